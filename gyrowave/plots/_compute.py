"""Trajectories for the figures computed on the fly: many lanes of the shipped batched
solve (:func:`gyrowave.solvers.batch.solve_batch`) in one compiled call, series included."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..config import Config


def as_config(config=None, overrides=None) -> Config:
    """A Config from a Config, a TOML path or None, plus ``{key: value}`` or
    ``["key=value"]`` overrides (``sweep.*`` items are left to the sweeps)."""
    from ..config import assemble

    return assemble(config, overrides, ("sweep",)).config


def runs(cfg: Config, values: Mapping[str, np.ndarray] | None = None) -> dict:
    """Solve one lane per entry of ``values`` (config key -> 1-D array, one common length).

    Returns ``t`` [s] (n_out,), ``pitch``, ``precession`` [rad], ``pitch_rate``,
    ``precession_rate`` [rad/s], ``power`` [W] (n, n_out), the metrics (n,) and the
    :class:`SolverSettings` used. Raises ConfigError on a cell the solver refuses.
    """
    import jax

    from ..edge import CONFIG_FIELDS, check_cells, solver_settings, system_params
    from ..hydro.table import load_table
    from ..physics.derived import pto_power
    from ..solvers.batch import LANE_MULTIPLE, broadcast_params, solve_batch

    values = {k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in (values or {}).items()}
    for k, v in values.items():
        for x in (v.min(), v.max()):
            cfg.replace(**{k: float(x)})  # each key's own range (raises ConfigError)
    n = len(next(iter(values.values()))) if values else 1
    table = load_table(cfg)
    omegas = values.get("wave.omega", [cfg.wave.omega])
    for w in (np.min(omegas), np.max(omegas)):
        table.check_omega(float(w))
    settings = solver_settings(cfg)
    with jax.enable_x64(True):
        lanes = broadcast_params(system_params(cfg),
                                 {CONFIG_FIELDS[k]: v for k, v in values.items()}, n=n)
        check_cells(lanes, table, settings, cfg.simulation.coupling)
        # in calls of simulate's size: every figure shares its compiled program
        out = solve_batch(lanes, table, settings, with_series=True,
                          lanes_per_call=LANE_MULTIPLE)
    ys = np.asarray(out["ys"])
    damping = np.asarray(lanes.pto_damping)[:, None]
    res = dict(t=np.asarray(settings.ts), pitch=ys[..., 0], pitch_rate=ys[..., 1],
               precession=ys[..., 2], precession_rate=ys[..., 3],
               power=pto_power(damping, ys[..., 3]), settings=settings, config=cfg)
    for k in (*settings.metrics, "status", "num_steps"):
        res[k] = np.asarray(out[k])
    return res


def spectrum(t, x, t0: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum of ``x(t)`` over t >= t0 (mean removed, Hann window,
    amplitude-corrected): frequencies [rad/s] and amplitudes [unit of x]."""
    t, x = np.asarray(t), np.asarray(x)
    w = t >= t0
    seg = x[..., w] - np.mean(x[..., w], axis=-1, keepdims=True)
    n = seg.shape[-1]
    win = np.hanning(n)
    amp = 2.0 * np.abs(np.fft.rfft(seg * win, axis=-1)) / np.sum(win)
    dt = float(t[1] - t[0])
    return 2 * np.pi * np.fft.rfftfreq(n, dt), amp


def zoom_window(t, omega: float, periods: float = 4.0) -> np.ndarray:
    """Mask of the last ``periods`` wave periods of ``t`` (the zoom of the time plots)."""
    t = np.asarray(t)
    span = periods * 2 * np.pi / omega
    return t >= t[-1] - span


def figure_config(config=None, overrides=None, defaults: Mapping | None = None) -> Config:
    """:func:`as_config` with the figure's own case (``defaults``, e.g. the paper's ω)
    applied first, so ``overrides`` still win."""
    from ..config import assemble, parse_overrides

    return assemble(config, {**parse_overrides(defaults), **parse_overrides(overrides)},
                    ("sweep",)).config
