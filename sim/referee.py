"""The turnover referee: judges the true state against the quasi-static tip-over conditions.

At every simulation step it evaluates the four inequalities of eq 25 and eq 27
(``vehicle.margins``) on the true resting attitude, the true longitudinal acceleration a and the
true lateral load v*omega. A negative margin is tip onset: the run ends as a turnover of that
kind. This is the same quasi-static model the supervisor relies on, applied to the truth; a
rigid-body dynamics referee can replace it later behind the same interface (docs/sim.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sim.vehicle import Trajectory
from vehicle import Margins, VehicleParams
from vehicle.params import G
from vehicle.stability import TURNOVER_KINDS

KINDS = ("pitch_backward", "pitch_forward", "roll_right", "roll_left")


@dataclass(frozen=True)
class Judgement:
    """The referee's view of one trajectory."""

    worst: Margins  # per kind, the smallest margin over the trajectory's steps (units of g)
    tip_index: int | None  # first step with a negative margin
    tip_kind: str | None

    @property
    def minimum(self) -> float:
        return self.worst.minimum


class Referee:
    """Accumulates margins over a run; ``judge`` each trajectory as it is driven."""

    def __init__(self, params: VehicleParams) -> None:
        self.params = params
        self.min_margin = float("inf")
        self.min_margin_t_s: float | None = None
        self.turnover_t_s: float | None = None
        self.turnover_kind: str | None = None

    @property
    def turned_over(self) -> bool:
        return self.turnover_kind is not None

    def judge(self, traj: Trajectory) -> Judgement:
        """Margins at every step of ``traj``, up to and including the first tip onset."""
        p = self.params
        # vehicle.margins' arithmetic inlined (the same expressions, in the same order: the
        # same bits; a test checks): it runs at every step of every run
        lp = p.track_length_m / (2.0 * p.cg_height_m)
        lr = (p.track_width_m / 2.0) / p.cg_height_m
        g = G
        cos, sin = math.cos, math.sin
        worst = [math.inf] * 4
        tip_index: int | None = None
        tip_kind: str | None = None
        rows = zip(
            traj.roll_rad.tolist(),
            traj.pitch_rad.tolist(),
            traj.a_mps2.tolist(),
            traj.vw_mps2.tolist(),
            strict=True,
        )
        for i, (roll, pitch, a, vw) in enumerate(rows):
            cp = cos(pitch)
            kx, ky, kz = -sin(pitch), sin(roll) * cp, cos(roll) * cp
            a_lb, a_ub = -g * (lp * kz + kx), g * (lp * kz - kx)
            vw_lb, vw_ub = -g * (ky + lr * kz), -g * (ky - lr * kz)
            values = ((a_ub - a) / g, (a - a_lb) / g, (vw_ub - vw) / g, (vw - vw_lb) / g)
            worst = [min(w, v) for w, v in zip(worst, values, strict=True)]
            minimum = min(values)
            if minimum < self.min_margin:
                self.min_margin = minimum
                self.min_margin_t_s = float(traj.t_s[i])
            if minimum < 0:
                tip_index, tip_kind = i, TURNOVER_KINDS[values.index(minimum)]
                if self.turnover_kind is None:
                    self.turnover_kind = tip_kind
                    self.turnover_t_s = float(traj.t_s[i])
                break
        return Judgement(Margins(*worst), tip_index, tip_kind)
