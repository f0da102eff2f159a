"""Maps over a swept grid: ``power-map`` (the paper's Fig. 11) from any cube, and
``coupling``: the readings of the precession equation side by side on one grid."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from . import style

OMEGA_AXIS = {"start": 0.88, "stop": 5.7, "num": 25}
DAMPING_AXIS = {"start": 0.1, "stop": 10.0, "num": 10, "spacing": "log"}
COUPLING_RPM = 40000.0


def as_dataset(cube):
    """The cube ``cube`` names: a path opened with :func:`gyrowave.open_cube`, or a Dataset
    as given."""
    from ..api import open_cube

    return open_cube(cube) if isinstance(cube, str | Path) else cube


def _results(ds, metric: str):
    """``ds[metric]`` where the cell is a result (status ok), NaN elsewhere: a failed cell,
    and one outside the model, whose metrics the cube keeps (gyrowave.solvers.solve)."""
    from ..solvers.status import STATUS_OK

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


def draw_cells(ax, xs, ys, values, *, xspacing: str | None = None,
               yspacing: str | None = None, **kw):
    """``values`` (len(ys), len(xs)) as cells centred on ``xs``, ``ys``, each axis log where
    :func:`style.scale_axis` says so (``xspacing``/``yspacing``: a spec's "log" or
    "linear"); the one helper of every map. Returns the QuadMesh."""
    logx = style.scale_axis(ax, "x", xs, xspacing)
    logy = style.scale_axis(ax, "y", ys, yspacing)
    mesh = ax.pcolormesh(style.cell_edges(xs, logx), style.cell_edges(ys, logy),
                         np.ma.masked_invalid(values), shading="flat", **kw)
    ax.grid(False)
    return mesh


# How flagged cells are marked on a map, by flag: a hatch over the cell (light, so the
# colour under it still reads) and the legend's words. A new flag (a cell status) adds an
# entry with its own hatch; :func:`_cell_flags` computes the masks.
CELL_MARKS = {
    "not_settled": dict(hatch="//////", color="0.15", alpha=0.55),
    # status outside the model (gyrowave.solvers.solve.outside_model): grey (no result), crossed
    "outside_model": dict(hatch="xxxx", color="0.3", alpha=0.8),
}


def _cell_flags(sel, order, values, panels) -> dict:
    """Flag -> (mask shaped like ``values``, legend label) of the cells each flag marks."""
    flags = {}
    if "transient_share" in sel:  # section 4: the window has not settled (solve.not_settled)
        from ..solvers.solve import DRIFT_FLAG, TRANSIENT_FLAG, not_settled

        def grid(name):
            if name not in sel:  # a cube written before power_drift_share: share alone
                return np.full(values.shape, np.nan)
            v = sel[name].transpose(*order).values
            return v if panels else v[None]

        mask = np.isfinite(values) & not_settled(grid("transient_share"),
                                                 grid("power_drift_share"))
        flags["not_settled"] = (mask, f"not settled (|transient share| > {TRANSIENT_FLAG:.0%} "
                                      f"or |power drift| > {DRIFT_FLAG:.0%})")
    if "status" in sel:  # theory.md section 3.6: metrics kept, not a result (drawn grey)
        from ..solvers.status import STATUS_OUTSIDE_MODEL

        st = sel["status"].transpose(*order).values
        mask = (st if panels else st[None]) == STATUS_OUTSIDE_MODEL
        flags["outside_model"] = (mask, "outside the model (hull angle or precession)")
    return flags


def mark_cells(ax, xs, ys, mask, hatch: str, color, alpha: float = 1.0):
    """Hatch the cells of ``mask`` (len(ys), len(xs)) on a map drawn by :func:`draw_cells`:
    one rectangle per cell, no outline, so adjacent cells read as one hatched region.
    Returns the PatchCollection (None when no cell is marked)."""
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Rectangle

    if not np.any(mask):
        return None
    xe = style.cell_edges(xs, ax.get_xscale() == "log")
    ye = style.cell_edges(ys, ax.get_yscale() == "log")
    jy, jx = np.nonzero(mask)
    cells = [Rectangle((xe[i], ye[j]), xe[i + 1] - xe[i], ye[j + 1] - ye[j])
             for j, i in zip(jy, jx, strict=True)]
    patches = PatchCollection(cells, facecolor="none", edgecolor="none", hatch=hatch,
                              linewidth=0.0, zorder=2)
    patches.set_hatchcolor(color)
    patches.set_hatch_linewidth(0.5)
    patches.set_alpha(alpha)
    ax.add_collection(patches, autolim=False)
    patches.gyrowave_cells = (jy, jx)
    return patches


def _mark_handle(style_kw, label):
    from matplotlib.patches import Patch

    h = Patch(facecolor="0.93", edgecolor="0.5", hatch=style_kw["hatch"], linewidth=0.5,
              label=label)
    h.set_hatchcolor(style_kw["color"])
    return h


def _map_legend_handles(contour: bool, star: bool, flags: dict) -> list:
    import matplotlib.patheffects as pe
    from matplotlib.lines import Line2D

    handles = []
    if star:
        handles.append(Line2D([], [], marker="*", ms=10, mfc="w", mec="k", ls="",
                              label="best cell"))
    if contour:
        handles.append(Line2D([], [], color="w", lw=1.2, label="10 % of the absorption limit",
                              path_effects=[pe.withStroke(linewidth=2.4, foreground="0.35")]))
    for name, (mask, label) in flags.items():
        if mask.any():
            handles.append(_mark_handle(CELL_MARKS[name],
                                        f"{label}:\n{int(mask.sum())} of {mask.size} cells"))
    return handles


def _grid_shape(panels: int, max_cols: int = 3) -> tuple[int, int]:
    """Rows and columns for ``panels`` panels, at most ``max_cols`` wide, the fewest empty
    slots (a wider grid on a tie)."""
    if panels <= max_cols:
        return 1, panels
    cols = min(range(max_cols, 1, -1), key=lambda c: (-panels) % c)
    return -(-panels // cols), cols


def power_map(cube, metric: str = "mean_power", *, x: str | None = None,
              y: str | None = None, panels: str | None = None):
    """``metric`` (mean_power or rms_power, [W]) over two axes of any cube with two or more,
    one panel per value of a third; the best cell is starred; white lines: where the power
    reaches 10 % of the absorption limit; flagged cells hatched (:data:`CELL_MARKS`: not
    settled: solve.not_settled), each mark named in the legend with its
    count; failed cells grey. A last panel gives the best power over y (and the panels) at
    each x against the absorption limit there. An axis is drawn log where its values are
    positive and log-spaced or span more than a decade (:func:`style.scale_axis`).

    ``cube``: a path or an :func:`gyrowave.open_cube` Dataset. Returns a matplotlib Figure.
    """
    from ..config import ConfigError

    ds = as_dataset(cube)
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
    flags = _cell_flags(sel, order, values, panels)
    pvals = sel[panels].values if panels else [None]
    n = len(pvals)
    rows, cols = _grid_shape(n + 1)
    width = 3.0 * cols + 0.9 if cols > 1 else 4.6
    legend_cols = 3 if cols >= 3 else 1  # the legend of the marks, under the maps
    height = 2.5 * rows + 0.7 + 0.3 * -(-3 // legend_cols)
    fig, axes = style.figure(rows, cols, width=width, height=height)
    xs, ys = sel[x].values, sel[y].values
    finite = np.isfinite(values)
    best = np.unravel_index(np.nanargmax(np.where(finite, values, -np.inf)), values.shape) \
        if finite.any() else None
    flat = list(axes.flat)
    mesh, contoured = _power_panels(flat[:n], cols, (x, y, panels), xs, ys, values, ratios,
                                    flags, best, pvals)
    style.colorbar(fig, mesh, ax=flat[:n], label=style.label(metric), shrink=0.9, extend="min")
    if rows * cols > n + 1:  # no empty slot: the last panel spans the rest of its row
        grid = flat[n].get_gridspec()
        for extra in flat[n:]:
            extra.remove()
        with style.style():
            flat[n] = fig.add_subplot(grid[rows - 1, n % cols:])
    bound = sel["power_bound"].transpose(*order).values
    _best_over_y(flat[n], flat[0], cols > 1, (x, y, panels), xs, values,
                 bound if panels else bound[None], metric)
    handles = _map_legend_handles(contoured, best is not None, flags)
    if handles:
        fig.legend(handles=handles, loc="outside lower center",
                   ncols=min(legend_cols, len(handles)), frameon=False)
    where = ""
    if best is not None:
        b = values[best]
        where = (f"best {b:.3g} W at {x} = {xs[best[2]]:.3g}, {y} = {ys[best[1]]:.3g}"
                 + (f", {panels} = {pvals[best[0]]:g}" if panels else ""))
    held = "".join(f", {d} = {float(sel[d].values):g}" for d in fixed)
    coupling = _coupling_of(ds)
    style.suptitle(fig, f"{metric.replace('_', ' ')}, {style.coupling_name(coupling)}"
                   f" coupling{held}" + (f"\n{where}" if where else ""))
    style.clear_legends(fig)
    fig.gyrowave_data = dict(x=x, y=y, panels=panels, fixed=fixed, values=values,
                             **{name: mask for name, (mask, _) in flags.items()})
    fig.gyrowave_data.setdefault("not_settled", np.zeros(values.shape, bool))
    return fig


def _power_panels(axes, cols, dims, xs, ys, values, ratios, flags, best, pvals):
    """Draw the power map's panels, one per panel value on ``axes``: cells on one shared
    colour scale, the 10 %-of-the-limit contour, the flagged cells' marks, the best cell's
    star, titles and outer labels. Returns (the last QuadMesh, whether a contour was
    drawn)."""
    x, y, panels = dims
    n = len(axes)
    norm, cmap = style.log_norm(values), style.map_cmap(style.POWER_CMAP)
    mesh = None
    contoured = False
    for k, ax in enumerate(axes):
        if k:  # one x and y axis for every panel, labelled at the outer edges only
            ax.sharex(axes[0])
            ax.sharey(axes[0])
        mesh = draw_cells(ax, xs, ys, values[k], norm=norm, cmap=cmap)
        r = ratios[k]
        if np.nanmax(np.where(np.isfinite(r), r, 0)) > 0.1 and min(r.shape) > 1:
            ax.contour(xs, ys, r, levels=[0.1], colors="w", linewidths=0.9)
            contoured = True
        for name, (mask, _) in flags.items():
            mark_cells(ax, xs, ys, mask[k], **CELL_MARKS[name])
        if best is not None and best[0] == k:
            ax.plot(xs[best[2]], ys[best[1]], marker="*", ms=11, mfc="w", mec="k", ls="",
                    label="best cell")
        title = ""
        if panels:
            name, _, unit = style.label(panels).partition(" [")
            title = f"{name} = {pvals[k]:g} {unit.rstrip(']')}".rstrip()
        ax.set_title(title, loc="left")
        if k + cols >= n:  # no map panel below
            ax.set_xlabel(style.label(x))
        else:
            ax.tick_params(labelbottom=False)
        if k % cols == 0:
            ax.set_ylabel(style.label(y))
        else:
            ax.tick_params(labelleft=False)
    return mesh, contoured


def _best_over_y(ax, first, right, dims, xs, values, bound, metric):
    """The power map's last panel: the best ``metric`` over y and the panels at each x,
    against the absorption limit ``bound`` (shaped like ``values``) there; x shared with the
    maps' ``first`` axes; its y axis on the right when it ends the last column."""
    x, y, panels = dims
    # fmax: NaN where no cell of an x is valid, without nanmax's All-NaN warning
    best_x = np.fmax.reduce(np.where(np.isfinite(values), values, np.nan), axis=(0, 1))
    bound_x = np.fmax.reduce(np.where(np.isfinite(values), np.broadcast_to(bound, values.shape),
                                      np.nan), axis=(0, 1))
    ax.semilogy(xs, best_x, "o-", ms=3, color=style.COLORS[0],
                label=f"best {metric.replace('_', ' ')}")
    ax.semilogy(xs, bound_x, "--", color="k", lw=1, label="absorption limit")
    ax.sharex(first)  # the maps' x axis (its scale and ticks)
    if right:  # it ends in the last column: its y axis on the right, so the columns of
        ax.yaxis.tick_right()  # maps keep even gaps
        ax.yaxis.set_label_position("right")
        ax.spines["right"].set_visible(True)
        ax.spines["left"].set_visible(False)
    ax.set(xlabel=style.label(x), ylabel="power [W]")
    ax.set_title(f"best over {y.split('.')[-1]}" + (f"\nand {panels.split('.')[-1]}"
                                                    if panels else ""), loc="left")
    style.legend(ax)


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
    from ..config import assemble, key_info, override_pairs

    couplings = couplings or key_info("simulation.coupling")["choices"]
    pairs = override_pairs(overrides)
    grid = {k: v for k, v in pairs if k.startswith("sweep.")}
    if not any(k.startswith("sweep.axes.") for k in grid):
        grid = {"sweep.axes.wave.omega": dict(OMEGA_AXIS),
                "sweep.axes.pto.damping": dict(DAMPING_AXIS), **grid}
    cfg = assemble(config, {"flywheel.spin_rpm": COUPLING_RPM, **dict(pairs)}, ("sweep",)).config
    settings.setdefault("progress", False)
    return {c: api.sweep(cfg.replace(**{"simulation.coupling": c}), overrides=grid,
                         **settings) for c in couplings}


