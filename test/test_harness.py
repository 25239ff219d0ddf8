"""The harness itself: contexts are isolated, executors deliver, spinning is bounded."""
import os
import time

from robur_testing import spin_until, session_domain_id


def test_domain_is_this_sessions():
    assert os.environ['ROS_DOMAIN_ID'] == str(session_domain_id())
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'


def test_pub_sub_on_each_executor(any_executor, node_factory):
    from std_msgs.msg import String
    pub_node, sub_node = node_factory('harness_pub'), node_factory('harness_sub')
    got = []
    sub_node.create_subscription(String, 'harness_chatter', lambda m: got.append(m.data), 10)
    pub = pub_node.create_publisher(String, 'harness_chatter', 10)
    any_executor.add_node(pub_node)
    any_executor.add_node(sub_node)

    def delivered():
        pub.publish(String(data='hello'))
        return bool(got)

    assert spin_until(any_executor, delivered, timeout=15.0)
    assert got[0] == 'hello'


def test_spin_until_gives_up_at_the_deadline(events_executor):
    start = time.monotonic()
    assert not spin_until(events_executor, lambda: False, timeout=0.3)
    assert 0.25 < time.monotonic() - start < 5.0


def test_contexts_are_fresh(ros_context):
    assert ros_context.ok()
