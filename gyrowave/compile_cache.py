"""JAX's persistent compilation cache, for the command line and the Python API alike.

``gyrowave.simulate``, ``gyrowave.sweep``, ``gyrowave.tune`` and every ``gyrowave``
command enable it on first use, so a restarted process (a new notebook kernel, the next
command) finds the XLA programs an earlier one compiled. Location: ``$GYROWAVE_CACHE_DIR``
(default ``~/.cache/gyrowave/jax``); ``GYROWAVE_CACHE_DIR=off`` disables it. The same
directory's ``programs/`` holds the exported programs of :mod:`gyrowave.solvers.programs`
(where the cache is enabled), so that a restarted process skips tracing and lowering too.
The test suite uses one fresh directory per run (tests/conftest.py).

Equinox's runtime checks compile to host callbacks, which JAX's cache refuses to store;
with the cache on, they should compile to NaN instead (``EQX_ON_ERROR=nan``: a failed check
makes the cell NaN, a failed status, as the CLI always did). Equinox reads the variable
once, when it is first imported (``equinox._config``), so the setting is applied at the
entry points, before that import, by :func:`set_error_mode`: the command line's
``gyrowave.cli.main`` (always: the CLI's mode, cache or not) and the API's first use of a
name that needs JAX (``gyrowave.simulate``, ``gyrowave.sweep``, ...: where the cache is on).
``import gyrowave`` sets nothing. A variable the user set is kept. Where equinox was
imported first (a script that imports ``gyrowave.study.run`` itself, or equinox), the mode
is equinox's own and cannot change in the process: the cache still works but stores fewer
programs.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

_enabled: list[str] = []  # the directory, once enabled in this process


def cache_dir() -> str | None:
    """The cache directory in force, or None where ``GYROWAVE_CACHE_DIR=off``."""
    where = os.environ.get("GYROWAVE_CACHE_DIR", str(Path.home() / ".cache/gyrowave/jax"))
    return None if where.lower() == "off" else where


def set_error_mode(always: bool = False) -> bool:
    """Set ``EQX_ON_ERROR=nan`` for this process where it can still take effect: equinox not
    yet imported, the variable not set by the user, and the cache on (or ``always``: the
    command line's mode). True if equinox will read ``nan``."""
    if "equinox" not in sys.modules and (always or cache_dir() is not None):
        os.environ.setdefault("EQX_ON_ERROR", "nan")
    return os.environ.get("EQX_ON_ERROR") == "nan"


def enabled_dir() -> str | None:
    """The cache directory enabled in this process (:func:`enable_compile_cache`), or None:
    where stored programs (:mod:`gyrowave.solvers.programs`) are kept too."""
    return _enabled[-1] if _enabled else None


def enable_compile_cache() -> None:
    """JAX's persistent compilation cache, so a repeated run skips compilation (see the
    module docstring for the location and the opt-out). Cheap after the first call."""
    where = cache_dir()
    if where is None or where in _enabled:
        return
    import jax

    jax.config.update("jax_compilation_cache_dir", where)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
    _enabled.append(where)
