"""The tuner's entry: :func:`tune` (``gyrowave.tune``) and :func:`warm_up`.

:func:`tune` reads what is given (a config or TOML path, overrides, the tuned keys, limits,
settings), plans the lanes (a point: the config's values as the one start; ``--from`` a cube:
:func:`gyrowave.tuning.source.plan_from_cube`), checks the configuration edge at every corner
of the tuned box, runs :func:`gyrowave.tuning.optimise.optimise` on a thread pool it closes,
and collects a :class:`gyrowave.tuning.result.TuneResult` (never worse than the cube's best
feasible cell).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from .. import edge
from ..config import Config, ConfigError, assemble, load_config
from ..edge import CONFIG_FIELDS, system_params
from ..spelling import python_names
from . import chaos_check
from .lane import Problem, evaluate, lane_pool, power_scale, unchecked
from .optimise import MU_START, Run, optimise
from .result import TuneResult
from .source import SEED_KEY
from .spec import (
    RESOLVED_KEY,
    Limit,
    TuneSettings,
    check_objective,
    parse_limits,
    parse_tune,
    settings_from,
)
from .stops import BEST_CELL


@python_names  # a Python caller's error names tune=, limits=, per=, not the CLI's flags
def tune(config: Config | str | Path | None = None,
         overrides: Mapping[str, Any] | Sequence[str] | None = None, *,
         tune: Mapping[str, tuple[float, float]] | Sequence[str],
         source: str | Path | None = None, per: str | None = None,
         limits: Sequence[str | Limit] = (), objective: str = "mean_power",
         settings: TuneSettings | Mapping[str, Any] | None = None, table=None,
         progress=None) -> TuneResult:
    """Tune ``tune``'s keys within their bounds to maximise ``objective``.

    Parameters
    ----------
    config : a :class:`Config`, a TOML path (its ``[tune]`` section read as settings) or None.
    overrides : ``{"wave.omega": 4.76}`` or ``["wave.omega=4.76", "tune.iterations=80"]``.
    tune : ``{"pto.damping": (0.1, 10.0), ...}`` or ``["pto.damping=0.1:10", ...]``.
    source : a sweep cube (HDF5): its config is the base, its best distinct local maxima
        the starts (see :mod:`gyrowave.tuning.source`).
    per : a cube axis: one optimisation per value, all in one vmapped batch (a schedule).
    limits : ``["peak_power<=200", "precession_min>=0.6"]``: ``METRIC<=VALUE`` or
        ``METRIC>=VALUE`` on a window extremum (SI units): ``peak_power`` [W] (the
        generator's rating, ``<=``), ``pitch_amplitude`` [rad], ``precession_min`` and
        ``precession_max`` [rad], the gimbal's end stops about upright (pi/2):
        ``precession_min>=pi/2 - X`` below, ``precession_max<=pi/2 + X`` above. Met
        "to 1 %": of VALUE, or for the precession of its distance from pi/2.
    objective : ``"mean_power"`` (the window mean of P = B_g beta_dot^2, what a battery
        receives) or ``"rms_power"`` (sqrt of the window mean of P^2, the paper's "rms
        power"; sqrt(3/2) times the mean where beta_dot is a sinusoid, so the two share
        their optimum in linear theory and part where the precession is nonlinear), or
        with losses ``"electrical_power"`` (the generator's output) or ``"net_power"``
        (electrical less the spin motor's power; docs/theory.md, "Losses and net power") [W].
    settings : :class:`TuneSettings` or a mapping of its fields (over the ``[tune]`` section).
    progress : None (a bar of iterations in a notebook or on a terminal, none in a pipe:
        :mod:`gyrowave.progress`), True / False (always / never), or a callable called every
        iteration as ``progress(iteration, lanes_active, aux)``.

    Float64 throughout (enabled for the call). Raises :class:`ConfigError` on bad input.
    """
    from ..compile_cache import enable_compile_cache
    from ..hydro.table import for_radiation, load_table

    enable_compile_cache()  # as the CLI (gyrowave.compile_cache)
    t_start = time.perf_counter()
    # the config (none to build where a cube gives it) and the [tune] section, with their
    # overrides: the one config entry (gyrowave.config.assemble)
    inputs = assemble(config, overrides, ("tune",), build=source is None)
    cfg, plain = inputs.config, inputs.config_overrides
    ts = settings_from(inputs.section("tune"), settings)
    check_objective(objective)
    lims = parse_limits(limits)
    if source is not None:
        from .source import plan_from_cube

        plan = plan_from_cube(source, config if not isinstance(config, Config) else None,
                              plain, tune, per, objective, ts, base=config
                              if isinstance(config, Config) else None, limits=lims)
        cfg, tuned, starts = plan.cfg, plan.tuned, plan.starts
    else:
        plan = None
        tuned, starts = _point_starts(tune, cfg, per)
    table = load_table(cfg) if table is None else for_radiation(table, cfg)
    seeds = plan.seeds if plan is not None else None
    if seeds is not None and objective != "mean_power":
        raise ConfigError(f"--objective {objective}: over a cube's wave.seed axis the "
                          "objective is the mean over seeds of mean_power; use "
                          "--objective mean_power, or --set wave.seed=VALUE (one seed)")
    sps, solver_settings, step_note = _lanes(cfg, table, tuned, starts, plan)
    chaotic, frozen = chaos_check.check_starts(sps, table, solver_settings)
    scale = power_scale(sps, table)
    if seeds is not None:  # (lanes x seeds) -> lanes of seeds
        scale = scale.reshape(-1, len(seeds)).mean(axis=1)
        sps = jax.tree.map(lambda v: np.asarray(v).reshape(-1, len(seeds)), sps)
    y0 = np.stack([t.to_internal(starts[:, :, j].reshape(-1)) for j, t in enumerate(tuned)],
                  axis=1)
    problem = Problem(tuned=tuned, settings=unchecked(solver_settings), objective=objective,
                      limits=lims, smoothing=ts.smoothing,
                      seeds=0 if seeds is None else len(seeds))
    with jax.enable_x64(True):
        args = (jax.tree.map(jnp.asarray, sps), table, jnp.asarray(scale), None, None)
        from ..progress import tuning_progress  # a bar of iterations (or the caller's hook)

        hook, close = tuning_progress(progress, (ts.limit_rounds if lims else 1)
                                      * ts.iterations, len(y0))
        try:
            with lane_pool(len(y0)) as pool:  # the lanes' threads, shut down with the run
                run = optimise(problem, y0, args, ts, hook, pool, frozen=frozen)
        finally:
            close()
    per_axis = plan.per if plan is not None else None
    result = collect(run, problem, cfg, tuned, lims, objective, per_axis,
                     plan.per_values if plan is not None else None, starts, ts,
                     str(source) if source is not None else None,
                     time.perf_counter() - t_start)
    result.cube_best = plan.cube_best if plan is not None else None
    result.seeds = seeds
    result.step_note = step_note
    if plan is not None:
        keep_best_cell(result, plan)
    if chaotic is not None:  # each group's start and result, judged by the indicator
        chaos_check.check_results(result, chaotic, starts.shape[1], cfg, per_axis, plan,
                                  table, solver_settings)
    return result if per_axis is not None else result.as_point()


def _point_starts(tune, cfg: Config, per):
    """(tuned keys, starts (1, 1, k)) of a tune without a cube: the config's values."""
    if per is not None:
        raise ConfigError(f"--per {per}: needs --from CUBE.h5 (the axis comes from a cube)")
    tuned = parse_tune(tune, cfg)
    start = []
    for t in tuned:
        v = float(getattr(getattr(cfg, t.key.split(".")[0]), t.key.split(".")[1]))
        if not t.lo <= v <= t.hi:
            raise ConfigError(f"{t.key} = {v:g} (the start) lies outside --tune "
                              f"{t.key}={t.lo:g}:{t.hi:g}; set a start inside with "
                              f"--set {t.key}=VALUE")
        start.append(v)
    return tuned, np.asarray(start, dtype=float)[None, None, :]  # (group, start, key)


def _lanes(cfg: Config, table, tuned, starts, plan):
    """(every lane's SystemParams, the solver settings, the step note): the configuration
    edge (gyrowave.edge: omega in the table, M, J > 0, the exprk4 step) checked at every
    corner of the tuned box, for every per value, and the step chosen for them."""
    from ..edge import check_cells, choose_step
    from ..solvers.batch import broadcast_params

    solver_settings = edge.solver_settings(cfg)
    n_groups, n_starts, k = starts.shape
    base = system_params(cfg)
    per_field = (CONFIG_FIELDS[RESOLVED_KEY.get(plan.per, plan.per)]
                 if plan is not None and plan.per is not None else None)
    corners = np.array(np.meshgrid(*[[t.lo, t.hi] for t in tuned], indexing="ij")
                       ).reshape(k, -1)
    edge_values = {t.field: np.tile(corners[j], n_groups) for j, t in enumerate(tuned)}
    if per_field is not None:
        edge_values[per_field] = np.repeat(plan.per_resolved, corners.shape[1])
    corner_cells = broadcast_params(base, edge_values)
    # automatic substeps (simulation.substeps = 0): those the box's fastest corner needs,
    # and no fewer than the cube was computed with (its cells are then the tuner's lanes)
    solver_settings, step_note = choose_step(
        corner_cells, table, solver_settings, cfg,
        at_least=plan.cube_substeps if plan is not None else 0)
    lane_values = {t.field: starts[:, :, j].reshape(-1) for j, t in enumerate(tuned)}
    if per_field is not None:
        lane_values[per_field] = np.repeat(plan.per_resolved, n_starts)
    seeds = plan.seeds if plan is not None else None
    if seeds is not None:  # every lane and corner once per seed (the seed varies fastest)
        seed_field = CONFIG_FIELDS[SEED_KEY]
        corner_cells = broadcast_params(base, _with_seeds(edge_values, seeds, seed_field))
        lane_values = _with_seeds(lane_values, seeds, seed_field)
    check_cells(corner_cells, table, solver_settings, cfg.simulation.coupling)
    return broadcast_params(base, lane_values), solver_settings, step_note


def _with_seeds(values: dict, seeds, seed_field: str) -> dict:
    """``values`` (field -> (n,)) repeated for every seed: (n x seeds,), the seed last."""
    n = len(next(iter(values.values())))
    out = {k: np.repeat(np.asarray(v), len(seeds)) for k, v in values.items()}
    out[seed_field] = np.tile(np.asarray(seeds, dtype=float), n)
    return out


def warm_up(config: Config | None, tune: Mapping[str, tuple[float, float]] | Sequence[str], *,
            lanes: int, objective: str = "mean_power") -> None:
    """Compile, ahead of :func:`tune`, the forward-mode evaluation that a tune of ``config``
    (no limits, default settings) over ``lanes`` lanes (per values x starts) calls: e.g.
    while the cube it will start from is being swept. One evaluation at the middle of the
    box; :func:`tune` then finds the program compiled (where its lanes give the same
    calls, :func:`evaluate`)."""
    from ..hydro.table import load_table
    from ..solvers.batch import broadcast_params

    cfg = config if isinstance(config, Config) else load_config(config)
    tuned = parse_tune(tune, cfg)
    problem = Problem(tuned=tuned, settings=unchecked(edge.solver_settings(cfg)),
                      objective=objective, limits=(), smoothing=TuneSettings().smoothing)
    sps = broadcast_params(system_params(cfg), {}, n=lanes)
    with jax.enable_x64(True):  # as optimise's first round passes them
        args = (jax.tree.map(jnp.asarray, sps), load_table(cfg), jnp.ones(lanes),
                jnp.asarray(np.zeros((lanes, 1))), jnp.asarray(MU_START))
        evaluate(problem, np.zeros((lanes, len(tuned))), args)


def keep_best_cell(result: TuneResult, plan) -> None:
    """Where the cube's best feasible cell beats what the optimisation reached (a start on
    a bound sits START_MARGIN inside it; with limits, a result that misses one), the cell is
    the answer: it lies inside the bounds, meets the limits as the cube measured them, and
    its metrics are the lane's, as the cube and gyrowave simulate compute them. ``plan``:
    the :class:`gyrowave.tuning.source.Plan` of the run."""
    cube_best, best_cell = plan.cube_best, plan.best_cell
    feasible = np.isfinite(cube_best) & np.asarray(plan.best_feasible, bool)
    met = np.asarray(result.limits_met, bool)
    worse = feasible & (~met | ~(result.objective >= cube_best))
    result.from_cube = worse
    for g in np.flatnonzero(worse):
        for j, t in enumerate(result.tuned):
            result.values[t.key][g] = best_cell[g, j]
        result.objective[g] = cube_best[g]
        if result.outside_model is not None:  # a cube's best cell is a result (status ok)
            result.outside_model[g] = False
        result.configs[g] = result.configs[g].replace(
            **{t.key: float(best_cell[g, j]) for j, t in enumerate(result.tuned)})
        for m in result.limit_values:
            result.limit_values[m][g] = plan.best_limits[m][g]
        result.limits_met[g] = True
        result.best_seen[g] = -1
        # the reason is the returned cell's; the optimisation's own result in brackets
        result.stop_reason[g] = (f"{BEST_CELL} (the optimisation did not beat it: "
                                 f"{result.stop_reason[g]})")
    if worse.any():
        result.mean_power = np.where(worse, plan.best_mean_power, result.mean_power)


def collect(run: Run, problem, cfg, tuned, lims, objective, per_axis, per_values, starts,
            ts, source, wall) -> TuneResult:
    """The :class:`TuneResult` of ``run``: per group the best start (status ok first, then
    limits met, then inside the model, then trustworthy, then power); ``wall`` [s]."""
    n_groups, n_starts, _ = starts.shape
    aux = run.aux
    obj = aux["objective"].reshape(n_groups, n_starts)
    met = np.ones(obj.shape, bool)
    for lim in lims:
        v = aux[f"limit_{lim.metric}"].reshape(n_groups, n_starts)
        met &= lim.met(v)  # "as gyrowave simulate measures it, to 1 %"
    stop = np.asarray(run.stop, dtype=object).reshape(n_groups, n_starts)
    trust = run.trustworthy.reshape(n_groups, n_starts)
    # the best start per group: ok first, then limits met, then inside the model, then
    # trustworthy, then power
    rank = np.where(np.isfinite(obj) & (stop != "failed"), obj, -np.inf)
    outside = aux["outside_model"].reshape(n_groups, n_starts) > 0
    key = rank + np.where(met, 0, -1e30) + np.where(outside, -1e25, 0) + np.where(trust, 0, -1e20)
    best = np.argmax(np.where(np.isfinite(key), key, -np.inf), axis=1)
    g = np.arange(n_groups)
    lane = g * n_starts + best
    values = {t.key: aux["x"][lane, j] for j, t in enumerate(tuned)}
    configs = []
    for i in range(n_groups):
        upd = {t.key: float(values[t.key][i]) for t in tuned}
        if per_axis is not None:
            upd[per_axis] = float(per_values[i])
        configs.append(cfg.replace(**upd))
    mean_power = aux["objective"][lane] if objective == "mean_power" else None
    if mean_power is None:  # rms objective: the mean power at the result, one plain solve
        mean_power = mean_power_at(configs)
    history = {k: v.reshape(v.shape[0], n_groups, n_starts) for k, v in run.history.items()}
    stop_best = [str(s) for s in stop[g, best]]
    final = np.asarray(run.final_stop if run.final_stop is not None else run.stop,
                       dtype=object).reshape(n_groups, n_starts)[g, best]
    return TuneResult(
        tuned=tuned, objective_name=objective, limits=lims,
        per=None if per_axis is None else (per_axis, np.asarray(per_values)),
        values=values, objective=aux["objective"][lane], mean_power=np.asarray(mean_power),
        power_bound=aux["power_bound"][lane],
        limit_values={lim.metric: aux[f"limit_{lim.metric}"][lane] for lim in lims},
        limits_met=met[g, best], converged=np.array([s in ("converged", "bound")
                                                     for s in final]),
        stop_reason=stop_best, trustworthy=trust[g, best],
        reason=[run.reasons[i] for i in lane], iterations=run.iterations[lane],
        best_seen=run.best_seen[lane] if run.best_seen is not None else np.full(n_groups, -1),
        best_start=best, starts=starts, history=history, configs=configs, settings=ts,
        source=source, evaluations=run.evaluations, probes=run.probes, wall_time=wall,
        outside_model=outside[g, best])


def mean_power_at(configs: list[Config]) -> np.ndarray:
    """The mean power of each config, one plain solve each (gyrowave simulate) [W]."""
    from ..study.run import simulate

    return np.array([simulate(c).summary["mean_power"] for c in configs])
