"""The CDR writers: their bytes read back (rclpy) as the messages set field by field."""
import math
import random

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from robur_msgs.msg import WingState
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from robur_control.controller_core import MECHANISM_FIELDS, MOTORS
from robur_control.messages import stamp_ns, window_to_msg
from robur_control.window import JOINTS, Window, wire_time
from robur_control.wire import CommandWriter, TrajectoryWriter, WingStateWriter, read_trajectory


def bits(values):
    return [float(v).hex() for v in values]       # (NaN, -0.0 compared too)


def assert_whole(raw, msg_type):
    """No byte past the message (a bag reader refuses them): one less does not read."""
    with pytest.raises(RuntimeError):
        deserialize_message(raw[:-1], msg_type)


def number(rng):
    return rng.choice((rng.uniform(-1e3, 1e3), -0.0, math.nan, math.inf, 1e308, 5e-324))


def test_commands_read_back_as_the_joint_state_written():
    rng = random.Random(5)
    writer = CommandWriter(MOTORS)
    for _ in range(200):
        t_ns = rng.randrange(0, 2 ** 31 * 10 ** 9)
        positions, velocities = ([number(rng) for _ in MOTORS] for _ in range(2))
        raw = writer.write(t_ns, positions, velocities)
        msg = deserialize_message(raw, JointState)
        assert msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec == t_ns
        assert msg.header.frame_id == '' and msg.name == list(MOTORS) and len(msg.effort) == 0
        assert bits(msg.position) == bits(positions) and bits(msg.velocity) == bits(velocities)
        assert_whole(raw, JointState)


def test_wing_states_read_back_field_by_field_in_every_mode():
    rng = random.Random(6)
    writer = WingStateWriter()
    for _ in range(300):
        mode = rng.choice(('redundant', 'paper', 'rest', 'hold', '', 'x' * rng.randrange(9)))
        t_ns = rng.randrange(0, 2 ** 31 * 10 ** 9)
        rows = [[number(rng) for _ in range(15)] + [rng.random() < 0.5 for _ in range(3)]
                for _ in range(2)]
        raw = writer.write(t_ns, mode, *rows)
        msg = deserialize_message(raw, WingState)
        assert msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec == t_ns
        assert (msg.mode, msg.front.name, msg.rear.name) == (mode, 'front', 'rear')
        for state, row in zip((msg.front, msg.rear), rows):
            got = [getattr(state, name) for name in MECHANISM_FIELDS]
            assert bits(got[:15]) == bits(row[:15]) and got[15:] == row[15:]
        assert_whole(raw, WingState)


def random_window(rng):
    n = rng.randrange(2, 120)
    times = np.cumsum([rng.uniform(1e-4, 0.01) for _ in range(n)]) - 1e-4
    values = [[[number(rng) for _ in range(n)] for _ in JOINTS] for _ in range(3)]
    return Window(rng.randrange(0, 2 ** 31 * 10 ** 9), times, *values)


def test_trajectories_written_read_back_as_window_to_msg_gives_them():
    rng = random.Random(7)
    writer = TrajectoryWriter()
    for _ in range(100):
        window = random_window(rng)
        raw = writer.write(window)
        assert_whole(raw, JointTrajectory)
        got = deserialize_message(raw, JointTrajectory)
        want = window_to_msg(window)
        assert got.header == want.header and got.joint_names == want.joint_names
        assert [p.time_from_start for p in got.points] == [p.time_from_start for p in want.points]
        for kind in ('positions', 'velocities', 'accelerations', 'effort'):
            assert [bits(getattr(p, kind)) for p in got.points] == \
                [bits(getattr(p, kind)) for p in want.points]


def test_trajectories_read_from_the_bytes_as_from_the_message():
    rng = random.Random(8)
    writer = TrajectoryWriter()
    for k in range(100):
        window = random_window(rng)
        msg = window_to_msg(window)
        # (rclpy's bytes, or a message's own size, as a DDS reader gets it)
        raw = serialize_message(msg) if k % 2 else writer.write(window)
        start_ns, names, times, *rows = read_trajectory(raw)
        assert start_ns == stamp_ns(msg.header.stamp) and names == msg.joint_names
        assert bits(times) == bits(wire_time(p.time_from_start.sec, p.time_from_start.nanosec)
                                   for p in msg.points)
        for kind, values in zip(('positions', 'velocities', 'accelerations'), rows):
            assert bits(values.ravel()) == bits(x for p in msg.points for x in getattr(p, kind))


def test_other_trajectories_and_bad_bytes_are_left_to_rclpy():
    rng = random.Random(9)
    msg = window_to_msg(random_window(rng))
    raw = serialize_message(msg)
    assert read_trajectory(b'\x00\x00' + raw[2:]) is None       # big-endian
    for cut in range(len(raw)):
        got = read_trajectory(raw[:cut])        # never an exception
        assert got is None or bits(got[3].ravel()) == bits(read_trajectory(raw)[3].ravel())
    for edit in (lambda m: setattr(m.points[1], 'effort', [0.0, 0.0]),
                 lambda m: setattr(m.points[2], 'velocities', [0.0]),
                 lambda m: setattr(m, 'joint_names', ['dihedral']),
                 lambda m: setattr(m, 'points', [])):
        other = window_to_msg(random_window(rng))
        edit(other)
        assert read_trajectory(serialize_message(other)) is None
    for _ in range(300):
        noise = b'\x00\x01' + bytes(rng.randrange(256) for _ in range(rng.randrange(300)))
        read_trajectory(noise)      # (None or some fields; no exception)
