"""exprk4g (gyrowave.solvers.expgyro): the exponential Runge-Kutta step whose linear part is
the (phi_dot, beta, beta_dot) block of the rest Jacobian, gyroscopic coupling included.

Checked against independent things: the block written out by hand from the model's
coefficients, the phi-functions of a matrix in 60-digit arithmetic (mpmath), classical RK4
(the L = 0 limit), the independent SciPy reference (gyrowave.solvers.reference), and the
order of convergence by step halving.
"""

import functools
import math
from decimal import Decimal, localcontext

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import SHORT_RUN

from gyrowave.config import load_config
from gyrowave.edge import system_params
from gyrowave.physics.model import initial_state, resolve, vector_field
from gyrowave.solvers import expgyro, expint
from gyrowave.solvers.batch import broadcast_params, solve_batch
from gyrowave.solvers.reference import reference_solve
from gyrowave.solvers.solve import STATUS_OK, SolverSettings

STIFF = (5.7, 10.0, 40000.0)  # omega [rad/s], B_g [N m s], spin [rpm]
MILD = (0.88, 0.1, 5000.0)


def _mp(table, cell, extra=()):
    w, b, s = cell
    cfg = load_config(None, [f"wave.omega={w}", f"pto.damping={b}", f"flywheel.spin_rpm={s}",
                             *extra])
    return resolve(system_params(cfg), table)


def test_rest_jacobian_is_the_block_written_out(table):
    """L = [[-B55/M, 0, h/M], [0, 0, 1], [s h/J, -c/J, -B_g/J]] at the gimbal's rest."""
    mp = _mp(table, STIFF)
    got = np.asarray(expgyro.rest_jacobian(mp))
    m, j, h = float(mp.inertia), float(mp.gimbal_inertia), float(mp.momentum)
    want = np.array([[-float(mp.damping) / m, 0.0, h / m], [0.0, 0.0, 1.0],
                     [float(mp.coupling_sign) * h / j, -float(mp.restoring_coefficient) / j,
                      -float(mp.pto_damping) / j]])
    np.testing.assert_allclose(got, want, rtol=1e-14, atol=1e-12)
    assert abs(want[2, 0]) > 2000 and abs(want[2, 2]) > 1400  # both stiff at this cell


def _phi_exact(z, k):
    # phi_k(Z) = sum_j Z^j / (j + k)! in 150 digits (the series converges for every Z; its
    # terms reach |Z|^j / j! ~ 1e53 at |Z| = 125 before they fall)
    n = z.shape[0]
    with localcontext() as ctx:
        ctx.prec = 150
        zd = [[Decimal(float(v)) for v in row] for row in z]
        term = [[Decimal(int(r == c)) / Decimal(math.factorial(k))
                 for c in range(n)] for r in range(n)]
        total = [row[:] for row in term]
        for j in range(1, 700):
            term = [[sum(term[r][q] * zd[q][c] for q in range(n)) / (j + k) for c in range(n)]
                    for r in range(n)]
            total = [[total[r][c] + term[r][c] for c in range(n)] for r in range(n)]
        return np.array([[float(v) for v in row] for row in total])


@pytest.mark.parametrize("substeps", [1, 3])
def test_phi_matrices_match_the_series(table, substeps):
    mp = _mp(table, STIFF)
    z = np.asarray(expgyro.rest_jacobian(mp)) * 0.05 / substeps
    got = expgyro.phi_matrices(jnp.asarray(z))
    for k, g in enumerate(got):
        want = _phi_exact(z, k)
        scale = np.max(np.abs(want))
        assert np.max(np.abs(np.asarray(g) - want)) < 1e-13 * scale, k
    zero = [np.asarray(g) for g in expgyro.phi_matrices(jnp.zeros((3, 3)))]
    for g, c in zip(zero, (1.0, 1.0, 0.5, 1.0 / 6.0)):
        np.testing.assert_allclose(g, c * np.eye(3), rtol=0, atol=1e-16)


def _explicit_tableau():
    # exprk4's tableau at z = 0 as numpy arrays (A lower triangular, b, c)
    p0 = (1.0, 0.5, 1.0 / 6.0)
    rows, b = expint.coefficients(p0, p0)
    a = np.zeros((5, 5))
    for i, row in enumerate(rows):
        a[i, :len(row)] = row
    return a, np.asarray(b, dtype=float), np.asarray(expint.NODES)


