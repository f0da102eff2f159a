"""Closed-form oracles for the pitch equation without the gyroscope (paper eqs. 12-13).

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
