"""The resynchronising frame scanner both MicroStrain parsers (3DM-GX1 and MIP) are built on.

A frame starts with a sync sequence, its length follows from a fixed-size header, and a checksum
closes it. ``feed`` accepts any chunking (single bytes, split or merged frames). Bytes that
cannot start a frame are discarded and counted; a candidate whose checksum fails is counted and
only its first byte is dropped, so a real frame starting inside it is still found. A trailing
partial sync sequence is kept for the next chunk.
"""

from __future__ import annotations

from collections.abc import Callable

from mas.inclinometer.attitude import ParserStats


class FrameScanner:
    """Cuts checksummed frames out of a byte stream, counting everything it drops in ``stats``.

    ``frame_length(buf, start)`` gives the whole frame's length once ``header_len`` bytes from
    ``start`` (the sync's first byte) are in; ``checksum_ok(frame)`` checks a complete frame.
    """

    def __init__(
        self,
        sync: bytes,
        header_len: int,
        frame_length: Callable[[bytearray, int], int],
        checksum_ok: Callable[[bytes], bool],
        stats: ParserStats,
    ) -> None:
        if not sync or header_len < len(sync):
            raise ValueError("FrameScanner: need a sync sequence inside the header")
        self._sync = sync
        self._header_len = header_len
        self._frame_length = frame_length
        self._checksum_ok = checksum_ok
        self.stats = stats
        self._buf = bytearray()

    def feed(self, data: bytes | bytearray | memoryview) -> list[bytes]:
        """The complete frames with a good checksum that ``data`` finishes, in order."""
        self._buf += data
        buf = self._buf
        out: list[bytes] = []
        start = 0
        while True:
            head = buf.find(self._sync, start)
            if head < 0:
                keep = self._partial_sync(start)
                self.stats.discarded_bytes += len(buf) - start - keep
                start = len(buf) - keep
                break
            self.stats.discarded_bytes += head - start
            start = head
            if len(buf) - start < self._header_len:
                break
            total = self._frame_length(buf, start)
            if len(buf) - start < total:
                break
            frame = bytes(buf[start : start + total])
            if self._checksum_ok(frame):
                out.append(frame)
                start += total
            else:
                self.stats.checksum_errors += 1
                self.stats.discarded_bytes += 1
                start += 1
        del buf[:start]
        return out

    def _partial_sync(self, start: int) -> int:
        """How many trailing bytes (after ``start``) could begin the next sync sequence."""
        buf = self._buf
        for k in range(min(len(self._sync) - 1, len(buf) - start), 0, -1):
            if buf.endswith(self._sync[:k]):
                return k
        return 0

    @property
    def pending_bytes(self) -> int:
        """Bytes held while waiting for the rest of a frame."""
        return len(self._buf)
