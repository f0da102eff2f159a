"""Eq. 4 in matrix form against the paper's expanded eq. 8 (row-2 typo fixed)."""

import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gyrowave.physics.gyroscope import moment_expanded, moment_matrix_form, rotation_matrix

finite = st.floats(-10, 10, allow_nan=False)


@settings(max_examples=50, deadline=None)
@given(st.lists(finite, min_size=8, max_size=8), st.floats(0, 5000), st.floats(-100, 100))
def test_matrix_form_equals_expanded_eq8(v, psi_dot, psi_ddot):
    beta, beta_dot, beta_ddot, th, ph, ga, _, _ = v
    inertia = (0.0034, 0.004, 0.0034)
    args = (beta, beta_dot, beta_ddot, psi_dot, psi_ddot, (th, ph, ga), inertia)
    a, b = moment_matrix_form(*args), moment_expanded(*args)
    scale = 1.0 + float(jnp.max(jnp.abs(a)))
    np.testing.assert_allclose(a, b, atol=1e-12 * scale, rtol=0)


def test_typo_matters():
    """Row 2 of eq. 8 as printed (first term I_yy psi_dot cos(beta)) disagrees with the
    matrix product of eq. 4, by exactly that term (0.38 N m here); moment_expanded, with
    I_yy psi_ddot cos(beta), agrees with it, at constant spin and under spin-up."""
    beta, beta_dot, psi_dot, body = 0.3, 0.7, 100.0, (0.1, -0.4, 0.2)
    inertia = (0.0034, 0.004, 0.0034)
    th, _, ga = body
    _, iyy, izz = inertia
    for psi_ddot in (0.0, 37.0):
        args = (beta, beta_dot, -2.0, psi_dot, psi_ddot, body, inertia)
        product = moment_matrix_form(*args)
        printed_row2 = (iyy * psi_dot * np.cos(beta) - iyy * psi_dot * beta_dot * np.sin(beta)
                        + iyy * psi_dot * ga * np.sin(beta) - izz * th * beta_dot)
        np.testing.assert_allclose(moment_expanded(*args), product, rtol=1e-13, atol=1e-15)
        miss = printed_row2 - float(product[1])
        expected = iyy * (psi_dot - psi_ddot) * np.cos(beta)
        assert miss == pytest.approx(expected, rel=1e-12)
        assert abs(miss) > 0.1  # 0.38 and 0.24 N m: the misprint is not a rounding matter


def test_rotation_is_orthonormal():
    r = rotation_matrix(0.7)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-15)
    assert np.isclose(float(jnp.linalg.det(r)), 1.0)


def test_pitch_only_reduces_to_the_1dof_coupling():
    """Pitch rate only, constant spin: (H_b_dot)_y = -h beta_dot sin(beta) and
    (H_b_dot)_z = I_zz beta_ddot - h phi_dot sin(beta), the terms of eqs. 9 and 11."""
    beta, bd, bdd, psi_dot, ph = 1.1, 0.7, -3.0, 3000.0, 0.25
    iyy, izz = 0.004, 0.0034
    m = moment_matrix_form(beta, bd, bdd, psi_dot, 0.0, (0.0, ph, 0.0), (izz, iyy, izz))
    h = iyy * psi_dot
    np.testing.assert_allclose(m[1], -h * bd * np.sin(beta), rtol=1e-13)
    np.testing.assert_allclose(m[2], izz * bdd - h * ph * np.sin(beta), rtol=1e-13)
