"""The device's ceiling (``gyrowave plot ceiling CEILING.h5``): the share of the absorption
limit that tuning B_g, the spin and the PTO spring reaches against the wave amplitude, and
what saturates it (:mod:`gyrowave.study.ceiling`)."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.lines import Line2D

from . import style

# what saturates a point (gyrowave.study.ceiling.saturation) -> (marker, filled)
MARKERS = {"none": ("o", True), "precession amplitude": ("o", False),
           "gimbal range": ("s", False), "spin bound": ("^", False),
           "spin bound, gimbal range": ("^", True), "hull angle": ("D", False)}
OTHER_MARKERS = ("v", "P", "X", "*", "h")


def _marker(name: str, others: dict) -> tuple[str, bool]:
    if name in MARKERS:
        return MARKERS[name]
    if name not in others:  # any other combination: a marker of its own, filled
        others[name] = (OTHER_MARKERS[len(others) % len(OTHER_MARKERS)], True)
    return others[name]


def ceiling(record):
    """The ceiling record (``gyrowave ceiling --out CEILING.h5``, or a
    :class:`gyrowave.study.ceiling.CeilingResult`) against the wave amplitude [m], one
    colour per frequency. Returns a Figure.

    (a) the tuned share of the absorption limit [%], each point's marker saying what
    saturates it (legend), beside the share linear theory reaches under the same limits
    (dashed); (b) the precession's largest excursion from upright [rad], the gimbal's
    range dotted; (c) the tuned spin [rpm], its bound dotted; (d) the tuned B_g [N m s]
    and the PTO spring c [N m] (open; c = 0, its lower bound, is not drawn on the log
    axis). A point that misses a limit or lies outside the model (not a result) is crossed.
    """
    from ..study.ceiling import DAMPING, SPIN, SPRING, read

    rec = read(record) if not hasattr(record, "data") else record
    d, amps = rec.data, np.asarray(rec.amplitudes)
    fig, ax = style.figure(2, 2, width=7.5, height=6.8, sharex=True)
    (a_share, a_prec), (a_spin, a_bg) = ax
    others: dict = {}
    seen: set = set()
    handles: list = []
    marks: list = []
    for i, w in enumerate(rec.omegas):
        c = style.COLORS[i % len(style.COLORS)]
        share = 100 * d["share"][i]
        a_share.plot(amps, share, color=c, lw=1.2)
        handles.append(Line2D([], [], color=c, lw=1.2, label=f"ω = {w:g} rad/s"))
        a_share.plot(amps, 100 * d["linear_share"][i], color=c, lw=0.9, ls="--")
        for j, a in enumerate(amps):
            name = str(d["saturated_by"][i, j])
            m, filled = _marker(name, others)
            a_share.plot([a], [share[j]], marker=m, ms=6, ls="", mec=c,
                         mfc=c if filled else "white")
            if name not in seen:
                seen.add(name)
                marks.append(Line2D([], [], marker=m, ms=6, ls="", mec="0.3",
                                    mfc="0.3" if filled else "white", label=name))
        bad = ~d["limits_met"][i] | d["outside_model"][i]
        for axis, ys in ((a_share, share), (a_prec, d["precession_excursion"][i]),
                         (a_spin, d[SPIN][i]), (a_bg, d[DAMPING][i])):
            if bad.any():
                axis.plot(amps[bad], np.asarray(ys)[bad], marker="x", ms=9, ls="", color="k")
        a_prec.plot(amps, d["precession_excursion"][i], color=c, marker="o", ms=3)
        a_spin.plot(amps, d[SPIN][i], color=c, marker="o", ms=3)
        a_bg.plot(amps, d[DAMPING][i], color=c, marker="o", ms=3)
        spring = np.where(d[SPRING][i] > 0, d[SPRING][i], np.nan)  # 0: not on a log axis
        a_bg.plot(amps, spring, color=c, marker="o", ms=3, mfc="white", ls=":")
    handles.append(Line2D([], [], color="0.4", ls="--", lw=0.9,
                          label="linear theory, same limits"))
    a_prec.axhline(rec.gimbal_range, color="0.3", ls=":", lw=1)
    a_prec.annotate("gimbal range", (amps[0], rec.gimbal_range), xytext=(2, -10),
                    textcoords="offset points", fontsize=7, color="0.3")
    a_spin.axhline(rec.tuned[SPIN][1], color="0.3", ls=":", lw=1)
    a_spin.annotate("spin bound", (amps[0], rec.tuned[SPIN][1]), xytext=(2, -10),
                    textcoords="offset points", fontsize=7, color="0.3")
    for axis in ax.ravel():
        axis.set_xscale("log")
    a_share.set(ylabel="share of the absorption limit [%]", ylim=(0, 105))
    a_prec.set(ylabel="precession excursion |β − π/2| [rad]", ylim=(0, 0.5 * math.pi))
    a_spin.set(ylabel=style.label(SPIN), xlabel="wave amplitude a [m]")
    a_bg.set(ylabel="B_g [N m s] (filled), c [N m] (open)", xlabel="wave amplitude a [m]",
             yscale="log")
    for axis, t in zip(ax.ravel(), "abcd"):
        axis.set_title(f"({t})", loc="left")
    fig.legend(handles=handles + marks, loc="outside lower center", ncols=4, fontsize=7,
               title="marker: what saturates the point", title_fontsize=7)
    style.suptitle(fig, "The ceiling: B_g, spin and PTO spring tuned at each wave amplitude")
    return fig
