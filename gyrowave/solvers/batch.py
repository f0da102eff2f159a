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
from . import expint, programs
from .solve import METRICS, SolverSettings, trajectory

OUTPUTS = (*METRICS, "status", "num_steps")
# lanes of every compiled call are a multiple of this: 8 float64 = one AVX-512 register
# (two AVX2 ones)
LANE_MULTIPLE = 8
# The lane counts of every compiled call (padded with copies of the last lane, which are
# dropped): calls of any size share a few programs. Measured on 2 cores (2026-12-18, a
# 200 s exprk4 run, CPU per lane): 6.3 ms at 8 lanes, 1.67 at 64, 1.48 at 256; a call of
# 64 lanes costs about two of 8, so a batch of up to 64 rounds up to one call, and a larger
# one runs in calls of the largest bucket that it fills (benchmarks/README.md, "Compilation").
LANE_BUCKETS = (8, 64, 256, 1024)


def padded_lanes(n: int) -> int:
    """The lanes of each call for a batch of ``n`` trajectories: the smallest of
    :data:`LANE_BUCKETS` that holds n where n <= 64, else the largest that n fills (the
    batch then runs in several calls: :func:`lane_calls`)."""
    if n <= LANE_BUCKETS[1]:
        return next(b for b in LANE_BUCKETS if b >= n)
    return max(b for b in LANE_BUCKETS if b <= n)


def lane_calls(n: int) -> int:
    """The number of calls of :func:`padded_lanes` lanes that solve ``n`` trajectories."""
    return -(-n // padded_lanes(n))


def _pad(sps: SystemParams, lanes: int | None = None) -> tuple[SystemParams, int]:
    n = len(np.atleast_1d(sps.omega))
    extra = (lanes or padded_lanes(n)) - n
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


def _solve_lanes(sps: SystemParams, table: HydroTable, settings: SolverSettings,
                 substeps, with_series: bool) -> dict:
    return jax.vmap(lambda sp: trajectory(resolve(sp, table), settings, full_series=with_series,
                                          substeps=substeps))(sps)


_solve_batch = eqx.filter_jit(_solve_lanes, compiler_options=expint.COMPILER_OPTIONS)


def precompile(sps: SystemParams, table: HydroTable, settings: SolverSettings, *,
               with_series: bool = False) -> float:
    """Compile :func:`solve_batch` for this batch's calls (:func:`padded_lanes`) and settings
    without running it,
    so that threads calling it next share one compilation instead of racing to compile.

    Returns the seconds spent (tracing, lowering, XLA compilation): the one compilation a
    sweep waits for; about a millisecond where this process holds the program already (JAX's
    own caches answer), and the full time again after ``jax.clear_caches()``. It does not
    keep a record of its own, which ``jax.clear_caches()`` would leave stale: a dry run
    then counted a compile inside its timed round (22 x the real run's time, CI 2026-12-18).
    """
    n = len(np.atleast_1d(sps.omega))
    per = padded_lanes(n)
    sps, _ = _pad(jax.tree_util.tree_map(lambda v: np.asarray(v)[:per], sps), per)
    static, substeps = _compiled(settings, sps)
    args = (sps, table, static, substeps, bool(with_series))
    t0 = time.perf_counter()
    with jax.enable_x64(True):
        prog, leaves = programs.program("_solve_batch", _solve_batch, args,
                                        expint.COMPILER_OPTIONS, _solve_lanes)
        prog.lower(*leaves).compile()
    return time.perf_counter() - t0


def solve_batch(sps: SystemParams, table: HydroTable, settings: SolverSettings, *,
                with_series: bool = False, lanes_per_call: int | None = None
                ) -> dict[str, np.ndarray]:
    """Solve every lane of ``sps``; returns numpy arrays of :data:`OUTPUTS` over the lanes.

    Float64 is enabled for the call. ``with_series`` also returns ``ys`` (n, n_out, 9).
    A failed lane has ``status != STATUS_OK`` and NaN metrics; the others are unaffected. The
    batch runs in calls of :func:`padded_lanes` lanes (one of :data:`LANE_BUCKETS`: batches
    of any size share a few programs), the last padded with copies of its last lane; only
    the n asked for are returned. ``lanes_per_call`` (a multiple of LANE_MULTIPLE): calls of
    that many lanes instead (the figures' runs share ``simulate``'s 8 lanes).
    """
    n = len(np.atleast_1d(sps.omega))
    per = lanes_per_call or padded_lanes(n)
    if n > per:
        cut = [jax.tree_util.tree_map(lambda v, a=a: np.asarray(v)[a:a + per], sps)
               for a in range(0, n, per)]
        parts = [solve_batch(c, table, settings, with_series=with_series, lanes_per_call=per)
                 for c in cut]
        return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    sps, n = _pad(sps, per)
    with jax.enable_x64(True):
        out = programs.run("_solve_batch", _solve_batch,
                           (sps, table, *_compiled(settings, sps), bool(with_series)),
                           expint.COMPILER_OPTIONS, _solve_lanes)
        return {k: np.asarray(v)[:n] for k, v in out.items()}
