"""Terrain prediction against ground truth (tests/terrain/harness.py): ``full`` is accurate on
every terrain and better than ``paper``, which fails while turning as documented."""

import pytest

from tests.terrain.accuracy import RUNS, errors_at_dtr, errors_corridor, frames_of

STRAIGHT = [n for n in RUNS if n.startswith("straight")]
TURNING = [n for n in RUNS if n.startswith("turning")]  # gentle: inside the camera view


@pytest.mark.parametrize("name", STRAIGHT)
def test_full_predicts_d_tr_accurately_on_straight_runs(name):
    """At D_tr, full's roll and pitch errors: median <= 0.5 deg, p95 <= 3.5 deg."""
    e = errors_at_dtr("full", RUNS[name][0], frames_of(name))
    assert e.predictions >= 15
    s = e.stats()
    for axis in ("roll", "pitch"):
        assert s[axis]["median"] <= 0.5, (axis, s)
        assert s[axis]["p95"] <= 3.5, (axis, s)


@pytest.mark.parametrize("name", STRAIGHT)
def test_full_corridor_is_accurate_at_every_distance(name):
    """Every known pose of the corridor, not just D_tr: median <= 0.5 deg, p95 <= 4.5 deg."""
    e = errors_corridor(RUNS[name][0], frames_of(name))
    s = e.stats()
    assert e.predictions > 200
    for axis in ("roll", "pitch"):
        assert s[axis]["median"] <= 0.5 and s[axis]["p95"] <= 4.5, (axis, s)


def test_full_beats_paper_on_the_ramp():
    """Eq 15 mixes body frames at different pitches: paper's pitch error on a ramp is several
    degrees, full's a fraction of one."""
    kind = RUNS["straight_ramp"][0]
    paper = errors_at_dtr("paper", kind, frames_of("straight_ramp")).stats()
    full = errors_at_dtr("full", kind, frames_of("straight_ramp")).stats()
    assert paper["pitch"]["median"] > 2.0
    assert full["pitch"]["median"] < paper["pitch"]["median"] / 4


@pytest.mark.parametrize("name", TURNING)
def test_turning_paper_is_wrong_full_is_right_or_unknown(name):
    """Paper ignores omega and mislocates the terrain (p95 over 5 deg); full's predictions,
    where it makes them, are far better, and it says unknown where the turn leaves the
    sensed strip."""
    kind = RUNS[name][0]
    frames = frames_of(name)
    paper = errors_at_dtr("paper", kind, frames)
    full = errors_corridor(kind, frames)
    ps, fs = paper.stats(), full.stats()
    assert max(ps["roll"]["p95"], ps["pitch"]["p95"]) > 5.0
    assert fs["roll"]["median"] < 2.0 and fs["pitch"]["median"] < 1.0
    assert fs["roll"]["median"] < ps["roll"]["median"] or ps["roll"]["median"] == 0
    assert fs["pitch"]["p95"] < ps["pitch"]["p95"]


def test_tight_turn_is_unknown_rather_than_wrong():
    """At 10 deg/s the inner track's path leaves the camera's view (about +-0.42 m at the
    line): full reports that terrain as unknown (fewer predictions at D_tr than paper makes)
    instead of predicting it, and the predictions it does make stay accurate."""
    name = "tight_turn_side_slope"
    kind = RUNS[name][0]
    frames = frames_of(name)
    paper = errors_at_dtr("paper", kind, frames)
    full = errors_at_dtr("full", kind, frames)
    assert full.predictions < paper.predictions / 2
    assert paper.stats()["roll"]["p95"] > 5.0
    corridor = errors_corridor(kind, frames).stats()
    assert corridor["roll"]["median"] < 1.0 and corridor["pitch"]["median"] < 1.0
