"""The MAS child process of ``rcs demo``: start it, find its port, and never leave it behind.

- It runs in its own session and process group (``start_new_session``), so a Ctrl-C at the
  terminal reaches only us and we stop it in order; stopping signals the whole group.
- Linux ``PR_SET_PDEATHSIG``: if we die without cleaning up (``kill -9``), the kernel sends the
  child SIGTERM, so it still stops its motors and writes its report. No orphans either way.
- Readiness: the child prints exactly one line ``MAS_LISTENING HOST:PORT`` on stdout when it
  accepts a handshake; we wait for it (with a timeout) and keep draining stdout afterwards.
- Stop: SIGTERM to the group, SIGKILL after a timeout, then SIGKILL to whatever is left of the
  group.

The link key is ephemeral: a fresh key in a private (0700) temporary directory, mode 0600,
removed with the directory at the end (:func:`ephemeral_dir`).
"""

from __future__ import annotations

import asyncio
import contextlib
import ctypes
import ctypes.util
import os
import shutil
import signal
import subprocess
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import IO, Any

import structlog

from common.cli import UsageError
from common.netaddr import parse_hostport
from protocol.keys import generate_key_file

log = structlog.get_logger(__name__)

READY_PREFIX = "MAS_LISTENING "
_PR_SET_PDEATHSIG = 1


class ChildError(UsageError):
    """The MAS child could not be started or did not become ready; the message says why."""


def _pdeathsig_hook() -> Any:
    """A preexec function that asks the kernel for SIGTERM when we (the parent) die.

    libc is loaded here, before the fork: the child only calls into it.
    """
    name = ctypes.util.find_library("c")
    if name is None:  # pragma: no cover - not Linux/glibc: rely on the process group
        return None
    try:
        libc = ctypes.CDLL(name, use_errno=True)
        prctl = libc.prctl
    except (OSError, AttributeError):  # pragma: no cover
        return None
    parent = os.getpid()

    def hook() -> None:
        prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
        if os.getppid() != parent:  # the parent died before the prctl took effect
            os._exit(1)

    return hook


@contextlib.contextmanager
def ephemeral_dir(prefix: str = "rcs-demo-") -> Iterator[Path]:
    """A private temporary directory (mode 0700), removed with everything in it at the end."""
    d = Path(tempfile.mkdtemp(prefix=prefix))
    try:
        os.chmod(d, 0o700)
        yield d
    finally:
        shutil.rmtree(d, ignore_errors=True)


def ephemeral_key(directory: Path) -> Path:
    """A fresh 32-byte link key in ``directory``, mode 0600."""
    return generate_key_file(directory / "link.key")


class MasChild:
    """A running MAS child. Create with :meth:`start`."""

    def __init__(
        self, proc: asyncio.subprocess.Process, argv: Sequence[str], log_path: Path | None
    ) -> None:
        self.proc = proc
        self.argv = list(argv)
        self.log_path = log_path
        self.address: tuple[str, int] | None = None
        self.stdout_lines: list[str] = []
        self._drain: asyncio.Task[None] | None = None
        self.pgid = proc.pid  # start_new_session: the child leads its own group

    @property
    def pid(self) -> int:
        return self.proc.pid

    @property
    def returncode(self) -> int | None:
        return self.proc.returncode

    @classmethod
    async def start(
        cls,
        argv: Sequence[str],
        *,
        ready_timeout_s: float = 60.0,
        log_file: Path | None = None,
        env: dict[str, str] | None = None,
    ) -> MasChild:
        """Start ``argv`` and wait for its MAS_LISTENING line; raises ChildError on failure."""
        child_env = dict(os.environ if env is None else env)
        child_env.setdefault("PYTHONUNBUFFERED", "1")
        err: IO[bytes] | int = subprocess.DEVNULL
        fh: IO[bytes] | None = None
        if log_file is not None:
            fh = log_file.open("ab")
            err = fh
        try:
            proc = await asyncio.create_subprocess_exec(
                *argv,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=err,
                start_new_session=True,
                preexec_fn=_pdeathsig_hook(),
                env=child_env,
            )
        except OSError as e:
            raise ChildError(f"cannot start the MAS ({argv[0]}): {e.strerror or e}") from None
        finally:
            if fh is not None:
                fh.close()  # the child has its own copy
        child = cls(proc, argv, log_file)
        try:
            child.address = await asyncio.wait_for(child._read_ready(), ready_timeout_s)
        except TimeoutError:
            await child.stop()
            raise ChildError(
                f"the MAS did not report MAS_LISTENING within {ready_timeout_s:g} s"
                f"{child.log_hint()}"
            ) from None
        except BaseException:
            await child.stop()
            raise
        child._drain = asyncio.ensure_future(child._drain_stdout())
        log.info("mas_child_ready", pid=proc.pid, address=f"{child.address[0]}:{child.address[1]}")
        return child

    async def _read_ready(self) -> tuple[str, int]:
        stdout = self.proc.stdout
        assert stdout is not None
        while True:
            line = await stdout.readline()
            if not line:
                code = await self.proc.wait()
                raise ChildError(
                    f"the MAS exited with status {code} before it was ready{self.log_hint()}"
                )
            text = line.decode("utf-8", "replace").strip()
            if text.startswith(READY_PREFIX):
                try:
                    return parse_hostport(text[len(READY_PREFIX) :].strip(), what="MAS_LISTENING")
                except ValueError as e:
                    raise ChildError(f"the MAS printed a bad ready line: {e}") from None
            self.stdout_lines.append(text)

    async def _drain_stdout(self) -> None:
        stdout = self.proc.stdout
        assert stdout is not None
        with contextlib.suppress(Exception):
            while line := await stdout.readline():
                text = line.decode("utf-8", "replace").rstrip()
                self.stdout_lines.append(text)
                del self.stdout_lines[:-200]
                log.debug("mas_child_stdout", line=text)

    async def wait(self) -> int:
        return await self.proc.wait()

    def signal_group(self, sig: int) -> bool:
        """Send ``sig`` to the child's process group; False if nothing is left of it."""
        try:
            os.killpg(self.pgid, sig)
        except (ProcessLookupError, PermissionError):
            return False
        return True

    async def stop(self, timeout_s: float = 8.0, kill_timeout_s: float = 3.0) -> int | None:
        """SIGTERM (the MAS stops its motors and writes its report), SIGKILL after ``timeout_s``.

        Returns the exit status (negative: killed by that signal), None if it could not be reaped.
        """
        proc = self.proc
        if proc.returncode is None:
            self.signal_group(signal.SIGTERM)
            try:
                await asyncio.wait_for(proc.wait(), timeout_s)
            except TimeoutError:
                log.warning("mas_child_kill", pid=proc.pid, after_s=timeout_s)
                self.signal_group(signal.SIGKILL)
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(proc.wait(), kill_timeout_s)
        self.signal_group(signal.SIGKILL)  # anything the child left in its group
        if self._drain is not None:
            self._drain.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._drain
        return proc.returncode

    def kill_now(self) -> None:
        """SIGKILL the whole group at once (a second Ctrl-C)."""
        self.signal_group(signal.SIGKILL)

    def log_tail(self, lines: int = 8) -> list[str]:
        if self.log_path is None:
            return []
        try:
            text = self.log_path.read_text(errors="replace")
        except OSError:
            return []
        return text.splitlines()[-lines:]

    def log_hint(self) -> str:
        tail = self.log_tail(3)
        return "; its last log lines: " + " | ".join(tail) if tail else ""
