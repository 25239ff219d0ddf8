"""CDR of many messages of one fixed layout at once, byte for byte as rosbags writes them.

A message whose strings and sequences have fixed lengths (joint names, four drives, one
mode, a window's points) holds each of its numbers at a fixed byte offset. ``Layout`` finds
those offsets from rosbags itself, never from CDR rules of its own: it serialises the
message once with every number 0 and once with every number of 4 or 8 bytes set to a value
of its own (a byte pattern found once in the result), and once per 1-byte number (a flag)
set to 1 alone, taken where that serialisation differs from the zero one; then it checks
that the offsets rebuild the marked serialisation. ``pack`` fills a chunk's columns into
copies of the zero message with numpy, one vector assignment per number.
"""
import struct

import numpy as np

_MAX = 1 << 12              # numbers a layout can mark (two 6-bit digits of each mark)


def _mark(kind, i):
    """The value marking number ``i`` and its bytes: the signature 0xA7 0x5C (8 bytes) or
    0x5C 0xA7 (4 bytes), then ``i`` in 6-bit digits (bytes below 0x40, so no signature can
    start inside a mark, nor in ASCII names); doubles near 1.06."""
    digits = bytes((i & 63, i >> 6 & 63))
    if kind == 'f8':
        data = b'\xa7\x5c' + digits + b'\x00\x01\xf1\x3f'
        return struct.unpack('<d', data)[0], data
    data = b'\x5c\xa7' + digits
    return struct.unpack('<' + {'i4': 'i', 'u4': 'I'}[kind], data)[0], data


class Layout:
    """The byte offsets of ``kinds`` (numpy kinds 'f8', 'i4', 'u4', 'u1') in the CDR of
    ``build(values)``, serialised by ``serialize`` (rosbags' ``serialize_cdr``)."""

    def __init__(self, serialize, build, kinds):
        if len(kinds) >= _MAX:
            raise ValueError(f'{len(kinds)} numbers: at most {_MAX - 1}')

        def cdr(values):
            return bytes(serialize(build(values)))
        zero = [0] * len(kinds)
        template = cdr(zero)
        marks = [_mark(k, i) if k != 'u1' else (0, None) for i, k in enumerate(kinds)]
        marked = cdr([value for value, _ in marks])
        offsets = []
        for i, (kind, (_, data)) in enumerate(zip(kinds, marks)):
            if data is not None:
                at = marked.find(data)
                if at < 0 or marked.find(data, at + 1) >= 0 or len(marked) != len(template):
                    raise ValueError(f'value {i} ({kind}) is not at one fixed offset')
            else:
                flag = cdr(zero[:i] + [1] + zero[i + 1:])
                changed = [j for j, (a, b) in enumerate(zip(flag, template)) if a != b]
                if len(flag) != len(template) or len(changed) != 1:
                    raise ValueError(f'value {i} ({kind}) is not at one fixed offset')
                at = changed[0]
            offsets.append(at)
        self.template = np.frombuffer(template, np.uint8)
        self.names = [f'v{i}' for i in range(len(kinds))]
        self.dtype = np.dtype({'names': self.names, 'formats': ['<' + k for k in kinds],
                               'offsets': offsets, 'itemsize': len(template)})
        if bytes(self.pack([[value] for value, _ in marks])[0]) != marked:
            raise ValueError('the numbers do not rebuild the message')

    def pack(self, columns):
        """The serialised messages (memoryviews, in row order) of ``columns``: one array of
        n values per number, in ``kinds`` order."""
        n = len(columns[0])
        raw = np.tile(self.template, n)
        rows = raw.view(self.dtype)
        for name, column in zip(self.names, columns):
            rows[name] = column
        size = self.dtype.itemsize
        view = memoryview(raw.tobytes())
        return [view[i:i + size] for i in range(0, n * size, size)]
