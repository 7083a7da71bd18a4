"""Plots of a run are written and carry real content."""

import numpy as np

from sim.drive import drive
from sim.plots import write_plots
from sim.scenario import load_scenario
from tests.sim.test_drive import DESCENT_BRAKE


def test_plots_are_written_and_non_trivial(tmp_path, write_scenario):
    """signals.png and path.png are valid PNGs of real size with varied pixels."""
    import matplotlib.image as mpimg

    s = load_scenario(write_scenario(DESCENT_BRAKE))
    r = drive(s)
    paths = write_plots(r.record, s.terrain, tmp_path / "plots")
    assert [p.name for p in paths] == ["signals.png", "path.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        img = mpimg.imread(p)
        assert img.shape[0] > 300 and img.shape[1] > 400
        assert np.unique(img.reshape(-1, img.shape[-1]), axis=0).shape[0] > 50  # not blank
