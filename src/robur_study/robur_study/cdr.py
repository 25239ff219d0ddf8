"""CDR of many messages of one fixed layout at once, byte for byte as rosbags writes them.

A message whose strings and sequences have fixed lengths (joint names, four drives, one
mode) holds each of its numbers at a fixed byte offset. ``Layout`` finds those offsets from
rosbags itself, never from CDR rules of its own: it serialises the message with every number
0, then once per number with that number alone set to a value whose bytes are all nonzero,
and takes where the two serialisations differ. ``pack`` fills a chunk's columns into copies
of the zero message with numpy, one vector assignment per number: about 1 µs a message
where building and serialising rosbags' message objects takes about 20 (bench_engine.py).
"""
import struct

import numpy as np

# A value per kind whose every byte is nonzero, so its offset and width show in a diff.
_MARKS = {'f8': struct.unpack('<d', bytes(range(1, 9)))[0], 'i4': 0x01020304,
          'u4': 0x01020304, 'u1': 1}


class Layout:
    """The byte offsets of ``kinds`` (numpy kinds 'f8', 'i4', 'u4', 'u1') in the CDR of
    ``build(values)``, serialised by ``serialize`` (rosbags' ``serialize_cdr``)."""

    def __init__(self, serialize, build, kinds):
        zero = [0] * len(kinds)
        self.template = np.frombuffer(bytes(serialize(build(zero))), np.uint8)
        offsets = []
        for i, kind in enumerate(kinds):
            values = list(zero)
            values[i] = _MARKS[kind]
            data = np.frombuffer(bytes(serialize(build(values))), np.uint8)
            width = np.dtype(kind).itemsize
            changed = np.flatnonzero(data != self.template) if len(data) == len(
                self.template) else None
            if changed is None or len(changed) != width or changed[-1] - changed[0] != width - 1:
                raise ValueError(f'value {i} ({kind}) is not at one fixed offset')
            offsets.append(int(changed[0]))
        self.names = [f'v{i}' for i in range(len(kinds))]
        self.dtype = np.dtype({'names': self.names, 'formats': ['<' + k for k in kinds],
                               'offsets': offsets, 'itemsize': len(self.template)})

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
