"""Maps over a swept grid: ``power-map`` (the paper's Fig. 11) from any cube, and
``coupling``: the readings of the precession equation side by side on one grid."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib.colors as mcolors
import numpy as np

from . import style

OMEGA_AXIS = {"start": 0.88, "stop": 5.7, "num": 25}
DAMPING_AXIS = {"start": 0.1, "stop": 10.0, "num": 10, "spacing": "log"}
COUPLING_RPM = 40000.0


def _dataset(cube):
    from ..api import open_cube

    return open_cube(cube) if isinstance(cube, str | Path) else cube


def _results(ds, metric: str):
    """``ds[metric]`` where the cell is a result (status ok), NaN elsewhere: a failed cell,
    and one outside the model, whose metrics the cube keeps (gyrowave.solve)."""
    from ..solve import STATUS_OK

    return ds[metric].where(ds["status"] == STATUS_OK) if "status" in ds else ds[metric]


def map_axes(ds, x: str | None = None, y: str | None = None, panels: str | None = None
             ) -> tuple[str, str, str | None, dict]:
    """Choose the map's x, y and panel dimensions of a cube (x: wave.omega if swept, y:
    pto.damping if swept, panels: a third axis), and the cell taken along any further axis
    (the best one). Raises ConfigError for a cube with fewer than two axes."""
    from ..config import ConfigError

    dims = list(ds["mean_power"].dims)
    if len(dims) < 2:
        raise ConfigError(f"power-map needs a cube with two or more axes; this one has "
                          f"{len(dims)} ({', '.join(dims) or 'none'})")
    for name, v in (("x", x), ("y", y), ("panels", panels)):
        if v is not None and v not in dims:
            raise ConfigError(f"--{name} {v!r}: not an axis of the cube; axes: {', '.join(dims)}")
    rest = [d for d in dims if d not in (x, y, panels)]
    x = x or ("wave.omega" if "wave.omega" in rest else rest[0])
    rest = [d for d in rest if d != x]
    y = y or ("pto.damping" if "pto.damping" in rest else rest[0])
    rest = [d for d in rest if d != y]
    if panels is None and rest:
        panels = "flywheel.spin_rpm" if "flywheel.spin_rpm" in rest else rest[0]
    rest = [d for d in rest if d != panels]
    fixed = {}
    if rest:  # further axes: the slice through the best cell
        power = _results(ds, "mean_power")
        best = power.where(np.isfinite(power)).argmax(...) if np.any(np.isfinite(power)) \
            else {d: 0 for d in dims}
        fixed = {d: int(best[d]) for d in rest}
    return x, y, panels, fixed


def _norm(values):
    v = np.asarray(values, dtype=float)
    pos = v[np.isfinite(v) & (v > 0)]
    hi = pos.max() if pos.size else 1.0
    lo = max(pos.min(), hi * 1e-6) if pos.size else 1e-6
    return mcolors.LogNorm(vmin=lo, vmax=max(hi, lo * 10))


def _cmap(name):
    import matplotlib.pyplot as plt

    cm = plt.get_cmap(name)
    return cm.with_extremes(bad="0.78", under=cm(0.0))


def power_map(cube, metric: str = "mean_power", *, x: str | None = None,
              y: str | None = None, panels: str | None = None):
    """``metric`` (mean_power or rms_power, [W]) over two axes of any cube with two or more,
    one panel per value of a third; the best cell is starred; white lines: where the power
    reaches 10 % of the absorption limit; failed cells grey. A last panel gives the best
    power over y (and the panels) at each x against the absorption limit there.

    ``cube``: a path or an :func:`gyrowave.open_cube` Dataset. Returns a matplotlib Figure.
    """
    from ..config import ConfigError

    ds = _dataset(cube)
    if metric not in ds:
        raise ConfigError(f"--metric {metric!r}: not in the cube; accepted: "
                          f"{', '.join(v for v in ds.data_vars if v.endswith('_power'))}")
    x, y, panels, fixed = map_axes(ds, x, y, panels)
    sel = ds.isel(fixed) if fixed else ds
    order = [d for d in (panels, y, x) if d]
    da = _results(sel, metric).transpose(*order)
    ratio = (_results(sel, "mean_power") / sel["power_bound"]).transpose(*order)
    values = da.values if panels else da.values[None]
    ratios = ratio.values if panels else ratio.values[None]
    outside = np.zeros(values.shape, bool)  # outside the model: grey, crossed
    if "status" in sel:
        from ..solve import STATUS_OUTSIDE_MODEL

        st = sel["status"].transpose(*order).values
        outside = (st if panels else st[None]) == STATUS_OUTSIDE_MODEL
    unsettled = np.zeros(values.shape, bool)  # |transient_share| > 1 %: dotted (section 4)
    if "transient_share" in sel:
        from ..solve import TRANSIENT_FLAG

        share = sel["transient_share"].transpose(*order).values
        share = share if panels else share[None]
        with np.errstate(invalid="ignore"):
            unsettled = np.isfinite(values) & (np.abs(share) > TRANSIENT_FLAG)
    pvals = sel[panels].values if panels else [None]
    n = len(pvals)
    cols = min(4, n + 1)
    rows = -(-(n + 1) // cols)
    fig, axes = style.figure(rows, cols, width=3.0 * cols + 0.8, height=2.7 * rows + 0.6)
    norm, cmap = _norm(values), _cmap(style.POWER_CMAP)
    xs, ys = sel[x].values, sel[y].values
    finite = np.isfinite(values)
    best = np.unravel_index(np.nanargmax(np.where(finite, values, -np.inf)), values.shape) \
        if finite.any() else None
    mesh = None
    flat = list(axes.flat)
    for k, ax in enumerate(flat[:n]):
        if k:  # one x and y axis for every panel, labelled at the outer edges only
            ax.sharex(flat[0])
            ax.sharey(flat[0])
        mesh = ax.pcolormesh(xs, ys, np.ma.masked_invalid(values[k]), norm=norm, cmap=cmap,
                             shading="nearest")
        ax.grid(False)
        r = ratios[k]
        if np.nanmax(np.where(np.isfinite(r), r, 0)) > 0.1 and min(r.shape) > 1:
            ax.contour(xs, ys, r, levels=[0.1], colors="w", linewidths=0.9)
        if unsettled[k].any():
            jy, jx = np.nonzero(unsettled[k])
            ax.plot(xs[jx], ys[jy], ".", ms=1.5, color="0.15", alpha=0.6, ls="")
        if outside[k].any():
            jy, jx = np.nonzero(outside[k])
            ax.plot(xs[jx], ys[jy], "x", ms=3, mew=0.7, color="0.3", ls="")
        if best is not None and best[0] == k:
            ax.plot(xs[best[2]], ys[best[1]], marker="*", ms=11, mfc="w", mec="k", ls="")
        if style.is_geometric(ys):
            ax.set_yscale("log")
        if style.is_geometric(xs):
            ax.set_xscale("log")
        title = ""
        if panels:
            name, _, unit = style.label(panels).partition(" [")
            title = f"{name} = {pvals[k]:g} {unit.rstrip(']')}".rstrip()
        ax.set_title(title, loc="left")
        if k + cols >= n:  # no panel below
            ax.set_xlabel(style.label(x))
        else:
            ax.tick_params(labelbottom=False)
        if k % cols == 0:
            ax.set_ylabel(style.label(y))
        else:
            ax.tick_params(labelleft=False)
    fig.colorbar(mesh, ax=flat[:n], label=style.label(metric), shrink=0.9, extend="min")
    ax = flat[n]
    best_x = np.nanmax(np.where(finite, values, np.nan), axis=(0, 1))
    bound_x = np.nanmax(np.where(np.isfinite(values), np.broadcast_to(
        (sel["power_bound"].transpose(*order).values if panels
         else sel["power_bound"].transpose(*order).values[None]), values.shape), np.nan),
        axis=(0, 1))
    ax.semilogy(xs, best_x, "o-", ms=3, color=style.COLORS[0], label=f"best {metric}")
    ax.semilogy(xs, bound_x, "--", color="k", lw=1, label="absorption limit")
    ax.set(xlabel=style.label(x), ylabel="power [W]")
    ax.set_title(f"best over {y.split('.')[-1]}" + (f" and {panels.split('.')[-1]}"
                                                    if panels else ""), loc="left")
    ax.legend(loc="lower right")
    for extra in flat[n + 1:]:
        extra.set_visible(False)
    where = ""
    if best is not None:
        b = values[best]
        where = (f"; best {b:.3g} W at {x} = {xs[best[2]]:.3g}, {y} = {ys[best[1]]:.3g}"
                 + (f", {panels} = {pvals[best[0]]:g}" if panels else ""))
    held = "".join(f", {d} = {float(sel[d].values):g}" for d in fixed)
    coupling = _coupling_of(ds)
    fig.suptitle(f"{metric.replace('_', ' ')}, {style.coupling_name(coupling)}"
                 f" coupling{held}; white: 10 % of the absorption limit"
                 + ("; dots: not settled (|transient share| > 1 %)" if unsettled.any() else "")
                 + (f"; x: outside the model ({int(outside.sum())} cells)" if outside.any()
                    else "")
                 + f"\n{where[2:]}")
    fig.gyrowave_data = dict(x=x, y=y, panels=panels, fixed=fixed, values=values,
                             not_settled=unsettled, outside_model=outside)
    return fig


def _coupling_of(ds) -> str:
    from ..config import config_from_toml

    try:
        return config_from_toml(ds.attrs["config"]).simulation.coupling
    except (KeyError, ValueError):
        return "?"


def coupling_cubes(config=None, overrides=None, couplings=None, **settings) -> dict:
    """Sweep the same grid in each coupling reading the config accepts (default grid:
    ω 0.88-5.7 rad/s x 25, B_g 0.1-10 N m s log x 10, 40 000 rpm; ``sweep.axes.*``
    overrides change it). Returns coupling -> Dataset."""
    from .. import api
    from ..config import key_info

    couplings = couplings or key_info("simulation.coupling")["choices"]
    pairs = api.override_pairs(overrides)
    grid = {k: v for k, v in pairs if k.startswith("sweep.")}
    if not any(k.startswith("sweep.axes.") for k in grid):
        grid = {"sweep.axes.wave.omega": dict(OMEGA_AXIS),
                "sweep.axes.pto.damping": dict(DAMPING_AXIS), **grid}
    cfg = api.config_of(config, [("flywheel.spin_rpm", COUPLING_RPM), *pairs])
    settings.setdefault("progress", False)
    return {c: api.sweep(cfg.replace(**{"simulation.coupling": c}), overrides=grid,
                         **settings) for c in couplings}


def coupling(cubes=None, config=None, overrides=None, metric: str = "mean_power"):
    """The readings of the gyroscopic coupling side by side on the same grid: ``metric`` [W]
    for each (one colour scale), the share of the dissipated energy that a non-conservative
    coupling creates (``energy_residual``), and the best power over B_g against ω beside the
    absorption limit, which no passive absorber exceeds. Returns a matplotlib Figure.

    ``cubes``: coupling -> cube path or Dataset (2-D over ω x B_g, or sliced by the best
    cell along further axes); None sweeps them (:func:`coupling_cubes`).
    """
    from ..config import ConfigError

    if cubes is None:
        cubes = coupling_cubes(config, overrides)
    elif not isinstance(cubes, Mapping):
        cubes = {_coupling_of(ds): ds for ds in map(_dataset, cubes)}
    cubes = {k: _dataset(v) for k, v in cubes.items()}
    readings = list(cubes)
    if len(set(readings)) < 2:
        raise ConfigError("coupling needs cubes of two or more readings (simulation.coupling)"
                          f"; got {', '.join(readings)}")
    grids = {}
    for name, ds in cubes.items():
        x, y, panels, fixed = map_axes(ds, "wave.omega" if "wave.omega" in ds.dims else None,
                                       "pto.damping" if "pto.damping" in ds.dims else None)
        sel = ds.isel(fixed) if fixed else ds
        if panels:  # a spin axis: the panel value holding the best cell
            r = _results(sel, metric)
            # no result at all (every cell failed or outside the model): the first panel
            p = r.where(np.isfinite(r)).argmax(...)[panels] if np.isfinite(r).any() else 0
            sel = sel.isel({panels: int(p)})
        # results only: a cell outside the model (or failed) is not drawn as a power
        sel = sel.assign({metric: _results(sel, metric)})
        grids[name] = (sel.transpose(y, x, ...), x, y)
    first = next(iter(grids.values()))
    for name, (g, x, y) in grids.items():
        if g[x].shape != first[0][first[1]].shape or not np.allclose(g[x], first[0][first[1]]) \
                or not np.allclose(g[y], first[0][first[2]]):
            raise ConfigError(f"coupling: the {name} cube is on another grid; sweep every "
                              "reading on the same axes")
    others = [r for r in readings if r != "conservative"]
    ncols = len(readings) + len(others) + 1
    fig, axes = style.figure(1, ncols, width=3.2 * ncols + 0.6, height=3.5)
    norm = _norm(np.concatenate([g[metric].values.ravel() for g, _, _ in grids.values()]))
    cmap = _cmap(style.POWER_CMAP)
    mesh = None
    for k, name in enumerate(readings):
        g, x, y = grids[name]
        ax = axes[0, k]
        mesh = ax.pcolormesh(g[x].values, g[y].values, np.ma.masked_invalid(g[metric].values),
                             norm=norm, cmap=cmap, shading="nearest")
        ax.grid(False)
        if style.is_geometric(g[y].values):
            ax.set_yscale("log")
        ax.set(xlabel=style.label(x), ylabel=style.label(y))
        ax.set_title(f"{style.coupling_name(name)}: max "
                     f"{np.nanmax(g[metric].values):.3g} W", loc="left")
    fig.colorbar(mesh, ax=axes[0, :len(readings)], label=style.label(metric), shrink=0.9,
                 extend="min")
    for j, name in enumerate(others):
        g, x, y = grids[name]
        ax = axes[0, len(readings) + j]
        share = g["energy_residual"].values
        m = ax.pcolormesh(g[x].values, g[y].values, np.ma.masked_invalid(share),
                          cmap=_cmap(style.RATIO_CMAP), shading="nearest")
        ax.grid(False)
        if style.is_geometric(g[y].values):
            ax.set_yscale("log")
        fig.colorbar(m, ax=ax, label="created / dissipated energy [-]")
        ax.set(xlabel=style.label(x), ylabel=style.label(y))
        ax.set_title(f"energy the {name} coupling creates", loc="left")
    ax = axes[0, -1]
    for k, name in enumerate(readings):
        g, x, y = grids[name]
        ax.semilogy(g[x].values, np.nanmax(g[metric].values, axis=0),
                    color=style.COUPLING_COLORS.get(name, style.COLORS[k]),
                    ls=style.LINESTYLES[k % 4], marker="o", ms=2.5,
                    label=style.coupling_name(name))
    g, x, y = grids[readings[0]]
    ax.semilogy(g[x].values, np.nanmax(g["power_bound"].values, axis=0), color="k", lw=1,
                ls=":", label="absorption limit")
    ax.set(xlabel=style.label(x), ylabel=f"best {style.label(metric)} over B_g")
    ax.set_title("against the absorption limit", loc="left")
    ax.legend(loc="lower right")
    c0 = next(iter(cubes.values()))
    spin = ""
    if "flywheel.spin_rpm" in g.coords:
        spin = f", {float(g['flywheel.spin_rpm']):g} rpm"
    elif "config" in c0.attrs:
        from ..config import config_from_toml

        spin = f", {config_from_toml(c0.attrs['config']).flywheel.spin_rpm:g} rpm"
    fig.suptitle(f"The readings of the gyroscopic coupling on one grid{spin}")
    fig.gyrowave_data = {name: g for name, (g, _, _) in grids.items()}
    return fig