ROUNDOFF_MARGIN = 10.0  # created energy within this many integration errors is none


def _integration_error(g, cons=None) -> float:
    """The largest integration error [-] of a reading's plane: the solver's own audit
    (``integration_error``, the energy balance with the coupling's work included), else the
    energy-consistent reading's residual, which creates nothing by construction."""
    for src, var in ((g, "integration_error"), (cons, "energy_residual")):
        if src is not None and var in src:
            v = np.abs(src[var].values)
            if np.isfinite(v).any():
                return float(np.nanmax(v))
    return 0.0


def coupling(cubes=None, config=None, overrides=None, metric: str = "mean_power", *,
             note: str | None = None):
    """The readings of the gyroscopic coupling on the same grid: ``metric`` [W] for each
    (top row, one colour scale; each titled with the best cell of this grid), the share of
    the dissipated energy that each non-conservative coupling creates (``energy_residual``,
    one linear colour scale from zero; a reading whose share stays within ROUNDOFF_MARGIN
    times the grid's largest integration error is titled as creating none, to round-off),
    and the best power over B_g against ω beside the absorption limit, which no passive
    absorber exceeds. Returns a matplotlib Figure.

    ``cubes``: coupling -> cube path or Dataset (2-D over ω x B_g, or sliced by the best
    cell along further axes); None sweeps them (:func:`coupling_cubes`). ``note``: a line
    under the title on where the grid comes from (the demo: a coarser plane of its grid).
    """
    from ..config import ConfigError

    if cubes is None:
        cubes = coupling_cubes(config, overrides)
    elif not isinstance(cubes, Mapping):
        cubes = {_coupling_of(ds): ds for ds in map(as_dataset, cubes)}
    cubes = {k: as_dataset(v) for k, v in cubes.items()}
    readings = list(cubes)
    if len(set(readings)) < 2:
        raise ConfigError("coupling needs cubes of two or more readings (simulation.coupling)"
                          f"; got {', '.join(readings)}")
    grids = _reading_grids(cubes, metric)
    others = [r for r in readings if r != "conservative"]
    ncols = max(len(readings), len(others) + 1)
    fig = style.bare_figure(width=3.1 * ncols + 0.9, height=6.9)
    top, bottom = fig.subfigures(2, 1, height_ratios=(1.0, 1.08))
    with style.style():
        maps = top.subplots(1, len(readings), squeeze=False, sharex=True, sharey=True)[0]
        lower = bottom.subplots(1, len(others) + 1, squeeze=False)[0]
    _power_row(top, maps, grids, metric)
    _created_row(bottom, lower[:len(others)], grids, others)
    _best_over_damping(lower[-1], grids, metric)
    fig.legend(handles=lower[-1].get_lines(), loc="outside lower center",
               ncols=len(readings) + 1, frameon=False, title="right panel: best over B_g",
               title_fontsize=8)
    g, x, y = grids[readings[0]]
    c0 = next(iter(cubes.values()))
    spin = ""
    if "flywheel.spin_rpm" in g.coords:
        spin = f", {float(g['flywheel.spin_rpm']):g} rpm"
    elif "config" in c0.attrs:
        from ..config import config_from_toml

        spin = f", {config_from_toml(c0.attrs['config']).flywheel.spin_rpm:g} rpm"
    cells = f"{g.sizes[x]} ω × {g.sizes[y]} B_g cells"
    style.suptitle(fig, f"The readings of the gyroscopic coupling on one grid of {cells}"
                   f"{spin}" + (f"\n{note}" if note else ""))
    fig.gyrowave_data = {name: g for name, (g, _, _) in grids.items()}
    return fig


