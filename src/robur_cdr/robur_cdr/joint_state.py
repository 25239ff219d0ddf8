"""A sensor_msgs/JointState read straight from its serialized (CDR) bytes, without rclpy.

hw_sim's /motor_commands subscription and the controller's /joint_states subscription are raw
(the 1 kHz lockstep path); building a JointState message from the bytes
(``rclpy.serialization.deserialize_message``: the message, its header and stamp objects, each
field's setter checks) costs about 11 µs, reading the five fields with ``struct`` about a
third of that. Both nodes read here, so neither depends on the other. Little-endian plain CDR, as the ROS 2 middlewares
write it: a 4-byte encapsulation header, then each value aligned to its size from the end of
that header. Anything else (big-endian, a truncated or inconsistent buffer) gives None, and
the caller deserializes the message the ordinary way. ``JointStateReader`` is the same
reader with a fast path for the one layout a publisher sends every tick (its bytes matched
against a template, the doubles unpacked with one precompiled ``struct``).
"""
import struct
from typing import NamedTuple

_CDR_LE = b'\x00\x01'
_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')
NS = 1_000_000_000


class JointStateFields(NamedTuple):
    """The fields of a JointState that the nodes read (stamp in integer ns)."""

    stamp_ns: int
    name: list
    position: tuple
    velocity: tuple
    effort: tuple

    @classmethod
    def of(cls, msg):
        """The same fields of a deserialized JointState message."""
        stamp = msg.header.stamp
        return cls(stamp.sec * NS + stamp.nanosec, msg.name, msg.position, msg.velocity,
                   msg.effort)


def _encoded_names(names):
    """The CDR bytes of a sequence<string>, from its count on (offset 4-aligned)."""
    out = _U32.pack(len(names))
    for name in names:
        data = name.encode() + b'\x00'
        out += _U32.pack(len(data)) + data
        out += b'\x00' * (-len(out) % 4)
    return out


def _names_mask(names):
    """``_encoded_names(names)`` with 0xff for each byte of a count or a string, 0 for padding."""
    out = b'\xff' * 4
    for name in names:
        out += b'\xff' * (4 + len(name.encode()) + 1)
        out += b'\x00' * (-len(out) % 4)
    return out


def read_joint_state(raw, usual_names):
    """``JointStateFields`` of the serialized JointState ``raw``, or None (not plain little-endian
    CDR, or not a whole message). ``usual_names``: the name list most messages carry; when
    the bytes spell it, that very list is the result's ``name`` (no decoding)."""
    if raw[:2] != _CDR_LE:
        return None
    try:
        sec, nanosec = _STAMP.unpack_from(raw, 4)
        (n,) = _U32.unpack_from(raw, 12)
        off = _align(16 + n, 4)                     # past frame_id
        usual = _names_bytes(usual_names)
        if raw[off:off + len(usual)] == usual:
            names, off = usual_names, off + len(usual)
        else:
            names, off = _read_names(raw, off)
        values = []
        for _ in range(3):
            off = _align(off, 4)
            (count,) = _U32.unpack_from(raw, off)
            off += 4
            if count:
                off = _align(off, 8)
                values.append(struct.unpack_from(f'<{count}d', raw, off))
                off += 8 * count
            else:
                values.append(())
    except (struct.error, UnicodeDecodeError, ValueError):
        return None
    if off > len(raw):
        return None
    return JointStateFields(sec * NS + nanosec, names, *values)


class JointStateReader:
    """``read_joint_state(raw, usual_names)``, the same result for every input, faster for the
    usual layout: an empty frame_id, ``usual_names``, and value counts among ``counts``
    ((position, velocity, effort) per layout; default n, n and 0 or n, with n names).

    Each layout is a template: its length, its bytes that never vary (the encapsulation's
    first two, the frame_id, the names, the counts), read by one precompiled ``struct``, and
    one more for the stamp and the doubles; both skip the padding, as the reader does, and
    what follows the last value. A buffer of a template's length (up to 7 bytes more) whose
    fixed bytes match is read by that struct; any other goes to ``read_joint_state``.
    """

    def __init__(self, usual_names, counts=None):
        self.usual_names = usual_names
        n = len(usual_names)
        self._layouts = {}
        for layout in counts or ((n, n, 0), (n, n, n)):
            size, template = _template(usual_names, layout)
            for extra in range(8):      # (serializers pad the end, up to an 8-byte multiple)
                self._layouts.setdefault(size + extra, []).append(template)

    def __call__(self, raw):
        return self.read(raw)[0]

    def read(self, raw):
        """(``JointStateFields`` or None, as ``__call__``; the doubles (position, velocity,
        effort) in one tuple when ``raw`` has a template's layout, else None)."""
        for fixed_unpack, fixed, values_unpack, a, b in self._layouts.get(len(raw), ()):
            if fixed_unpack(raw) == fixed:
                v = values_unpack(raw)
                return JointStateFields(v[0] * NS + v[1], self.usual_names, v[2:a], v[a:b],
                                        v[b:]), v[2:]
        return read_joint_state(raw, self.usual_names), None


