"""``rcs bounds``: the DESIGN.md §6 contract."""

import json

import pytest

from rcs.cli import main


def test_json_contract(capsys):
    """--json prints exactly the contract keys with the hand-checked values."""
    assert (
        main(
            [
                "bounds",
                "--roll-deg",
                "20",
                "--pitch-deg",
                "10",
                "--v-mps",
                "0.5",
                "--cg-height-m",
                "0.7",
                "--json",
            ]
        )
        == 0
    )
    got = json.loads(capsys.readouterr().out)
    assert set(got) == {
        "a_lb",
        "a_ub",
        "vw_lb",
        "vw_ub",
        "omega_lb_dps",
        "omega_ub_dps",
        "pitch_case",
        "roll_region",
    }
    assert got["omega_ub_dps"] == pytest.approx(-12.77, abs=0.05)
    assert (got["pitch_case"], got["roll_region"]) == ("none", "B1")


def test_summary_text(capsys):
    """Without --json it prints a readable summary."""
    assert main(["bounds", "--roll-deg", "35", "--pitch-deg", "0", "--v-mps", "0.3"]) == 0
    out = capsys.readouterr().out
    assert "roll region C1" in out and "statically unstable" in out


@pytest.mark.parametrize(
    "argv", [["--roll-deg", "nan"], ["--roll-deg", "95"], ["--cg-height-m", "-1"]]
)
def test_bad_values_exit_2(argv, capsys):
    """Non-finite or out-of-range values are a one-line error with exit status 2."""
    base = {"--roll-deg": "0", "--pitch-deg": "0", "--v-mps": "0.5"}
    base.update(dict(zip(argv[::2], argv[1::2], strict=True)))
    args = ["bounds", *[x for kv in base.items() for x in kv]]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "error" in err and "Traceback" not in err


def test_bad_config_file_exit_2(tmp_path, capsys):
    """A config error names the file and key and exits 2."""
    f = tmp_path / "rcs.toml"
    f.write_text("[vehicle]\ncg_hieght_m = 0.5\n")
    assert (
        main(["bounds", "--roll-deg", "0", "--pitch-deg", "0", "--v-mps", "0", "--config", str(f)])
        == 2
    )
    err = capsys.readouterr().err
    assert "rcs.toml" in err and "vehicle.cg_hieght_m" in err and "did you mean" in err
