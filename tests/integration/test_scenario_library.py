"""Every shipped scenario in every supervisor mode, envelope off (issue 5): the hazards are real
(`none` turns over on each hazardous one), `full` never turns over, and `paper` and
`inclinometer` do what they really do, for the reasons given with each expectation."""

import pytest

from rcs.supervisor import MODES
from sim.results_table import run_one, shipped_scenarios

# scenario -> expected turnover kind (None: no turnover) for none, inclinometer, paper, full.
# Why `inclinometer` and `paper` fail where they do (DESIGN.md §3):
#  - inclinometer has no look-ahead (the current attitude only), so any hazard the vehicle drives
#    onto shows only once it is on it: too late for the rock, the ditch and the no-go slope;
#  - both brake at a_c whatever the terrain (only full bounds the ramp by a_lb), so slowing on a
#    nose-down slope pitches them over forward (steep-descent; diagonal-descent, where their
#    turn cap saves the roll but the slow-down on the 18 deg nose-down slope does not);
#  - paper looks at the D_tr sample only: its linear interpolation bridges the ditch the line
#    jumps over (predicted pitch 0 deg, truth 48 deg), eq 9's single pair of points sees the
#    rock as 14.5 deg of roll (truth 24 deg, under the 18.9 deg static limit), and the no-go
#    slope reaches D_tr when the front is already on it;
#  - path2: both cap the left turns from the measured 14 deg roll, but without look-ahead they
#    let the robot speed up on the climb with that roll and it rolls over to the right there;
#  - side-slope-turn: the robot is already on the 16 deg side slope when the operator turns, so
#    the measured roll alone caps the uphill turn (min margin ~0.01 g: a narrow escape).
HAZARDOUS: dict[str, tuple[str | None, ...]] = {
    "diagonal-descent": ("roll_right", "pitch_forward", "pitch_forward", None),
    "ditch": ("pitch_forward", "pitch_forward", "pitch_forward", None),
    "path2": ("roll_right", "roll_right", "roll_right", None),
    "rock-under-track": ("roll_right", "roll_right", "roll_right", None),
    "side-slope-nogo": ("roll_right", "roll_right", "roll_right", None),
    "side-slope-turn": ("roll_left", None, None, None),
    "steep-descent": ("pitch_forward", "pitch_forward", "pitch_forward", None),
}
BENIGN = ("benign-hills", "faults-flat", "path1")  # nothing turns over, in any mode
EXPECTED = {**HAZARDOUS, **{name: (None,) * len(MODES) for name in BENIGN}}
PATHS = {p.stem: p for p in shipped_scenarios()}
CASES = [(name, mode) for name in sorted(EXPECTED) for mode in MODES]


def test_the_table_covers_every_shipped_scenario():
    """A scenario added to sim/scenarios/ without an expected outcome here fails."""
    assert sorted(PATHS) == sorted(EXPECTED)
    assert MODES == ("none", "inclinometer", "paper", "full")


def test_the_hazards_are_real_and_full_prevents_them_all():
    """`none` turns over on every hazardous scenario and `full` on none (the table's shape)."""
    assert all(kinds[0] is not None for kinds in HAZARDOUS.values())
    assert all(kinds[-1] is None for kinds in EXPECTED.values())


@pytest.mark.parametrize(("name", "mode"), CASES, ids=[f"{n}-{m}" for n, m in CASES])
def test_scenario_outcome_per_mode(name, mode):
    """The run's turnover (and its kind) is the expected one for this scenario and mode."""
    expected = EXPECTED[name][MODES.index(mode)]
    row = run_one(PATHS[name], mode)
    assert row["turnover_kind"] == expected, row
    assert row["turnover"] is (expected is not None)
    if expected is None:
        assert row["min_margin"] > 0.0, row
        assert row["duration_s"] == row["scenario_duration_s"], row  # ran to the end
    else:
        assert row["min_margin"] < 0.0, row
    if mode == "none":
        assert row["restricted_s"] == 0.0  # `none` never restricts
    if mode == "full" and name in BENIGN:
        assert row["distance_m"] > 2.0, row  # full does not park on benign ground
