"""The regime map: linear, nonlinear periodic and chaotic cells over a cube's grid.

``gyrowave plot regimes CUBE.h5 [CUBE2.h5 ...]``: one row per cube (a cube swept with
``simulation.lyapunov = true``: its ``regime`` metric, docs/theory.md section 15), one panel
per spin plane (at most :data:`PANELS`, evenly chosen), wave frequency across, PTO damping
up, categorical colours; the cells outside the model outlined.
"""

from __future__ import annotations

import numpy as np

from . import style
from .maps import as_dataset, draw_cells, map_axes

PANELS = 4
COLOURS = {0: "#9ecae1", 1: "#3182bd", 2: "#e6550d"}  # linear, nonlinear periodic, chaotic


def _title(ds) -> str:
    import tomllib

    cfg = tomllib.loads(str(ds.attrs.get("config", "")))
    roll = cfg.get("auv", {}).get("roll", False)
    return "roll" if roll else "1-DOF"


def _outline(ax, xs, ys, mask) -> None:
    """Outline the region of ``mask`` (len(ys), len(xs)) along the cells' edges (a hatch
    aliases away on cells this small)."""
    from matplotlib.collections import LineCollection

    xe = style.cell_edges(xs, ax.get_xscale() == "log")
    ye = style.cell_edges(ys, ax.get_yscale() == "log")
    m = np.pad(np.asarray(mask, bool), 1)
    segs = [[(xe[i], ye[j]), (xe[i], ye[j + 1])]
            for j, i in zip(*np.nonzero(m[1:-1, 1:] != m[1:-1, :-1]))]
    segs += [[(xe[i], ye[j]), (xe[i + 1], ye[j])]
             for j, i in zip(*np.nonzero(m[1:, 1:-1] != m[:-1, 1:-1]))]
    if segs:
        ax.add_collection(LineCollection(segs, colors="k", linewidths=0.8), autolim=False)


def regimes(cubes, metric: str = "regime"):
    """The figure: a row of spin-plane panels per cube of ``cubes`` (paths or Datasets).
    Raises ConfigError for a cube without the ``regime`` metric."""
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    from ..config import ConfigError
    from ..solvers.status import REGIME_TEXT, STATUS_OUTSIDE_MODEL

    sets = [as_dataset(c) for c in cubes]
    for c, ds in zip(cubes, sets):
        if "regime" not in ds:
            raise ConfigError(f"plot regimes: {c} has no regime metric (sweep it with "
                              "--set simulation.lyapunov=true)")
    x, y, panels, _ = map_axes(sets[0])
    n_p = min(PANELS, sets[0].sizes[panels]) if panels else 1
    fig, axes = style.figure(len(sets), n_p, width=7.5, height=1.9 * len(sets) + 0.6,
                             sharex=True, sharey=True)
    cmap = ListedColormap([COLOURS[k] for k in sorted(COLOURS)])
    norm = BoundaryNorm([-0.5, 0.5, 1.5, 2.5], cmap.N)
    for r, ds in enumerate(sets):
        pick = (np.unique(np.linspace(0, ds.sizes[panels] - 1, n_p).round().astype(int))
                if panels else [None])
        for c, k in enumerate(pick):
            ax = axes[r][c]
            sel = ds.isel({panels: k}) if panels else ds
            code = np.asarray(sel["regime"].transpose(y, x), dtype=float)
            code = np.where(code >= 0, code, np.nan)  # undefined: a failed cell, blank
            xs, ys = np.asarray(ds[x]), np.asarray(ds[y])
            draw_cells(ax, xs, ys, code, cmap=cmap, norm=norm)
            out = np.asarray(sel["status"].transpose(y, x)) == STATUS_OUTSIDE_MODEL
            _outline(ax, xs, ys, out)
            n_chaos = int(np.sum(code == 2))
            head = f"{_title(ds)}, {float(ds[panels][k]) / 1000:g}k rpm" if panels else _title(ds)
            ax.set_title(f"{head}: {n_chaos} chaotic", fontsize=8)
            if r == len(sets) - 1:
                ax.set_xlabel(f"{x} [{ds[x].attrs.get('units', '')}]")
            if c == 0:
                ax.set_ylabel(f"{y} [{ds[y].attrs.get('units', '')}]")
    handles = [Patch(color=COLOURS[k], label=REGIME_TEXT[k]) for k in sorted(COLOURS)]
    handles.append(Line2D([], [], color="k", linewidth=0.8,
                          label="outside the model (outlined)"))
    fig.legend(handles=handles, loc="outside lower center", ncols=4, fontsize=8)
    return fig
