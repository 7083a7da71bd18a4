"""The console's picture of a run (rich renderables), rebuilt at every refresh (~10 Hz).

Rows: link (state, RTT), timing (eq 1: T_s > T_a + 2 T_d, green or red), command (v_cmd
against v_d, omega_cmd against [omega_lb, omega_ub], with gauges), robot (measured state and
the inclinometer), decision (``Decision.describe()``: the binding rule with its Table 2 case
and Table 3 region), the predicted terrain samples (each classified by Table 2 and Table 3),
the force-effect parameters per axis, the robot-side envelope's interventions, the alarms
with what to do, and the keys.
"""

from __future__ import annotations

import math

from rich.console import Group, RenderableType
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

from protocol.messages import FaultFlag
from rcs.daemon.app import RcsRun
from rcs.haptics.spring import SpringParams
from vehicle import VehicleParams
from vehicle.prediction import SampleFlag, TerrainStatus
from vehicle.stability import bounds_at

KEYBOARD_HELP = (
    "keys: up/w faster  down/s slower  left/a  right/d  space stop  x straight  "
    "e e-stop  r reset  q quit"
)
JOYSTICK_HELP = "keys: r reset the e-stop (stick at neutral)  q quit"
SCRIPT_HELP = "scripted operator; keys: q quit"

_LEVEL_STYLE = {"error": "bold red", "warning": "yellow", "info": "cyan"}


def _fmt(x: float | None, fmt: str, unit: str = "") -> str:
    if x is None or not math.isfinite(x):
        return "-"
    return f"{x:{fmt}}{unit}"


def gauge(
    value: float, lo: float, hi: float, lim_lo: float, lim_hi: float, *, width: int = 41
) -> Text:
    """A one-line gauge over [lo, hi]: the allowed interval as '=', the value as '|'."""
    text = Text()
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        return text

    def col(x: float) -> int:
        x = min(hi, max(lo, x))
        return round((x - lo) / (hi - lo) * (width - 1))

    a, b = col(lim_lo), col(lim_hi)
    v = col(value) if math.isfinite(value) else None
    zero = col(0.0)
    for i in range(width):
        if i == v:
            text.append("|", "bold white")
        elif a <= i <= b:
            text.append("=" if i != zero else "+", "green")
        else:
            text.append("-" if i != zero else "+", "red")
    return text


def _spring(s: SpringParams) -> str:
    return (
        f"centre {s.center:+6.0f}  deadband {s.deadband:5.0f}  coeff +{s.right_coeff:.0f}/"
        f"-{s.left_coeff:.0f}  sat +{s.right_saturation:.0f}/-{s.left_saturation:.0f}"
    )


def _flags(flags: int) -> str:
    names = [f.name for f in SampleFlag if f and int(f) & flags and f.name]
    return "|".join(n.lower() for n in names) or "-"


def _faults(faults: int) -> str:
    names = [f.name for f in FaultFlag if f and int(f) & faults and f.name]
    return ", ".join(n.lower() for n in names) or "none"


