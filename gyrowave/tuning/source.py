"""Starting the tuner from a sweep cube (``gyrowave tune --from CUBE.h5 [--per AXIS]``).

The cube's resolved config (attribute ``config``) is the base. A CONFIG file given beside it
(its ``[sweep]`` and ``[tune]`` sections aside) and ``--set`` values are accepted where they
agree with it and refused where they contradict it, naming the key; a value of a cube axis
that is one of the axis's values selects that slice of the cube; an axis of one value is
that value (a slice without being named). A ``wave.seed`` axis (realisations of a sea
state) is averaged over: the objective is the mean over the seeds of the same cells, as a
power matrix takes it, and every lane of the tuner is that many realisations. Every other
cube axis must then be tuned, or the ``--per`` axis: a resolved key (``wave.omega``) or a
stated one (``wave.period`` T [s], ``wave.height`` H [m]), whose values the model reads as
2 pi / T and H / 2.

Starts: per value of the ``per`` axis (or once), the cube's distinct local maxima of the
objective over the tuned axes (cells not below any neighbour, diagonals included), best
first, up to ``tune.starts``; where there are fewer, the next best cells not adjacent to a
chosen one. Candidates are the cells inside the tuned bounds whose status is ok and, with
limits, that meet every limit as the cube measured it (to 1 %, as the tuner's result is
judged): the best feasible cells. A ``per`` value without a feasible cell starts from the
cells that miss the limits least.
"""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path

import numpy as np

from ..config import (
    STATED,
    Config,
    ConfigError,
    config_from_toml,
    flatten_doc,
    load_config,
    override_pairs,
    read_toml,
)
from .spec import LIMIT_MET, Tuned, TuneSettings, parse_tune

SEED_KEY = "wave.seed"  # a cube axis of sea realisations: the tuner averages over it


@dataclasses.dataclass
class Plan:
    cfg: Config
    tuned: tuple[Tuned, ...]
    per: str | None
    per_values: np.ndarray | None
    starts: np.ndarray  # (group, start, key)
    # (group,) the best feasible cell's objective in the bounds [W] (NaN: none feasible)
    cube_best: np.ndarray
    best_cell: np.ndarray  # (group, key) its tuned values
    # (group,) the field values the model reads for the per axis (wave.period T [s] ->
    # omega = 2 pi / T [rad/s]); None without per
    per_resolved: np.ndarray | None = None
    # (group,) whether the best cell meets every limit (True without limits)
    best_feasible: np.ndarray | None = None
    # metric -> (group,) the best cell's measured limit metrics (with limits)
    best_limits: dict | None = None
    # the best cell's mean power (group,) [W]
    best_mean_power: np.ndarray | None = None
    # the exprk4 substeps the cube's cells were computed with (0: unknown or adaptive)
    cube_substeps: int = 0
    # the cube's wave.seed values averaged over (a sea state's realisations); None: no
    # seed axis (or one fixed by a given value)
    seeds: np.ndarray | None = None


def _given_values(config, overrides, base: Config | None) -> dict:
    """Every key the caller stated: the base config's, else the file's, then the overrides
    (``{"section.key": value}`` or ``--set`` strings)."""
    given = {}
    if base is not None:
        for section, body in base.to_dict().items():
            for k, v in body.items():
                given[f"{section}.{k}"] = v
    elif config is not None:
        given.update(flatten_doc(read_toml(config), str(config)))
    given.update(override_pairs(overrides))
    return given


