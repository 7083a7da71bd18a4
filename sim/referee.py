"""The turnover referee: judges the true state against the quasi-static tip-over conditions.

At every simulation step it evaluates the four inequalities of eq 25 and eq 27
(``vehicle.margins``) on the true resting attitude, the true longitudinal acceleration a and the
true lateral load v*omega. A negative margin is tip onset: the run ends as a turnover of that
kind. This is the same quasi-static model the supervisor relies on, applied to the truth; a
rigid-body dynamics referee can replace it later behind the same interface (docs/sim.md).
"""

from __future__ import annotations

from dataclasses import dataclass

from sim.vehicle import Trajectory
from vehicle import Margins, VehicleParams, margins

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
        worst = [float("inf")] * 4
        tip_index: int | None = None
        tip_kind: str | None = None
        for i in range(len(traj)):
            m = margins(
                p,
                float(traj.roll_rad[i]),
                float(traj.pitch_rad[i]),
                float(traj.a_mps2[i]),
                float(traj.vw_mps2[i]),
            )
            values = (m.pitch_backward, m.pitch_forward, m.roll_right, m.roll_left)
            worst = [min(w, v) for w, v in zip(worst, values, strict=True)]
            if m.minimum < self.min_margin:
                self.min_margin = m.minimum
                self.min_margin_t_s = float(traj.t_s[i])
            if m.minimum < 0:
                tip_index, tip_kind = i, m.worst_kind
                if self.turnover_kind is None:
                    self.turnover_kind = tip_kind
                    self.turnover_t_s = float(traj.t_s[i])
                break
        return Judgement(Margins(*worst), tip_index, tip_kind)
