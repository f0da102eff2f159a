"""The tuner's figures: ``tune`` (the optimisation path of a TUNE.h5 record on a power map)
and ``schedule`` (a schedule record's optimal keys and power against its ``--per`` axis)."""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path

import numpy as np
from matplotlib.ticker import MaxNLocator

from . import style
from .maps import as_dataset, draw_cells

GRID_NUM = 9  # computed background: cells per tuned key, over its bounds
LINE_NUM = 17  # ... with one tuned key
SCHEDULE_HINT = "`gyrowave tune --from CUBE.h5 --per AXIS`"


def load_record(record, *, schedule: bool | None = None) -> dict:
    """A tune record as :func:`gyrowave.tuning.record.read` gives it, plus ``path``, ``tuned``
    (key -> (low, high, log)) and ``per`` (the schedule axis or None).

    ``record``: a TUNE.h5 path or a :class:`gyrowave.TuneResult`. ``schedule``: True
    accepts only a schedule record (``tune --per``), False only a point record. A missing,
    corrupt, unfinished or wrong kind of file raises :class:`gyrowave.api.InputFileError`
    with one line naming the file and what was expected.
    """
    from ..study.files import InputFileError

    if isinstance(record, str | Path):
        rec, name = _read(record), str(record)
    else:
        from ..tuning.result import TuneResult

        if not isinstance(record, TuneResult):
            raise InputFileError(f"record = {type(record).__name__}: expected a TUNE.h5 path "
                                 "or a gyrowave.TuneResult")
        with tempfile.TemporaryDirectory(prefix="gyrowave-") as tmp:
            record.to_hdf5(Path(tmp) / "tune.h5")
            rec, name = _read(Path(tmp) / "tune.h5"), "the TuneResult"
    per = rec["attrs"].get("per") or None
    if schedule and per is None:
        raise InputFileError(f"{name}: is a point tune record (no --per); expected a schedule "
                             f"record, written by {SCHEDULE_HINT}")
    if schedule is False and per is not None:
        raise InputFileError(f"{name}: is a schedule record (--per {per}); expected a point "
                             "tune record (`gyrowave plot schedule` draws this one)")
    return dict(rec, path=name, per=per)


def _read(path) -> dict:
    """:func:`gyrowave.tuning.record.read` of a file checked to be a tune record, with
    ``tuned``: key -> (low, high, log) (raises InputFileError)."""
    from ..study.files import TUNE, InputFileError, expect_kind
    from ..tuning import record as tuner_record

    path = expect_kind(path, "tune")
    try:
        rec = tuner_record.read(path)
        tuned = {k: (float(lo), float(hi), scale == "log")
                 for k, lo, hi, scale in json.loads(rec["attrs"]["tuned"])}
    except ValueError as e:  # unfinished, or an unreadable config / bounds attribute
        raise InputFileError(f"{e}; expected a complete {TUNE}") from None
    except (OSError, KeyError) as e:
        raise InputFileError(f"{path}: cannot be read as {TUNE}: {e}") from None
    return dict(rec, tuned=tuned)


def _flat(cfg) -> dict:
    return {f"{s}.{k}": v for s, body in cfg.to_dict().items() for k, v in body.items()}


def _same(a, b) -> bool:
    if isinstance(a, float | int) and isinstance(b, float | int) and not isinstance(a, bool):
        return math.isclose(a, b, rel_tol=1e-12, abs_tol=0.0)
    return a == b


def _cube_background(rec, cube, keys, metric):
    """The cube's ``metric`` over ``keys``, the other axes at the record's values (a tuned
    key that is not drawn: the nearest axis value). Returns (DataArray, note)."""
    from ..config import ConfigError, config_from_toml

    ds = as_dataset(cube)
    name = str(cube) if isinstance(cube, str | Path) else "the cube"
    if metric not in ds:
        raise ConfigError(f"{name}: has no {metric}; expected a gyrowave sweep cube")
    dims = list(ds[metric].dims)
    for k in keys:
        if k not in dims:
            raise ConfigError(f"{name}: has no axis {k} (tuned in {rec['path']}); its axes: "
                              f"{', '.join(dims)}; sweep the tuned keys for the background")
    flat = _flat(rec["attrs"]["config"])
    if "config" in ds.attrs:  # the same case: every key that is neither an axis nor tuned
        for k, v in _flat(config_from_toml(ds.attrs["config"])).items():
            if k not in dims and k not in rec["tuned"] and not _same(v, flat[k]):
                raise ConfigError(f"{name}: {k} = {v!r} in the cube but {flat[k]!r} in "
                                  f"{rec['path']}; the background must be the record's case")
    sel, held = {}, []
    for d in dims:
        if d in keys:
            continue
        axis = ds[d].values.astype(float)
        i = int(np.argmin(np.abs(axis - flat[d])))
        if d not in rec["tuned"] and not math.isclose(axis[i], flat[d], rel_tol=1e-9):
            raise ConfigError(f"{name}: axis {d} has no value {flat[d]:g} (the record's); "
                              f"its values: {', '.join(f'{v:g}' for v in axis)}")
        sel[d] = i
        held.append(f"{d} = {axis[i]:g}")
    da = ds[metric].isel(sel).transpose(*reversed(keys))
    return da, Path(name).name + (f" at {', '.join(held)}" if held else "")


