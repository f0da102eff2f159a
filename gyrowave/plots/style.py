"""One look for every figure: sizes, fonts, colours, axis labels with units, saving.

Colours: sequential maps are ``viridis`` (power) and ``cividis`` (ratios, spectra), both
perceptually uniform and monotone in lightness, so they read in greyscale and for colour
vision deficiencies; line colours are the Okabe-Ito palette, paired with distinct line
styles so two traces stay apart without colour.
"""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from ..config import ConfigError

POWER_CMAP = "viridis"
RATIO_CMAP = "cividis"
# Okabe & Ito (2008): distinguishable with every common colour vision deficiency
COLORS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000")
LINESTYLES = ("-", "--", "-.", ":")
COUPLING_COLORS = {"conservative": COLORS[0], "published": COLORS[1], "literal": COLORS[2]}
COUPLING_NAMES = {"conservative": "energy-consistent", "published": "published (eq. 9)",
                  "literal": "literal reading of eq. 9"}
FORMATS = (".png", ".svg", ".pdf")

RC = {
    "figure.dpi": 110, "savefig.dpi": 130, "font.size": 9, "axes.titlesize": 9,
    "axes.labelsize": 9, "legend.fontsize": 8, "xtick.labelsize": 8, "ytick.labelsize": 8,
    "axes.grid": True, "grid.color": "0.88", "grid.linewidth": 0.6, "axes.axisbelow": True,
    "axes.spines.top": False, "axes.spines.right": False, "lines.linewidth": 1.1,
    "axes.prop_cycle": matplotlib.cycler(color=COLORS),
}

# axis labels with units, by config key or quantity
LABELS = {
    "wave.omega": "wave frequency ω [rad/s]",
    "wave.amplitude": "wave amplitude a [m]",
    "pto.damping": "PTO damping B_g [N m s]",
    "pto.inertia": "PTO inertia I_g [kg m²]",
    "pto.restoring_coefficient": "restoring coefficient c [N m]",
    "flywheel.spin_rpm": "spin [rpm]",
    "flywheel.spin_inertia": "spin inertia I_yy [kg m²]",
    "flywheel.transverse_inertia": "transverse inertia I_xx [kg m²]",
    "auv.pitch_inertia": "pitch inertia I55 [kg m²]",
    "auv.pitch_restoring": "pitch restoring C55 [N m/rad]",
    "simulation.ramp": "ramp [s]",
    "t": "time t [s]",
    "mean_power": "mean power [W]",
    "rms_power": "rms power [W]",
    "peak_power": "peak power [W]",
    "power_bound": "absorption limit [W]",
    "precession": "precession β [deg]",
    "precession_rate": "precession rate β̇ [rad/s]",
    "power": "PTO power B_g β̇² [W]",
    "pitch": "pitch φ [deg]",
    "frequency": "frequency [rad/s]",
}


def coupling_name(coupling: str) -> str:
    """The reader's name of a ``simulation.coupling`` value ("energy-consistent", ...)."""
    return COUPLING_NAMES.get(coupling, coupling)


def label(key: str) -> str:
    """Axis label with unit for a config key or quantity: the reader's name where known, else
    a config key with its unit from the schema ("pto.inertia [kg m²]"), else the key itself."""
    if key in LABELS:
        return LABELS[key]
    from ..config import key_info

    try:
        unit = key_info(key)["unit"]
    except ConfigError:
        return key
    return f"{key} [{unit or '-'}]"


class GyrowaveFigure(Figure):
    """A matplotlib Figure that shows itself in Jupyter (``_repr_png_``) whatever the
    backend, being outside pyplot's figure manager."""

    def _repr_png_(self) -> bytes:
        import io

        buf = io.BytesIO()
        with style():
            self.savefig(buf, format="png", dpi=100)
        return buf.getvalue()


@contextmanager
def style():
    """Matplotlib settings of every gyrowave figure (a context: the user's are restored)."""
    with plt.rc_context(RC):
        yield


def figure(nrows: int = 1, ncols: int = 1, *, width: float = 7.5, height: float = 4.0,
           **kw):
    """A new Figure and its axes (constrained layout), in gyrowave's style.

    The Figure is not registered with pyplot: no GUI window opens whatever the backend, a
    notebook shows it once (as the cell's value), and it is freed with its last reference.
    """
    with style():
        fig = GyrowaveFigure(figsize=(width, height), layout="constrained")
        axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes


LEGEND_PAD = 0.06  # of the axes height, between a legend and the data under it


def legend(ax, loc: str = "upper right", **kw):
    """A legend in the top of ``ax`` that stays off the data: :func:`clear_legends` (at the
    end of the figure) raises the top of the y-axis until no line reaches under it."""
    lg = ax.legend(loc=loc, **kw)
    ax.gyrowave_clear_legend = True
    return lg


