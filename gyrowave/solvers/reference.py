"""An independent reference solver: the same equations written again in plain Python and
integrated with SciPy at tight tolerance.

It shares no code with the JAX path (no vector field, no statistics), so agreement between
the two is evidence for both. Slow by design (scalar Python); use it on a few cells.

It covers the three readings of eq. 9 (the literal one in its first-order form when
J = I_g - I_zz = 0, docs/theory.md section 3.4) and the free-roll model (section 3.5), and
integrates the rms metrics (roll reaction moment, spin-drive power) as exact quadratures
rather than sampling them, so it also measures the sampling error of the JAX path.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp


def _coeffs(mp) -> dict:
    names = ("inertia", "damping", "restoring", "excitation", "phase", "omega", "ramp",
             "momentum", "gimbal_inertia", "pto_damping", "restoring_coefficient",
             "coupling_sign", "roll_inertia", "roll_damping", "roll_restoring")
    c = {n: float(getattr(mp, n)) for n in names}
    c["law"] = mp.restoring_law
    c["first_order"] = bool(mp.first_order)
    c["roll"] = bool(mp.roll)
    return c


def _equations(c: dict):
    # The model's equations, written again for one cell's coefficients ``c``
    # (:func:`_coeffs`): (motion, rhs, jac, potential) of the state phi, dphi, beta, dbeta,
    # W, D, E_pto, Q, Sroll, Sdrive[, theta, dtheta] (dbeta is unused, held 0, in the
    # first-order form).
    M, B, C, F, ph, w, ramp = (c[k] for k in ("inertia", "damping", "restoring",
                                               "excitation", "phase", "omega", "ramp"))
    h, J, Bg, cg, s, law = (c[k] for k in ("momentum", "gimbal_inertia", "pto_damping",
                                           "restoring_coefficient", "coupling_sign", "law"))
    R, B44, C44 = c["roll_inertia"], c["roll_damping"], c["roll_restoring"]
    first, roll = c["first_order"], c["roll"]
    half_pi = math.pi / 2

    def torque(beta):
        if law == "sine":
            return cg * math.sin(beta - half_pi)
        if law == "linear":
            return cg * (beta - half_pi)
        return 0.0

    def dtorque(beta):
        if law == "sine":
            return cg * math.cos(beta - half_pi)
        if law == "linear":
            return cg
        return 0.0

    def potential(beta):
        if law == "sine":
            return cg * (1.0 - math.cos(beta - half_pi))
        if law == "linear":
            return 0.5 * cg * (beta - half_pi) ** 2
        return 0.0

    def moment(t):
        r = min(t / ramp, 1.0) if ramp > 0 else 1.0
        return r * F * math.cos(w * t + ph)

    def motion(t, y):
        phi, dphi, beta = y[0], y[1], y[2]
        th, dth = (y[10], y[11]) if roll else (0.0, 0.0)
        sb, cb = math.sin(beta), math.cos(beta)
        drive = s * h * sb * dphi + (h * cb * dth if roll else 0.0)
        if first:
            dbeta = (drive - torque(beta)) / Bg
            ddbeta = 0.0
        else:
            dbeta = y[3]
            ddbeta = (drive - Bg * dbeta - torque(beta)) / J
        m = moment(t)
        ddphi = (m - B * dphi - C * phi + h * sb * dbeta) / M
        ddth = (-h * dbeta * cb - B44 * dth - C44 * th) / R if roll else 0.0
        return dphi, ddphi, dbeta, ddbeta, th, dth, ddth, m, sb, cb

    def rhs(t, y):
        dphi, ddphi, dbeta, ddbeta, th, dth, ddth, m, sb, cb = motion(t, y)
        p = Bg * dbeta * dbeta
        roll_m = h * dbeta * cb
        drive_p = h * (ddphi * cb - dphi * dbeta * sb + ddth * sb + dth * dbeta * cb)
        out = [dphi, ddphi, dbeta, ddbeta, m * dphi, B * dphi * dphi + B44 * dth * dth,
               p, p * p, roll_m * roll_m, drive_p * drive_p]
        if roll:
            out += [dth, ddth]
        return out

    def jac(t, y):  # the 1-DOF second-order model only (its first 8 rows; the rest by FD)
        dphi, beta, dbeta = y[1], y[2], y[3]
        m = moment(t)
        sb, cb = math.sin(beta), math.cos(beta)
        p = Bg * dbeta * dbeta
        jm = np.zeros((10, 10))
        jm[0, 1] = 1.0
        jm[1, 0], jm[1, 1], jm[1, 2], jm[1, 3] = -C / M, -B / M, h * cb * dbeta / M, h * sb / M
        jm[2, 3] = 1.0
        jm[3, 1] = s * h * sb / J
        jm[3, 2] = (s * h * cb * dphi - dtorque(beta)) / J
        jm[3, 3] = -Bg / J
        jm[4, 1] = m
        jm[5, 1] = 2 * B * dphi
        jm[6, 3] = 2 * Bg * dbeta
        jm[7, 3] = 2 * p * 2 * Bg * dbeta
        return jm

    return motion, rhs, jac, potential


def _whole_periods(duration: float, average_from: float, omega: float):
    # the window (t_w, t_m, m): the largest even number 2m of wave periods after
    # average_from, halves of m periods; [average_from, duration] and its middle if m = 0
    period = 2 * math.pi / omega
    m_half = int((duration - average_from) // (2 * period))
    if m_half >= 1:
        return duration - 2 * m_half * period, duration - m_half * period, m_half
    return average_from, 0.5 * (average_from + duration), 0


def _steady_start(c: dict, y0: list) -> None:
    # y0 set to the linear steady state at t = 0 (its own 2x2 solve)
    M, B, C, F, ph, om = (c[k] for k in ("inertia", "damping", "restoring", "excitation",
                                          "phase", "omega"))
    h, J, Bg, s = (c[k] for k in ("momentum", "gimbal_inertia", "pto_damping",
                                  "coupling_sign"))
    k = c["restoring_coefficient"] if c["law"] != "none" else 0.0
    a = np.array([[C - om**2 * M + 1j * om * B, -1j * om * h],
                  [-1j * om * s * h, k - om**2 * J + 1j * om * Bg]])
    amp = np.linalg.solve(a, np.array([F * np.exp(1j * ph), 0.0]))
    y0[0], y0[1] = amp[0].real, -om * amp[0].imag
    y0[2] = math.pi / 2 + amp[1].real
    if not c["first_order"]:
        y0[3] = -om * amp[1].imag


def reference_solve(mp, duration: float, dt: float, average_from: float, *,
                    method: str = "DOP853", rtol: float = 1e-11, atol: float = 1e-12,
                    start: str = "rest") -> dict:
    """Integrate with ``scipy.integrate.solve_ivp`` and return the same window statistics
    as :func:`gyrowave.solvers.solve.statistics` (mean/rms power via quadrature, energy residual,
    roll moment and drive power rms via quadrature, transient share).

    ``method`` "Radau" (implicit, with the exact Jacobian for the 1-DOF second-order
    model, finite differences otherwise) suits the stiff high-damping cells; "DOP853" the
    rest. The returned ``ys`` hold (phi, phi_dot, beta, beta_dot[, theta, theta_dot]) at
    the output times (beta_dot computed from the precession equation in the first-order
    form).

    The window is the whole-period one of docs/theory.md section 4 (written again here:
    the largest even number 2m of wave periods after ``average_from``, halves of m
    periods), its ends solved for exactly (``t_eval`` holds them); also returned:
    ``power_drift`` [W], ``power_drift_share`` [-], ``window_periods``, ``t_w`` [s].
    ``start`` 'steady': from the linear steady state (its own 2x2 solve), no ramp.
    """
    c = _coeffs(mp)
    first, roll = c["first_order"], c["roll"]
    if first and c["gimbal_inertia"] != 0:
        raise ValueError("first-order precession needs J = 0")
    motion, rhs, jac, potential = _equations(c)
    n = int(round(duration / dt)) + 1
    grid = np.linspace(0.0, duration, n)
    t_w, t_m, m_half = _whole_periods(duration, average_from, c["omega"])
    ts = np.unique(np.concatenate([grid, [t_w, t_m]]))
    y0 = [0.0, 0.0, math.pi / 2] + [0.0] * 7 + ([0.0, 0.0] if roll else [])
    if start == "steady":
        c["ramp"] = 0.0
        motion, rhs, jac, potential = _equations(c)
        _steady_start(c, y0)
    # The quadratures of the roll moment and drive power do not feed back, so leaving their
    # rows out of the Jacobian only slows the Newton iteration on them.
    implicit = method in ("Radau", "BDF", "LSODA")
    kw = dict(jac=jac) if implicit and not (first or roll) else {}
    sol = solve_ivp(rhs, (0.0, duration), y0, method=method, t_eval=ts, rtol=rtol,
                    atol=atol, **kw)
    if not sol.success:
        raise RuntimeError(f"reference solve failed: {sol.message}")
    y = sol.y.T
    rates = np.array([motion(t, row)[2] for t, row in zip(ts, y)])
    i0 = int(np.argmin(np.abs(ts - t_w)))
    i_mid = int(np.argmin(np.abs(ts - t_m)))
    span = ts[-1] - ts[i0]
    d = y[-1] - y[i0]

    def energy(i):
        row = y[i]
        e = (0.5 * c["inertia"] * row[1] ** 2 + 0.5 * c["restoring"] * row[0] ** 2
             + potential(row[2]))
        if not first:
            e += 0.5 * c["gimbal_inertia"] * rates[i] ** 2
        if roll:
            e += 0.5 * c["roll_inertia"] * row[11] ** 2 + 0.5 * c["roll_restoring"] * row[10] ** 2
        return e

    delta_e = energy(len(ts) - 1) - energy(i0)
    imbalance = delta_e - d[4] + d[5] + d[6]
    states = np.column_stack([y[:, 0], y[:, 1], y[:, 2], rates]
                             + ([y[:, 10], y[:, 11]] if roll else []))
    on_grid = np.isin(ts, grid)
    win = rates[i0:][on_grid[i0:]]
    drift = ((y[-1, 6] - y[i_mid, 6]) / (ts[-1] - ts[i_mid])
             - (y[i_mid, 6] - y[i0, 6]) / (ts[i_mid] - ts[i0]))
    states = states[on_grid]
    return dict(ts=ts[on_grid], ys=states, mean_power=d[6] / span,
                rms_power=math.sqrt(d[7] / span), t_w=ts[i0],
                power_drift=drift, power_drift_share=drift * span / d[6] if d[6] > 0
                else float("nan"), window_periods=2 * m_half if m_half >= 1 else 0,
                peak_power=float(np.max(c["pto_damping"] * win ** 2)),
                energy_residual=imbalance / (d[5] + d[6]),
                roll_moment_rms=math.sqrt(d[8] / span),
                drive_power_rms=math.sqrt(d[9] / span),
                transient_share=delta_e / d[6] if d[6] > 0 else float("nan"),
                nfev=sol.nfev)
