"""Time and frequency domain figures of the precession and the power: ``precession``
(Fig. 9), ``response`` (Fig. 10) and ``low-frequency`` (Fig. 12)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from . import style
from ._compute import figure_config, runs, spectrum, zoom_window

HEADLINE = {"wave.omega": 4.76, "pto.damping": 0.3}  # Fig. 9
FIG10 = {"wave.omega": 2 * np.pi * 0.7, "pto.damping": 0.2}  # 0.7 Hz, B_g 0.2 N m s
FIG10_RPM = (15000.0, 30000.0)  # linear (blue) and nonlinear (red)
FIG12 = {"wave.omega": 2 * np.pi * 0.16, "flywheel.spin_rpm": 35000.0}  # 0.16 Hz


def _finish(ax, title):
    ax.set_title(title, loc="left")


def precession(config=None, overrides=None, *, spins=None, phase_spins=(20000.0, 30000.0,
                                                                          40000.0)):
    """The precession over spin rates at ω = 4.76 rad/s, B_g = 0.3 N m s (unless
    overridden). Returns a matplotlib Figure.

    (a) phase plots β [deg] against β̇ [rad/s] over the statistics window for
    ``phase_spins`` [rpm]; (b) the amplitude spectrum of β over the window [deg] for every
    spin of ``spins`` (default 5 000 to 40 000 rpm), frequency against spin.
    """
    cfg = figure_config(config, overrides, HEADLINE)
    spins = np.asarray(spins if spins is not None else np.arange(5000.0, 40001.0, 2500.0))
    all_spins = np.unique(np.concatenate([spins, np.asarray(phase_spins, dtype=float)]))
    res = runs(cfg, {"flywheel.spin_rpm": all_spins})
    t, t0 = res["t"], cfg.simulation.average_from
    w = t >= t0
    freq, amp = spectrum(t, np.degrees(res["precession"]), t0)
    fig, axes = style.figure(1, 2, width=10.0, height=4.0)
    ax = axes[0, 0]
    for j, rpm in enumerate(phase_spins):
        i = int(np.flatnonzero(all_spins == rpm)[0])
        ax.plot(np.degrees(res["precession"][i, w]), res["precession_rate"][i, w],
                color=style.COLORS[j], ls=style.LINESTYLES[j], lw=0.8, label=f"{rpm:g} rpm")
    for y in (0, 90, 180):
        ax.axvline(y, color="0.6", lw=0.6, ls=":")
    ax.set(xlabel=style.label("precession"), ylabel=style.label("precession_rate"))
    _finish(ax, f"(a) phase plots (t ≥ {t0:g} s)")
    style.legend(ax)
    ax = axes[0, 1]
    keep = freq <= 4 * cfg.wave.omega
    rows = np.isin(all_spins, spins)
    data = amp[rows][:, keep]
    positive = data[data > 0]
    lo = max(positive.min(), positive.max() * 1e-4) if positive.size else 1e-6
    import matplotlib.colors as mcolors

    from .maps import draw_cells

    mesh = draw_cells(ax, freq[keep], all_spins[rows], data, cmap=style.RATIO_CMAP,
                      norm=mcolors.LogNorm(vmin=lo, vmax=max(lo * 10, data.max())))
    for h in (1, 3):  # short ticks at the top, so the marks hide no data
        ax.axvline(h * cfg.wave.omega, ymin=0.94, color="w", lw=1.5)
    style.colorbar(fig, mesh, ax=ax, label="precession amplitude [deg]")
    ax.set(xlabel=style.label("frequency"), ylabel=style.label("flywheel.spin_rpm"))
    ax.grid(False)
    _finish(ax, "(b) frequency content (ticks: ω, 3ω)")
    fig.suptitle(f"Precession over spin rates, ω = {cfg.wave.omega:g} rad/s, B_g = "
                 f"{cfg.pto.damping:g} N m s ({style.coupling_name(cfg.simulation.coupling)})")
    style.clear_legends(fig)
    fig.gyrowave_data = dict(spins=all_spins, precession=res["precession"], freq=freq,
                             amplitude=amp)
    return fig


def _as_runs(items) -> dict[str, dict]:
    """Label -> dict(t, precession, power, summary, config) from run files, RunResults or
    Datasets of :func:`gyrowave.open_run`."""
    from ..api import open_run
    from ..config import config_from_toml

    if isinstance(items, Mapping):
        pairs = list(items.items())
    else:
        pairs = [(None, x) for x in (items if isinstance(items, Sequence)
                                     and not isinstance(items, str) else [items])]
    out = {}
    for label, item in pairs:
        if isinstance(item, str | Path):
            item = open_run(item)
        if hasattr(item, "series"):  # RunResult
            d = dict(t=item.t, precession=item.precession, power=item.power,
                     summary=dict(item.summary), config=item.config)
        else:  # xarray Dataset
            d = dict(t=item["t"].values, precession=item["precession"].values,
                     power=item["power"].values, summary=dict(item.attrs),
                     config=config_from_toml(item.attrs["config"]))
        c = d["config"]
        label = label or (f"{c.flywheel.spin_rpm:g} rpm, B_g {c.pto.damping:g}, "
                          f"{style.coupling_name(c.simulation.coupling)}")
        out[label] = d
    return out


def response(runs_in=None, config=None, overrides=None, *, periods: float = 4.0):
    """Precession and instantaneous power of one or more runs in the time domain (a zoom on
    the last ``periods`` wave periods, so the waveform can be seen) and the frequency
    domain (amplitude spectra over the statistics window). Returns a matplotlib Figure.

    ``runs_in``: run file paths, :class:`RunResult` objects or :func:`gyrowave.open_run`
    Datasets (a list, or a mapping label -> run). None computes Fig. 10's pair: ω = 0.7 Hz,
    B_g = 0.2 N m s, 15 000 rpm (linear) and 30 000 rpm (nonlinear).

    Each run has its own row of time plots, so no trace hides another; the spectra share
    the bottom row (distinct colours and line styles).
    """
    if runs_in is None:
        cfg = figure_config(config, overrides, FIG10)
        res = runs(cfg, {"flywheel.spin_rpm": np.array(FIG10_RPM)})
        from ..solvers.solve import METRICS

        runs_in = {}
        for i, rpm in enumerate(FIG10_RPM):
            c = cfg.replace(**{"flywheel.spin_rpm": rpm})
            runs_in[f"{rpm:g} rpm" + (" (linear)" if i == 0 else " (nonlinear)")] = dict(
                t=res["t"], precession=res["precession"][i], power=res["power"][i],
                summary={k: float(res[k][i]) for k in METRICS}, config=c)
        data = runs_in
    else:
        data = _as_runs(runs_in)
    n = len(data)
    fig, axes = style.figure(n + 1, 2, width=9.5, height=2.1 * (n + 1) + 0.4)
    spec_p, spec_w = axes[n, 0], axes[n, 1]
    for j, (label, d) in enumerate(data.items()):
        c, t = d["config"], np.asarray(d["t"])
        color, ls = style.COLORS[j % len(style.COLORS)], style.LINESTYLES[j % 4]
        z = zoom_window(t, c.wave.omega, periods)
        ax_b, ax_p = axes[j, 0], axes[j, 1]
        ax_b.plot(t[z], np.degrees(d["precession"][z]), color=color, ls=ls)
        ax_b.axhline(90, color="0.6", lw=0.6, ls=":")
        ax_b.set(ylabel=style.label("precession"))
        ax_p.plot(t[z], d["power"][z], color=color, ls=ls)
        mean = d["summary"].get("mean_power", np.nan)
        bound = d["summary"].get("power_bound", np.nan)
        ax_p.axhline(mean, color="0.3", lw=0.8, ls="--", label=f"mean {mean:.3g} W")
        ax_p.set(ylabel=style.label("power"))
        style.legend(ax_p)
        _finish(ax_b, f"{label}: last {periods:g} periods")
        _finish(ax_p, f"mean {mean:.3g} W, absorption limit {bound:.3g} W")
        t0 = c.simulation.average_from
        f, a = spectrum(t, np.degrees(d["precession"]), t0)
        keep = f <= 4.5 * c.wave.omega
        spec_p.semilogy(f[keep], np.maximum(a[keep], 1e-9), color=color, ls=ls, lw=0.9,
                        label=label)
        f, a = spectrum(t, d["power"], t0)
        spec_w.semilogy(f[keep], np.maximum(a[keep], 1e-12), color=color, ls=ls, lw=0.9,
                        label=label)
    for ax in axes[n - 1]:
        ax.set_xlabel(style.label("t"))
    first = next(iter(data.values()))["config"]
    for ax, harmonics in ((spec_p, (1, 3)), (spec_w, (2, 4))):
        for h in harmonics:
            ax.axvline(h * first.wave.omega, color="0.5", lw=0.6, ls=":")
        ax.set_xlabel(style.label("frequency"))
    spec_p.set_ylabel("precession amplitude [deg]")
    spec_w.set_ylabel("power amplitude [W]")
    _finish(spec_p, "precession spectrum (dotted: ω, 3ω)")
    _finish(spec_w, "power spectrum (dotted: 2ω, 4ω)")
    style.legend(spec_p)
    fig.suptitle(f"Precession and PTO power, ω = {first.wave.omega:.3g} rad/s, "
                 f"a = {first.wave.amplitude:g} m")
    style.clear_legends(fig)
    fig.gyrowave_data = data
    return fig


def low_frequency(config=None, overrides=None, *, dampings=(1.0, 0.2),
                  spectrum_dampings=None, couplings=("conservative", "published"),
                  periods: float = 3.0):
    """Fig. 12's low-frequency cases (ω = 0.16 Hz, 35 000 rpm unless overridden) in each
    coupling reading. Returns a matplotlib Figure.

    One row per reading: the precession over the last ``periods`` wave periods for each of
    ``dampings`` [N m s] (Fig. 12a: B_g = 1, linear; 12b: B_g = 0.2, "nonlinear"), titled
    with the mean power, and (last column) the precession spectrum over
    ``spectrum_dampings`` (Fig. 12c), frequency against B_g.
    """
    import matplotlib.colors as mcolors

    from ..config import key_info
    from .maps import draw_cells

    accepted = key_info("simulation.coupling")["choices"]
    couplings = [c for c in couplings if c in accepted]
    base = figure_config(config, overrides, FIG12)
    sd = np.asarray(spectrum_dampings if spectrum_dampings is not None
                    else np.geomspace(0.1, 10.0, 9))
    lanes = np.unique(np.concatenate([sd, np.asarray(dampings, dtype=float)]))
    nd = len(dampings)
    fig, axes = style.figure(len(couplings), nd + 1, width=3.8 * (nd + 1),
                             height=2.6 * len(couplings) + 0.5)
    results = {}
    for r, coupling in enumerate(couplings):
        cfg = base.replace(**{"simulation.coupling": coupling})
        res = runs(cfg, {"pto.damping": lanes})
        results[coupling] = res
        t = res["t"]
        z = zoom_window(t, cfg.wave.omega, periods)
        color = style.COUPLING_COLORS.get(coupling, style.COLORS[r])
        for j, bg in enumerate(dampings):
            i = int(np.flatnonzero(lanes == bg)[0])
            ax = axes[r, j]
            ax.plot(t[z], np.degrees(res["precession"][i, z]), color=color)
            ax.axhline(90, color="0.6", lw=0.6, ls=":")
            _finish(ax, f"{style.coupling_name(coupling)}\nB_g = {bg:g} N m s: "
                        f"mean {res['mean_power'][i]:.3g} W")
            ax.set_ylabel(style.label("precession"))
            if r == len(couplings) - 1:
                ax.set_xlabel(style.label("t"))
        f, a = spectrum(t, np.degrees(res["precession"]), cfg.simulation.average_from)
        keep = f <= 6 * cfg.wave.omega
        rows = np.isin(lanes, sd)
        data = a[rows][:, keep]
        pos = data[data > 0]
        lo = max(pos.min(), pos.max() * 1e-4) if pos.size else 1e-6
        ax = axes[r, nd]
        mesh = draw_cells(ax, f[keep], lanes[rows], data, cmap=style.RATIO_CMAP, yspacing="log",
                          norm=mcolors.LogNorm(vmin=lo, vmax=max(lo * 10, data.max())))
        ax.set_ylabel(style.label("pto.damping"))
        style.colorbar(fig, mesh, ax=ax, label="β amplitude [deg]")
        _finish(ax, "precession spectrum")
        if r == len(couplings) - 1:
            ax.set_xlabel(style.label("frequency"))
    fig.suptitle(f"Low frequency: ω = {base.wave.omega:.3g} rad/s, "
                 f"{base.flywheel.spin_rpm:g} rpm, a = {base.wave.amplitude:g} m")
    fig.gyrowave_data = dict(dampings=lanes, results=results)
    return fig
