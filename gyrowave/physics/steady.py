"""The linear steady state of a cell: pitch and precession (and the memory states) at the
wave's frequency, from the coupled equations linearised about beta = pi/2.

What the steady start (``simulation.start = "steady"``) starts from, what the edge's check
of a resonance reads, and the oracle of the regular-wave tests (docs/theory.md sections 3
and 12). Units: angles [rad], rates [rad/s], M [kg m^2], B [N m s].
"""

from __future__ import annotations

import jax.numpy as jnp

from .derived import pto_spring
from .memory import memory_steady_amplitudes, radiation_transfer
from .model import BETA_DOT, ModelParams, initial_state, memory_slots


def steady_radiation(p: ModelParams, xp=jnp):
    """(M [kg m^2], B [N m s]): the pitch inertia and radiation damping the linear steady
    state at ``p.omega`` sees: (I55 + A55, B55) of the table for the constant model, and
    (I55 + A_fit(omega), B_fit(omega)) of the fit for the state-space one (the memory's
    K(j omega) = B_fit + j omega (A_fit - A_inf),
    :func:`gyrowave.physics.memory.radiation_transfer`)."""
    if not p.radiation_order:
        return p.inertia, p.damping
    k = radiation_transfer(p, p.omega, xp)
    return p.inertia + xp.imag(k) / p.omega, xp.real(k)


def linear_steady_amplitudes(p: ModelParams):
    """Complex amplitudes (Phi [rad], X [rad]) of the linear steady state of pitch and
    precession at the cell's omega: phi = Re(Phi e^{i omega t}), beta - pi/2 =
    Re(X e^{i omega t}), from the coupled equations linearised about beta = pi/2 (small
    angles: sin beta = 1, the roll coupling h theta_dot cos beta dropped, the restoring
    law's spring C_g = c (beta - pi/2), c = 0 for 'none'), with the forcing at full
    amplitude (r = 1):

        (C55 - omega^2 M + i omega B55) Phi - i omega h X = F5 e^{i Phi5}
        - s i omega h Phi + (c - omega^2 J + i omega B_g) X = 0

    solved by Cramer's rule (a 2x2 complex system; J = 0 for the literal first-order
    form). Traceable; NaN where the system is singular. With radiation with memory, M and
    B55 are those of :func:`steady_radiation` (the fit's, at omega)."""

    def cx(x):  # strict promotion: the float -> complex cast standard promotion inserts
        return jnp.asarray(x, complex)

    w = p.omega
    c = pto_spring(p, jnp)
    if p.radiation_order:  # the memory's K(j omega): - omega^2 (A_fit - A_inf) + i omega B_fit
        a11 = (cx(p.restoring - w**2 * p.inertia)
               + 1j * cx(w) * radiation_transfer(p, w, jnp))
    else:
        a11 = cx(p.restoring - w**2 * p.inertia) + 1j * cx(w) * cx(p.damping)
    a12 = -1j * cx(w) * cx(p.momentum)
    a21 = -1j * cx(w) * cx(p.coupling_sign) * cx(p.momentum)
    a22 = cx(c - w**2 * p.gimbal_inertia) + 1j * cx(w) * cx(p.pto_damping)
    if p.loss.friction:  # the viscous part only: the Coulomb friction is not linear
        a22 = a22 + 1j * cx(w) * cx(p.loss.friction_viscous)
    det = a11 * a22 - a12 * a21
    f = cx(p.excitation) * jnp.exp(1j * cx(p.phase))
    det = jnp.where(det == 0, jnp.nan, det)
    return f * a22 / det, -a21 * f / det


def steady_start_state(p: ModelParams, dtype=None):
    """The state at t = 0 of the linear steady state (:func:`linear_steady_amplitudes`),
    quadratures zero (the steady start): phi = Re Phi, phi_dot =
    -omega Im Phi, beta = pi/2 + Re X, beta_dot = -omega Im X (held 0 in the first-order
    form, whose slot 3 is not integrated), theta = theta_dot = 0 with free roll (its
    forcing, h beta_dot cos beta, is second order in the angles), and the memory states
    at their steady amplitudes X = (i omega I - A)^-1 b i omega Phi (x = Re X) with
    radiation with memory."""
    phi, x = linear_steady_amplitudes(p)
    y = initial_state(p, dtype)
    y = y.at[0].set(jnp.real(phi)).at[1].set(-p.omega * jnp.imag(phi))
    y = y.at[2].add(jnp.real(x))
    if not p.first_order:
        y = y.at[BETA_DOT].set(-p.omega * jnp.imag(x))
    if p.radiation_order:
        mem = memory_steady_amplitudes(p, phi)
        y = y.at[memory_slots(p)].set(jnp.real(mem).astype(y.dtype))
    return y
