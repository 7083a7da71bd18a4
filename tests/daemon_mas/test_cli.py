"""``mas run`` user errors: one line naming the problem and the fix, exit status 2, no
traceback, nothing left running."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from tests.daemon_mas.conftest import write_scenario


def mas_run(*args: str, timeout: float = 30.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "mas.cli", "run", *args],
        check=False,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def one_line_error(p: subprocess.CompletedProcess[str], *fragments: str) -> None:
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith("mas run: error: ")
    for f in fragments:
        assert f in lines[0], (f, lines[0])
    assert "MAS_LISTENING" not in p.stdout


@pytest.fixture
def scenario(tmp_path: Path) -> Path:
    return write_scenario(tmp_path)


def test_neither_config_nor_sim() -> None:
    """Without --config or --sim it says which to give."""
    one_line_error(mas_run(), "--config", "--sim")


def test_missing_key_file_names_rcs_keygen(tmp_path: Path, scenario: Path) -> None:
    """A missing key file: exit 2 with the `rcs keygen` command that fixes it."""
    key = tmp_path / "nokey"
    one_line_error(mas_run("--sim", str(scenario), "--key", str(key)), f"rcs keygen {key}")


def test_key_file_readable_by_others(tmp_path: Path, scenario: Path, key_file: Path) -> None:
    """A key file others can read is refused with the chmod fix."""
    os.chmod(key_file, 0o644)
    one_line_error(mas_run("--sim", str(scenario), "--key", str(key_file)), "chmod 600")


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("[daemon]\nspin_s = 5.0\n", "daemon.spin_s"),
        ("[watchdog]\nloop_stall_s = 0.0\n", "watchdog.loop_stall_s"),
        ("[daemon]\nrecrod = 'x.mcap'\n", "recrod"),
        ("[link\n", "not valid TOML"),
    ],
)
def test_bad_config_is_one_line(tmp_path: Path, scenario: Path, text: str, fragment: str) -> None:
    """A bad value, an unknown key or broken TOML names the file and the key."""
    cfg = tmp_path / "mas.toml"
    cfg.write_text(text)
    one_line_error(mas_run("--config", str(cfg), "--sim", str(scenario)), str(cfg), fragment)


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--listen", "nonsense"], "HOST:PORT"),
        (["--max-duration-s", "-1"], "--max-duration-s"),
        (["--report", "/nonexistent-dir/r.json"], "does not exist"),
    ],
)
def test_bad_flags(scenario: Path, key_file: Path, args: list[str], fragment: str) -> None:
    """Bad --listen, --max-duration-s or --report directory: one line, exit 2."""
    one_line_error(mas_run("--sim", str(scenario), "--key", str(key_file), *args), fragment)


def test_bad_scenario(tmp_path: Path, key_file: Path) -> None:
    """A scenario file that does not exist is named."""
    one_line_error(
        mas_run("--sim", str(tmp_path / "none.toml"), "--key", str(key_file)), "none.toml"
    )


def test_port_in_use(scenario: Path, key_file: Path) -> None:
    """A taken UDP port fails before any device opens, with the fix."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        p = mas_run("--sim", str(scenario), "--key", str(key_file), "--listen", f"127.0.0.1:{port}")
    one_line_error(p, f"127.0.0.1:{port}", "another process")


def test_missing_device_on_the_robot(tmp_path: Path, key_file: Path) -> None:
    """Robot mode with a camera that cannot be opened: exit 2 naming the device."""
    cfg = tmp_path / "mas.toml"
    cfg.write_text(
        f'[link]\nlisten = "127.0.0.1:0"\nkey_file = "{key_file}"\n'
        f'[camera]\nbackend = "file"\ndevice = "{tmp_path / "missing.mp4"}"\n'
    )
    p = mas_run("--config", str(cfg))
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert p.stderr.strip().splitlines()[-1].startswith("mas run: error: [camera]")
    assert "missing.mp4" in p.stderr.strip().splitlines()[-1]


def test_sim_run_args_parse_as_mas_run_options(tmp_path: Path) -> None:
    """The benchmarks' ``mas run`` argument list is what ``mas run``'s own parser accepts:
    the scenario, an ephemeral port, the key, the report, the config when given, quiet logs."""
    import argparse

    from mas.commands import run as run_cmd
    from mas.daemon.probe import sim_run_args

    parser = argparse.ArgumentParser()
    run_cmd.add_arguments(parser)
    sc, key, rep, cfg = (tmp_path / n for n in ("s.toml", "k.key", "r.json", "m.toml"))
    with_cfg = parser.parse_args(sim_run_args(sc, key, rep, cfg))
    assert (with_cfg.sim, with_cfg.key, with_cfg.report) == (str(sc), str(key), str(rep))
    assert str(with_cfg.config) == str(cfg) and with_cfg.listen == "127.0.0.1:0"
    assert with_cfg.log_format == "json" and with_cfg.log_level == "warning"
    assert parser.parse_args(sim_run_args(sc, key, rep)).config is None
