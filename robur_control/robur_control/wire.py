"""The controller's 1 kHz messages written straight as CDR bytes (``Publisher.publish`` sends them).

A /motor_commands JointState or a /wing/state WingState filled field by field (each setter
checks its value) and serialised by rclpy costs several times what packing the numbers into
the bytes of a template does. Each writer serialises its message once with distinct sentinel
values (rclpy's own layout: little-endian CDR), finds where the numbers sit, and then only
overwrites them; the bytes equal ``serialize_message`` of the message set field by field
(test_wire.py), up to the padding bytes, which CDR leaves unspecified.
"""
import struct

from rclpy.serialization import serialize_message
from robur_msgs.msg import MechanismState, WingState
from sensor_msgs.msg import JointState

from robur_control.controller_core import MECHANISM_FIELDS

NS = 1_000_000_000
_STAMP = struct.Struct('<iI')       # header.stamp, right after the 4-byte encapsulation
_SEC, _NANOSEC = 0x5EC0ED00, 0x0DDBA11
_MECHANISM = struct.Struct('<15d3?')     # MechanismState after its name: 15 float64, 3 bool


def _sentinels(first, count):
    return [first + 0.001953125 * k for k in range(count)]      # exact and distinct


def _template(msg):
    """(bytearray of ``msg`` serialised with the sentinel stamp, its bytes)."""
    msg.header.stamp.sec, msg.header.stamp.nanosec = _SEC, _NANOSEC
    raw = serialize_message(msg)
    if raw[:2] != b'\x00\x01' or raw[4:12] != _STAMP.pack(_SEC, _NANOSEC):
        raise RuntimeError('expected little-endian CDR from rclpy, the stamp first')
    return bytearray(raw), raw


def _offset(raw, packed):
    """Where ``packed`` is in ``raw``, found exactly once."""
    at = raw.find(packed)
    if at < 0 or raw.find(packed, at + 1) >= 0:
        raise RuntimeError('message template: a sentinel is not found exactly once')
    return at


class CommandWriter:
    """/motor_commands: JointState ``names`` with a position and a velocity each, no effort."""

    def __init__(self, names):
        n = len(names)
        self._values = struct.Struct(f'<{n}d')
        position, velocity = _sentinels(1.0e9, n), _sentinels(2.0e9, n)
        self._buffer, raw = _template(JointState(name=list(names), position=position,
                                                 velocity=velocity))
        self._position = _offset(raw, self._values.pack(*position))
        self._velocity = _offset(raw, self._values.pack(*velocity))

    def write(self, t_ns, positions, velocities):
        """The serialised JointState stamped ``t_ns``."""
        buffer = self._buffer
        _STAMP.pack_into(buffer, 4, *divmod(t_ns, NS))
        self._values.pack_into(buffer, self._position, *positions)
        self._values.pack_into(buffer, self._velocity, *velocities)
        return bytes(buffer)


class WingStateWriter:
    """/wing/state: mode, then the front and rear rows (``MECHANISM_FIELDS`` order)."""

    def __init__(self):
        self._modes = {}        # mode -> (buffer, front offset, rear offset)

    def _layout(self, mode):
        rows = [_sentinels(3.0e9, 15) + [True, False, True],
                _sentinels(4.0e9, 15) + [False, True, False]]
        mechanisms = []
        for name, row in zip(('front', 'rear'), rows):
            m = MechanismState(name=name)
            for field, value in zip(MECHANISM_FIELDS, row):
                setattr(m, field, value)
            mechanisms.append(m)
        buffer, raw = _template(WingState(mode=mode, front=mechanisms[0], rear=mechanisms[1]))
        layout = buffer, *(_offset(raw, _MECHANISM.pack(*row)) for row in rows)
        self._modes[mode] = layout
        return layout

    def write(self, t_ns, mode, front, rear):
        """The serialised WingState stamped ``t_ns``; ``front``, ``rear``: 15 floats, 3 bools."""
        buffer, at_front, at_rear = self._modes.get(mode) or self._layout(mode)
        _STAMP.pack_into(buffer, 4, *divmod(t_ns, NS))
        _MECHANISM.pack_into(buffer, at_front, *front)
        _MECHANISM.pack_into(buffer, at_rear, *rear)
        return bytes(buffer)
