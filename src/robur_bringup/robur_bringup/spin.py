"""Spin nodes on one EventsExecutor until a signal, a condition or a deadline."""
import contextlib
import signal
import time

import rclpy
from rclpy.clock import Clock, ClockType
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


def spin_nodes(context, nodes, *, stop=None, wall_timeout=None, check_period=0.05):
    """Spin ``nodes`` until SIGINT/SIGTERM, ``stop()`` is true or ``wall_timeout`` passes.

    The EventsExecutor's spin with a timeout does not return while events keep arriving
    (measured: a lockstep run never came back), so a wall-clock timer on a hidden watch node
    checks the conditions every ``check_period`` s and completes the future the spin waits for.
    """
    executor = EventsExecutor(context=context)
    watch = rclpy.create_node('_robur_spin_watch', context=context, enable_rosout=False,
                              start_parameter_services=False)
    done = Future()
    deadline = None if wall_timeout is None else time.monotonic() + wall_timeout
    with stop_on_signals() as received:
        def check():
            if (received or (stop is not None and stop())
                    or (deadline is not None and time.monotonic() >= deadline)):
                done.set_result(True)

        watch.create_timer(check_period, check, clock=Clock(clock_type=ClockType.STEADY_TIME))
        for node in (*nodes, watch):
            executor.add_node(node)
        check()
        if not done.done():
            executor.spin_until_future_complete(done)
    for node in (*nodes, watch):
        executor.remove_node(node)
    watch.destroy_node()
    executor.shutdown(timeout_sec=1.0)
    return executor
