"""The PTO tuner (``gyrowave.tune``): gradient-based optimisation of the tuned keys (B_g,
spin, ...) through the same batched lane the sweeps use.

    gyrowave.tune(config=None, overrides=None, tune={"pto.damping": (0.1, 10.0), ...},
                  source=None, per=None, limits=(), objective="mean_power") -> TuneResult

The package (each module imports only those above it in this list):

- :mod:`~gyrowave.tuning.stops`: the words a run stops with (no JAX).
- :mod:`~gyrowave.tuning.spec`: the problem as given and its parsers: the tuned keys and
  their bounds (:class:`Tuned`, :func:`parse_tune`), the limits (:class:`Limit`,
  :func:`parse_limit`), the ``[tune]`` settings (:class:`TuneSettings`).
- :mod:`~gyrowave.tuning.lane`: the lane and its evaluation (:class:`Problem`, the
  forward-mode :func:`evaluate` on a thread pool that is closed).
- :mod:`~gyrowave.tuning.optimise`: the optimisation as init / step / terminate with pure
  helpers (the augmented Lagrangian, restarts, bound logic, roughness checks, history).
- :mod:`~gyrowave.tuning.record`: TUNE.h5, written and read (no JAX).
- :mod:`~gyrowave.tuning.result`: :class:`TuneResult` and its texts.
- :mod:`~gyrowave.tuning.source`: the starts from a sweep cube (``--from``, ``--per``).
- :mod:`~gyrowave.tuning.tuner`: the entry, :func:`tune` and :func:`warm_up`.

The names below are imported on first use (importing the package, or its record, loads
no JAX); ``gyrowave.tuner``, ``gyrowave.tuner_source`` and ``gyrowave.tuner_record``, the
old paths, import this package and its ``source`` and ``record`` with a warning.

How it works (docs/theory.md, "Gradients and the tuner"):

- **Bounds by reparameterisation.** Each tuned key x in [LOW, HIGH] is x = LOW + (HIGH - LOW)
  sigmoid(u), or on a log scale x = exp(log LOW + (log HIGH - log LOW) sigmoid(u)) where
  HIGH / LOW > 10 (a decade or more; :func:`parse_tune` says which). The optimiser works on
  the unconstrained u, so every evaluated point is inside the bounds.
- **Gradients in forward mode.** One evaluation is the sweeps' lane
  (:func:`gyrowave.physics.model.resolve` then
  :func:`gyrowave.solvers.solve.trajectory`, the exprk4 scan by default) pushed forward
  along the k tuned directions at once (``jax.vmap`` of ``jax.jvp``): the primal and k
  tangents run through the scan together, so memory stays
  flat (no stored trajectory) and a gradient costs about 1 + k forward solves (only the
  objective's quadrature carries a tangent; :func:`~gyrowave.tuning.lane.evaluate` spreads
  the lanes over the CPUs in calls of :data:`LANE_CHUNK`). The adaptive diffrax solvers
  take the same route through ``diffrax.ForwardMode``.
- **The optimiser** is optimistix's BFGS (Armijo backtracking), stepped one iteration at a
  time by a jitted, vmapped step over every start (and every ``per`` value), so that the
  history of each start is recorded. Its loss is a ``jax.custom_jvp`` function whose
  derivative is the forward-mode Jacobian above, so linearising it stores k numbers.
- **Limits** (``peak_power <= 500``, ``precession_min >= 0.5`` ...) are handled by an
  augmented Lagrangian on a smooth extremum (log-sum-exp over the window's output samples
  of the same quantity :data:`gyrowave.physics.model.WINDOW_EXTREMA` reduces, a smooth maximum or
  minimum as the metric is one), which bounds the true sampled extremum from the limit's
  safe side (shifted by its largest overshoot for a ``>=`` on a maximum or ``<=`` on a
  minimum); the result is checked against the true extrema.
- **Roughness.** Along the path and at the result the autodiff directional derivative is
  compared with central finite differences at two steps and the curvature at a tiny step;
  a rough objective (the paper's nonlinear regime, its Fig. 8d) is reported untrustworthy.
"""

from __future__ import annotations

import importlib

# public name -> the module of this package that defines it
_LAZY = {
    **dict.fromkeys(("STOP_REASONS", "BEST_SEEN", "BEST_CELL", "stop_kind"), "stops"),
    **dict.fromkeys(("RESOLVED_KEY", "OBJECTIVES", "LIMIT_METRICS", "START_MARGIN",
                     "BOUND_MARGIN", "LIMIT_MET", "ON_BOUND_U", "TuneSettings", "Tuned",
                     "value_text", "parse_tune", "Limit", "parse_limit"), "spec"),
    **dict.fromkeys(("FAILED_LOSS", "LANE_CHUNK", "Problem", "evaluate"), "lane"),
    **dict.fromkeys(("INWARD_START", "MU_START", "roughness_check"), "optimise"),
    "TuneResult": "result",
    **dict.fromkeys(("tune", "warm_up"), "tuner"),
}

__all__ = list(_LAZY)


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module 'gyrowave.tuning' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
