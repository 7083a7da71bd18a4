"""Crash-safe telemetry log: MCAP with JSON channels (Foxglove and PlotJuggler open it).

    with Recorder("run.mcap", metadata={"supervisor": "full"}) as rec:
        for each cycle:
            rec.write("/rcs/decision", t_ns, {"v_d": 0.4, "case": "none"})
            rec.write("/rcs/command", t_ns, {...})
            rec.flush()                      # end of cycle: one write(2) to the file

    for channel, t_ns, msg in read_records("run.mcap", channel="/rcs/command"): ...

Crash safety, and why it holds:

- The file is an MCAP *stream*: magic, header, then schema/channel records before their first
  message, then messages, unchunked. A streaming reader needs nothing else; the summary that
  ``close()`` appends (statistics, repeated channels, footer) is an optional index. So a file
  cut anywhere is readable up to its last complete record.
- Records are encoded into memory and reach the kernel in one ``write(2)`` per ``flush()``
  (one cycle). SIGKILL cannot undo data already handed to the kernel, so a kill loses at most
  the cycle being encoded or written; a torn write leaves a truncated last record, which
  ``read_records`` drops. ``fsync`` runs every ``fsync_interval_s`` (default 1 s) and at close,
  which bounds the loss on power failure too.
- Nothing grows in memory with the length of the run (unchunked MCAP keeps no message index).
  ``mcap recover`` (the MCAP CLI) can rewrite a crashed file with a full index if a tool wants
  one.
- Disk errors never reach the caller: the recorder logs once, stops writing (appending after a
  torn record would corrupt the stream) and counts what it dropped.
"""

from __future__ import annotations

import dataclasses
import enum
import json
import math
import os
import struct
import time
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import IO, Any, BinaryIO, cast

import structlog
from mcap.exceptions import EndOfFile, McapError
from mcap.records import Channel, DataEnd, Message
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

log = structlog.get_logger(__name__)

PROFILE = ""  # no ROS profile: plain JSON channels
LIBRARY = "turnover-guard recorder"
MAX_RECORD = 64 * 2**20  # a larger length field is corruption, not a record
_PERMISSIVE_SCHEMA = json.dumps({"type": "object"}).encode()


class RecorderError(Exception):
    """The file cannot be opened for recording or is not a recording; the message says why."""


def to_jsonable(value: Any) -> Any:
    """Plain JSON types from telemetry values: NaN/inf -> null, numpy -> lists/numbers,
    enums -> their value, dataclasses -> objects, anything else -> its str()."""
    if value is None or isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, enum.Enum):
        return to_jsonable(value.value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: to_jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, set, frozenset)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, (bytes, bytearray, memoryview)):
        return bytes(value).hex()
    if isinstance(value, Path):
        return str(value)
    tolist = getattr(value, "tolist", None)  # numpy arrays and scalars, without importing numpy
    if callable(tolist):
        return to_jsonable(tolist())
    return str(value)


def encode_message(message: Any) -> bytes:
    """One message as compact UTF-8 JSON; a non-object is wrapped as {"value": ...}."""
    obj = to_jsonable(message)
    if not isinstance(obj, dict):
        obj = {"value": obj}
    return json.dumps(obj, separators=(",", ":"), allow_nan=False).encode("utf-8")


class _PendingBytes:
    """The stream the MCAP writer writes into: bytes wait here until the next flush()."""

    def __init__(self) -> None:
        self.buf = bytearray()
        self.offset = 0  # bytes already in the file

    def write(self, data: bytes) -> int:
        self.buf += data
        return len(data)

    def tell(self) -> int:
        return self.offset + len(self.buf)

    def flush(self) -> None:
        pass