def test_zero_linear_part_is_a_classical_order_four_method(table):
    """The L -> 0 limit: with L = 0 the step is the explicit Runge-Kutta method of the
    tableau at z = 0, which meets the eight classical order-four conditions."""
    a, b, c = _explicit_tableau()
    np.testing.assert_allclose(a.sum(axis=1), c, atol=1e-15)
    conditions = [(b.sum(), 1), (b @ c, 1 / 2), (b @ c**2, 1 / 3), (b @ c**3, 1 / 4),
                  (b @ a @ c, 1 / 6), (b @ (c * (a @ c)), 1 / 8), (b @ a @ c**2, 1 / 12),
                  (b @ a @ a @ c, 1 / 24)]
    for got, want in conditions:
        assert got == pytest.approx(want, abs=1e-15)
    mp = _mp(table, MILD)
    n = 9
    y0 = initial_state(mp).at[1].set(0.3).at[3].set(-0.2).at[0].set(0.01)
    h, t = 1.0 / 60, 12.3

    def rhs(t, y):
        f = vector_field(t, jnp.stack(y), mp)
        return [f[i] for i in range(n)]

    @jax.jit
    def both(y0):
        got = jnp.stack(expgyro.block_stepper(rhs, jnp.zeros((3, 3)), n, h)(tuple(y0), t))
        k = []
        for i in range(5):
            u = y0 + h * sum(a[i, j] * k[j] for j in range(i)) if i else y0
            k.append(vector_field(t + c[i] * h, u, mp))
        return got, y0 + h * sum(b[j] * k[j] for j in range(5))

    got, want = (np.asarray(v) for v in both(y0))
    np.testing.assert_allclose(got, want, rtol=1e-14, atol=1e-16)


@functools.cache
def _end_state(stepper):
    # the state after 20 s (401 output samples), substeps traced: one program per scheme
    return jax.jit(lambda mp, n: expint.integrate(mp, 0.05, n, 401, 0, stepper=stepper)[0]
                   ["y_end"])


def test_order_four_at_the_stiff_corner(table):
    """Step halving at the stiff corner (lambda h = 24.5 at the default step): exprk4g
    converges with order four in every slot, the PTO energy's included; exprk4, whose
    explicit part carries the gyroscopic coupling, with about two."""
    mp = _mp(table, STIFF)
    orders = {}
    for name, st in (("exprk4g", expgyro.stepper), ("exprk4", None)):
        run = _end_state(st)
        ref = np.asarray(run(mp, 128))
        err = {n: np.abs(np.asarray(run(mp, n)) - ref) for n in (2, 4, 8)}
        # slots phi, phi_dot, beta, beta_dot, W, D, E_pto, Q (G is 0 for this coupling)
        orders[name] = [np.log2(err[a][:8] / err[2 * a][:8]) for a in (2, 4)]
    for o in orders["exprk4g"]:
        assert np.all(o > 3.7), orders  # measured 3.99-5.8
    assert np.all(orders["exprk4"][0][4:] < 2.7), orders  # measured 2.1-2.3


def _agreement(table, cells, bound):
    # a short run (20 s) of ``cells``: exprk4g at the default step against SciPy (DOP853,
    # or Radau with the exact Jacobian where B_g >= 3 N m s), nearer than exprk4 at each
    cfg = load_config(None).replace(**SHORT_RUN)
    c = np.array(cells)
    sps = broadcast_params(system_params(cfg), {"omega": c[:, 0], "pto_damping": c[:, 1],
                                                 "spin_rpm": c[:, 2]})
    short = dict(duration=20.0, average_from=10.0)
    out = {s: solve_batch(sps, table, SolverSettings(solver=s, **short))
           for s in ("exprk4g", "exprk4")}
    for i, cell in enumerate(cells):
        mp = _mp(table, cell, [f"{k}={v}" for k, v in SHORT_RUN.items()])
        stiff = cell[1] >= 3.0
        ref = reference_solve(mp, 20.0, 0.05, 10.0, method="Radau" if stiff else "DOP853",
                              rtol=1e-10 if stiff else 1e-11, atol=1e-13)
        err = {s: abs(float(o["mean_power"][i]) / ref["mean_power"] - 1) for s, o in out.items()}
        assert out["exprk4g"]["status"][i] == STATUS_OK
        assert err["exprk4g"] < bound, (cell, err)
        assert err["exprk4g"] < err["exprk4"], (cell, err)


@pytest.mark.long
def test_agrees_with_the_independent_reference(table):
    """Three cells, exprk4's worst paper-grid cells among them: exprk4g at the default step
    within 1e-6 of SciPy's DOP853 in mean power, and nearer than exprk4 at each (24 s here,
    most of it compiling two short programs: long)."""
    _agreement(table, [MILD, (4.76, 0.3, 30000.0), (4.72, 2.3, 40000.0)], 1e-6)


@pytest.mark.long
def test_agrees_with_the_independent_reference_at_the_stiff_corner(table):
    """The stiff corner against Radau with the exact Jacobian (the SciPy solve is most of
    this test's time)."""
    _agreement(table, [STIFF], 1e-6)


def test_small_damping_and_no_spin_limit(table):
    """lambda -> 0 (B_g 1e-9 N m s) and h -> 0 (no spin): no phi-function cancels; the
    block's coefficients tend to RK4's and the run matches exprk4's to 1e-9."""
    mp = _mp(table, MILD)
    mp = eqx.tree_at(lambda m: (m.pto_damping, m.momentum), mp,
                     (np.asarray(1e-9), np.asarray(1e-12)))
    a = np.asarray(_end_state(expgyro.stepper)(mp, 3))
    b = np.asarray(_end_state(None)(mp, 3))
    assert np.all(np.isfinite(a))
    np.testing.assert_allclose(a[:4], b[:4], rtol=1e-9, atol=1e-12)
