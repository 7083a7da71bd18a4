"""Real processes for the end-to-end tests: ``mas run --sim``, ``rcs run`` and ``rcs demo``.

Every process is started in its own process group and killed (the whole group) when the test
ends, whatever happened, so a failing test leaves nothing behind.
"""

from __future__ import annotations

import contextlib
import json
import os
import select
import signal
import subprocess
import sys
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

from common.recorder import read_records

ROOT = Path(__file__).resolve().parents[2]
DATA = Path(__file__).resolve().parent / "data"
PY = sys.executable
MAS = [PY, "-m", "mas.cli"]
RCS = [PY, "-m", "rcs.cli"]
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONUNBUFFERED": "1"}


@dataclass
class Proc:
    popen: subprocess.Popen[bytes]
    log: Path
    report: Path | None = None
    record: Path | None = None
    port: int | None = None

    @property
    def pid(self) -> int:
        return self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    def stop(self, sig: int = signal.SIGTERM, timeout_s: float = 20.0) -> int:
        """Signal it and wait for its exit (the MAS writes its report on SIGTERM)."""
        if self.popen.poll() is None:
            self.popen.send_signal(sig)
        return self.popen.wait(timeout_s)

    def kill9(self) -> None:
        self.popen.kill()
        self.popen.wait(10)

    def report_json(self) -> dict[str, Any]:
        assert self.report is not None
        data = json.loads(self.report.read_text())
        assert isinstance(data, dict)
        return data

    def log_events(self) -> list[dict[str, Any]]:
        out = []
        for line in self.log.read_text(errors="replace").splitlines():
            try:
                obj = json.loads(line)
            except ValueError:
                continue
            if isinstance(obj, dict):
                out.append(obj)
        return out

    def events(self, name: str) -> list[dict[str, Any]]:
        return [e for e in self.log_events() if e.get("event") == name]

    def wait_started(self, timeout_s: float = 30.0) -> None:
        """An rcs process: until its link is up and its run has started (it logs run_started)."""
        assert wait_for(lambda: self.events("run_started") or not self.alive(), timeout_s)
        assert self.alive(), self.log.read_text(errors="replace")[-800:]

    def cycles(self) -> list[dict[str, Any]]:
        assert self.record is not None
        return [m for _, _, m in read_records(self.record, channel="mas/cycle")]


@dataclass
class Procs:
    """Starts processes for one test and cleans them all up."""

    tmp: Path
    started: list[Proc] = field(default_factory=list)
    n: int = 0

    def _start(self, argv: Sequence[str], name: str, **kw: Any) -> Proc:
        self.n += 1
        log = self.tmp / f"{name}-{self.n}.log"
        fh = log.open("wb")
        popen = subprocess.Popen(
            list(argv),
            cwd=ROOT,
            env=ENV,
            stdin=subprocess.DEVNULL,
            stdout=kw.pop("stdout", subprocess.DEVNULL),
            stderr=fh,
            start_new_session=True,
        )
        fh.close()
        p = Proc(popen, log, **kw)
        self.started.append(p)
        return p

    def mas(
        self,
        scenario: Path,
        key: Path,
        *,
        listen: str = "127.0.0.1:0",
        record: bool = False,
        extra: Sequence[str] = (),
        ready_timeout_s: float = 40.0,
    ) -> Proc:
        """``mas run --sim`` started and ready (its MAS_LISTENING line read)."""
        self.n += 1
        report = self.tmp / f"mas-report-{self.n}.json"
        rec = self.tmp / f"mas-{self.n}.mcap" if record else None
        argv = [*MAS, "run", "--sim", str(scenario), "--listen", listen, "--key", str(key)]
        argv += ["--report", str(report), "--log-format", "json", "--max-duration-s", "120"]
        if rec is not None:
            argv += ["--record", str(rec)]
        argv += list(extra)
        p = self._start(argv, "mas", stdout=subprocess.PIPE, report=report, record=rec)
        p.port = _ready_port(p, ready_timeout_s)
        return p

    def rcs_run(self, script: Path, port: int, key: Path, *, extra: Sequence[str] = ()) -> Proc:
        self.n += 1
        report = self.tmp / f"rcs-report-{self.n}.json"
        argv = [*RCS, "run", "--headless", "--script", str(script), "--peer"]
        argv += [f"127.0.0.1:{port}", "--key", str(key), "--report", str(report)]
        argv += ["--log-format", "json", *extra]
        return self._start(argv, "rcs", report=report)

    def cleanup(self) -> None:
        for p in self.started:
            if p.popen.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGKILL)
                p.popen.wait(10)
            if p.popen.stdout is not None:
                p.popen.stdout.close()


def _ready_port(p: Proc, timeout_s: float) -> int:
    out = p.popen.stdout
    assert out is not None
    end = time.monotonic() + timeout_s
    buf = b""
    while time.monotonic() < end:
        r, _, _ = select.select([out], [], [], 0.2)
        if r:
            chunk = os.read(out.fileno(), 4096)
            if not chunk:
                break
            buf += chunk
            for line in buf.decode(errors="replace").splitlines():
                if line.startswith("MAS_LISTENING "):
                    return int(line.rsplit(":", 1)[1])
        elif p.popen.poll() is not None:
            break
    tail = p.log.read_text(errors="replace")[-600:]
    raise AssertionError(f"mas run --sim was not ready (exit {p.popen.poll()}): {tail}")


@pytest.fixture
def procs(tmp_path: Path) -> Iterator[Procs]:
    ps = Procs(tmp_path)
    try:
        yield ps
    finally:
        ps.cleanup()


@pytest.fixture
def key(tmp_path: Path) -> Path:
    from protocol.keys import generate_key_file

    return generate_key_file(tmp_path / "link.key")


def wait_for(cond: Any, timeout_s: float, step_s: float = 0.05) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(step_s)
    return bool(cond())


def truth_speeds(cycles: list[dict[str, Any]], *, world: bool = False) -> list[tuple[float, float]]:
    """(time, true |v|) per recorded MAS cycle: the time on the monotonic clock (the same as
    time.monotonic() here), or the simulated world's time with ``world``."""
    out = []
    for c in cycles:
        t = c.get("truth") or {}
        when = t.get("t_s") if world else c.get("t_s")
        if isinstance(when, (int, float)) and isinstance(t.get("v_mps"), (int, float)):
            out.append((float(when), abs(float(t["v_mps"]))))
    return out