def plan_from_cube(source, config, overrides, tune_items, per, objective,
                   ts: TuneSettings, base: Config | None = None, limits=()) -> Plan:
    """The base config, tuned keys and starts for ``--from source`` (raises ConfigError).
    ``limits``: :class:`gyrowave.tuning.spec.Limit` objects; the starts are the best cells
    that meet them."""
    from ..study import cube

    path = Path(source)
    try:
        c = cube.read(path)
    except (OSError, KeyError) as e:
        raise ConfigError(f"--from {path}: not a readable gyrowave cube: {e}") from None
    cube_cfg = config_from_toml(c["attrs"]["config"])
    axes = c["axes"]
    # validate what was given like any config (types, ranges), then compare with the cube;
    # bare overrides on the cube's config (an irregular sea's keys are read only there)
    if base is None and config is not None:
        load_config(config, overrides)
    elif base is None:
        cube_cfg.replace(**dict(override_pairs(overrides)))
    tuned_keys = set()
    for item in (tune_items if isinstance(tune_items, dict) else
                 [s.split("=", 1)[0].strip() for s in tune_items]):
        tuned_keys.add(item)
    slices = _slices(cube_cfg, axes, _given_values(config, overrides, base), tuned_keys, per,
                     base, path)
    cfg = cube_cfg.replace(**slices) if slices else cube_cfg
    tuned = parse_tune(tune_items, cfg)
    _check_axes(axes, slices, tuned, per, path)
    cells = _Cells(c, axes, slices, tuned, per, objective, limits)
    fixed = {}
    for t in tuned:
        if t.key not in axes:
            section, name = t.key.split(".")
            v = float(getattr(getattr(cfg, section), name))
            if not t.lo <= v <= t.hi:
                raise ConfigError(f"{t.key} = {v:g} (the start, not a cube axis) lies outside "
                                  f"--tune {t.key}={t.lo:g}:{t.hi:g}")
            fixed[t.key] = v
    plan = _starts(cells, tuned, fixed, ts, per, axes, path)
    per_values = None if per is None else np.asarray(axes[per], dtype=float)
    return dataclasses.replace(
        plan, cfg=cfg, per_values=per_values, seeds=cells.seeds,
        per_resolved=None if per is None else resolved_values(per, per_values),
        cube_substeps=int(c["attrs"].get("solver_substeps", 0))
        if c["attrs"].get("solver_solver", "exprk4") == "exprk4" else 0)


def _slices(cube_cfg: Config, axes, given: dict, tuned_keys, per, base, path) -> dict:
    """The cube axes fixed by a given value (one of the axis's values) or of one value
    only; a given value that contradicts the cube's config refused (ConfigError)."""
    slices: dict[str, float] = {}
    flat_cube = {f"{s}.{k}": v for s, b in cube_cfg.to_dict().items() for k, v in b.items()}
    for key, value in given.items():
        if key in tuned_keys or key == per:
            continue
        if key in axes:
            hit = np.flatnonzero(np.isclose(axes[key], float(value), rtol=1e-12, atol=0))
            if not len(hit):
                if base is not None and value == flat_cube.get(key):
                    continue  # a Config object repeats the cube's base value: no slice
                raise ConfigError(f"{key} = {value!r} is not a value of the cube axis {key} "
                                  f"in {path} ({len(axes[key])} values from "
                                  f"{axes[key][0]:g} to {axes[key][-1]:g})")
            slices[key] = float(axes[key][hit[0]])
            continue
        if key in flat_cube and flat_cube[key] != value and not (
                isinstance(value, (int, float)) and isinstance(flat_cube[key], (int, float))
                and float(value) == float(flat_cube[key])):
            raise ConfigError(f"{key} = {value!r} contradicts the cube {path}, made with "
                              f"{key} = {flat_cube[key]!r}; drop it or sweep a new cube")
    for key in axes:  # an axis of one value is that value
        if len(axes[key]) == 1 and key not in slices and key != per and key not in tuned_keys:
            slices[key] = float(axes[key][0])
    return slices


def _check_axes(axes, slices, tuned, per, path) -> None:
    """Every cube axis tuned, the ``per`` axis, or fixed (raises ConfigError)."""
    from ..edge import CONFIG_FIELDS

    if per is not None and per not in axes:
        raise ConfigError(f"--per {per}: not an axis of {path}; axes: {', '.join(axes)}")
    if per is not None and per in {t.key for t in tuned}:
        raise ConfigError(f"--per {per}: a tuned key cannot also be the schedule axis")
    if per is not None and per not in STATED and per not in CONFIG_FIELDS:
        raise ConfigError(f"--per {per}: not a key the model reads per lane; accepted: "
                          f"{', '.join([*CONFIG_FIELDS, *STATED])}")
    if SEED_KEY in {t.key for t in tuned} or per == SEED_KEY:
        raise ConfigError(f"{SEED_KEY}: the sea's realisations are averaged over (the "
                          "objective is their mean), not tuned or scheduled; --set "
                          f"{SEED_KEY}=VALUE takes one of them")
    for key in axes:
        if key not in slices and key != per and key not in {t.key for t in tuned} \
                and key != SEED_KEY:
            raise ConfigError(f"cube axis {key} is neither tuned, nor --per, nor fixed: "
                              f"use --per {key}, or --set {key}=VALUE (one of its values)")


