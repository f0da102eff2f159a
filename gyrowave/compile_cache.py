"""JAX's persistent compilation cache, for the command line and the Python API alike.

``gyrowave.simulate``, ``gyrowave.sweep``, ``gyrowave.tune`` and every ``gyrowave``
command enable it on first use, so a restarted process (a new notebook kernel, the next
command) finds the XLA programs an earlier one compiled. Location: ``$GYROWAVE_CACHE_DIR``
(default ``~/.cache/gyrowave/jax``); ``GYROWAVE_CACHE_DIR=off`` disables it (the test suite
does, tests/conftest.py).

Equinox's runtime checks compile to host callbacks, which JAX's cache refuses to store;
``import gyrowave`` therefore sets ``EQX_ON_ERROR=nan`` (a failed check makes the cell NaN,
a failed status, as the CLI always did) unless the cache is off or the variable is already
set. It must precede equinox's import: where equinox was imported first, the cache still
works but stores fewer programs.
"""

from __future__ import annotations

import os
from pathlib import Path

_enabled: list[str] = []  # the directory, once enabled in this process


def cache_dir() -> str | None:
    """The cache directory in force, or None where ``GYROWAVE_CACHE_DIR=off``."""
    where = os.environ.get("GYROWAVE_CACHE_DIR", str(Path.home() / ".cache/gyrowave/jax"))
    return None if where.lower() == "off" else where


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
