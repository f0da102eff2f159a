"""The general gyroscopic moment of a gimballed flywheel (paper eqs. 1-8).

The flywheel frame (X_f, Y_f, Z_f) precesses by beta about Z_f relative to the body frame;
the flywheel spins at psi_dot about Y_f and is restricted about X_f. The rate of change of
angular momentum in the body frame, including the body's own rotation, is (eq. 4)

    H_b_dot = (A I) w_dot + (A_dot I + Omega^x A I) w,

with A the rotation matrix of eq. 5, I = diag(I_xx, I_yy, I_zz) (eq. 6) and
w = [0, psi_dot, beta_dot] (eq. 7). :func:`moment_matrix_form` evaluates this product;
:func:`moment_expanded` is the paper's expanded eq. 8 with its typo fixed (row 2, first
term: I_yy psi_ddot cos(beta), not I_yy psi_dot cos(beta)). The tests check that they agree.

All functions are pure jax.numpy and work on scalars; units: angles [rad], rates [rad/s],
inertias [kg m^2], moments [N m].
"""

from __future__ import annotations

import jax.numpy as jnp


def rotation_matrix(beta):
    """A_f^b of eq. 5: components in the flywheel frame -> body frame [-]."""
    c, s = jnp.cos(beta), jnp.sin(beta)
    return jnp.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_matrix_rate(beta, beta_dot):
    """d/dt A_f^b = (dA/dbeta) beta_dot [1/s]."""
    c, s = jnp.cos(beta), jnp.sin(beta)
    return beta_dot * jnp.array([[-s, c, 0.0], [-c, -s, 0.0], [0.0, 0.0, 0.0]])


def skew(rates):
    """Omega^x of eq. 2 for body rates (theta_dot, phi_dot, gamma_dot) [rad/s]."""
    p, q, r = rates
    return jnp.array([[0.0, -r, q], [r, 0.0, -p], [-q, p, 0.0]])


def moment_matrix_form(beta, beta_dot, beta_ddot, psi_dot, psi_ddot, body_rates, inertia):
    """Gyroscopic moment H_b_dot [N m] from the matrix product of eq. 4.

    ``body_rates`` = (theta_dot, phi_dot, gamma_dot) [rad/s] (roll, pitch, yaw rates);
    ``inertia`` = (I_xx, I_yy, I_zz) [kg m^2].
    """
    a = rotation_matrix(beta)
    a_dot = rotation_matrix_rate(beta, beta_dot)
    i_f = jnp.diag(jnp.asarray(inertia))
    w = jnp.array([0.0, psi_dot, beta_dot])
    w_dot = jnp.array([0.0, psi_ddot, beta_ddot])
    return a @ i_f @ w_dot + (a_dot @ i_f + skew(body_rates) @ a @ i_f) @ w


def moment_expanded(beta, beta_dot, beta_ddot, psi_dot, psi_ddot, body_rates, inertia):
    """Gyroscopic moment H_b_dot [N m] written out as eq. 8 (row-2 typo fixed)."""
    th, ph, ga = body_rates
    _, iyy, izz = inertia
    sb, cb = jnp.sin(beta), jnp.cos(beta)
    return jnp.array([
        iyy * psi_ddot * sb + iyy * psi_dot * beta_dot * cb - iyy * psi_dot * ga * cb
        + izz * ph * beta_dot,
        iyy * psi_ddot * cb - iyy * psi_dot * beta_dot * sb + iyy * psi_dot * ga * sb
        - izz * th * beta_dot,
        izz * beta_ddot - iyy * psi_dot * ph * sb + iyy * psi_dot * th * cb,
    ])