def _computed_background(rec, keys, metric, overrides, num):
    """``metric`` swept over ``keys`` (``num`` cells each over the bounds, log where the key
    is tuned in log; ``sweep.axes.<key>`` overrides replace them) at the record's case with
    ``overrides``. Returns (DataArray, note)."""
    from .. import api
    from ..config import ConfigError, assemble, override_pairs

    pairs = override_pairs(overrides)
    axes = {}
    for k in keys:
        lo, hi, log = rec["tuned"][k]
        axes[k] = {"start": lo, "stop": hi, "num": num, "spacing": "log" if log else "linear"}
    for k, v in pairs:
        if k.startswith("sweep.axes."):
            key = k.removeprefix("sweep.axes.")
            if key not in keys:
                raise ConfigError(f"--set {k}: the background is swept over "
                                  f"{', '.join(keys)} only")
            axes[key] = v
    cfg = assemble(rec["attrs"]["config"], dict(pairs), ("sweep",)).config
    ds = api.sweep(cfg, axes={k: axes[k] for k in keys}, progress=False,
                   **{k.removeprefix("sweep."): v for k, v in pairs
                      if k.startswith("sweep.") and not k.startswith("sweep.axes.")})
    shape = " x ".join(str(ds.sizes[k]) for k in keys)
    return ds[metric].transpose(*reversed(keys)), f"computed, {shape} cells"


def _stroke():
    import matplotlib.patheffects as pe

    return [pe.withStroke(linewidth=2.6, foreground="w")]


