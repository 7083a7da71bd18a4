"""The RCS's per-cycle recording (channel ``rcs/cycle``) and its conversion to a RunRecord.

One message per new terrain packet: the packet (measured state, faults, T_a, the envelope), its
terrain prediction, the operator's intent, the supervisor's decision and the command sent, the
force parameters and the link. ``run_record`` turns a recording into a sim.record.RunRecord so
``sim.plots`` draws the paper's Fig. 22/23 panels from a real run. The vehicle's truth (pose,
true attitude, margins) is not known to the RCS: those columns stay NaN, or come from the MAS's
``mas/cycle`` messages of the same cycle number when its recording is given (fields named like
RunRecord columns, at the top level or in a ``truth`` object, are taken).

Pure: messages are plain dicts (what common.recorder reads back).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

from protocol.messages import CommandFlag
from rcs.core import RcsCore
from sim.record import COLUMNS, CycleRow, RecordBuilder, RunRecord

CHANNEL = "rcs/cycle"
META_CHANNEL = "rcs/meta"  # once at the start: supervisor, T_s, vehicle, scenario
MAS_CHANNEL = "mas/cycle"

NAN = math.nan


def command_flags(core: RcsCore) -> CommandFlag:
    """The flags the core puts on the command it sends now (same rule as RcsCore)."""
    it = core.operator_intent
    flags = CommandFlag.NONE
    if it.deadman:
        flags |= CommandFlag.DEADMAN
    if it.estop:
        flags |= CommandFlag.ESTOP
    if core.armed and it.deadman and not it.estop:
        flags |= CommandFlag.REENABLE
    return flags


def cycle_message(core: RcsCore, now: float, start_s: float) -> dict[str, Any]:
    """The ``rcs/cycle`` message for the core's state now (call it after a new packet)."""
    rx = core.latest
    d = core.decision
    it = core.operator_intent
    st = core.link.stats()
    m = core.matcher
    msg: dict[str, Any] = {
        "t_s": now - start_s,
        "rcs_time_s": now,
        "cycle": rx.telemetry.cycle if rx is not None else None,
        "seq": rx.seq if rx is not None else None,
        "armed": core.armed,
        "link": {
            "state": core.link.state.value,
            "rtt_ms": None if st.rtt_last_s is None else 1e3 * st.rtt_last_s,
            "rtt_smoothed_ms": None if st.rtt_smoothed_s is None else 1e3 * st.rtt_smoothed_s,
        },
        "intent": {
            "v_mps": it.v_mps,
            "omega_rad_s": it.omega_rad_s,
            "deadman": it.deadman,
            "estop": it.estop,
            "input_ok": it.input_ok,
        },
        "joy": {"x": 1e4 * m.omega.position(it.omega_rad_s), "y": 1e4 * m.v.position(it.v_mps)},
        "telemetry": None,
        "terrain": None,
        "decision": None,
        "command": None,
        "springs": None,
    }
    if rx is not None:
        t = rx.telemetry
        msg["telemetry"] = {
            "mas_time_s": t.mas_time_s,
            "v_mps": t.v_mps,
            "omega_rad_s": t.omega_rad_s,
            "roll_rad": t.roll_rad,
            "pitch_rad": t.pitch_rad,
            "faults": int(t.faults),
            "ta_ms": t.ta_ms,
            "cg_height_m": t.cg_height_m,
            "envelope": {
                "reason": t.envelope.reason,
                "v_mps": t.envelope.v_mps,
                "omega_rad_s": t.envelope.omega_rad_s,
            },
            "age_s": now - rx.at_s,
        }
        p = t.terrain
        msg["terrain"] = {
            "status": int(p.status),
            "unknown_distance_m": p.unknown_distance_m,
            "sensed_distance_m": p.sensed_distance_m,
            "known_behind_m": p.known_behind_m,
            "samples": [[s.distance_m, s.roll_rad, s.pitch_rad, int(s.flags)] for s in p.samples],
        }
    if d is not None:
        r = d.reason
        msg["decision"] = {
            "v_mps": d.v_mps,
            "omega_rad_s": d.omega_rad_s,
            "v_d_mps": d.v_d_mps,
            "v_lb_mps": d.v_lb_mps,
            "omega_lb_rad_s": d.omega_lb_rad_s,
            "omega_ub_rad_s": d.omega_ub_rad_s,
            "target_v_mps": d.target_v_mps,
            "target_omega_rad_s": d.target_omega_rad_s,
            "none_v_mps": d.none_v_mps,
            "none_omega_rad_s": d.none_omega_rad_s,
            "restricted": d.restricted,
            "stop": None if d.stop is None else d.stop.value,
            "fault": d.fault,
            "reason": d.describe(),
            "constraint": r.constraint.value,
            "pitch_case": None if r.pitch_case is None else r.pitch_case.value,
            "roll_region": None if r.roll_region is None else r.roll_region.value,
            "degraded": d.degraded,
            "alarms": list(d.alarms),
            "cg_height_m": d.cg_height_m,
        }
        msg["command"] = {
            "v_mps": d.v_mps if core.link_ok else None,
            "omega_rad_s": d.omega_rad_s if core.link_ok else None,
            "flags": int(command_flags(core)),
        }
    sp = core.springs
    if sp is not None:
        msg["springs"] = {"x": sp.x._asdict(), "y": sp.y._asdict()}
    return msg


