"""DDS between two test hosts crosses the veth link, and nothing else is reachable."""
import os
import subprocess
import sys
import textwrap

import pytest

from robur_testing.netns import NetnsUnavailable, TwoHosts

TALKER = textwrap.dedent('''
    import time, rclpy
    from std_msgs.msg import String
    rclpy.init()
    node = rclpy.create_node('netns_talker')
    # Deep history: a reliable writer must not overwrite samples not yet acknowledged.
    pub = node.create_publisher(String, 'netns_chatter', 500)
    deadline = time.monotonic() + 20
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(0.5)  # matched on discovery; let the reliable handshake finish
    for i in range(200):
        pub.publish(String(data='x' * 1000 + str(i)))
        rclpy.spin_once(node, timeout_sec=0.005)
    time.sleep(1.0)
''')
LISTENER = textwrap.dedent('''
    import time, rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String
    rclpy.init()
    node = rclpy.create_node('netns_listener')
    got = set()
    node.create_subscription(String, 'netns_chatter', lambda m: got.add(m.data[1000:]),
                             QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE))
    deadline = time.monotonic() + 30
    while len(got) < 200 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(len(got))
''')


def test_dds_crosses_the_link_between_two_hosts():
    try:
        hosts = TwoHosts(f'{os.getpid() % 10000}')
        hosts.__enter__()
    except NetnsUnavailable as exc:
        pytest.fail(f'cannot create the two test hosts: {exc}')
    try:
        for host in (hosts.a, hosts.b):
            assert host.interfaces() == sorted(['lo', host.interface])
            assert all('default' not in r for r in host.routes()), host.routes()
        before = hosts.b.link_bytes()
        env = dict(os.environ)
        listener = hosts.b.popen([sys.executable, '-c', LISTENER],
                                 env={**env, 'ROS_STATIC_PEERS': hosts.a.address},
                                 stdout=subprocess.PIPE, text=True)
        talker = hosts.a.popen([sys.executable, '-c', TALKER],
                               env={**env, 'ROS_STATIC_PEERS': hosts.b.address})
        out, _ = listener.communicate(timeout=60)
        talker.wait(timeout=30)
        rx = hosts.b.link_bytes()[0] - before[0]
        assert int(out.strip().splitlines()[-1]) == 200
        assert rx > 200 * 1000, f'only {rx} bytes crossed the link'
    finally:
        hosts.__exit__(None, None, None)
