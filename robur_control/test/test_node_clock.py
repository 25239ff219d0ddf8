"""robur_control.node_clock: periodic work on the node clock without a ROS-time timer."""
from rclpy.parameter import Parameter
from rclpy.time import Time
from rosgraph_msgs.msg import Clock

from robur_testing import spin_until

from robur_control.node_clock import NodeClockPeriodic

MS = 1_000_000


def _sim_time_node(events_executor, node_factory, name):
    """(a sim-time node, a /clock publisher of another node), both spun by the executor."""
    node = node_factory(name, parameter_overrides=[Parameter('use_sim_time', value=True)])
    source = node_factory(f'{name}_clock_source')
    clock = source.create_publisher(Clock, '/clock', 10)
    for n in (node, source):
        events_executor.add_node(n)
    return node, clock


def test_under_sim_time_it_fires_once_per_period_skips_missed_ones_and_follows_a_reset(
        events_executor, node_factory):
    node, clock = _sim_time_node(events_executor, node_factory, 'periodic')
    calls = []
    periodic = NodeClockPeriodic(node, 0.05, lambda: calls.append(node.get_clock().now()
                                                                  .nanoseconds), sim_time=True)
    assert spin_until(events_executor, lambda: clock.get_subscription_count() > 0, 5.0)

    def step_to(t_ns):
        clock.publish(Clock(clock=Time(nanoseconds=t_ns).to_msg()))
        assert spin_until(events_executor, lambda: node.get_clock().now().nanoseconds == t_ns,
                          2.0)

    for k in range(1, 501):                      # 0.5 s in 1 ms steps
        step_to(k * MS)
    assert calls == [k * 50 * MS for k in range(1, 11)]
    step_to(730 * MS)                            # a jump over three periods: one call
    step_to(749 * MS)
    assert calls[10:] == [730 * MS]
    step_to(750 * MS)                            # back on the period grid
    step_to(10 * MS)                             # the clock went back: due again 50 ms later
    step_to(59 * MS)
    step_to(60 * MS)
    assert calls[11:] == [750 * MS, 60 * MS]
    assert periodic.handle is not None


def test_added_periodic_work_shares_the_clock_hook_each_on_its_own_period(events_executor,
                                                                          node_factory):
    node, clock = _sim_time_node(events_executor, node_factory, 'periodic2')
    calls = []
    periodic = NodeClockPeriodic(node, 0.05, lambda: calls.append(('a', node.get_clock().now()
                                                                   .nanoseconds)), sim_time=True)
    periodic.add(0.2, lambda: calls.append(('b', node.get_clock().now().nanoseconds)))
    assert spin_until(events_executor, lambda: clock.get_subscription_count() > 0, 5.0)
    for k in range(1, 401):
        clock.publish(Clock(clock=Time(nanoseconds=k * MS).to_msg()))
        assert spin_until(events_executor,
                          lambda: node.get_clock().now().nanoseconds == k * MS, 2.0)
    expected = sorted([('a', k * 50 * MS) for k in range(1, 9)]
                      + [('b', k * 200 * MS) for k in range(1, 3)], key=lambda c: c[1])
    assert calls == expected          # at a shared due time, in the order they were added
    assert len(periodic.entries) == 1 + 1 and periodic.handle is not None
