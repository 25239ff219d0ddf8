"""Shared test harness for the robur workspace (pytest plugin: ``robur_testing.plugin``).

Each test gets its own ``rclpy.Context`` on a ``ROS_DOMAIN_ID`` owned by this
test session, so tests neither hang on each other nor see each other's
traffic. Helpers spin an executor until a condition holds, with a deadline.
"""
from robur_testing.ros import (  # noqa: F401
    EXECUTORS,
    make_executor,
    spin_for,
    spin_until,
    session_domain_id,
)