def _template(names, counts):
    """(length, (unpack of the fixed bytes, their values, unpack of the stamp and doubles,
    end index of the positions, of the velocities)) of the CDR bytes of a JointState with an
    empty frame_id, ``names`` and ``counts`` (position, velocity, effort) doubles."""
    segments = [('fixed', _CDR_LE), ('skip', 2), ('values', 'iI', 8),
                ('fixed', _U32.pack(1) + b'\x00')]       # frame_id '': length 1, terminator
    off = 17

    def pad(size):
        n = -(off - 4) % size
        if n:
            segments.append(('skip', n))
        return off + n

    off = pad(4)
    segments.append(('fixed', _encoded_names(names)))     # (4-aligned at its end)
    off += len(segments[-1][1])
    for count in counts:
        off = pad(4)
        segments.append(('fixed', _U32.pack(count)))
        off += 4
        if count:
            off = pad(8)
            segments.append(('values', f'{count}d', 8 * count))
            off += 8 * count
    fixed_format, values_format, fixed = '<', '<', []
    for kind, *what in segments:
        size = len(what[0]) if kind == 'fixed' else what[-1]
        if kind == 'fixed':
            fixed_format += f'{size}s'
            fixed.append(what[0])
        else:
            fixed_format += f'{size}x'
        values_format += what[0] if kind == 'values' else f'{size}x'
    a = 2 + counts[0]
    return off, (struct.Struct(fixed_format).unpack_from, tuple(fixed),
                 struct.Struct(values_format).unpack_from, a, a + counts[1])


def _align(off, size):
    """``off`` rounded up to ``size`` from the end of the encapsulation header."""
    return off + (-(off - 4) % size)


def _read_names(raw, off):
    (count,) = _U32.unpack_from(raw, off)
    off += 4
    if count > len(raw):
        raise ValueError('name count beyond the buffer')
    names = []
    for _ in range(count):
        off = _align(off, 4)
        (n,) = _U32.unpack_from(raw, off)
        if n < 1 or off + 4 + n > len(raw):
            raise ValueError('string beyond the buffer')
        names.append(raw[off + 4:off + 3 + n].decode())
        off += 4 + n
    return names, off


_NAMES_BYTES = {}


def _names_bytes(names):
    key = tuple(names)
    if key not in _NAMES_BYTES:
        _NAMES_BYTES[key] = _encoded_names(names)
    return _NAMES_BYTES[key]


class UsualReader:
    """``read_joint_state(raw, names)``, one ``struct`` read when the bytes have the layout of
    the usual message: an empty frame_id, ``names``, and as many positions, velocities and
    efforts (hw_sim's /joint_states); any other message is read by ``read_joint_state``."""

    def __init__(self, names):
        if not names:
            raise ValueError('UsualReader: no names (empty arrays are not padded)')
        self.names, n = names, len(names)
        self._frame = _U32.pack(1) + b'\x00'               # frame_id '' (then 3 bytes padding)
        # The names' bytes as an integer, their padding (unspecified bytes) masked out.
        spelled = _names_bytes(names)
        self._names = int.from_bytes(spelled, 'little')
        self._mask = int.from_bytes(_names_mask(names), 'little')
        off, fmt = 20 + len(spelled), '<'
        self._at = off
        for _ in range(3):                                 # count, padding to 8, n doubles
            pad = -off % 8      # (off + 4, after the count, from the end of the header)
            fmt += f'I{pad}x{n}d'
            off += 4 + pad + 8 * n
        self._values = struct.Struct(fmt)
        self._end = off

    def read(self, raw):
        """``JointStateFields`` of ``raw``, or None as ``read_joint_state`` gives it."""
        if (raw[:2] != _CDR_LE or raw[12:17] != self._frame or len(raw) < self._end
                or int.from_bytes(raw[20:self._at], 'little') & self._mask != self._names):
            return read_joint_state(raw, self.names)
        values = self._values.unpack_from(raw, self._at)
        n = len(self.names)
        if values[0] != n or values[n + 1] != n or values[2 * n + 2] != n:
            return read_joint_state(raw, self.names)
        sec, nanosec = _STAMP.unpack_from(raw, 4)
        return JointStateFields(sec * NS + nanosec, self.names, values[1:n + 1],
                                values[n + 2:2 * n + 2], values[2 * n + 3:])