def tune(record, cube=None, overrides=None, metric: str | None = None, *,
         keys: tuple[str, ...] | None = None, num: int | None = None):
    """The optimisation path of a point tune record on a power map. Returns a Figure.

    (a) two tuned keys: ``metric`` [W] (default: the record's objective) over them, from
    ``cube`` (a path or Dataset with both keys as axes, the record's case; further axes at
    the record's values) or, without one, swept over the bounds on ``num`` x ``num`` cells
    (default 9) at the record's case with ``overrides`` (``simulation.duration`` etc. make
    it cheaper; ``sweep.axes.<key>`` sets a key's cells); each start's path, its start
    (square) and the result (star), the bounds dashed. One tuned key: the objective against
    it along each path over the background curve. More: ``keys`` picks two (the others at
    the result). (b) the objective [W] against iteration for each start.

    ``record``: a TUNE.h5 path or a :class:`gyrowave.TuneResult`.
    """
    from ..config import ConfigError

    rec = load_record(record, schedule=False)
    a, data, tuned = rec["attrs"], rec["data"], rec["tuned"]
    metric = metric or a["objective"]
    keys = tuple(keys or list(tuned)[:2])
    for k in keys:
        if k not in tuned:
            raise ConfigError(f"keys: {k} is not tuned in {rec['path']}; tuned: "
                              f"{', '.join(tuned)}")
    if not 1 <= len(keys) <= 2:
        raise ConfigError(f"keys: {', '.join(keys)}: expected one or two tuned keys")
    if cube is not None:
        if overrides:
            raise ConfigError("--set changes a computed map; with a cube given for the map "
                              "there is nothing to compute")
        bg, note = _cube_background(rec, cube, keys, metric)
    else:
        bg, note = _computed_background(rec, keys, metric, overrides,
                                        num or (GRID_NUM if len(keys) == 2 else LINE_NUM))
    paths = {k: np.asarray(data[f"history_{k}"]) for k in keys}
    objective = np.asarray(data["history_objective"])
    iteration = np.asarray(data["iteration"])
    n_starts = objective.shape[1]
    fig, axes = style.figure(1, 2, width=10.5, height=4.2, width_ratios=(1.35, 1))
    ax = axes[0, 0]
    x = keys[0]
    if len(keys) == 2:
        y = keys[1]
        mesh = draw_cells(ax, bg[x].values, bg[y].values, bg.values,
                          norm=style.log_norm(bg.values), cmap=style.map_cmap(style.POWER_CMAP),
                          **{f"{w}spacing": "log" if tuned[k][2] else None
                             for w, k in (("x", x), ("y", y))})
        style.colorbar(fig, mesh, ax=ax, label=style.label(metric), extend="min")
        ys = paths[y]
        result_y = a[y]
    else:
        y = metric
        ax.plot(bg[x].values, bg.values, color="0.55", lw=1.4, marker=".", label="map")
        ys = objective
        result_y = a["objective_value"]
    for s in range(n_starts):
        c = style.COLORS[s % len(style.COLORS)]
        ax.plot(paths[x][:, s], ys[:, s], marker="o", ms=3, color=c,
                ls=style.LINESTYLES[s % 4], path_effects=_stroke(), label=f"start {s}")
        ax.plot(paths[x][0, s], ys[0, s], marker="s", ms=6, mfc="w", mec=c, ls="")
    ax.plot(a[x], result_y, marker="*", ms=13, mfc="w", mec="k", ls="", label="result")
    _bounds(ax, tuned[x], "x")
    if len(keys) == 2:
        _bounds(ax, tuned[y], "y", label=None)
    ax.set(xlabel=style.label(x), ylabel=style.label(y))
    ax.set_title(f"(a) the path on {metric.replace('_', ' ')}\nmap: {note}", loc="left")
    ax.legend(loc="best", fontsize=7)
    ax = axes[0, 1]
    for s in range(n_starts):
        ax.plot(iteration, objective[:, s], marker="o", ms=3, color=style.COLORS[s % 7],
                ls=style.LINESTYLES[s % 4], label=f"start {s}")
    ax.axhline(a["objective_value"], color="k", lw=0.8, ls=":", label="result")
    ax.set(xlabel="iteration [-]", ylabel=style.label(a["objective"]))
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_title("(b) objective against iteration\n ", loc="left")
    ax.legend(loc="lower right", fontsize=7)
    values = ", ".join(f"{k} = {a[k]:.5g} {_unit(k)}" for k in tuned)
    fig.suptitle(f"Tuned {values}\n{a['objective'].replace('_', ' ')} "
                 f"{a['objective_value']:.4g} W ({a['objective_value'] / a['power_bound']:.1%} "
                 f"of the absorption limit), {a['stop_reason']} after {a['iterations']} "
                 "iterations" + ("" if a["trustworthy"] else " [UNTRUSTWORTHY]"))
    fig.gyrowave_data = dict(keys=keys, background=bg, paths=paths, objective=objective)
    return fig


