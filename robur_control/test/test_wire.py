"""The CDR writers: their bytes read back (rclpy) as the messages set field by field."""
import math
import random

from rclpy.serialization import deserialize_message, serialize_message
from robur_msgs.msg import WingState
from sensor_msgs.msg import JointState

from robur_control.controller_core import MECHANISM_FIELDS, MOTORS
from robur_control.wire import CommandWriter, WingStateWriter


def bits(values):
    return [float(v).hex() for v in values]       # (NaN, -0.0 compared too)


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
        assert len(raw) == len(serialize_message(msg))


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
        assert len(raw) == len(serialize_message(msg))