class _Cells:
    """The cube's cells as (group, tuned axes...): ``values`` (the objective, NaN where the
    status is not ok: a failed cell, or one outside the model, whose metrics the cube
    keeps; over a ``wave.seed`` axis the mean over the seeds, NaN unless every seed is
    ok: the tuner's objective there), ``seeds`` (that axis's values, or None), ``miss``
    (the worst relative miss of a limit, <= 0.01: met, as the tuner's
    result is), ``measured`` (the limited metrics), ``mean`` (mean power), ``grid`` (the
    tuned axes' values), ``inside`` (the cells inside the tuned bounds)."""

    def __init__(self, c, axes, slices, tuned, per, objective, limits):
        from ..solvers.status import STATUS_OK

        ok = c["data"]["status"] == STATUS_OK
        keys = list(axes)
        # slice, then order the dimensions (per, tuned axes in --tune order)
        index = tuple(int(np.flatnonzero(axes[k] == slices[k])[0]) if k in slices
                      else slice(None) for k in keys)
        kept = [k for k in keys if k not in slices]
        self.tuned_axes = [t for t in tuned if t.key in axes]
        order = ([kept.index(per)] if per else []) + [kept.index(t.key)
                                                      for t in self.tuned_axes]
        over_seeds = SEED_KEY in kept
        self.seeds = np.asarray(axes[SEED_KEY], dtype=float) if over_seeds else None
        if over_seeds:
            order.append(kept.index(SEED_KEY))

        def arrange(name):  # a cube dataset as (group, tuned axes...), status ok only
            a = np.where(ok, np.asarray(c["data"][name], dtype=float), np.nan)
            a = np.transpose(np.asarray(a)[index], order)
            if over_seeds:  # the mean over the realisations (NaN if one is not ok);
                # a limit's metric the worst seed's (as the tuner's lanes measure it)
                worst = {"min": np.min, "max": np.max}.get(_extremum(name), np.mean)
                a = worst(a, axis=-1)
            return a[None] if per is None else a

        self.values = arrange(objective)
        self.miss = np.zeros(self.values.shape)
        self.measured = {}
        for lim in limits:
            self.measured[lim.metric] = arrange(lim.metric)
            self.miss = np.maximum(self.miss, np.nan_to_num(
                lim.violation(self.measured[lim.metric]), nan=np.inf))
        self.mean = arrange("mean_power")
        self.grid = [np.asarray(axes[t.key], dtype=float) for t in self.tuned_axes]
        self.inside = np.ones(self.values.shape[1:], bool)
        for d, (t, g) in enumerate(zip(self.tuned_axes, self.grid)):
            shape = [1] * len(self.grid)
            shape[d] = len(g)
            self.inside &= ((g >= t.lo) & (g <= t.hi)).reshape(shape)


def _extremum(metric: str) -> str:
    """'max' or 'min': which extremum a limited window metric is (as the tuner's lanes
    combine seeds), '' for any other metric (averaged)."""
    from ..physics.model import WINDOW_EXTREMA

    if metric not in WINDOW_EXTREMA:
        return ""
    import jax.numpy as jnp

    return "max" if WINDOW_EXTREMA[metric][1] is jnp.maximum else "min"


