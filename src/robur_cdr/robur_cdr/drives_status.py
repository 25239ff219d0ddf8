"""The drive positions of a robur_msgs/DrivesStatus, read from its serialized (CDR) bytes.

wing_markers draws the linkages from the four motor angles of /drives/status; building the
whole message from its bytes (``rclpy.serialization.deserialize_message``: four DriveStatus
objects, their names and ten numbers each) costs about 22 µs, reading the names and the
positions with ``struct`` a fraction of that. Little-endian plain CDR, as in
``robur_cdr.joint_state``; anything else (big-endian, a truncated buffer) gives None and the
caller deserializes the message the ordinary way.
"""
import struct

_CDR_LE = b'\x00\x01'
_U32 = struct.Struct('<I')
_F64 = struct.Struct('<d')


def _align(off, size):
    """``off`` rounded up to ``size`` from the end of the 4-byte encapsulation header."""
    return off + (-(off - 4) % size)


def _string(raw, off):
    """(the string at ``off``, 4-aligned, the offset after it)."""
    off = _align(off, 4)
    (n,) = _U32.unpack_from(raw, off)
    if n < 1 or off + 4 + n > len(raw):
        raise ValueError('string beyond the buffer')
    return raw[off + 4:off + 3 + n].decode(), off + 4 + n


def read_drive_positions(raw):
    """{drive name: position} of the serialized DrivesStatus ``raw``, or None (not plain
    little-endian CDR, or not a whole message)."""
    if raw[:2] != _CDR_LE:
        return None
    try:
        _, off = _string(raw, 12)                      # past the stamp: frame_id
        off = _align(off, 8) + 8                       # supply_voltage
        off = _align(off, 4)
        (count,) = _U32.unpack_from(raw, off)
        off += 4
        if count > len(raw):
            raise ValueError('drive count beyond the buffer')
        positions = {}
        for _ in range(count):
            name, off = _string(raw, off)
            off = _align(off + 1, 8)                   # armed (bool), then position
            (positions[name],) = _F64.unpack_from(raw, off)
            off += 8 * 8 + 2                           # position .. temperature, 2 bytes
        if off > len(raw):
            return None
    except (struct.error, UnicodeDecodeError, ValueError):
        return None
    return positions
