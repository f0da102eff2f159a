"""``convergence``: mean power against step, solver and tolerance, and the divergence of a
nonlinear case (the paper's Fig. 8)."""

from __future__ import annotations

import numpy as np

from . import style
from ._compute import figure_config, runs

OMEGA = 2 * np.pi * 0.7  # Fig. 8: 0.7 Hz [rad/s]
LINEAR_RPM, NONLINEAR_RPM = 10000.0, 30000.0  # Fig. 8(a-c) and 8(d)


def convergence(config=None, overrides=None, *, substeps=(2, 3, 6, 12, 24),
                solvers=("exprk4", "tsit5", "dopri8"), rtols=(1e-4, 1e-6, 1e-8, 1e-10)):
    """Mean power of a linear case (10 000 rpm) and a nonlinear one (30 000 rpm) at
    ω = 0.7 Hz, B_g from the config, against: (a) the exprk4 step h = dt / substeps,
    (b) the integrator, (c) the adaptive tolerance (tsit5, atol = rtol / 10); (d) the
    difference [deg] between the 30 000 rpm precession under exprk4 and under the tightest
    tsit5, in the config's reading and in the published one: the paper reports that its
    nonlinear cases drift apart under any change of settings (Fig. 8d); this panel shows
    whether they do here. Returns a Figure.

    The config's wave.omega and spin are replaced by Fig. 8's unless given in
    ``overrides``.
    """
    cfg = figure_config(config, overrides, {"wave.omega": OMEGA})
    spins = {"flywheel.spin_rpm": np.array([LINEAR_RPM, NONLINEAR_RPM])}
    by_step = {n: runs(cfg.replace(**{"simulation.solver": "exprk4",
                                      "simulation.substeps": int(n)}), spins)
               for n in substeps}
    by_solver = {}
    for name in solvers:
        if name == "exprk4":
            by_solver[name] = by_step.get(3) or runs(cfg.replace(**{"simulation.solver":
                                                                    "exprk4"}), spins)
        else:
            by_solver[name] = runs(cfg.replace(**{"simulation.solver": name}), spins)
    by_rtol = {r: runs(cfg.replace(**{"simulation.solver": "tsit5", "simulation.rtol": r,
                                      "simulation.atol": r / 10}), spins) for r in rtols}

    fig, axes = style.figure(2, 2, width=9.0, height=6.2)
    dt = cfg.simulation.dt
    ref = by_rtol[min(rtols)]["mean_power"]  # the reference: tsit5 at the tightest rtol

    def dev(p, j):
        return max(abs(p[j] / ref[j] - 1.0), 1e-16)

    for j, (rpm, marker) in enumerate(((LINEAR_RPM, "o"), (NONLINEAR_RPM, "s"))):
        kw = dict(marker=marker, ms=4, color=style.COLORS[j], ls=style.LINESTYLES[j],
                  label=f"{rpm:g} rpm (reference {ref[j]:.4g} W)")
        axes[0, 0].loglog([dt / n for n in substeps],
                          [dev(by_step[n]["mean_power"], j) for n in substeps], **kw)
        axes[0, 1].semilogy(range(len(solvers)),
                            [dev(by_solver[s]["mean_power"], j) for s in solvers], **kw)
        axes[1, 0].loglog(rtols, [dev(by_rtol[r]["mean_power"], j) for r in rtols], **kw)
    ylabel = "|mean power / reference − 1| [-]"
    style.scale_axis(axes[0, 0], "x", [dt / n for n in substeps], "log")  # ticks at the steps
    style.scale_axis(axes[1, 0], "x", rtols, "log")
    axes[0, 0].set(xlabel="exprk4 step h = dt / substeps [s]", ylabel=ylabel,
                   title="(a) step")
    axes[0, 1].set_xticks(range(len(solvers)), solvers)
    axes[0, 1].set(xlabel="integrator (adaptive ones at the config's rtol)", ylabel=ylabel,
                   title="(b) integrator")
    axes[1, 0].set(xlabel="tsit5 relative tolerance rtol [-]", ylabel=ylabel,
                   title="(c) tolerance")
    style.legend(axes[0, 0])
    ax = axes[1, 1]
    finest = by_rtol[min(rtols)]
    t = finest["t"]
    d = np.abs(np.degrees(by_solver.get("exprk4", by_step[max(substeps)])["precession"][1]
                          - finest["precession"][1]))
    name = style.coupling_name(cfg.simulation.coupling)
    ax.semilogy(t, np.maximum(d, 1e-12), color=style.COLORS[0],
                label=f"{name} (max {d.max():.1e}°)")
    diffs = {cfg.simulation.coupling: float(d.max())}
    pub = cfg.replace(**{"simulation.coupling": "published", "simulation.substeps": 0})
    one = {"flywheel.spin_rpm": np.array([NONLINEAR_RPM])}
    a = runs(pub.replace(**{"simulation.solver": "exprk4"}), one)
    b = runs(pub.replace(**{"simulation.solver": "tsit5", "simulation.rtol": min(rtols),
                            "simulation.atol": min(rtols) / 10}), one)
    dp = np.abs(np.degrees(a["precession"][0] - b["precession"][0]))
    diffs["published"] = float(dp.max())
    ax.semilogy(t, np.maximum(dp, 1e-12), color=style.COLORS[1], ls="--",
                label=f"{style.coupling_name('published')} (max {dp.max():.1e}°)")
    ax.set(xlabel=style.label("t"), ylabel="precession difference [deg]",
           title=f"(d) exprk4 − tsit5 {min(rtols):g} at {NONLINEAR_RPM:g} rpm")
    style.legend(ax)
    for a in axes.flat:
        a.set_title(a.get_title(), loc="left")
        a.set_title("")
    fig.suptitle(f"Numerical convergence at ω = {cfg.wave.omega:.3g} rad/s, "
                 f"B_g = {cfg.pto.damping:g} N m s ({cfg.simulation.coupling})")
    style.clear_legends(fig)
    fig.gyrowave_data = dict(by_step={n: r["mean_power"] for n, r in by_step.items()},
                             by_solver={s: r["mean_power"] for s, r in by_solver.items()},
                             by_rtol={r: v["mean_power"] for r, v in by_rtol.items()},
                             divergence_deg=diffs)
    return fig
