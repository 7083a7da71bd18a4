"""The RCS's answer path in-process: ``RcsCore.receive_datagram`` of each terrain packet.

    python -m bench.rcs_decide_bench [--scenario path2] [--reps 7] [--pieces] [--trace FILE]

Runs one virtual-time scenario (full mode, camera rendering and vision on: 8-sample packets) and records every call the runner
makes into the RCS core (datagrams, timers, operator intents, the random bytes of its
handshake). Then it replays that trace ``--reps`` times into fresh cores and times each
Telemetry's ``receive_datagram`` (verify + decode, the supervisor step, the springs, the
Command's encode + HMAC: the loopback benchmark's ``rcs_decide`` leg without the daemon).
Each packet's figure is its fastest replay (a burst of load hits one replay, not all), and the
JSON gives their median and mean in microseconds. ``digest`` hashes everything the core
produced (decisions, springs, datagrams, stats): a change that keeps behaviour and the bytes on
the wire keeps it. ``--pieces`` adds the median of the main calls inside (perf_counter
wrappers, which add ~0.2 us each). ``--trace FILE`` saves the recording there, or replays the
one already there without running the scenario: the replay then runs in a process that never
rendered (steadier figures; record once, then time two trees alternately with the same file).
Not a test: compare two trees in the same minute.
"""

from __future__ import annotations

import argparse
import gc
import hashlib
import json
import pickle
import statistics
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import protocol.link
import rcs.core
import rcs.supervisor.core
from protocol.messages import MsgType
from rcs.core import RcsCore
from sim.runner import RunOptions, run_scenario
from sim.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parent.parent / "sim" / "scenarios"
_TELEMETRY = int(MsgType.TELEMETRY)
Trace = dict[str, Any]


def record(scenario: str) -> Trace:
    """Every call the virtual-time runner makes into its RcsCore, in order."""
    calls: list[tuple[str, tuple[Any, ...]]] = []
    rand: list[bytes] = []
    init = RcsCore.__init__
    names = ("connect", "receive_datagram", "handle_timer", "set_intent")
    originals = {n: getattr(RcsCore, n) for n in names}

    def recording_init(self: RcsCore, *args: Any, **kw: Any) -> None:
        source = kw["random_bytes"]

        def rb(n: int) -> bytes:
            b = bytes(source(n))
            rand.append(b)
            return b

        kw["random_bytes"] = rb
        calls.append(("init", (args, {k: v for k, v in kw.items() if k != "random_bytes"})))
        init(self, *args, **kw)

    def recorder(name: str) -> Callable[..., Any]:
        def call(self: RcsCore, *args: Any) -> Any:
            calls.append((name, args))
            return originals[name](self, *args)

        return call

    try:
        RcsCore.__init__ = recording_init  # type: ignore[method-assign]
        for n in names:
            setattr(RcsCore, n, recorder(n))
        run_scenario(
            load_scenario(SCENARIOS / f"{scenario}.toml"),
            RunOptions(supervisor="full", envelope=False, render=True),
        )
    finally:
        RcsCore.__init__ = init  # type: ignore[method-assign]
        for n, f in originals.items():
            setattr(RcsCore, n, f)
    return {"calls": calls, "rand": rand}


def replay(trace: Trace) -> tuple[str, list[float]]:
    """(digest of the core's outputs, seconds of each Telemetry's receive_datagram)."""
    rand = list(trace["rand"])
    h = hashlib.sha256()
    core: RcsCore | None = None
    decisions: list[Any] = []
    times: list[float] = []
    clock = time.perf_counter
    for name, args in trace["calls"]:
        if name == "init":
            a, kw = args
            core = RcsCore(*a, random_bytes=lambda n: rand.pop(0), **kw)
            core.on_decision = decisions.append
            continue
        assert core is not None
        if name == "receive_datagram" and args[0][1] == _TELEMETRY:
            t0 = clock()
            core.receive_datagram(*args)
            times.append(clock() - t0)
            h.update(repr(core.springs).encode())
        else:
            getattr(core, name)(*args)
        for d in decisions:
            h.update(repr(d).encode())
        decisions.clear()
        for data, _ in core.link.datagrams_to_send(0.0):
            h.update(data)
    assert core is not None
    h.update(repr(core.stats).encode())
    h.update(repr(core.link.stats()).encode())
    return h.hexdigest(), times


_PIECES = (
    (protocol.link.Link, "receive_datagram", "link_receive"),
    (protocol.link, "decode_body", "decode_body"),
    (rcs.core.RcsCore, "step", "core_step"),
    (rcs.supervisor.core.Supervisor, "step", "supervisor_step"),
    (rcs.supervisor.core, "envelope", "envelope"),
    (rcs.core, "reflect_decision", "reflect"),
    (protocol.link.Link, "send", "link_send"),
    (protocol.link, "encode_datagram", "encode_datagram"),
)


def _wrap_pieces(acc: dict[str, list[float]]) -> None:
    clock = time.perf_counter
    for owner, name, label in _PIECES:
        orig = getattr(owner, name)

        def timed(*a: Any, _o: Any = orig, _l: str = label, **k: Any) -> Any:
            t0 = clock()
            r = _o(*a, **k)
            acc[_l].append(clock() - t0)
            return r

        setattr(owner, name, timed)


def run(
    scenario: str = "path2", reps: int = 7, pieces: bool = False, trace_file: Path | None = None
) -> dict[str, Any]:
    if trace_file is not None and trace_file.exists():
        with trace_file.open("rb") as f:
            trace = pickle.load(f)  # our own recording: trusted input
    else:
        trace = record(scenario)
        if trace_file is not None:
            with trace_file.open("wb") as f:
                pickle.dump(trace, f)
    acc: dict[str, list[float]] = defaultdict(list)
    if pieces:
        _wrap_pieces(acc)
    best: list[float] | None = None
    digest = ""
    gc.collect()
    gc.disable()  # a collection lands in one replay: the per-packet minimum drops it anyway
    try:
        for _ in range(reps):
            digest, times = replay(trace)
            best = times if best is None else [min(a, b) for a, b in zip(best, times, strict=True)]
            gc.collect()
    finally:
        gc.enable()
    assert best
    out: dict[str, Any] = {
        "scenario": scenario,
        "packets": len(best),
        "reps": reps,
        "receive_telemetry_us": {
            "median": round(statistics.median(best) * 1e6, 1),
            "mean": round(statistics.mean(best) * 1e6, 1),
        },
        "digest": digest,
    }
    if pieces:
        out["pieces_median_us"] = {k: round(statistics.median(v) * 1e6, 1) for k, v in acc.items()}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="path2", help="a shipped scenario (sim/scenarios)")
    ap.add_argument("--reps", type=int, default=7, help="replays; each packet's fastest counts")
    ap.add_argument("--pieces", action="store_true", help="also time the main calls inside")
    ap.add_argument("--trace", type=Path, help="save the recording here, or replay this one")
    args = ap.parse_args()
    print(json.dumps(run(args.scenario, args.reps, args.pieces, args.trace), indent=1))


if __name__ == "__main__":
    main()
