"""The shared doctor machinery: timeouts and crashes become failed checks, the shared checks
(key file, groups, installed files) name their fixes, and the JSON report has its contract."""

import asyncio
import json
import os
import threading
from pathlib import Path

import pytest

from common import doctor
from common.doctor import Check, CheckResult, check_groups, check_installed, check_key_file


async def test_timeouts_and_crashes_fail_only_their_check():
    """A hanging check and a crashing one fail with their names; the others still run."""

    async def hangs() -> CheckResult:
        await asyncio.sleep(10)
        raise AssertionError("not reached")

    async def crashes() -> CheckResult:
        raise RuntimeError("boom")

    async def fine() -> CheckResult:
        return doctor.passed("fine", "ok")

    results = await doctor.run_checks(
        [Check("hangs", hangs, 0.05, "plug it in"), Check("crashes", crashes), Check("fine", fine)]
    )
    assert [(r.name, r.ok) for r in results] == [
        ("hangs", False),
        ("crashes", False),
        ("fine", True),
    ]
    assert results[0].fix == "plug it in" and "within 0.05 s" in results[0].detail
    assert "RuntimeError: boom" in results[1].detail and results[1].fix


async def test_a_blocking_call_that_never_returns_cannot_hold_the_doctor():
    """in_thread gives up after its timeout; the stuck thread is a daemon."""
    release = threading.Event()
    with pytest.raises(TimeoutError):
        await doctor.in_thread(release.wait, 0.05)
    release.set()
    assert await doctor.in_thread(lambda: 42, 1.0) == 42
    with pytest.raises(ValueError, match="bad"):
        await doctor.in_thread(lambda: (_ for _ in ()).throw(ValueError("bad")), 1.0)


def test_json_report_contract(capsys):
    """--json prints {"checks": [{name, ok, detail, fix}]}; exit 1 when any check fails."""
    import argparse

    results = [doctor.passed("a", "fine"), doctor.failed("b", "broken", "do X")]
    code = doctor.report(results, argparse.Namespace(json=True), "t")
    out = json.loads(capsys.readouterr().out)
    assert code == 1
    assert out == {
        "checks": [
            {"name": "a", "ok": True, "detail": "fine", "fix": ""},
            {"name": "b", "ok": False, "detail": "broken", "fix": "do X"},
        ]
    }
    assert doctor.exit_status([doctor.passed("a", "x")]) == 0 and doctor.exit_status([]) == 1


def test_table_report_names_every_check(capsys):
    """Without --json the same checks print as a table with the fixes and a summary line."""
    import argparse

    results = [
        doctor.passed("camera", "fine"),
        doctor.failed("key_file", "missing", "rcs keygen K"),
    ]
    doctor.report(results, argparse.Namespace(json=False), "mas doctor")
    out = capsys.readouterr().out
    assert (
        "camera" in out
        and "key_file" in out
        and "rcs keygen K" in out
        and "1 of 2 checks failed" in out
    )


def test_key_file_checks(tmp_path: Path):
    """Missing, too open, wrong length and good key files, each with its own fix."""
    key = tmp_path / "link.key"
    r = check_key_file(key)
    assert not r.ok and f"rcs keygen {key}" in r.fix
    key.write_text("ab" * 32 + "\n")
    key.chmod(0o644)
    r = check_key_file(key)
    assert not r.ok and "0644" in r.detail and r.fix == f"chmod 600 {key}"
    key.chmod(0o600)
    assert check_key_file(key).ok
    key.write_text("abcd\n")
    r = check_key_file(key)
    assert not r.ok and "rcs keygen --force" in r.fix
    assert "ab" * 8 not in check_key_file(key).detail  # never shows key material


def test_groups_missing_and_stale_session(monkeypatch):
    """A user without the groups gets the usermod line; one added since login is told to relog."""
    import grp
    import pwd

    me = pwd.getpwuid(os.getuid())
    monkeypatch.setattr(
        pwd, "getpwuid", lambda uid: type(me)(("alice", "x", uid, uid, "", "/", "/bin/sh"))
    )
    groups = {"video": 44, "dialout": 20}
    members = {"video": [], "dialout": ["alice"]}

    def getgrnam(name: str) -> grp.struct_group:
        if name not in groups:
            raise KeyError(name)
        return grp.struct_group((name, "x", groups[name], members[name]))

    def getgrgid(gid: int) -> grp.struct_group:
        name = {v: k for k, v in groups.items()}.get(gid, "users")
        return grp.struct_group((name, "x", gid, []))

    monkeypatch.setattr(grp, "getgrnam", getgrnam)
    monkeypatch.setattr(grp, "getgrgid", getgrgid)
    r = check_groups(("video", "dialout"), uid=1000, process_gids=[100])
    assert not r.ok and "sudo usermod -aG video,dialout alice" in r.fix
    members["video"] = ["alice"]
    r = check_groups(("video", "dialout"), uid=1000, process_gids=[100])
    assert not r.ok and "log out and in again" in r.fix
    assert check_groups(("video", "dialout"), uid=1000, process_gids=[44, 20]).ok


def test_installed_file_found_and_compared(tmp_path: Path):
    """A missing rule fails with the install line; an edited copy passes with a note."""
    shipped = tmp_path / "shipped.rules"
    shipped.write_text("A\n")
    etc, lib = tmp_path / "etc", tmp_path / "lib"
    etc.mkdir()
    lib.mkdir()
    r, path = check_installed(
        "udev", "x.rules", [str(etc), str(lib)], "install it", shipped=shipped
    )
    assert not r.ok and r.fix == "install it" and path is None
    (lib / "x.rules").write_text("B\n")
    r, path = check_installed(
        "udev", "x.rules", [str(etc), str(lib)], "install it", shipped=shipped
    )
    assert r.ok and path == lib / "x.rules" and "differs" in r.detail