def clear_legends(fig) -> None:
    """Give every :func:`legend` of ``fig`` its headroom: one draw measures each legend's
    height against its axes, and the axis top is raised so that the data's highest point
    sits LEGEND_PAD below the legend (in log space on a log axis)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    axes = [a for a in fig.axes if getattr(a, "gyrowave_clear_legend", False)]
    if not axes:
        return
    with style():
        canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
        canvas.draw()
        renderer = canvas.get_renderer()
        for ax in axes:
            frac = min(0.75, ax.get_legend().get_window_extent(renderer).height
                       / max(ax.bbox.height, 1.0) + LEGEND_PAD)
            lo, hi = ax.get_ylim()
            if ax.get_yscale() == "log":
                llo, lhi = np.log10(lo), np.log10(hi)
                ax.set_ylim(lo, 10 ** (llo + (lhi - llo) / (1 - frac)))
            else:
                ax.set_ylim(lo, lo + (hi - lo) / (1 - frac))


CHARS_PER_INCH = 10  # of a suptitle (10.8 pt DejaVu Sans), with a margin


def suptitle(fig, text: str, width: float | None = None):
    """``fig.suptitle(text)`` with each line wrapped to the figure's ``width`` [in] (its
    own by default), so no title runs off a narrow figure."""
    import textwrap

    width = width or fig.get_figwidth()
    lines = [w for line in text.split("\n")
             for w in textwrap.wrap(line, max(20, int(width * CHARS_PER_INCH)))]
    return fig.suptitle("\n".join(lines))


def bare_figure(width: float = 7.5, height: float = 4.0):
    """A new Figure without axes (constrained layout, gyrowave's style), for subfigures."""
    with style():
        return GyrowaveFigure(figsize=(width, height), layout="constrained")


def is_geometric(values) -> bool:
    """True if ``values`` are positive and log-spaced (then the axis is drawn on a log scale)."""
    v = np.asarray(values, dtype=float)
    if v.size < 3 or np.any(v <= 0):
        return False
    d = np.diff(np.log(v))
    return bool(np.allclose(d, d[0], rtol=1e-6))


LOG_SPAN = 10.0  # an axis of positive values spanning more than this ratio is drawn log
VALUE_TICKS = 6  # a log axis of at most this many values is ticked at its values


def is_log_axis(values, spacing: str | None = None) -> bool:
    """Whether an axis of ``values`` is drawn on a log scale: ``spacing`` "log" (a sweep
    spec's) says yes and "linear" no; else yes when the values are positive and either
    log-spaced or spanning more than a decade (a list [0.3, 1, 3, 10] too)."""
    if spacing in ("log", "linear"):
        return spacing == "log"
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size < 2 or np.any(v <= 0):
        return False
    return is_geometric(v) or bool(v.max() > LOG_SPAN * v.min())


def scale_axis(ax, which: str, values, spacing: str | None = None) -> bool:
    """Draw ``ax``'s ``which`` ("x" or "y") axis log where :func:`is_log_axis` says so, its
    ticks labelled in plain numbers (0.3, 1, 10; at the values themselves when there are
    at most VALUE_TICKS); the one helper of every map's axes. Returns whether it is log."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, LogLocator, NullFormatter

    if not is_log_axis(values, spacing):
        return False
    axis = ax.xaxis if which == "x" else ax.yaxis
    (ax.set_xscale if which == "x" else ax.set_yscale)("log")
    v = np.unique(np.asarray(values, dtype=float))
    if v.size <= VALUE_TICKS:
        axis.set_major_locator(FixedLocator(v))
    elif v.max() < 100 * v.min():  # under two decades: 1, 2, 5 of each
        axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:.3g}"))
    axis.set_minor_formatter(NullFormatter())
    return True


def colorbar(parent, mappable, **kw):
    """``parent.colorbar(mappable, **kw)`` (a Figure or SubFigure), a log scale ticked as
    :func:`scale_axis` ticks (plain numbers, minor ticks unlabelled, 1-2-5 under two
    decades, so no two labels collide)."""
    from matplotlib.colors import LogNorm
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    cb = parent.colorbar(mappable, **kw)
    norm = mappable.norm
    if isinstance(norm, LogNorm) and norm.vmin and norm.vmax:
        axis = cb.ax.yaxis if cb.orientation == "vertical" else cb.ax.xaxis
        axis.set_minor_formatter(NullFormatter())
        if norm.vmax < 100 * norm.vmin:
            axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
            axis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:.3g}"))
    return cb


def log_norm(values):
    """A log colour scale over the positive finite ``values``: from the smallest (at least
    1e-6 of the largest) to the largest, at least a decade wide (1e-6 to 1 when none is
    positive). A map's power scale."""
    import matplotlib.colors as mcolors

    v = np.asarray(values, dtype=float)
    pos = v[np.isfinite(v) & (v > 0)]
    hi = pos.max() if pos.size else 1.0
    lo = max(pos.min(), hi * 1e-6) if pos.size else 1e-6
    return mcolors.LogNorm(vmin=lo, vmax=max(hi, lo * 10))


def map_cmap(name: str):
    """Colour map ``name`` as the maps draw it: cells without a value grey (0.78), values
    under the scale in its lowest colour."""
    cm = plt.get_cmap(name)
    return cm.with_extremes(bad="0.78", under=cm(0.0))


def cell_edges(values, log: bool) -> np.ndarray:
    """Edges of the cells centred on sorted ``values`` (n + 1): midpoints, geometric on a
    log axis, so each cell spans half-way to its neighbours as the axis draws them."""
    v = np.asarray(values, dtype=float)
    if v.size == 1:
        return v[0] * np.array([0.9, 1.1]) if log or v[0] else np.array([-0.5, 0.5])
    if log:
        lv = np.log(v)
        mid = 0.5 * (lv[1:] + lv[:-1])
        return np.exp(np.concatenate([[2 * lv[0] - mid[0]], mid, [2 * lv[-1] - mid[-1]]]))
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])


def check_out(out: str | Path) -> Path:
    """The output path, checked: .png, .svg or .pdf (raises ConfigError)."""
    p = Path(out)
    if p.suffix.lower() not in FORMATS:
        raise ConfigError(f"--out {p}: unknown figure format {p.suffix or '(none)'!r}; "
                          f"accepted: {', '.join(FORMATS)}")
    return p


def save(fig, out: str | Path) -> Path:
    """Write ``fig`` (format from the extension: PNG, SVG or PDF) and close it."""
    p = check_out(out)
    p.parent.mkdir(parents=True, exist_ok=True)
    with style():
        fig.savefig(p)
    return p
