"""Spin nodes on one EventsExecutor until a signal, a condition or a deadline."""
import contextlib
import signal
import time

from rclpy.experimental import EventsExecutor
from rclpy.task import Future


@contextlib.contextmanager
def stop_on_signals(signals=(signal.SIGINT, signal.SIGTERM)):
    """Yield a list that becomes non-empty when one of ``signals`` arrives."""
    received = []

    def handler(signum, _frame):
        received.append(signum)

    previous = {s: signal.signal(s, handler) for s in signals}
    try:
        yield received
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def spin_nodes(context, nodes, *, stop=None, wall_timeout=None, slice_sec=0.05):
    """Spin ``nodes`` until SIGINT/SIGTERM, ``stop()`` is true or ``wall_timeout`` passes.

    The executor runs natively for ``slice_sec`` at a time (no Python per event), and the
    conditions are checked between slices. Returns the executor, already shut down.
    """
    executor = EventsExecutor(context=context)
    for node in nodes:
        executor.add_node(node)
    never = Future()
    deadline = None if wall_timeout is None else time.monotonic() + wall_timeout
    with stop_on_signals() as received:
        while not received and context.ok():
            if stop is not None and stop():
                break
            if deadline is not None and time.monotonic() >= deadline:
                break
            executor.spin_until_future_complete(never, timeout_sec=slice_sec)
    for node in nodes:
        executor.remove_node(node)
    executor.shutdown(timeout_sec=1.0)
    return executor
