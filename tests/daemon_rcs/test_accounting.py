"""restricted_s and stopped_s from the RCS's own decisions, integrated over time."""

import math

from rcs.daemon.accounting import RunAccounting
from rcs.supervisor import Intent, Measured, Mode, Supervisor
from tests.daemon_rcs.fake_mas import FLAT
from tests.daemon_rcs.helpers import side_slope_decision
from vehicle import VehicleParams


def free(t: float):
    return Supervisor(Mode.FULL, VehicleParams()).step(t, Intent(0.2, 0.0), FLAT, Measured())


def stopped(t: float):
    sup = Supervisor(Mode.FULL, VehicleParams())
    return sup.step(t, Intent(0.0, 0.0, deadman=False), FLAT, Measured())


def test_each_decision_holds_until_the_next():
    """Time under a restricted decision counts as restricted, under a stop as stopped."""
    acc = RunAccounting(0.0)
    acc.on_decision(free(0.0))
    acc.on_decision(side_slope_decision(1.0))  # free from 0 to 1
    acc.on_decision(stopped(3.0))  # restricted from 1 to 3
    acc.finish(3.5)  # stopped from 3 to 3.5
    assert math.isclose(acc.restricted_s, 2.0)
    assert math.isclose(acc.stopped_s, 0.5)
    assert math.isclose(acc.elapsed_s, 3.5)


def test_independent_of_the_decision_rate():
    """Deciding twice as often over the same states gives the same seconds."""
    totals = []
    for step in (0.1, 0.05):
        acc = RunAccounting(0.0)
        n = round(2.0 / step)
        for i in range(n):
            t = i * step
            acc.on_decision(side_slope_decision(t) if t < 1.0 - 1e-9 else free(t))
        acc.finish(2.0)
        totals.append((acc.restricted_s, acc.stopped_s))
    assert math.isclose(totals[0][0], 1.0) and math.isclose(totals[1][0], 1.0)
    assert totals[0][1] == totals[1][1] == 0.0


def test_time_before_the_first_decision_is_stopped_and_before_start_is_ignored():
    """Nothing moves before the first decision; decisions before the start do not count."""
    acc = RunAccounting(10.0)
    acc.on_decision(side_slope_decision(9.0))  # before the start: only sets the state
    acc.finish(10.5)
    assert math.isclose(acc.restricted_s, 0.5) and acc.stopped_s == 0.0
    acc2 = RunAccounting(0.0)
    acc2.on_decision(free(0.3))
    acc2.finish(1.0)
    assert math.isclose(acc2.stopped_s, 0.3)
