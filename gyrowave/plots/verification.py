"""``verification``: the numerical pitch without gyroscope against the exact solution
(the paper's Fig. 7)."""

from __future__ import annotations

import numpy as np

from . import style
from ._compute import as_config, runs

EXAMPLE_OMEGA = 2 * np.pi * 0.6  # Fig. 7(a): 0.6 Hz [rad/s]


def _coefficients(cfg, omegas, table):
    """M, B, C, F, Φ of the pitch equation at each ω (numpy, SI), interpolated as the model
    interpolates them (:meth:`gyrowave.hydro.table.HydroTable.at`: the excitation as a
    complex value)."""
    import jax

    from ..physics.derived import pitch_inertia

    with jax.enable_x64(True):
        a55, b55, amp, ph = (np.asarray(v) for v in table.at(np.asarray(omegas, dtype=float)))
    return (pitch_inertia(cfg.auv, a55), b55, cfg.auv.pitch_restoring,
            cfg.wave.amplitude * amp, ph)


def verification(config=None, overrides=None, *, omegas=None, example_omega=EXAMPLE_OMEGA):
    """Flywheel at rest (spin 0): the integrated pitch against the exact ramped solution
    (:func:`gyrowave.physics.analytic.ramped_response`). Returns a matplotlib Figure.

    Panels: (a) a time history at ``example_omega`` [rad/s] (0.6 Hz as in the paper) with
    the steady-state solution of eq. 13; (b) the frequency response, pitch amplitude over
    the statistics window [deg] against the analytic |F / (C - M ω² + i B ω)|; (c) R² of
    the numerical series against the exact one at every ω (the paper's criterion).
    """
    from ..hydro.table import load_table
    from ..physics.analytic import r_squared, ramped_response, steady_state

    cfg = as_config(config, overrides).replace(**{"flywheel.spin_rpm": 0.0})
    table = load_table(cfg)
    lo, hi = table.omega_range
    if omegas is None:
        omegas = np.linspace(max(lo, 0.5), min(hi, 8.0), 24)
    omegas = np.unique(np.append(np.asarray(omegas, dtype=float), example_omega))
    res = runs(cfg, {"wave.omega": omegas})
    t, s = res["t"], cfg.simulation
    m, b, c, f, ph = _coefficients(cfg, omegas, table)
    exact = np.array([ramped_response(t, m[i], b[i], c, f[i], omegas[i], ph[i], s.ramp)
                      for i in range(len(omegas))])
    r2 = np.array([r_squared(res["pitch"][i], exact[i]) for i in range(len(omegas))])
    window = t >= s.average_from
    num_amp = np.degrees(0.5 * np.ptp(res["pitch"][:, window], axis=1))
    ana_amp = np.degrees(np.abs(f / (c - m * omegas**2 + 1j * b * omegas)))
    exact_amp = np.degrees(0.5 * np.ptp(exact[:, window], axis=1))  # transient included

    fig, axes = style.figure(1, 3, width=10.5, height=3.9)
    ax = axes[0, 0]
    k = int(np.argmin(np.abs(omegas - example_omega)))
    ax.plot(t, np.degrees(res["pitch"][k]), color=style.COLORS[0], label="numerical")
    ax.plot(t, np.degrees(exact[k]), color=style.COLORS[1], ls="--", label="exact (ramped)")
    ax.plot(t, np.degrees(steady_state(t, m[k], b[k], c, f[k], omegas[k], ph[k])),
            color="0.55", ls=":", lw=0.9, label="steady state (eq. 13)")
    ax.axvline(s.ramp, color="0.4", lw=0.7)
    ax.set_xlim(0, min(t[-1], s.ramp + 6 * 2 * np.pi / omegas[k]))
    ax.set(xlabel=style.label("t"), ylabel=style.label("pitch"))
    ax.set_title("(a) time history", loc="left")
    style.legend(ax, loc="upper left", title=f"ω = {omegas[k]:.3g} rad/s, ramp {s.ramp:g} s",
                 alignment="left")
    ax = axes[0, 1]
    ax.plot(omegas, num_amp, "o", ms=3.5, color=style.COLORS[0], label="numerical")
    ax.plot(omegas, exact_amp, "x", ms=5, color=style.COLORS[1],
            label="exact from rest (transient incl.)")
    ax.plot(omegas, ana_amp, "-", color="0.45", lw=0.9, label="steady |F/(C−Mω²+iBω)|")
    ax.set(xlabel=style.label("wave.omega"), ylabel="pitch amplitude [deg]")
    ax.set_title("(b) frequency response", loc="left")
    style.legend(ax)
    ax = axes[0, 2]
    ax.semilogy(omegas, np.maximum(1 - r2, 1e-16), "o-", ms=3.5, color=style.COLORS[2])
    ax.axhline(1e-4, color="0.4", ls="--", lw=0.8, label="R² = 0.9999 (paper's criterion)")
    ax.set(xlabel=style.label("wave.omega"), ylabel="1 − R², numerical vs exact [-]")
    ax.set_title(f"(c) 1 − R² (max {np.max(1 - r2):.1e})", loc="left")
    style.legend(ax, loc="upper left")
    fig.suptitle(f"Pitch without gyroscope: numerical ({res['settings'].solver}, "
                 f"dt = {s.dt:g} s, {s.duration:g} s) against the exact solution; "
                 f"amplitudes over t ≥ {s.average_from:g} s")
    style.clear_legends(fig)
    fig.gyrowave_data = dict(omegas=omegas, r2=r2, numerical_amplitude=num_amp,
                             analytic_amplitude=ana_amp, exact_amplitude=exact_amp)
    return fig