def _starts(cells: _Cells, tuned, fixed: dict, ts: TuneSettings, per, axes, path) -> Plan:
    """Per group, the best feasible cells' distinct local maxima as starts (the next best
    cells where there are fewer), and the best feasible cell: a :class:`Plan` without its
    config and per values."""
    values, miss, measured, mean = cells.values, cells.miss, cells.measured, cells.mean
    n_groups = values.shape[0]
    masked = []
    feasible = np.zeros(n_groups, bool)
    for gi in range(n_groups):
        v = np.where(cells.inside, values[gi], np.nan)
        if not np.isfinite(v).any():
            raise ConfigError(f"--from {path}: no computed cell inside the tuned bounds"
                              + (f" at {per} = {axes[per][gi]:g}" if per else ""))
        met = miss[gi] <= LIMIT_MET
        feasible[gi] = bool(np.any(met & np.isfinite(v)))
        # the best feasible cells; where none is, those that miss the limits least
        masked.append(np.where(met, v, np.nan) if feasible[gi] else
                      np.where(np.isfinite(v), -miss[gi], np.nan))
    # as many starts as the group with the most distinct local maxima has (<= tune.starts):
    # every lane costs a solve per iteration, so no group pays for starts no group needs
    n_starts = max(min(ts.starts, _count_maxima(v)) for v in masked)
    starts = np.zeros((n_groups, n_starts, len(tuned)))
    best = np.zeros(n_groups)
    best_limits = {m: np.zeros(n_groups) for m in measured}
    best_mean = np.zeros(n_groups)
    for gi, v in enumerate(masked):
        chosen = _starting_cells(v, n_starts)
        # chosen[0] is the best (feasible) cell
        best[gi] = values[gi][chosen[0]] if feasible[gi] else np.nan
        best_mean[gi] = mean[gi][chosen[0]]
        for m, a in measured.items():
            best_limits[m][gi] = a[gi][chosen[0]]
        for si, cell in enumerate(chosen):
            for j, t in enumerate(tuned):
                if t.key in fixed:
                    starts[gi, si, j] = fixed[t.key]
                else:
                    d = cells.tuned_axes.index(t)
                    starts[gi, si, j] = cells.grid[d][cell[d]]
    return Plan(cfg=None, tuned=tuned, per=per, per_values=None, starts=starts,
                cube_best=best, best_cell=starts[:, 0, :].copy(), best_feasible=feasible,
                best_limits=best_limits, best_mean_power=best_mean)


def resolved_values(key: str, values) -> np.ndarray:
    """The values the model reads for ``key``'s ``values``: a stated key's resolved ones
    (``wave.period`` T [s] -> 2 pi / T [rad/s], ``wave.height`` H [m] -> H / 2 [m])."""
    values = np.asarray(values, dtype=float)
    return STATED[key][1](values) if key in STATED else values


def _local_maxima(v: np.ndarray) -> np.ndarray:
    filled = np.where(np.isfinite(v), v, -np.inf)
    padded = np.pad(filled, 1, constant_values=-np.inf)
    is_max = np.isfinite(filled)
    for offset in itertools.product((-1, 0, 1), repeat=v.ndim):
        if any(offset):
            sl = tuple(slice(1 + o, 1 + o + s) for o, s in zip(offset, v.shape))
            is_max &= filled >= padded[sl]
    return is_max


def _count_maxima(v: np.ndarray) -> int:
    """Distinct local maxima of ``v`` (adjacent maxima, a plateau, count once)."""
    return len(_starting_cells(v, 0, only_maxima=True))


def _starting_cells(v: np.ndarray, n: int, only_maxima: bool = False) -> list[tuple[int, ...]]:
    """Up to ``n`` distinct local maxima of ``v`` (NaN: never), best first, padded with the
    next best cells not adjacent to a chosen one, then with the best (n cells in all)."""
    filled = np.where(np.isfinite(v), v, -np.inf)
    is_max = _local_maxima(v)
    order = np.argsort(-filled, axis=None, kind="stable")
    ranked = [np.unravel_index(i, v.shape) for i in order if np.isfinite(filled.flat[i])]
    chosen: list[tuple[int, ...]] = []

    def near(c):
        return any(max(abs(a - b) for a, b in zip(c, o)) <= 1 for o in chosen)

    for c in ranked:  # distinct local maxima (a plateau counts once)
        if (only_maxima or len(chosen) < n) and is_max[c] and not near(c):
            chosen.append(tuple(int(i) for i in c))
    if only_maxima:
        return chosen
    for c in ranked:
        if len(chosen) < n and not near(c):
            chosen.append(tuple(int(i) for i in c))
    while len(chosen) < n:
        chosen.append(chosen[0])
    return chosen
