"""``power-matrix``: a power matrix (PM.h5 of ``gyrowave power-matrix``) as a heat map with
its cell values, and beside it the site's scatter table (occurrence per bin) with the
matrix's sea states on it and the site's mean power and annual energy."""

from __future__ import annotations

import numpy as np

from ..config import ConfigError
from . import style

SHOWN_PERCENT = 0.05  # the site panel spans the bins of at least this occurrence [%]
SYMBOLS = {"wave.significant_height": "Hm0", "wave.energy_period": "Te",
           "wave.peak_period": "Tp"}


def _axis_label(key: str) -> str:
    unit = "m" if key == "wave.significant_height" else "s"
    return f"{SYMBOLS.get(key, key)} ({key}) [{unit}]"


def _annotate(ax, xs, ys, values, fmt, norm, cmap, skip=None):
    """Write each finite cell's value in it, dark on light cells and light on dark."""
    for i, y in enumerate(ys):
        for j, x in enumerate(xs):
            v = values[i, j]
            if not np.isfinite(v) or (skip is not None and skip(v)):
                continue
            r, g, b, _ = cmap(norm(v))
            light = 0.299 * r + 0.587 * g + 0.114 * b > 0.5
            ax.text(x, y, fmt(i, j, v), ha="center", va="center", fontsize=7,
                    color="black" if light else "white")


def _matrix_panel(fig, ax, pm: dict) -> None:
    from matplotlib.colors import Normalize

    pk = pm["period_key"]
    hs, ts = pm["axes"]["wave.significant_height"], pm["axes"][pk]
    mean, count = pm["tables"]["mean_power"], pm["tables"]["count"]
    n_seeds = int(pm["attrs"]["n_seeds"])
    finite = mean[np.isfinite(mean)]
    norm = Normalize(vmin=0.0, vmax=float(finite.max()) if finite.size and finite.max() > 0
                     else 1.0)
    cmap = style.map_cmap(style.POWER_CMAP)
    mesh = ax.pcolormesh(style.cell_edges(ts, False), style.cell_edges(hs, False),
                         np.ma.masked_invalid(mean), cmap=cmap, norm=norm, shading="flat")
    ax.grid(False)
    ax.set_xticks(ts)
    ax.set_yticks(hs)
    ax.tick_params(axis="x", labelrotation=45 if len(ts) > 8 else 0)

    def fmt(i, j, v):
        mark = "*" if count[i, j] < n_seeds else ""
        return f"{v:.2g}{mark}"

    _annotate(ax, ts, hs, mean, fmt, norm, cmap)
    style.colorbar(fig, mesh, ax=ax, label="mean PTO power [W]")
    ax.set_xlabel(_axis_label(pk))
    ax.set_ylabel(_axis_label("wave.significant_height"))
    excluded = int(sum(pm["tables"][k].sum() for k in ("failed", "outside_model",
                                                       "not_computed")))
    ax.set_title(f"power matrix: mean over {n_seeds} seed(s) a bin"
                 + (f"\n*: some seeds excluded, grey: none ok ({excluded} cells out)"
                    if excluded else ""))


def _site_panel(fig, ax, pm: dict) -> None:
    from matplotlib.colors import Normalize

    sc, attrs = pm["scatter"], pm["attrs"]
    skey = str(pm["scatter_attrs"]["period_key"])
    short = skey.split(".", 1)[1]
    he, te = sc["significant_height_edges"], sc[f"{short}_edges"]
    occ = 100 * sc["occurrence"]
    shown = np.where(occ > 0, occ, np.nan)
    norm = Normalize(vmin=0.0, vmax=float(np.nanmax(shown)))
    cmap = style.map_cmap(style.RATIO_CMAP)
    mesh = ax.pcolormesh(te, he, np.ma.masked_invalid(shown), cmap=cmap, norm=norm,
                         shading="flat")
    ax.grid(False)
    _annotate(ax, 0.5 * (te[1:] + te[:-1]), 0.5 * (he[1:] + he[:-1]), shown,
              lambda i, j, v: f"{v:.0f}", norm, cmap, skip=lambda v: v < 1.0)
    covered = sc["covered"]
    while covered.ndim > 2:
        covered = covered[0]
    edge_h, edge_t = np.nonzero(covered)
    for i, j in zip(edge_h, edge_t):
        ax.add_patch(_box(te[j], he[i], te[j + 1] - te[j], he[i + 1] - he[i]))
    style.colorbar(fig, mesh, ax=ax, label="occurrence [% of the time] (written from 1 %)")
    ax.set_xlabel(_axis_label(skey))
    ax.set_ylabel(_axis_label("wave.significant_height"))
    # the part of the table that holds the time: bins of 0.05 % or more, and the matrix's
    used = np.nonzero((np.nan_to_num(shown) >= SHOWN_PERCENT) | (covered > 0))
    if used[0].size:
        ax.set_ylim(he[used[0].min()], he[used[0].max() + 1])
        ax.set_xlim(te[used[1].min()], te[used[1].max() + 1])
    p = float(np.ravel(attrs["site_mean_power"])[0])
    unc = float(np.ravel(attrs["uncovered_occurrence"])[0])
    bound = "≥ " if unc > 0 else ""
    ax.set_title(f"site: {bound}{p:.3g} W mean, {bound}{8.766 * p:.3g} kWh a year\n"
                 "outlined: bins in the matrix"
                 + (f" ({unc:.0%} of the time in none)" if unc > 0 else ""), pad=10)


def _box(x, y, w, h):
    from matplotlib.patches import Rectangle

    return Rectangle((x, y), w, h, fill=False, edgecolor="#D55E00", linewidth=1.2)


def power_matrix(path):
    """The power matrix of ``path`` (PM.h5): the mean-power heat map with cell values, and
    with a site the scatter's occurrence per bin, the bins with a matrix value outlined, the
    site's mean power and annual energy in the title."""
    from ..study.power_matrix import read_power_matrix

    pm = read_power_matrix(path)
    if pm["kept"]:
        raise ConfigError(f"plot power-matrix: {path} keeps the axes {', '.join(pm['kept'])} "
                          "(one matrix each); write one matrix: gyrowave power-matrix "
                          "--select KEY=VALUE for each of them")
    site = "scatter" in pm
    fig, axes = style.figure(1, 2 if site else 1, width=10.0 if site else 5.5, height=4.6)
    _matrix_panel(fig, axes[0, 0], pm)
    if site:
        _site_panel(fig, axes[0, 1], pm)
        conv = str(pm["attrs"].get("period_conversion", ""))
        if conv:
            style.suptitle(fig, conv.split(" (")[0])
    return fig
