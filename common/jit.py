"""Compiled kernels: ``@kernel`` is ``numba.njit(cache=True, nogil=True)``, typed for mypy and
imported lazily.

Why numba: the hot loops (resting poses, the laser march, bilinear samples) run on arrays of
2-300 elements, where numpy's fixed cost per call (a few µs) is most of the time. A kernel is a
plain Python function over arrays and floats in a small ``kernels`` module per area, named for
what it computes; the public API calls it.

Lazy: decorating records the function; the first call of any kernel of a module imports numba
and replaces every ``@kernel`` function of that module (its globals) by its dispatcher, so
kernels may call each other and later calls through the module go straight to numba. Importing
a kernels module therefore costs nothing, and numba (0.3 s to import, and it loads stdlib
modules such as socket through importlib.metadata) only comes with the first use. Callers use
``module.name(...)`` (not ``from module import name``), so they reach the dispatcher.

Compiling costs about a second per kernel; ``cache=True`` keeps the machine code in
``__pycache__`` next to the module, or where that is read-only in numba's user-wide cache
(``NUMBA_CACHE_DIR`` overrides both: deploy/mas.service sets it). A daemon calls its kernels once
at start-up (:func:`warm_up`) so no cycle waits for a compile.

Results equal the numpy expressions they replace to rounding (libm's atan/cos may differ from
numpy's in the last bit), not always bit for bit.
"""

from __future__ import annotations

import functools
import importlib
import sys
import threading
import time
from collections.abc import Callable
from typing import Any, TypeVar, cast

F = TypeVar("F", bound=Callable[..., Any])

_lock = threading.Lock()


class _Lazy:
    """A kernel not yet handed to numba: compiles its module's kernels on the first call."""

    def __init__(self, fn: Callable[..., Any]) -> None:
        self.fn = fn
        functools.update_wrapper(self, fn)

    def __call__(self, *args: Any) -> Any:
        return _materialise(self.fn.__module__)[self.fn.__name__](*args)


def kernel(fn: F) -> F:
    """Mark ``fn`` (a module-level function) as a numba kernel of its module."""
    return cast(F, _Lazy(fn))


def _materialise(module: str) -> dict[str, Any]:
    """Replace the module's ``@kernel`` functions by numba dispatchers; its globals."""
    names = sys.modules[module].__dict__
    with _lock:
        lazy = [(k, v) for k, v in names.items() if isinstance(v, _Lazy)]
        if lazy:
            import numba

            for k, v in lazy:
                try:
                    names[k] = numba.njit(cache=True, nogil=True)(v.fn)
                except RuntimeError as e:  # no writable cache directory anywhere
                    if not _no_cache_warned:
                        _warn_no_cache(str(e))
                    names[k] = numba.njit(nogil=True)(v.fn)
    return names


_no_cache_warned = False


def _warn_no_cache(error: str) -> None:
    global _no_cache_warned  # noqa: PLW0603 - warn once per process
    _no_cache_warned = True
    _log().warning(
        "no writable numba cache: kernels are compiled at every start (seconds); set "
        "NUMBA_CACHE_DIR to a writable directory",
        error=error,
    )


_warmed: set[str] = set()


def warm_up(*modules: str) -> float:
    """Import each kernels module and run its ``warm_up()`` once per process (every kernel
    once, on the argument types its callers pass: compiled, or loaded from the cache, now and
    not in a cycle). Returns the seconds it took (0 when all were warm already)."""
    t0 = time.perf_counter()
    for name in modules:
        if name not in _warmed:
            importlib.import_module(name).warm_up()
            _warmed.add(name)
    return time.perf_counter() - t0


def _log() -> Any:
    """structlog's logger, imported on use (it loads asyncio: not at a core module's import)."""
    import structlog

    return structlog.get_logger(__name__)