def _reading_grids(cubes, metric: str) -> dict:
    """Reading -> (its ω x B_g plane, x, y): the plane through the best cell along further
    axes, ``metric`` kept where a result (failed or outside-the-model cells: NaN). Raises
    ConfigError when a reading is on another grid than the first."""
    from ..config import ConfigError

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
    return grids


def _power_row(top, maps, grids: dict, metric: str) -> None:
    """The coupling figure's top row: ``metric`` of each reading on one log colour scale,
    each titled with its best cell."""
    norm = style.log_norm(np.concatenate([g[metric].values.ravel()
                                          for g, _, _ in grids.values()]))
    cmap = style.map_cmap(style.POWER_CMAP)
    mesh = None
    for k, name in enumerate(grids):
        g, x, y = grids[name]
        ax = maps[k]
        mesh = draw_cells(ax, g[x].values, g[y].values, g[metric].values, norm=norm, cmap=cmap)
        ax.set_xlabel(style.label(x))
        if k:
            ax.tick_params(labelleft=False)
        else:
            ax.set_ylabel(style.label(y))
        best = np.fmax.reduce(np.ravel(g[metric].values))
        ax.set_title(f"{style.coupling_name(name)}\n"
                     + (f"best cell {best:.3g} W" if np.isfinite(best) else "no cell valid"),
                     loc="left")
    style.colorbar(top, mesh, ax=maps, label=style.label(metric), shrink=0.9, extend="min")