def render(run: RcsRun) -> RenderableType:
    core = run.core
    p = core.cfg.vehicle
    st = core.link.stats()
    rx = core.latest
    t = rx.telemetry if rx is not None else None
    d = core.decision
    it = core.operator_intent
    rows = Table.grid(padding=(0, 1))
    rows.add_column(style="bold", width=9)
    rows.add_column()

    # link
    state = core.link.state.value
    style = "green" if core.link_ok else "bold red"
    link = Text(state, style)
    sid = st.session_id
    link.append(f"  session {sid:08x}" if sid is not None else "")
    link.append(
        f"  RTT {_fmt(_ms(st.rtt_last_s), '.2f', ' ms')} (p50 {_fmt(_ms(st.rtt_p50_s), '.2f')}, "
        f"p99 {_fmt(_ms(st.rtt_p99_s), '.2f')})  rx {st.received} tx {st.sent} "
        f"rejected {st.rejected_total}  losses {core.stats.link_losses}"
    )
    rows.add_row("Link", link)

    # timing budget, eq 1
    b = run.status.budget
    timing = Text(f"T_s {1e3 * b.cycle_s:.0f} ms > T_a {_fmt(_ms(b.ta_s), '.1f')} + 2T_d ")
    timing.append(f"{_fmt(_ms(b.rtt_s), '.2f')} = {_fmt(_ms(b.total_s), '.1f', ' ms')}  ")
    if b.ok is None:
        timing.append("not measured yet", "dim")
    elif b.ok:
        timing.append(f"OK (margin {_fmt(_ms(b.margin_s), '.0f', ' ms')})", "bold green")
    else:
        timing.append(f"BROKEN (streak {run.status.budget_streak})", "bold red")
    if d is not None and d.degraded:
        timing.append("  supervisor degraded", "bold red")
    rows.add_row("Timing", timing)

    # command
    w_max = p.omega_max_rad_s
    deg = math.degrees
    if d is not None:
        v_line = Text(
            f"v  cmd {it.v_mps:+.2f} -> out {d.v_mps:+.2f} m/s  (v_d {d.v_d_mps:.2f}, "
            f"reverse {d.v_lb_mps:+.2f})  measured {_fmt(t.v_mps if t else None, '+.2f')}  "
        )
        v_line.append(gauge(it.v_mps, -p.v_rev_max_mps, p.v_max_mps, d.v_lb_mps, d.v_d_mps))
        w_line = Text(
            f"w  cmd {deg(it.omega_rad_s):+.1f} -> out {deg(d.omega_rad_s):+.1f} deg/s  "
            f"[{deg(d.omega_lb_rad_s):+.1f}, {deg(d.omega_ub_rad_s):+.1f}]  measured "
            f"{_fmt(deg(t.omega_rad_s) if t else None, '+.1f')}  "
        )
        w_line.append(gauge(it.omega_rad_s, -w_max, w_max, d.omega_lb_rad_s, d.omega_ub_rad_s))
        rows.add_row("Command", Group(v_line, w_line))
    else:
        rows.add_row("Command", Text("no decision yet", "dim"))
    held = "deadman held" if it.deadman else "deadman released"
    arm = "armed" if core.armed else "not armed (neutral + deadman re-enables)"
    op = Text(f"{run.operator.kind}: {held}, {arm}")
    if run.core.holding:
        op.append("  holding zero until the robot confirms it is enabled", "yellow")
    rows.add_row("Operator", op)

    # robot
    if rx is not None and t is not None:
        robot = Text(
            f"roll {deg(t.roll_rad):+.1f} deg  pitch {deg(t.pitch_rad):+.1f} deg (inclinometer)"
            f"  h {t.cg_height_m:.2f} m  cycle {t.cycle}  age {1e3 * (run.now_s - rx.at_s):.0f} ms"
        )
        robot.append(f"  faults: {_faults(int(t.faults))}", "red" if t.faults else "green")
        rows.add_row("Robot", robot)
    else:
        rows.add_row("Robot", Text("no terrain packet yet", "dim"))

    # decision
    if d is not None:
        dec = Text(d.describe(), "bold yellow" if d.restricted or d.stop else "green")
        if d.restricted:
            dec.append("  (restricted)", "yellow")
        lim = d.limits
        if lim is not None:
            dec.append(
                f"\nv_d: {lim.v_reason.describe()}   omega_ub: {lim.omega_ub_reason.describe()}"
                f"   omega_lb: {lim.omega_lb_reason.describe()}",
                "dim",
            )
        rows.add_row("Decision", dec)

    # terrain samples, each with its Table 2 case and Table 3 region
    if t is not None:
        pr = t.terrain
        head = Text(
            f"status {TerrainStatus(pr.status).name.lower()}  sensed {pr.sensed_distance_m:.2f} m"
            f"  unknown at {pr.unknown_distance_m:.2f} m  known behind {pr.known_behind_m:.2f} m"
        )
        samples = Table(box=None, padding=(0, 1), show_edge=False)
        for name in ("d (m)", "roll", "pitch", "Table 2", "Table 3", "flags"):
            samples.add_column(
                name, justify="right" if name in ("d (m)", "roll", "pitch") else "left"
            )
        ph = p.with_cg_height(t.cg_height_m) if t.cg_height_m > 0 else p
        for s in pr.samples:
            case, region = _classify(ph, s.roll_rad, s.pitch_rad, t.v_mps)
            samples.add_row(
                f"{s.distance_m:+.2f}",
                f"{deg(s.roll_rad):+.1f}",
                f"{deg(s.pitch_rad):+.1f}",
                case,
                region,
                _flags(int(s.flags)),
            )
        rows.add_row("Terrain", Group(head, samples) if pr.samples else head)

    # forces
    sp = core.springs
    forces = Text(f"backend {run.haptics.backend_kind}")
    if run.haptics.cue_active:
        forces.append("  LINK-LOSS CUE (strong centring)", "bold red")
    if sp is not None:
        forces.append(f"\nX (omega): {_spring(sp.x)}\nY (v):     {_spring(sp.y)}")
    rows.add_row("Forces", forces)

    # robot-side envelope
    env = run.status.envelope
    et = Text(f"interventions {env.episodes} ({env.packets} packets)")
    if env.active:
        et.append(
            f"  ACTIVE: reason {env.reason}, clamped to {env.v_mps:+.2f} m/s "
            f"{deg(env.omega_rad_s):+.0f} deg/s",
            "bold yellow",
        )
    elif env.episodes:
        et.append(f"  last reason {env.reason}", "dim")
    rows.add_row("Envelope", et)

    # alarms
    if run.alarms:
        al = Text()
        for i, a in enumerate(run.alarms):
            if i:
                al.append("\n")
            al.append(f"* {a.text}", _LEVEL_STYLE[a.level])
            if a.remedy:
                al.append(f": {a.remedy}")
        rows.add_row("Alarms", al)
    else:
        rows.add_row("Alarms", Text("none", "green"))

    kind = run.operator.kind
    keys = {"keyboard": KEYBOARD_HELP, "joystick": JOYSTICK_HELP}.get(kind, SCRIPT_HELP)
    title = f"turnover-guard RCS  mode {core.mode.value}  peer {run.peer_text}"
    border = "red" if any(a.level == "error" for a in run.alarms) else "blue"
    return Panel(rows, title=title, subtitle=keys, border_style=border)


def _classify(p: VehicleParams, roll: float, pitch: float, v_mps: float) -> tuple[str, str]:
    """Table 2 case and Table 3 region of one sample, eq 29 at D_tr as in the paper."""
    try:
        bd = bounds_at(p, roll, pitch, abs(v_mps))
    except (ArithmeticError, ValueError):
        return "?", "?"
    return bd.pitch_case.value, bd.roll_region.value + (" static no-go" if bd.static_nogo else "")


def _ms(s: float | None) -> float | None:
    return None if s is None else 1e3 * s
