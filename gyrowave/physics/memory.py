"""Radiation with memory: the arithmetic of the memory states (simulation.radiation =
'state-space'; docs/theory.md section 12), for :mod:`gyrowave.physics.model`.

The n memory states x obey ``x' = A x + b phi_dot`` and give the pitch radiation moment
``c . x`` [N m] (``A, b, c``: ``radiation_a``, ``radiation_b``, ``radiation_c`` of a
:class:`~gyrowave.physics.model.ModelParams`, the table's balanced state-space fit,
:class:`~gyrowave.hydro.table.RadiationMemory`); their transfer function is
``K(jw) = c (jw I - A)^-1 b = B_fit(w) + jw (A_fit(w) - A_inf)`` [N m s]. Each function
takes the parameters ``p`` (their ``radiation_*`` fields and static ``radiation_order``).
"""

from __future__ import annotations

import jax.numpy as jnp


def memory_terms(y, p, phi_dot, start: int):
    """The radiation moment c . x [N m] and the memory states' rates A x + b phi_dot (a
    list, one per state) of the state ``y`` (1-D) whose memory states begin at slot
    ``start``, at pitch rate ``phi_dot`` [rad/s].

    The products are written out over the (static, small) order: elementwise arithmetic
    that XLA fuses with the rest of the step (a batched matrix product does not fuse and
    made a cell 5x as costly), and only within the diagonal blocks of A
    (``p.radiation_blocks``, static: the fit's real modal form, 2 x 2 per pole pair), so
    that A x costs 2n products, not n^2."""
    n = p.radiation_order
    x = [y[start + j] for j in range(n)]
    a, b, c = p.radiation_a, p.radiation_b, p.radiation_c
    force = c[0] * x[0]
    for j in range(1, n):
        force = force + c[j] * x[j]
    rates = [b[i] * phi_dot for i in range(n)]
    for lo, hi in _blocks(p):  # a x, within a's diagonal blocks (zero outside them)
        for j in range(lo, hi):
            for i in range(lo, hi):
                rates[i] = rates[i] + a[i, j] * x[j]
    return force, rates


def _blocks(p):
    """(first, end) of each diagonal block of ``p.radiation_a`` (static): its
    ``radiation_blocks`` (the fit's modal form), or one block of the whole order (dense)."""
    sizes = p.radiation_blocks or (p.radiation_order,)
    ends = [sum(sizes[:i + 1]) for i in range(len(sizes))]
    return list(zip([0, *ends[:-1]], ends))


def radiation_transfer(p, omega, xp=jnp):
    """The memory's transfer function K(j omega) = c (j omega I - A)^-1 b [N m s] (complex)
    at ``omega`` [rad/s] (any shape; xp numpy or jax.numpy): B_fit(omega) + j omega
    (A_fit(omega) - A_inf). Needs ``p.radiation_order`` > 0."""
    n = p.radiation_order
    w = xp.asarray(omega, dtype=complex)[..., None, None]
    mat = 1j * w * xp.eye(n, dtype=complex) - xp.asarray(p.radiation_a, dtype=complex)
    rhs = xp.broadcast_to(xp.asarray(p.radiation_b, dtype=complex)[:, None],
                          mat.shape[:-1] + (1,))
    x = xp.linalg.solve(mat, rhs)[..., 0]
    return xp.sum(xp.asarray(p.radiation_c, dtype=complex) * x, axis=-1)


def memory_steady_amplitudes(p, phi):
    """The memory states' complex amplitudes X = (i w I - A)^-1 b i w Phi in the linear
    steady state at ``p.omega`` [rad/s] of pitch amplitude ``phi`` [rad] (complex; x =
    Re(X e^{i w t}))."""
    n = p.radiation_order
    w = jnp.asarray(p.omega, complex)
    mat = 1j * w * jnp.eye(n, dtype=complex) - jnp.asarray(p.radiation_a, complex)
    return jnp.linalg.solve(mat, jnp.asarray(p.radiation_b, complex) * (1j * w * phi))