# --- recording -> RunRecord ---------------------------------------------------------------------

_STATE: tuple[str, ...] = ("x_m", "y_m", "yaw_rad", "z_m", "roll_rad", "pitch_rad")
_STATE += ("v_mps", "omega_rad_s", "a_mps2", "vw_mps2")


def _f(x: Any) -> float:
    """A recorded number (None for NaN/inf in JSON) as a float."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return NAN
    return float(x)


def _get(msg: Mapping[str, Any], *path: str) -> Any:
    cur: Any = msg
    for key in path:
        if not isinstance(cur, Mapping):
            return None
        cur = cur.get(key)
    return cur


def pred_at(samples: Any, d_tr_m: float) -> tuple[float, float]:
    """The prediction's attitude at D_tr: the recorded sample ahead nearest to it (NaN if none)."""
    best: tuple[float, float] | None = None
    best_err = math.inf
    if not isinstance(samples, list):
        return NAN, NAN
    for s in samples:
        if not (isinstance(s, list) and len(s) >= 3):
            continue
        d = _f(s[0])
        if not d > 0:
            continue
        err = abs(d - d_tr_m)
        if err < best_err:
            best_err, best = err, (_f(s[1]), _f(s[2]))
    return best if best is not None else (NAN, NAN)


def _truth(mas_msg: Mapping[str, Any] | None) -> dict[str, float]:
    """RunRecord columns found in a mas/cycle message (top level or in its ``truth`` object)."""
    if mas_msg is None:
        return {}
    out: dict[str, float] = {}
    for source in (mas_msg, mas_msg.get("truth")):
        if isinstance(source, Mapping):
            for k, v in source.items():
                if k in COLUMNS and k != "t_s":
                    out[k] = _f(v)
    return out


def run_record(
    rcs_msgs: Iterable[Mapping[str, Any]],
    mas_msgs: Iterable[Mapping[str, Any]] | None = None,
    *,
    d_tr_m: float = 0.68,
    **meta: Any,
) -> RunRecord:
    """One RunRecord row per ``rcs/cycle`` message, with the MAS's truth merged by cycle number."""
    by_cycle: dict[int, Mapping[str, Any]] = {}
    for m in mas_msgs or ():
        c = m.get("cycle")
        if isinstance(c, int):
            by_cycle[c] = m
    builder = RecordBuilder(runner="loopback", d_tr_m=d_tr_m, **meta)
    bool_cols = {"restricted", "stopped", "deadman"}
    for msg in rcs_msgs:
        d = msg.get("decision")
        if not isinstance(d, Mapping):
            continue
        cycle = msg.get("cycle")
        truth = _truth(by_cycle.get(cycle) if isinstance(cycle, int) else None)
        row: dict[str, Any] = {c: NAN for c in COLUMNS if c not in bool_cols}
        row["t_s"] = _f(msg.get("t_s"))
        for c in _STATE:
            row[c] = truth.get(c, NAN)
        deadman = bool(_get(msg, "intent", "deadman"))
        row["v_cmd_mps"] = _f(_get(msg, "intent", "v_mps")) if deadman else 0.0
        row["omega_cmd_rad_s"] = _f(_get(msg, "intent", "omega_rad_s")) if deadman else 0.0
        for col, key in (
            ("v_d_mps", "v_d_mps"),
            ("omega_lb_rad_s", "omega_lb_rad_s"),
            ("omega_ub_rad_s", "omega_ub_rad_s"),
            ("v_out_mps", "v_mps"),
            ("omega_out_rad_s", "omega_rad_s"),
            ("v_none_mps", "none_v_mps"),
            ("omega_none_rad_s", "none_omega_rad_s"),
        ):
            row[col] = _f(d.get(key))
        row["restricted"] = bool(d.get("restricted"))
        row["stopped"] = d.get("stop") is not None
        row["deadman"] = deadman
        pr, pp = pred_at(_get(msg, "terrain", "samples"), d_tr_m)
        row["pred_roll_rad"], row["pred_pitch_rad"] = pr, pp
        row["incl_roll_rad"] = _f(_get(msg, "telemetry", "roll_rad"))
        row["incl_pitch_rad"] = _f(_get(msg, "telemetry", "pitch_rad"))
        row["joy_x"] = _f(_get(msg, "joy", "x"))
        row["joy_y"] = _f(_get(msg, "joy", "y"))
        for axis in ("x", "y"):
            row[f"ff_{axis}_center"] = _f(_get(msg, "springs", axis, "center"))
            row[f"ff_{axis}_deadband"] = _f(_get(msg, "springs", axis, "deadband"))
        for col in (
            "true_roll_dtr_rad",
            "true_pitch_dtr_rad",
            "margin_pitch_backward",
            "margin_pitch_forward",
            "margin_roll_right",
            "margin_roll_left",
        ):
            row[col] = truth.get(col, NAN)
        for col in ("fault_camera_stall", "fault_imu_unplug", "fault_link_drop"):
            row[col] = bool(truth.get(col, 0.0) == 1.0)
        builder.append(CycleRow(**row))
    return builder.build()
