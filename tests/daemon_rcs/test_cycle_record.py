"""The rcs/cycle recording message and its conversion to a sim.record.RunRecord."""

import json
import math

import numpy as np

from common.recorder import Recorder, read_records
from protocol.messages import CommandFlag, FaultFlag
from rcs.daemon.cycle_record import CHANNEL, command_flags, cycle_message, pred_at, run_record
from rcs.supervisor import Intent
from tests.daemon_rcs.helpers import MemoryMas, core
from vehicle.prediction import TerrainPrediction, TerrainSample, TerrainStatus

SLOPE = TerrainPrediction(
    TerrainStatus.OK,
    (TerrainSample(0.3, math.radians(14), 0.0), TerrainSample(0.7, math.radians(16), 0.05)),
    unknown_distance_m=2.0,
    sensed_distance_m=2.0,
)


TURNING = Intent(0.5, math.radians(60))


def recorded_cycles(n: int = 5, intent: Intent = TURNING):
    c = core()
    mas = MemoryMas(c)
    c.set_intent(intent)
    msgs = []
    for _ in range(n):
        mas.packet(terrain=SLOPE, faults=FaultFlag.CAMERA_STALE, v_mps=0.3)
        msgs.append(cycle_message(c, mas.t, 0.0))
    return c, msgs


def test_message_has_terrain_decision_command_and_forces():
    """Each cycle records the packet, the prediction, the decision with its reason, the command
    flags and both spring axes; it is JSON (what the recorder writes)."""
    c, msgs = recorded_cycles()
    m = msgs[-1]
    assert m["cycle"] == 5 and m["telemetry"]["faults"] == int(FaultFlag.CAMERA_STALE)
    assert len(m["terrain"]["samples"]) == 2
    d = m["decision"]
    assert d["restricted"] is True and d["reason"] == c.decision.describe()
    assert d["roll_region"] in ("B1", "C1") or d["constraint"] != "free"
    assert m["command"]["flags"] & int(CommandFlag.DEADMAN)
    assert set(m["springs"]) == {"x", "y"} and "deadband" in m["springs"]["x"]
    json.dumps(m, allow_nan=False)


def test_command_flags_follow_the_arming_rule():
    """REENABLE only while armed with the deadman held; ESTOP when the e-stop is latched."""
    c = core(armed=False)
    c.set_intent(Intent(0.4, 0.0))
    assert command_flags(c) == CommandFlag.DEADMAN
    c.set_intent(Intent(0.0, 0.0))
    assert command_flags(c) == CommandFlag.DEADMAN | CommandFlag.REENABLE
    c.set_intent(Intent(0.0, 0.0, deadman=False, estop=True))
    assert command_flags(c) == CommandFlag.ESTOP


def test_run_record_has_nan_truth_without_the_mas_log():
    """The RCS cannot know the truth: those columns stay NaN; its own columns are filled."""
    _, msgs = recorded_cycles()
    rec = run_record(msgs, cycle_period_s=0.1, scenario="t")
    assert len(rec) == 5
    assert np.isnan(rec["x_m"]).all() and np.isnan(rec["margin_roll_right"]).all()
    assert rec["restricted"].all() and not rec["stopped"].any()
    assert np.isfinite(rec["v_d_mps"]).all() and np.isfinite(rec["ff_x_center"]).all()
    assert np.allclose(rec["pred_roll_rad"], math.radians(16), atol=1e-3)  # nearest to D_tr
    assert np.allclose(rec["v_cmd_mps"], 0.5)


def test_truth_is_merged_by_cycle_number():
    """mas/cycle fields named like RunRecord columns (top level or in truth) join by cycle."""
    _, msgs = recorded_cycles(3)
    mas = [
        {"cycle": 2, "v_mps": 0.25, "truth": {"x_m": 1.5, "margin_roll_right": 0.2}},
        {"cycle": 3, "truth": {"x_m": 1.6, "y_m": -0.1}},
        {"cycle": 99, "truth": {"x_m": 7.0}},
    ]
    rec = run_record(msgs, mas)
    assert np.isnan(rec["x_m"][0]) and rec["x_m"][1] == 1.5 and rec["x_m"][2] == 1.6
    assert rec["v_mps"][1] == 0.25 and rec["margin_roll_right"][1] == 0.2


def test_round_trip_through_a_recording(tmp_path):
    """Messages written with the recorder read back and convert identically."""
    _, msgs = recorded_cycles(4)
    path = tmp_path / "rcs.mcap"
    with Recorder(path) as rec:
        for i, m in enumerate(msgs):
            rec.write(CHANNEL, i, m)
            rec.flush()
    back = [m for _, _, m in read_records(path, channel=CHANNEL)]
    assert np.array_equal(run_record(back)["v_out_mps"], run_record(msgs)["v_out_mps"])


def test_pred_at_ignores_behind_and_garbage():
    """The D_tr sample is the nearest one ahead; malformed entries are skipped."""
    samples = [[-0.5, 1.0, 1.0, 4], "x", [0.6, 0.1, 0.2, 0], [1.5, 0.3, 0.4, 0]]
    assert pred_at(samples, 0.68) == (0.1, 0.2)
    assert all(math.isnan(v) for v in pred_at(None, 0.68))