class Recorder:
    """Append-only MCAP recorder. ``write`` buffers, ``flush`` commits a cycle, ``close`` finishes."""

    def __init__(
        self,
        path: str | Path,
        *,
        metadata: Mapping[str, str] | None = None,
        fsync_interval_s: float | None = 1.0,
        overwrite: bool = False,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.path = Path(path)
        flags = os.O_WRONLY | os.O_CREAT | os.O_CLOEXEC
        flags |= os.O_TRUNC if overwrite else os.O_EXCL
        try:
            self._fd: int | None = os.open(self.path, flags, 0o644)
        except FileExistsError:
            raise RecorderError(
                f"{self.path}: already exists. Fix: choose a new file name "
                "(recordings are never overwritten unless asked)"
            ) from None
        except OSError as e:
            raise RecorderError(
                f"{self.path}: cannot create the recording ({e.strerror}). "
                "Fix: check the directory exists and is writable"
            ) from None
        self._pending = _PendingBytes()
        self._writer = Writer(
            cast(IO[Any], self._pending),
            compression=CompressionType.NONE,
            use_chunking=False,
            use_summary_offsets=True,
        )
        self._channels: dict[str, int] = {}
        self._sequence: dict[int, int] = {}
        self._fsync_interval = fsync_interval_s
        self._clock = clock
        self._last_fsync = clock()
        self._closed = False
        self.failed: str | None = None
        self.messages = 0
        self.dropped = 0
        self._writer.start(profile=PROFILE, library=LIBRARY)
        if metadata:
            self._writer.add_metadata(
                "turnover-guard", {str(k): str(v) for k, v in metadata.items()}
            )
        self.flush()  # a valid, empty MCAP stream on disk from the start

    def write(self, channel: str, t_ns: int, message: Any) -> None:
        """Queue one message on ``channel`` at ``t_ns`` (ns since the epoch of your choice)."""
        if self._closed or self.failed is not None:
            self.dropped += 1
            return
        try:
            data = encode_message(message)
        except (TypeError, ValueError) as e:
            self.dropped += 1
            log.warning("recorder_unencodable_message", channel=channel, error=str(e))
            return
        channel_id = self._channels.get(channel)
        if channel_id is None:
            schema_id = self._writer.register_schema(channel, "jsonschema", _PERMISSIVE_SCHEMA)
            channel_id = self._writer.register_channel(channel, "json", schema_id)
            self._channels[channel] = channel_id
            self._sequence[channel_id] = 0
        t = max(0, int(t_ns))
        seq = self._sequence[channel_id]
        self._sequence[channel_id] = seq + 1
        self._writer.add_message(channel_id, t, data, t, seq)
        self.messages += 1

    def write_cycle(self, t_ns: int, messages: Mapping[str, Any]) -> None:
        """Write one message per channel, all at ``t_ns``, and commit them as one cycle."""
        for channel, message in messages.items():
            self.write(channel, t_ns, message)
        self.flush()

    def flush(self) -> None:
        """Hand everything written since the last flush to the kernel, in one write."""
        pending = self._pending
        if self._fd is None or self.failed is not None:
            pending.buf.clear()
            return
        data = memoryview(bytes(pending.buf))
        pending.buf.clear()
        try:
            while data:
                n = os.write(self._fd, data)
                pending.offset += n
                data = data[n:]
            if self._fsync_interval is not None:
                now = self._clock()
                if now - self._last_fsync >= self._fsync_interval:
                    os.fsync(self._fd)
                    self._last_fsync = now
        except OSError as e:
            self.failed = f"{self.path}: {e.strerror or e}"
            log.error("recorder_write_failed", path=str(self.path), error=str(e))

    def close(self) -> None:
        """Write the MCAP summary and footer, fsync and close. Safe to call twice."""
        if self._closed:
            return
        self._closed = True
        if self.failed is None:
            self._writer.finish()  # type: ignore[no-untyped-call]  # mcap leaves it unannotated
            self.flush()
        if self._fd is not None:
            try:
                if self.failed is None:
                    os.fsync(self._fd)
            except OSError as e:
                log.error("recorder_fsync_failed", path=str(self.path), error=str(e))
            finally:
                os.close(self._fd)
                self._fd = None

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _WholeReads:
    """A file whose short reads raise EndOfFile, so a torn last record is not misparsed."""

    def __init__(self, f: BinaryIO) -> None:
        self._f = f

    def read(self, n: int = -1) -> bytes:
        data = self._f.read(n)
        if n > 0 and len(data) < n:
            raise EndOfFile()
        return data


def read_records(
    path: str | Path, channel: str | None = None
) -> Iterator[tuple[str, int, dict[str, Any]]]:
    """Messages of a recording as ``(channel, t_ns, dict)``, in file order.

    Tolerates a truncated tail (a crash while writing): reading stops at the last complete
    record. Raises RecorderError only when the file is not an MCAP recording at all."""
    p = Path(path)
    try:
        f = p.open("rb")
    except OSError as e:
        raise RecorderError(f"{p}: cannot read ({e.strerror}). Fix: check the path") from None
    with f:
        head = f.read(8)
        if len(head) < 8:
            return  # killed before the header reached the disk: an empty recording
        if head != b"\x89MCAP0\r\n":
            raise RecorderError(f"{p}: not an MCAP file. Fix: pass a recording made by Recorder")
        f.seek(0)
        reader = StreamReader(
            cast(IO[bytes], _WholeReads(f)), record_size_limit=MAX_RECORD, validate_crcs=False
        )
        topics: dict[int, str] = {}
        records = reader.records
        while True:
            try:
                record = next(records)
            except StopIteration:
                return
            except (EndOfFile, McapError, struct.error, UnicodeDecodeError, ValueError):
                return  # truncated or torn tail
            if isinstance(record, Channel):
                topics[record.id] = record.topic
            elif isinstance(record, Message):
                topic = topics.get(record.channel_id)
                if topic is None or (channel is not None and topic != channel):
                    continue
                try:
                    obj = json.loads(record.data)
                except (UnicodeDecodeError, ValueError):
                    continue
                if isinstance(obj, dict):
                    yield topic, record.log_time, obj
            elif isinstance(record, DataEnd):
                return  # the summary after it only repeats what we have read


def channels(path: str | Path) -> list[str]:
    """The channel names in a recording, in order of first appearance."""
    seen: dict[str, None] = {}
    for topic, _, _ in read_records(path):
        seen.setdefault(topic, None)
    return list(seen)
