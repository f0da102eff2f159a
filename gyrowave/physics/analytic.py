"""Closed-form oracles: the pitch equation without the gyroscope (paper eqs. 12-13), and
the linear gyroscopic absorber (:func:`gyro_linear_response`, :func:`impedance_match`).

With the flywheel at rest (h = 0) the pitch equation is linear with constant coefficients:

    M phi'' + B phi' + C phi = r(t) F cos(omega t + Phi),   r(t) = min(t / T, 1)

:func:`steady_state` is the paper's eq. 13, the particular solution once r = 1.
:func:`ramped_response` is the exact solution from rest with the linear ramp: particular
solutions of the ramp and of the steady forcing plus the homogeneous solution (roots of
M s^2 + B s + C) matched to the state at t = 0 and t = T. It includes the transient, which
never decays where B is tiny (near the pitch natural frequency sqrt(C / M) in this table).
Units: SI (rad, s, kg m^2, N m s, N m/rad, N m).
"""

from __future__ import annotations

import numpy as np


def steady_state(t, M, B, C, F, omega, phase=0.0):
    """phi(t) = A_p cos(omega t) + B_p sin(omega t) (eq. 13, phase folded in) [rad]."""
    z = F * np.exp(1j * phase) / (C - M * omega**2 + 1j * B * omega)
    return np.real(z * np.exp(1j * omega * np.asarray(t)))


def _homogeneous(tau, x0, v0, M, B, C):
    disc = np.sqrt(complex(B * B - 4.0 * M * C))
    l1, l2 = (-B + disc) / (2 * M), (-B - disc) / (2 * M)
    c1 = (v0 - l2 * x0) / (l1 - l2)
    c2 = x0 - c1
    x = c1 * np.exp(l1 * tau) + c2 * np.exp(l2 * tau)
    v = c1 * l1 * np.exp(l1 * tau) + c2 * l2 * np.exp(l2 * tau)
    return np.real(x), np.real(v)


def ramped_response(t, M, B, C, F, omega, phase, ramp):
    """Exact phi(t) [rad] from rest (phi = phi' = 0 at t = 0) under the ramped forcing.

    For t < T the forcing is Re(F^ t/T e^{st}) with s = i omega and F^ = F e^{i phase};
    its particular solution is Re((a t + b) e^{st}) with a = F^ / (T p(s)),
    b = -p'(s) a / p(s), p(s) = M s^2 + B s + C. For t >= T it is Re(F^ / p(s) e^{st}).
    """
    t = np.asarray(t, dtype=float)
    s = 1j * omega
    p, dp = M * s * s + B * s + C, 2 * M * s + B
    fhat = F * np.exp(1j * phase)
    out = np.empty_like(t)
    if ramp > 0:
        a = fhat / (ramp * p)
        b = -dp * a / p

        def part1(tt):
            e = np.exp(s * tt)
            return np.real((a * tt + b) * e), np.real((a + s * (a * tt + b)) * e)

        x0, v0 = part1(0.0)
        early = t < ramp
        xp, _ = part1(t[early])
        xh, _ = _homogeneous(t[early], -x0, -v0, M, B, C)
        out[early] = xp + xh
        xT_p, vT_p = part1(ramp)
        xT_h, vT_h = _homogeneous(ramp, -x0, -v0, M, B, C)
        xT, vT, t_switch = xT_p + xT_h, vT_p + vT_h, ramp
    else:
        xT, vT, t_switch, early = 0.0, 0.0, 0.0, np.zeros(t.shape, bool)
    c = fhat / p
    late = ~early
    xs = np.real(c * np.exp(s * t[late]))
    xs_T, vs_T = np.real(c * np.exp(s * t_switch)), np.real(s * c * np.exp(s * t_switch))
    xh, _ = _homogeneous(t[late] - t_switch, xT - xs_T, vT - vs_T, M, B, C)
    out[late] = xs + xh
    return out


def r_squared(observed, predicted) -> float:
    """Coefficient of determination of ``predicted`` as a model of ``observed`` [-]."""
    observed, predicted = np.asarray(observed), np.asarray(predicted)
    ss_res = np.sum((observed - predicted) ** 2)
    ss_tot = np.sum((observed - np.mean(observed)) ** 2)
    return float(1.0 - ss_res / ss_tot)


# ---- the linear gyroscopic absorber (docs/theory.md section 5, "How small small waves are")
# sin(beta) ~ 1 and C_g ~ K (beta - pi/2) about upright: the pitch impedance
# Z_i = B55 + i (omega M - C55 / omega) [N m s], the gimbal's Z_g = B_g + i (omega J -
# K / omega) [N m s], the gyroscope a transformer of ratio h: the gimbal loads the pitch
# with h^2 / Z_g, so phi_dot = F5 / (Z_i + h^2 / Z_g) and beta_dot = h phi_dot / Z_g.


def gyro_linear_response(omega, m, c55, b55, f5, j, k, h, b_g):
    """The linear steady state of the gyroscopic absorber, numpy arrays broadcast.

    ``omega`` [rad/s], ``m`` = I55 + A55 [kg m^2], ``c55`` [N m/rad], ``b55`` [N m s],
    ``f5`` the excitation amplitude [N m], ``j`` = I_g + I_zz [kg m^2], ``k`` the PTO
    spring [N m/rad], ``h`` = I_yy psi_dot [N m s], ``b_g`` [N m s]. Returns a dict: mean
    PTO power ``power`` = B_g |beta_dot|^2 / 2 [W], ``precession`` |beta_dot| / omega and
    ``pitch`` |phi_dot| / omega amplitudes [rad], and ``limit`` |F5|^2 / (8 B55) [W].
    """
    omega = np.asarray(omega, dtype=float)
    zi = b55 + 1j * (omega * m - c55 / omega)
    zg = b_g + 1j * (omega * j - k / omega)
    phi_dot = f5 / (zi + h * h / zg)
    beta_dot = h * phi_dot / zg
    return {"power": 0.5 * b_g * np.abs(beta_dot) ** 2, "precession": np.abs(beta_dot) / omega,
            "pitch": np.abs(phi_dot) / omega, "limit": f5 * f5 / (8.0 * b55)}


def impedance_match(omega, m, c55, b55, j, k):
    """(h [N m s], B_g [N m s]) at which the linear absorber takes the absorption limit:
    h^2 / Z_g = conj(Z_i), i.e. h^2 = |Z_i|^2 (omega J - K / omega) / Im Z_i and B_g =
    h^2 B55 / |Z_i|^2 (arguments as :func:`gyro_linear_response`). NaN where no spin
    matches (Im Z_i <= 0, below the pitch resonance, or K >= omega^2 J)."""
    zi = b55 + 1j * (np.asarray(omega, dtype=float) * m - c55 / omega)
    h2 = np.abs(zi) ** 2 * (omega * j - k / omega) / zi.imag
    h2 = np.where((zi.imag > 0) & (h2 > 0), h2, np.nan)
    return np.sqrt(h2), h2 * b55 / np.abs(zi) ** 2
