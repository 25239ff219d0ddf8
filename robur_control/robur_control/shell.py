"""main() of both nodes: rclpy init, one EventsExecutor, clean shutdown, exit 2 on bad input."""
import faulthandler
import signal
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor

from robur_control.params import StartupError


def run_node(node_class, argv=None):
    """Build ``node_class()`` and spin it until SIGINT/SIGTERM; returns the exit code."""
    rclpy.init(args=argv if argv is not None else sys.argv)
    try:
        try:
            node = node_class()
        except StartupError as error:
            print(f'{node_class.__name__}: invalid parameter {error}', file=sys.stderr)
            return 2
        executor = EventsExecutor()
        executor.add_node(node)
        stop = []
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: stop.append(True))
        # SIGUSR1 prints every thread's Python stack to stderr: a look inside a hung node.
        faulthandler.register(signal.SIGUSR1, all_threads=True)
        try:
            # EventsExecutor.spin() of rclpy 7.1.6 ignores the signals and never returns
            # (and spins a core, as robur_hw_sim measured); spin_once in a loop does not.
            while not stop and rclpy.ok():
                executor.spin_once(timeout_sec=0.1)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            executor.shutdown(timeout_sec=1.0)
            node.destroy_node()
        return 0
    finally:
        rclpy.try_shutdown()