def schedule(record):
    """A schedule record (``gyrowave tune --from CUBE.h5 --per AXIS``) against its axis.
    Returns a Figure.

    One panel per tuned key: its optimum [key unit] at each value of the axis, the bounds
    dashed (an optimum on a line sits on a bound); a last panel: the tuned mean power [W]
    (and the tuned rms power when that was the objective), the cube's best cell and the
    absorption limit |F5|^2 / (8 B55). With limits (``--limit``) the cube's cell is its best
    *feasible* one (meeting the limits as the cube measured them), and each limit is drawn:
    a ``peak_power`` limit [W] on the power panel beside the tuned peak power, any other in
    a panel of its own (the measured extremum at the result against the limit). Values that
    did not converge, are untrustworthy or miss a limit are crossed.

    ``record``: a TUNE.h5 path or a :class:`gyrowave.TuneResult`.
    """
    import json

    rec = load_record(record, schedule=True)
    a, data, tuned, per = rec["attrs"], rec["data"], rec["tuned"], rec["per"]
    xs = np.asarray(data[per], dtype=float)
    flagged = ~(np.asarray(data["converged"], bool) & np.asarray(data["trustworthy"], bool)
                & np.asarray(data["limits_met"], bool))
    limits = []  # (metric, op, value)
    for text in json.loads(a.get("limits", "[]")):
        op = "<=" if "<=" in text else ">="
        metric, value = text.split(op)
        limits.append((metric, op, float(value)))
    other = [lim for lim in limits if lim[0] != "peak_power"]
    n = len(tuned) + 1 + len(other)
    rows = 1 if n <= 3 else 2
    cols = -(-n // rows)
    fig, grid = style.figure(rows, cols, width=3.3 * cols + 0.4, height=3.6 * rows)
    axes = grid.reshape(1, -1)
    for ax in axes[0, n:]:
        ax.set_visible(False)
    logx = style.is_geometric(xs)

    def cross(ax, ys):
        if flagged.any():
            ax.plot(xs[flagged], np.asarray(ys)[flagged], marker="x", ms=8, mew=1.6, ls="",
                    color=style.COLORS[1], label="not converged / untrustworthy / limit")

    for j, (key, (lo, hi, log)) in enumerate(tuned.items()):
        ax = axes[0, j]
        ax.plot(xs, data[key], marker="o", ms=4, color=style.COLORS[0], label="optimum")
        _bounds(ax, (lo, hi, log), "y")
        cross(ax, data[key])
        ax.set(xlabel=style.label(per), ylabel=style.label(key))
        if logx:
            ax.set_xscale("log")
        ax.set_title(f"optimal {key.split('.')[-1].replace('_', ' ')}", loc="left")
        ax.legend(loc="best", fontsize=7)
    ax = axes[0, len(tuned)]
    ax.semilogy(xs, data["mean_power"], marker="o", ms=4, color=style.COLORS[0],
                label="tuned mean power")
    if a["objective"] != "mean_power":
        ax.semilogy(xs, data["objective"], marker="^", ms=4, ls="-.", color=style.COLORS[2],
                    label=f"tuned {a['objective'].replace('_', ' ')}")
    if "cube_best" in data:
        ax.semilogy(xs, data["cube_best"], marker="s", ms=3, ls=":", color=style.COLORS[4],
                    label=f"best {'feasible ' if limits else ''}cube cell "
                          f"({a['objective'].replace('_', ' ')})")
    ax.semilogy(xs, data["power_bound"], ls="--", color="k", lw=1, label="absorption limit")
    for metric, op, value in limits:
        if metric == "peak_power":
            ax.semilogy(xs, data["limit_peak_power"], marker="v", ms=4, ls="-",
                        color=style.COLORS[3], label="tuned peak power")
            ax.axhline(value, color=style.COLORS[3], ls="-.", lw=1.2,
                       label=f"limit peak power {op} {value:.4g} W")
    cross(ax, data["mean_power"])
    ax.set(xlabel=style.label(per), ylabel="power [W]")
    if logx:
        ax.set_xscale("log")
    ax.set_title("power and the absorption limit", loc="left")
    ax.legend(loc="best", fontsize=7)
    for j, (metric, op, value) in enumerate(other):
        ax = axes[0, len(tuned) + 1 + j]
        ax.plot(xs, data[f"limit_{metric}"], marker="o", ms=4, color=style.COLORS[0],
                label=f"tuned {metric.replace('_', ' ')}")
        ax.axhline(value, color=style.COLORS[3], ls="-.", lw=1.2,
                   label=f"limit {op} {value:.4g}")
        cross(ax, data[f"limit_{metric}"])
        ax.set(xlabel=style.label(per), ylabel=f"{metric.replace('_', ' ')} [rad]")
        if logx:
            ax.set_xscale("log")
        ax.set_title(f"limit on {metric.replace('_', ' ')}", loc="left")
        ax.legend(loc="best", fontsize=7)
    fig.suptitle(f"Schedule over {per}: {a['objective'].replace('_', ' ')} tuned by "
                 f"{', '.join(tuned)}\n{a['stop_reason']}"
                 + ("" if a["trustworthy"] else " [UNTRUSTWORTHY]"))
    fig.gyrowave_data = dict(per=per, x=xs, flagged=flagged, limits=limits)
    return fig


def _bounds(ax, bound, which: str, label: str | None = "bounds") -> None:
    """The tuned key's bounds (low, high, log) as dashed lines across ``ax`` (``which``: "x"
    or "y"; a log key gets a log axis); ``label`` on the first, for the legend."""
    lo, hi, log = bound
    line = ax.axvline if which == "x" else ax.axhline
    for v, name in ((lo, label), (hi, None)):
        line(v, color="k", lw=1.0, ls="--", label=name or "_bound")
    if log:
        (ax.set_xscale if which == "x" else ax.set_yscale)("log")


def _unit(key: str) -> str:
    from ..config import key_info

    return key_info(key)["unit"]

