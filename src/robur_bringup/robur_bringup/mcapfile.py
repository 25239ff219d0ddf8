"""MCAP plumbing for the recorder: a crash-tolerant output stream and zstd for `mcap`.

`CheckpointFile` keeps the file a complete MCAP at every checkpoint: it buffers what the
`mcap.Writer` writes and, on each flush, writes it in one ``pwrite`` followed by a provisional
tail (DataEnd + a Footer with no summary + the magic) that the next checkpoint overwrites.
A recorder killed with SIGKILL therefore leaves a file that readers open by scanning records
(rosbags' ``meta_scan``, mcap's non-indexed reader); it loses only what came after the last
checkpoint. A clean close writes the real summary and footer and truncates the file there.
"""
import os
import struct

MAGIC = b'\x89MCAP0\r\n'
_OP_FOOTER = 0x02
_OP_DATA_END = 0x0F
# DataEnd(data_section_crc=0), Footer(summary_start=0, summary_offset_start=0, summary_crc=0).
PROVISIONAL_TAIL = (struct.pack('<BQI', _OP_DATA_END, 4, 0)
                    + struct.pack('<BQQQI', _OP_FOOTER, 20, 0, 0, 0) + MAGIC)


class CheckpointFile:
    """A write-only binary stream for `mcap.Writer` that is a valid MCAP at each flush."""

    def __init__(self, path):
        # O_EXCL: never clobber an earlier recording.
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self._buf = bytearray()
        self._pos = 0

    def write(self, data) -> int:
        self._buf += data
        return len(data)

    def tell(self) -> int:
        return self._pos + len(self._buf)

    def flush(self) -> None:
        """Write what is buffered plus the provisional tail (one system call)."""
        if self._buf:
            self._pwrite_all(bytes(self._buf) + PROVISIONAL_TAIL, self._pos)
            self._pos += len(self._buf)
            self._buf.clear()

    def close(self) -> None:
        """Write the rest and cut the file where the writer stopped (drops the tail)."""
        if self._fd < 0:
            return
        try:
            if self._buf:
                self._pwrite_all(bytes(self._buf), self._pos)
                self._pos += len(self._buf)
                self._buf.clear()
            os.ftruncate(self._fd, self._pos)
            os.fsync(self._fd)
        finally:
            os.close(self._fd)
            self._fd = -1

    def _pwrite_all(self, data: bytes, offset: int) -> None:
        view = memoryview(data)
        while view:
            written = os.pwrite(self._fd, view, offset)
            view = view[written:]
            offset += written


class _BackportsZstd:
    """The two `zstandard` functions `mcap` calls, on top of the stdlib-style backport."""

    def __init__(self, module):
        self._zstd = module

    def compress(self, data: bytes) -> bytes:
        return self._zstd.compress(data)

    def decompress(self, data: bytes, max_output_size: int = 0) -> bytes:
        return self._zstd.decompress(data)


def ensure_zstd() -> None:
    """Give `mcap` zstd chunk (de)compression when `zstandard` is not installed.

    The pinned venv ships `backports.zstd` (a rosbags dependency) but not `zstandard`, which is
    the only zstd binding `mcap` 1.6 looks for.
    """
    import mcap.stream_reader
    import mcap.writer
    if mcap.writer.zstandard is not None and mcap.stream_reader.zstandard is not None:
        return
    try:
        from compression import zstd  # Python >= 3.14
    except ImportError:
        from backports import zstd
    shim = _BackportsZstd(zstd)
    if mcap.writer.zstandard is None:
        mcap.writer.zstandard = shim
    if mcap.stream_reader.zstandard is None:
        mcap.stream_reader.zstandard = shim
