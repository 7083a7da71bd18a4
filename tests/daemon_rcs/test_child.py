"""The MAS child process of rcs demo: readiness, failure reports, teardown, no orphans."""

import asyncio
import os
import signal
import stat
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from protocol.keys import load_key
from rcs.daemon.child import ChildError, MasChild, ephemeral_dir, ephemeral_key

PY = sys.executable
ROOT = Path(__file__).resolve().parents[2]


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is dead for our purposes
        with open(f"/proc/{pid}/stat") as f:
            state = f.read().split(") ", 1)[1][0]
    except OSError:
        return False
    return state != "Z"


def wait_dead(pid: int, timeout_s: float = 5.0) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if not alive(pid):
            return True
        time.sleep(0.02)
    return not alive(pid)


def script(code: str) -> list[str]:
    return [PY, "-c", textwrap.dedent(code)]


READY_THEN_SLEEP = script(
    """
    import time
    print("hello from the MAS", flush=True)
    print("MAS_LISTENING 127.0.0.1:4242", flush=True)
    time.sleep(60)
    """
)


async def test_ready_line_gives_the_address_and_stop_terminates():
    """The MAS_LISTENING line is parsed (other lines kept); stop() ends the child with SIGTERM."""
    child = await MasChild.start(READY_THEN_SLEEP, ready_timeout_s=10)
    assert child.address == ("127.0.0.1", 4242)
    assert child.stdout_lines == ["hello from the MAS"]
    assert child.returncode is None
    code = await child.stop(timeout_s=5)
    assert code == -signal.SIGTERM and not alive(child.pid)


async def test_exit_before_ready_is_a_clear_error_with_the_log(tmp_path):
    """A child that dies before it is ready gives its status and its last log lines."""
    log = tmp_path / "mas.log"
    argv = script("import sys; sys.stderr.write('key file refused\\n'); sys.exit(2)")
    with pytest.raises(ChildError, match=r"status 2 before it was ready.*key file refused"):
        await MasChild.start(argv, log_file=log, ready_timeout_s=10)


async def test_ready_timeout_stops_the_child(tmp_path):
    """No ready line in time: an error, and the child does not outlive it."""
    pid_file = tmp_path / "pid"
    argv = script(
        f"import os, time; open({str(pid_file)!r}, 'w').write(str(os.getpid())); time.sleep(60)"
    )
    with pytest.raises(ChildError, match="did not report MAS_LISTENING within 1 s"):
        await MasChild.start(argv, ready_timeout_s=1.0)
    assert wait_dead(int(pid_file.read_text()))


async def test_a_child_ignoring_sigterm_is_killed_after_the_timeout():
    """SIGTERM first; SIGKILL when it does not exit in time."""
    argv = script(
        """
        import signal, time
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        print("MAS_LISTENING 127.0.0.1:1", flush=True)
        time.sleep(60)
        """
    )
    child = await MasChild.start(argv, ready_timeout_s=10)
    t0 = time.monotonic()
    code = await child.stop(timeout_s=0.5, kill_timeout_s=3)
    assert code == -signal.SIGKILL and time.monotonic() - t0 < 3.0


async def test_grandchildren_in_the_group_are_stopped_too(tmp_path):
    """Whatever the child started in its process group is signalled with it."""
    pid_file = tmp_path / "grandchild"
    argv = [
        "sh",
        "-c",
        f"sleep 60 & echo $! > {pid_file}; echo MAS_LISTENING 127.0.0.1:7; wait",
    ]
    child = await MasChild.start(argv, ready_timeout_s=10)
    grandchild = int(pid_file.read_text())
    assert alive(grandchild)
    await child.stop(timeout_s=3)
    assert wait_dead(grandchild)


def test_kill_9_of_the_parent_stops_the_child(tmp_path):
    """PDEATHSIG: when the parent dies without cleaning up, the child still gets SIGTERM."""
    marker = tmp_path / "got-sigterm"
    child_code = textwrap.dedent(
        f"""
        import signal, sys, time
        def bye(*_):
            open({str(marker)!r}, "w").write("term")
            sys.exit(0)
        signal.signal(signal.SIGTERM, bye)
        print("MAS_LISTENING 127.0.0.1:9", flush=True)
        time.sleep(60)
        """
    )
    parent_code = textwrap.dedent(
        f"""
        import asyncio, sys, time
        from rcs.daemon.child import MasChild
        async def main():
            c = await MasChild.start([{PY!r}, "-c", {child_code!r}], ready_timeout_s=20)
            print("CHILD_PID", c.pid, flush=True)
            await asyncio.sleep(60)
        asyncio.run(main())
        """
    )
    parent = subprocess.Popen(
        [PY, "-c", parent_code],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    try:
        assert parent.stdout is not None
        line = ""
        while not line.startswith("CHILD_PID"):
            line = parent.stdout.readline()
            assert line, "the parent exited early"
        child_pid = int(line.split()[1])
        assert alive(child_pid)
        parent.kill()
        parent.wait(5)
        assert wait_dead(child_pid, 5.0)
        assert marker.read_text() == "term"  # it stopped in order (report written, motors zero)
    finally:
        parent.kill()
        parent.wait(5)


def test_ephemeral_key_is_private_and_removed():
    """The demo's key lives in a 0700 directory, is 0600 and is gone afterwards."""
    with ephemeral_dir() as d:
        key = ephemeral_key(d)
        assert stat.S_IMODE(d.stat().st_mode) == 0o700
        assert stat.S_IMODE(key.stat().st_mode) == 0o600
        assert len(load_key(key)) == 32
    assert not d.exists()


async def test_kill_now_ends_it_at_once():
    """A second Ctrl-C kills the child group immediately."""
    child = await MasChild.start(READY_THEN_SLEEP, ready_timeout_s=10)
    child.kill_now()
    assert await asyncio.wait_for(child.wait(), 5) == -signal.SIGKILL
    await child.stop()
