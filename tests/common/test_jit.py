"""common.jit: lazy numba kernels, the cache directory (and working without one), warm-up."""

import subprocess
import sys
import textwrap
from pathlib import Path

KERNEL_MODULE = """
import numpy as np
from common.jit import kernel

@kernel
def _square(v: float) -> float:
    return v * v

@kernel
def sum_of_squares(a: np.ndarray) -> float:
    total = 0.0
    for v in a:
        total += _square(v)
    return total

def warm_up() -> None:
    sum_of_squares(np.zeros(1))
"""

ROOT = Path(__file__).resolve().parents[2]


def _run(code: str, cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    base = {"PATH": "/usr/bin:/bin", "PYTHONPATH": f"{cwd}:{ROOT}", "PYTHONDONTWRITEBYTECODE": "1"}
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        cwd=cwd,
        env={**base, **env},
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def test_kernels_compile_on_first_use_and_cache_where_told(tmp_path):
    """Importing a kernels module loads no numba; the first call compiles every kernel of the
    module (kernels calling kernels), the module's names become numba dispatchers, and the
    machine code is cached in NUMBA_CACHE_DIR."""
    (tmp_path / "kmod.py").write_text(KERNEL_MODULE)
    cache = tmp_path / "cache"
    out = _run(
        """
        import sys, numpy as np
        import kmod
        assert "numba" not in sys.modules
        from common import jit
        jit.warm_up("kmod")
        assert kmod.sum_of_squares(np.array([1.0, 2.0, 3.0])) == 14.0
        print(type(kmod.sum_of_squares).__name__, type(kmod._square).__name__)
        """,
        tmp_path,
        {"NUMBA_CACHE_DIR": str(cache)},
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines()[-1].split() == ["CPUDispatcher", "CPUDispatcher"]
    assert list(cache.rglob("kmod.sum_of_squares*.nbi")), "no cache index written"


def test_without_a_writable_cache_kernels_still_run(tmp_path):
    """Where no cache directory is writable (a read-only install, no home), the kernels are
    compiled in memory with one warning, and give the same results."""
    (tmp_path / "kmod.py").write_text(KERNEL_MODULE)
    (tmp_path / "__pycache__").write_text("not a directory")  # next to the module: unusable
    blocked = tmp_path / "file"
    blocked.write_text("")
    out = _run(
        """
        import numpy as np
        import kmod
        print(kmod.sum_of_squares(np.array([1.0, 2.0])))
        """,
        tmp_path,
        {"HOME": str(blocked), "XDG_CACHE_HOME": str(blocked / "cache")},
    )
    assert out.returncode == 0, out.stderr
    lines = (out.stdout + out.stderr).splitlines()
    assert lines[-1] == "5.0"
    assert sum("no writable numba cache" in line for line in lines) == 1


def test_mas_core_has_its_kernels_compiled_when_built():
    """Building the MAS core compiles (or loads) the resting-pose kernel, so the daemon's first
    cycle never waits for numba."""
    from mas.config import MasConfig
    from mas.core import MasCore
    from vehicle import kernels

    MasCore(MasConfig(), b"k" * 32)
    assert kernels.resting_poses.signatures  # type: ignore[attr-defined]
