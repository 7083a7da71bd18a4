"""Shared code of ``mas doctor`` and ``rcs doctor``: checks with timeouts, the report (JSON or a
table) and the checks both machines need (key file, groups, installed files).

A check is an async callable returning one :class:`CheckResult` or several. The runner gives
each a timeout and turns a timeout or any exception into a failed result naming the check, so
a doctor never hangs and never prints a traceback. Blocking device calls (opening a camera,
an evdev device) run in a daemon thread through :func:`in_thread`, so a driver that never
returns cannot hold the doctor either.

Output: ``--json`` prints ``{"checks": [{"name", "ok", "detail", "fix"}, ...]}``; otherwise a
table. Exit status 0 when every check passes, 1 otherwise. Every failed check names its fix.
"""

from __future__ import annotations

import argparse
import asyncio
import grp
import json
import os
import pwd
import stat
import threading
from collections.abc import Awaitable, Callable, Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TypeVar

T = TypeVar("T")

UDEV_RULES = "99-turnover-guard.rules"
UDEV_DIRS = ("/etc/udev/rules.d", "/run/udev/rules.d", "/lib/udev/rules.d", "/usr/lib/udev/rules.d")
DEPLOY_DIR = Path(__file__).resolve().parent.parent / "deploy"  # in a source checkout


@dataclass(frozen=True)
class CheckResult:
    name: str
    ok: bool
    detail: str
    fix: str = ""


def passed(name: str, detail: str) -> CheckResult:
    return CheckResult(name, True, detail)


def failed(name: str, detail: str, fix: str) -> CheckResult:
    return CheckResult(name, False, detail, fix)


CheckFn = Callable[[], Awaitable[CheckResult | Sequence[CheckResult]]]


@dataclass(frozen=True)
class Check:
    name: str
    run: CheckFn
    timeout_s: float = 5.0
    timeout_fix: str = "the device or service did not answer; check that it is connected"


async def run_checks(checks: Iterable[Check]) -> list[CheckResult]:
    """Run the checks one after another; a timeout or an exception fails only that check."""
    results: list[CheckResult] = []
    for check in checks:
        try:
            out = await asyncio.wait_for(check.run(), check.timeout_s)
        except TimeoutError:
            results.append(
                failed(check.name, f"no result within {check.timeout_s:g} s", check.timeout_fix)
            )
            continue
        except Exception as e:  # a doctor reports; it never dies with a traceback
            results.append(
                failed(
                    check.name,
                    f"the check itself failed: {type(e).__name__}: {e}",
                    "report this as a bug, with the output of the doctor run with --json",
                )
            )
            continue
        results.extend([out] if isinstance(out, CheckResult) else out)
    return results


async def in_thread(fn: Callable[[], T], timeout_s: float) -> T:
    """Run a blocking call in a daemon thread; raise TimeoutError if it takes longer. A call
    that never returns is left behind in its thread (it cannot block the exit)."""
    loop = asyncio.get_running_loop()
    fut: asyncio.Future[T] = loop.create_future()

    def work() -> None:
        try:
            value = fn()
        except BaseException as e:
            loop.call_soon_threadsafe(_settle, fut, None, e)
        else:
            loop.call_soon_threadsafe(_settle, fut, value, None)

    threading.Thread(target=work, name="doctor-blocking", daemon=True).start()
    return await asyncio.wait_for(fut, timeout_s)


def _settle(fut: asyncio.Future[T], value: T | None, exc: BaseException | None) -> None:
    if fut.done():
        return
    if exc is not None:
        fut.set_exception(exc)
    else:
        fut.set_result(value)  # type: ignore[arg-type]


# --------------------------------------------------------------------------- the report


def to_json(results: Sequence[CheckResult]) -> str:
    return json.dumps({"checks": [asdict(r) for r in results]})


def exit_status(results: Sequence[CheckResult]) -> int:
    return 0 if results and all(r.ok for r in results) else 1


def print_table(results: Sequence[CheckResult], title: str) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title, show_lines=True, expand=True)
    table.add_column("check", no_wrap=True)
    table.add_column("", no_wrap=True)
    table.add_column("detail", ratio=3, overflow="fold")
    table.add_column("fix", ratio=2, overflow="fold")
    for r in results:
        mark = "[green]ok[/green]" if r.ok else "[bold red]FAIL[/bold red]"
        table.add_row(r.name, mark, _plain(r.detail), _plain(r.fix))
    console = Console(width=None if Console().is_terminal else 120)
    console.print(table)
    bad = sum(not r.ok for r in results)
    console.print(
        "[green]all checks passed[/green]"
        if not bad
        else f"[bold red]{bad} of {len(results)} checks failed[/bold red]"
    )


def _plain(text: str) -> str:
    from rich.markup import escape

    return escape(text)


