"""A one-line progress bar on stderr (only when stderr is a terminal)."""
import sys
import time


class Progress:
    """``update(done)`` redraws ``[####....]  42%  label`` at most 10 times per second."""

    def __init__(self, total: float, label: str, unit: str = 's', stream=None):
        self.total = max(total, 1e-9)
        self.label = label
        self.unit = unit
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty()
        self._last = 0.0

    def update(self, done: float) -> None:
        now = time.monotonic()
        if not self.enabled or now - self._last < 0.1:
            return
        self._last = now
        frac = min(max(done / self.total, 0.0), 1.0)
        bar = '#' * int(30 * frac)
        self.stream.write(f'\r[{bar:<30}] {100 * frac:3.0f}%  {self.label} '
                          f'{done:.1f}/{self.total:g} {self.unit}')
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write('\r' + ' ' * 79 + '\r')
            self.stream.flush()
