"""Periodic callbacks on a node's clock without a ROS-time timer under sim time.

On rclpy 7.1.6's EventsExecutor a timer on ROS time makes every /clock update expensive.
Measured in ``bench/bench_hw_sim.py``'s message skeleton at 1 kHz: with one such timer in
the generator it runs at 6.2× real time, without it 9.6× (about 55 µs a tick), and with a
clock-jump callback doing the timer's job 7.7× (about 25 µs a tick). Such timers can also
miss single clock steps after a large jump. Under sim time these nodes therefore
run their periodic work from a jump callback; on the wall clock, from a plain timer.
"""
from rclpy.clock import JumpThreshold
from rclpy.duration import Duration

_FORWARD = JumpThreshold(min_forward=Duration(nanoseconds=1), min_backward=None,
                         on_clock_change=False)
_ANY = JumpThreshold(min_forward=Duration(nanoseconds=1), min_backward=Duration(nanoseconds=-1),
                     on_clock_change=True)


def on_every_clock_update(node, callback, backward=False):
    """Call ``callback()`` after each forward step of the node's (ROS) clock (and each backward
    one with ``backward``); keep the returned handle alive."""
    return node.get_clock().create_jump_callback(_ANY if backward else _FORWARD,
                                                 post_callback=lambda _: callback())


class NodeClockPeriodic:
    """``callback()`` every ``period`` s of the node clock: a timer, or under sim time a jump
    callback that fires once per update that reaches the next due time (missed periods are
    skipped, as a timer does). ``add`` puts more periodic work on the same jump callback: each
    one the clock calls costs about as much as a /clock update's own work."""

    def __init__(self, node, period, callback, sim_time):
        self.node, self.sim_time = node, sim_time
        self.entries = []           # [period ns, due ns, callback] under sim time
        self.timers = []
        self.handle = (on_every_clock_update(node, self._on_update, backward=True) if sim_time
                       else None)
        self.add(period, callback)

    def add(self, period, callback):
        """Also ``callback()`` every ``period`` s, from now."""
        if not self.sim_time:
            self.timers.append(self.node.create_timer(period, callback))
            return
        period_ns = round(period * 1e9)
        self.entries.append([period_ns, self.node.get_clock().now().nanoseconds + period_ns,
                             callback])

    def _on_update(self):
        now = self.node.get_clock().now().nanoseconds
        for entry in self.entries:
            period_ns, due_ns, callback = entry
            if now + period_ns < due_ns:      # the clock went back (a restarted sim)
                entry[1] = due_ns = now + period_ns
            if now < due_ns:
                continue
            entry[1] = due_ns + period_ns * ((now - due_ns) // period_ns + 1)
            callback()