def add_arguments(parser: argparse.ArgumentParser, default_config: str) -> None:
    parser.add_argument(
        "--config", help=f"config file (default: {default_config} if it exists, else built-ins)"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument(
        "--log-level", choices=("debug", "info", "warning", "error"), default="error"
    )


def report(results: Sequence[CheckResult], args: argparse.Namespace, title: str) -> int:
    if args.json:
        print(to_json(results))
    else:
        print_table(results, title)
    return exit_status(results)


# --------------------------------------------------------------------------- shared checks


def check_key_file(path: str | Path, name: str = "key_file") -> CheckResult:
    """The link key: present, a regular file, mode 0600 (no group/other access), 32 bytes."""
    from protocol.keys import KeyFileError, load_key

    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        return failed(
            name,
            f"{p} does not exist",
            f"create it once with `rcs keygen {p}` and copy it to the other machine (scp), "
            f"then `chmod 600 {p}`",
        )
    except OSError as e:
        return failed(name, f"{p}: {e.strerror}", f"check the directory permissions of {p.parent}")
    mode = stat.S_IMODE(st.st_mode)
    if stat.S_ISREG(st.st_mode) and mode & 0o077:
        return failed(
            name, f"{p} has mode {mode:04o}: group or others can read the key", f"chmod 600 {p}"
        )
    try:
        load_key(p)
    except KeyFileError as e:
        text = str(e)
        if "permission denied" in text:
            fix = f"run as the key's owner, or `sudo chown USER {p}` for the daemon's user"
        elif "not a regular file" in text:
            fix = f"replace {p} with the key file itself (`rcs keygen {p}`)"
        else:
            fix = f"make a new key with `rcs keygen --force {p}` and copy it to the other machine"
        return failed(name, text, fix)
    owner = _user_name(st.st_uid)
    return passed(name, f"{p}: mode {mode:04o}, owner {owner}, a 32-byte key")


def _user_name(uid: int) -> str:
    try:
        return pwd.getpwuid(uid).pw_name
    except KeyError:
        return str(uid)


def _group_name(gid: int) -> str:
    try:
        return grp.getgrgid(gid).gr_name
    except KeyError:
        return str(gid)


def check_groups(
    needed: Sequence[str],
    *,
    uid: int | None = None,
    process_gids: Sequence[int] | None = None,
    name: str = "groups",
) -> CheckResult:
    """The current user is in the device groups (video, dialout, input), in this session."""
    uid = os.geteuid() if uid is None else uid
    user = _user_name(uid)
    gids = [*os.getgroups(), os.getegid()] if process_gids is None else list(process_gids)
    have = {_group_name(g) for g in gids}
    if uid == 0:
        return passed(
            name,
            "running as root, which opens every device; the service gets "
            f"{', '.join(needed)} from SupplementaryGroups= in its unit",
        )
    missing = [g for g in needed if g not in have]
    unknown = [g for g in missing if not _group_exists(g)]
    if not missing:
        return passed(name, f"{user} is in {', '.join(needed)}")
    in_db = [g for g in missing if g not in unknown and user in grp.getgrnam(g).gr_mem]
    if in_db and len(in_db) == len(missing):
        return failed(
            name,
            f"{user} was added to {', '.join(in_db)} but this session predates it",
            "log out and in again (or run `newgrp " + in_db[0] + "`)",
        )
    add = [g for g in missing if g not in unknown]
    fix = f"sudo usermod -aG {','.join(add)} {user}, then log out and in again" if add else ""
    if unknown:
        fix = (fix + "; " if fix else "") + f"create the group(s) {', '.join(unknown)} (groupadd)"
    return failed(name, f"{user} is not in {', '.join(missing)}", fix)


def _group_exists(group: str) -> bool:
    try:
        grp.getgrnam(group)
    except KeyError:
        return False
    return True


def check_installed(
    name: str,
    filename: str,
    directories: Sequence[str],
    fix: str,
    *,
    shipped: Path | None = None,
) -> tuple[CheckResult, Path | None]:
    """A file installed in one of ``directories`` (udev rules, a systemd unit)."""
    for d in directories:
        p = Path(d) / filename
        if p.is_file():
            note = ""
            if shipped is not None and shipped.is_file():
                same = p.read_bytes() == shipped.read_bytes()
                note = "" if same else f" (differs from {shipped.name} shipped here: edited ids?)"
            return passed(name, f"{p}{note}"), p
    where = " or ".join(directories[:2])
    return failed(name, f"{filename} is not installed in {where}", fix), None


def check_udev_rules(directories: Sequence[str] = UDEV_DIRS) -> CheckResult:
    result, _ = check_installed(
        "udev_rules",
        UDEV_RULES,
        directories,
        f"sudo install -m 0644 deploy/{UDEV_RULES} /etc/udev/rules.d/ && sudo udevadm control "
        "--reload && sudo udevadm trigger (docs/deploy.md section 4)",
        shipped=DEPLOY_DIR / UDEV_RULES,
    )
    return result


def device_users(path: str | Path, proc: str = "/proc") -> list[tuple[int, str]]:
    """Other processes holding ``path`` open, as (pid, command line), like ``fuser``. Only
    processes whose /proc entries this user may read are seen (all of them for root)."""
    try:
        target = os.path.realpath(path)
    except OSError:
        return []
    found: list[tuple[int, str]] = []
    try:
        pids = [int(p) for p in os.listdir(proc) if p.isdigit()]
    except OSError:
        return []
    for pid in pids:
        if pid == os.getpid():
            continue
        fd_dir = Path(proc) / str(pid) / "fd"
        try:
            links = [os.readlink(fd_dir / fd) for fd in os.listdir(fd_dir)]
        except OSError:
            continue  # gone, or not ours to read
        if target in links:
            try:
                raw = (Path(proc) / str(pid) / "cmdline").read_bytes()
            except OSError:
                raw = b""
            cmd = " ".join(a.decode(errors="replace") for a in raw.split(b"\0") if a)
            found.append((pid, cmd or "?"))
    return found


def is_mas(cmdline: str) -> bool:
    """Whether a command line is the MAS daemon (``mas ...`` or ``python -m mas.cli``)."""
    args = cmdline.split()
    return any(Path(a).name == "mas" for a in args[:3]) or "mas.cli" in args[:4]
