"""The tuner's chaos check (``simulation.lyapunov = true``; docs/theory.md section 15).

A gradient through the solve of a chaotic trajectory is the derivative of one realisation:
it grows with the horizon like e^(lambda T) and says nothing of the mean power's slope. So
where the chaos indicator (:mod:`gyrowave.solvers.chaos`) marks a tuner's start chaotic,
the tuner takes no gradient step from it (the lane stops at its start, untrustworthy, with
the reason :data:`CHAOTIC_START`), and where it marks a result chaotic the result is
untrustworthy; both are said in a warning and recorded per group (``chaotic``).
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np

from ..solvers.status import REGIME_CHAOTIC

CHAOTIC_START = "chaotic start"


def regime_at(sps, table, settings) -> tuple[np.ndarray, np.ndarray]:
    """(chaotic (n,) bool, lyapunov (n,) [1/s]) of the lanes ``sps``: one plain solve with
    the chaos indicator on (the lanes' own step, the model's check off as the tuner's)."""
    from ..solvers.batch import solve_batch

    s = dataclasses.replace(settings, lyapunov=True, check_model=False)
    out = solve_batch(sps, table, s)
    return np.asarray(out["regime"]) == REGIME_CHAOTIC, np.asarray(out["lyapunov"])


def check_starts(sps, table, settings) -> tuple[np.ndarray | None, dict | None]:
    """(chaotic (n,) bool, lane -> reason of each chaotic start) of the tuner's start lanes
    ``sps``; (None, None) without the chaos indicator (``settings.lyapunov`` False)."""
    import jax

    if not settings.lyapunov:
        return None, None
    with jax.enable_x64(True):
        chaotic, lam = regime_at(sps, table, settings)
    return chaotic, {int(i): f"{CHAOTIC_START}: the start cell is chaotic (Lyapunov exponent "
                     f"{lam[i]:.3g} 1/s): gradients there are not trusted, no step taken"
                     for i in np.flatnonzero(chaotic)}


def check_results(result, chaotic: np.ndarray, n_starts: int, cfg, per_axis, plan,
                  table, settings) -> None:
    """Judge each group's result by the indicator and :func:`mark_results` (``chaotic``:
    the starts' verdicts, ``n_starts`` per group; ``plan`` a cube's, or None)."""
    import jax

    per_values = plan.per_values if plan is not None else None

    lanes = np.arange(len(result.best_start)) * n_starts + result.best_start
    with jax.enable_x64(True):
        end, lam_end = regime_at(result_lanes(cfg, result.tuned, result.values, per_axis,
                                              per_values), table, settings)
    mark_results(result, chaotic[lanes], end, lam_end)


def result_lanes(cfg, tuned, values: dict, per_axis, per_values):
    """The SystemParams of each group's result (the tuned values, the per value)."""
    from ..edge import CONFIG_FIELDS, system_params
    from ..solvers.batch import broadcast_params
    from .source import resolved_values
    from .spec import RESOLVED_KEY

    lane = {t.field: np.asarray(values[t.key], float) for t in tuned}
    if per_axis is not None:
        lane[CONFIG_FIELDS[RESOLVED_KEY.get(per_axis, per_axis)]] = resolved_values(
            per_axis, per_values)
    return broadcast_params(system_params(cfg), lane)


def mark_results(result, chaotic_start: np.ndarray, chaotic_end: np.ndarray,
                 lyapunov_end: np.ndarray) -> None:
    """Record per group whether its result's start or the result itself is chaotic
    (``result.chaotic``); a chaotic result is untrustworthy, with its reason; warn once."""
    result.chaotic = np.asarray(chaotic_start, bool) | np.asarray(chaotic_end, bool)
    for g in np.flatnonzero(chaotic_end):
        result.trustworthy[g] = False
        why = (f"the result lies in a chaotic cell (Lyapunov exponent {lyapunov_end[g]:.3g} "
               "1/s): its gradient is not trusted")
        result.reason[g] = f"{result.reason[g]}; {why}" if result.reason[g] else why
    if result.chaotic.any():
        n = int(result.chaotic.sum())
        warnings.warn(f"tune: {n} of {len(result.chaotic)} results start or end in a cell "
                      "the chaos indicator marks chaotic (simulation.lyapunov): no gradient "
                      "steps from a chaotic start, and such results are untrustworthy",
                      stacklevel=3)
