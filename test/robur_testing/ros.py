"""rclpy helpers for tests: the session's domain id, executors, bounded spinning."""
import os
import time

# Fast DDS maps a domain to UDP ports; ids above 232 do not fit the port range.
_DOMAIN_SPAN = (101, 230)

EXECUTORS = ('events', 'single_threaded')


def session_domain_id() -> int:
    """The ROS_DOMAIN_ID this test session uses (ROBUR_TEST_DOMAIN_ID overrides)."""
    override = os.environ.get('ROBUR_TEST_DOMAIN_ID')
    if override:
        return int(override)
    lo, hi = _DOMAIN_SPAN
    return lo + os.getpid() % (hi - lo)


def make_executor(kind: str, context):
    """An executor of the named kind ('events' or 'single_threaded') on ``context``."""
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    if kind == 'single_threaded':
        from rclpy.executors import SingleThreadedExecutor
        return SingleThreadedExecutor(context=context)
    raise ValueError(f'unknown executor kind {kind!r}; expected one of {EXECUTORS}')


def spin_until(executor, predicate, timeout: float = 10.0, step: float = 0.01) -> bool:
    """Spin ``executor`` until ``predicate()`` is true; False if ``timeout`` (wall s) passes."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=step)
    return True


def spin_for(executor, duration: float, step: float = 0.01) -> None:
    """Spin ``executor`` for ``duration`` wall seconds."""
    deadline = time.monotonic() + duration
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=step)