def _created_row(bottom, lower, grids: dict, others: list) -> None:
    """The coupling figure's lower maps: the energy each non-conservative reading (``others``)
    creates, as a share of the dissipated energy, on one linear scale from zero; titled as
    none (round-off) within :data:`ROUNDOFF_MARGIN` integration errors."""
    from matplotlib.colors import Normalize

    cons = grids.get("conservative", (None,))[0]
    shares = {name: grids[name][0]["energy_residual"].values for name in others}
    finite = np.concatenate([v[np.isfinite(v)] for v in shares.values()] or [np.zeros(1)])
    lo, hi = min(0.0, float(finite.min(initial=0.0))), max(0.0, float(finite.max(initial=0.0)))
    share_norm = Normalize(lo, hi if hi > lo else lo + 1.0)  # the physical scale: from zero
    m = None
    for j, name in enumerate(others):
        g, x, y = grids[name]
        ax = lower[j]
        if j:
            ax.sharex(lower[0])
            ax.sharey(lower[0])
            ax.tick_params(labelleft=False)
        else:
            ax.set_ylabel(style.label(y))
        share = shares[name]
        m = draw_cells(ax, g[x].values, g[y].values, share, norm=share_norm,
                       cmap=style.map_cmap(style.RATIO_CMAP))
        ax.set_xlabel(style.label(x))
        size = float(np.nanmax(np.abs(share))) if np.isfinite(share).any() else 0.0
        if size <= ROUNDOFF_MARGIN * _integration_error(g, cons):
            ax.set_title(f"{style.coupling_name(name)}\ncreated: none (≤ {size:.0e}, "
                         "round-off)", loc="left")
        else:
            ax.set_title(f"{style.coupling_name(name)}\ncreated: up to {size:.2g} × "
                         "dissipated", loc="left")
    style.colorbar(bottom, m, ax=lower, label="created / dissipated energy [-]", shrink=0.9)


def _best_over_damping(ax, grids: dict, metric: str) -> None:
    """The coupling figure's right panel: each reading's best ``metric`` over B_g against ω,
    beside the absorption limit."""
    readings = list(grids)
    for k, name in enumerate(readings):
        g, x, y = grids[name]
        # fmax: NaN (a gap in the line) where every B_g of an omega is NaN, without nanmax's
        # "All-NaN slice" warning
        ax.semilogy(g[x].values, np.fmax.reduce(g[metric].values, axis=0),
                    color=style.COUPLING_COLORS.get(name, style.COLORS[k]),
                    ls=style.LINESTYLES[k % 4], marker="o", ms=2.5,
                    label=style.coupling_name(name))
    g, x, y = grids[readings[0]]
    ax.semilogy(g[x].values, np.fmax.reduce(g["power_bound"].values, axis=0), color="k", lw=1,
                ls=":", label="absorption limit")
    style.scale_axis(ax, "x", g[x].values)
    ax.set(xlabel=style.label(x), ylabel=f"best {metric.replace('_', ' ')} over B_g [W]")
    ax.set_title("best over B_g, beside\nthe absorption limit", loc="left")
