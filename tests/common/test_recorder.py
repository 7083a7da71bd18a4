"""Telemetry recorder: valid MCAP, JSON channels, and at most one cycle lost on kill -9."""

import enum
import math
import random
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from bench.recorder_crash import run_once
from common.recorder import Recorder, RecorderError, channels, read_records, to_jsonable


def test_round_trip_and_standard_reader(tmp_path: Path) -> None:
    """Messages read back in order, and the closed file opens with mcap's indexed reader."""
    path = tmp_path / "run.mcap"
    with Recorder(path, metadata={"supervisor": "full"}) as rec:
        for k in range(5):
            rec.write_cycle(1_000 + k, {"/a": {"k": k}, "/b": {"v": 0.5 * k}})
    got = list(read_records(path))
    assert got[:2] == [("/a", 1_000, {"k": 0}), ("/b", 1_000, {"v": 0.0})]
    assert len(got) == 10 and channels(path) == ["/a", "/b"]
    assert [m for _, _, m in read_records(path, channel="/b")][-1] == {"v": 2.0}
    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == 10
        assert {c.topic: c.message_encoding for c in summary.channels.values()} == {
            "/a": "json",
            "/b": "json",
        }
        topics = [ch.topic for _s, ch, _m in reader.iter_messages()]
        assert topics.count("/a") == 5
        assert [md.metadata for md in reader.iter_metadata()] == [{"supervisor": "full"}]


class Mode(enum.Enum):
    FULL = "full"


@dataclass
class Decision:
    v_d: float
    mode: Mode


def test_jsonable_values() -> None:
    """NaN -> null, numpy -> lists and numbers, enums -> values, dataclasses -> objects."""
    value = {
        "nan": math.nan,
        "arr": np.array([1.5, 2.5]),
        "f32": np.float32(0.25),
        "d": Decision(0.4, Mode.FULL),
        "t": (1, 2),
        "b": b"\x01\xff",
    }
    assert to_jsonable(value) == {
        "nan": None,
        "arr": [1.5, 2.5],
        "f32": 0.25,
        "d": {"v_d": 0.4, "mode": "full"},
        "t": [1, 2],
        "b": "01ff",
    }


def test_non_object_messages_wrapped(tmp_path: Path) -> None:
    """A bare value is stored as {"value": ...} so every channel holds JSON objects."""
    path = tmp_path / "x.mcap"
    with Recorder(path) as rec:
        rec.write("/v", 5, 3.5)
        rec.flush()
    assert list(read_records(path)) == [("/v", 5, {"value": 3.5})]


def test_unclosed_file_readable(tmp_path: Path) -> None:
    """Without close() (no summary), everything flushed is still read back."""
    path = tmp_path / "open.mcap"
    rec = Recorder(path)
    for k in range(3):
        rec.write_cycle(k, {"/c": {"k": k}})
    rec.write("/c", 99, {"k": 99})  # written but never flushed: not on disk
    assert [m["k"] for _, _, m in read_records(path)] == [0, 1, 2]
    rec.close()
    assert [m["k"] for _, _, m in read_records(path)] == [0, 1, 2, 99]


def test_truncated_anywhere_is_readable(tmp_path: Path) -> None:
    """Cutting the file at any byte keeps every message before the cut and never raises."""
    path = tmp_path / "full.mcap"
    with Recorder(path) as rec:
        for k in range(6):
            rec.write_cycle(k, {"/c": {"k": k, "pad": "y" * 20}})
    data = path.read_bytes()
    full = [m["k"] for _, _, m in read_records(path)]
    cut = tmp_path / "cut.mcap"
    for n in range(len(data) + 1):
        cut.write_bytes(data[:n])
        got = [m["k"] for _, _, m in read_records(cut)]
        assert got == full[: len(got)]
    assert full == list(range(6))


def test_torn_record_garbage_tail(tmp_path: Path) -> None:
    """Random bytes after the last record (a torn write) end the read cleanly."""
    path = tmp_path / "torn.mcap"
    rec = Recorder(path)
    rec.write_cycle(1, {"/c": {"k": 1}})
    with path.open("ab") as f:
        f.write(bytes(random.Random(3).randrange(256) for _ in range(300)))
    assert [m["k"] for _, _, m in read_records(path)] == [1]
    rec.close()


def test_refuses_overwrite_and_non_mcap(tmp_path: Path) -> None:
    """An existing file is never overwritten by default; a non-MCAP file is a clear error."""
    path = tmp_path / "a.mcap"
    Recorder(path).close()
    with pytest.raises(RecorderError, match="already exists"):
        Recorder(path)
    Recorder(path, overwrite=True).close()
    other = tmp_path / "notes.txt"
    other.write_text("hello, not a recording")
    with pytest.raises(RecorderError, match="not an MCAP"):
        list(read_records(other))
    with pytest.raises(RecorderError, match="cannot create"):
        Recorder(tmp_path / "missing-dir" / "x.mcap")


def test_disk_error_does_not_raise(tmp_path: Path) -> None:
    """A failing write (here /dev/full) is logged and counted; writes after it are dropped."""
    if not Path("/dev/full").exists():
        pytest.skip("/dev/full is not available")
    rec = Recorder(Path("/dev/full"), overwrite=True)
    assert rec.failed is not None
    rec.write("/c", 1, {"k": 1})
    rec.flush()
    assert rec.dropped == 1
    rec.close()


def test_kill_9_loses_at_most_one_cycle(tmp_path: Path) -> None:
    """SIGKILL at random moments: the file stays readable and at most the last cycle is lost."""
    rng = random.Random(7)
    results = [run_once(tmp_path, rng.uniform(0.02, 0.25)) for _ in range(8)]
    assert all(r.started > 0 for r in results)
    assert all(r.contiguous for r in results)
    assert max(r.lost for r in results) <= 1
