"""Many trajectories at once: the one-trajectory solve of :mod:`gyrowave.solvers.solve`, vmapped.

There is no second copy of the physics here: a batch is a :class:`SystemParams` whose leaves
carry a leading axis, each lane is resolved against the table and solved by
:func:`gyrowave.solvers.solve.trajectory`, and the batch is reduced to its metrics inside the same
compiled call. One compiled function serves every batch of the same size and settings, the
exprk4 step (``substeps``, passed traced) excepted: every step shares it.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping

import equinox as eqx
import jax
import numpy as np

from ..hydro.table import HydroTable
from ..physics.model import SystemParams, resolve
from . import expint
from .solve import METRICS, SolverSettings, trajectory

OUTPUTS = (*METRICS, "status", "num_steps")
# lanes of every compiled call are a multiple of this: 8 float64 = one AVX-512 register
# (two AVX2 ones)
LANE_MULTIPLE = 8


def padded_lanes(n: int) -> int:
    """The lane count of a call for ``n`` trajectories: n rounded up to LANE_MULTIPLE."""
    return -(-n // LANE_MULTIPLE) * LANE_MULTIPLE


def _pad(sps: SystemParams) -> tuple[SystemParams, int]:
    n = len(np.atleast_1d(sps.omega))
    extra = padded_lanes(n) - n
    if extra:
        sps = jax.tree_util.tree_map(
            lambda v: np.concatenate([np.asarray(v), np.repeat(np.asarray(v)[-1:], extra)]),
            sps)
    return sps, n


def broadcast_params(base: SystemParams, values: Mapping[str, np.ndarray],
                     n: int | None = None) -> SystemParams:
    """``base`` with the named fields replaced by 1-D arrays and every other leaf broadcast.

    ``values`` maps :class:`SystemParams` field names to arrays of one common length n (or
    is empty, with ``n`` given); the result has leaves of shape (n,), ready for
    :func:`solve_batch`.
    """
    lengths = {len(np.atleast_1d(v)) for v in values.values()} | ({n} if n else set())
    if len(lengths) != 1:
        raise ValueError(f"batched values must share one length, got {sorted(lengths)}")
    (n,) = lengths
    fields = {}
    static = {f.name: getattr(base, f.name) for f in dataclasses.fields(SystemParams)
              if f.metadata.get("static")}  # restoring_law, first_order, roll: structure
    for name in SystemParams.__dataclass_fields__:
        if name in static:
            continue
        v = values.get(name, getattr(base, name))
        fields[name] = np.broadcast_to(np.asarray(v, dtype=np.float64), (n,))
    unknown = set(values) - set(fields)
    if unknown:
        raise ValueError(f"not SystemParams fields: {sorted(unknown)}")
    return SystemParams(**fields, **static)


def _compiled(settings: SolverSettings, sps: SystemParams | None = None
              ) -> tuple[SolverSettings, np.ndarray | None]:
    # The static part of the settings and the exprk4 substeps, passed traced: every step
    # size shares one compiled program (the default conservative and published steps, a
    # convergence study's steps). An irregular sea keeps them static: its excitation
    # samples sit on the stage grid h / 2 (their count depends on the step).
    if sps is not None and sps.sea != "regular":
        return settings, None
    return dataclasses.replace(settings, substeps=0), np.asarray(settings.substeps, np.int32)


@eqx.filter_jit(compiler_options=expint.COMPILER_OPTIONS)
def _solve_batch(sps: SystemParams, table: HydroTable, settings: SolverSettings,
                 substeps, with_series: bool) -> dict:
    return jax.vmap(lambda sp: trajectory(resolve(sp, table), settings, full_series=with_series,
                                          substeps=substeps))(sps)


def precompile(sps: SystemParams, table: HydroTable, settings: SolverSettings, *,
               with_series: bool = False) -> float:
    """Compile :func:`solve_batch` for this batch shape and settings without running it,
    so that threads calling it next share one compilation instead of racing to compile.

    Returns the seconds spent (tracing, lowering, XLA compilation): the one compilation a
    sweep waits for; about a millisecond where this process holds the program already (JAX's
    own caches answer), and the full time again after ``jax.clear_caches()``. It does not
    keep a record of its own, which ``jax.clear_caches()`` would leave stale: a dry run
    then counted a compile inside its timed round (22 x the real run's time, CI 2026-12-18).
    """
    sps, _ = _pad(sps)
    static, substeps = _compiled(settings, sps)
    args = (sps, table, static, substeps, bool(with_series))
    t0 = time.perf_counter()
    with jax.enable_x64(True):
        _solve_batch.lower(*args).compile()
    return time.perf_counter() - t0


def solve_batch(sps: SystemParams, table: HydroTable, settings: SolverSettings, *,
                with_series: bool = False, lanes_per_call: int | None = None
                ) -> dict[str, np.ndarray]:
    """Solve every lane of ``sps``; returns numpy arrays of :data:`OUTPUTS` over the lanes.

    Float64 is enabled for the call. ``with_series`` also returns ``ys`` (n, n_out, 9).
    A failed lane has ``status != STATUS_OK`` and NaN metrics; the others are unaffected. The call
    is padded to :func:`padded_lanes` lanes; only the n asked for are returned.
    ``lanes_per_call`` (a multiple of LANE_MULTIPLE): solve in calls of that many lanes
    instead, so that batches of any size share one compiled program (the figures' runs
    share ``simulate``'s 8 lanes).
    """
    n = len(np.atleast_1d(sps.omega))
    if lanes_per_call is not None and n > lanes_per_call:
        cut = [jax.tree_util.tree_map(lambda v, a=a: np.asarray(v)[a:a + lanes_per_call], sps)
               for a in range(0, n, lanes_per_call)]
        parts = [solve_batch(c, table, settings, with_series=with_series) for c in cut]
        return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    sps, n = _pad(sps)
    with jax.enable_x64(True):
        out = _solve_batch(sps, table, *_compiled(settings, sps), bool(with_series))
        return {k: np.asarray(v)[:n] for k, v in out.items()}
