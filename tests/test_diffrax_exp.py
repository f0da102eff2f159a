"""exprk4 as a diffrax solver (gyrowave.solvers.diffrax_exp) against the hand loop
(gyrowave.solvers.expint, itself checked against the tight adaptive solve in test_expint).

The scheme is the same, so the states must agree to rounding: one step bit for bit, and a
short run (SHORT_RUN's 20 s, 1 200 steps) to the last digits, the window's extrema and
sums included, on the mild, headline and stiff cells. benchmarks/bench_diffrax_exp.py
measures the cost.
"""

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import SHORT_RUN

from gyrowave.config import load_config
from gyrowave.edge import system_params
from gyrowave.physics.model import initial_state, observed, resolve, vector_field
from gyrowave.solvers import diffrax_exp, expint
from gyrowave.solvers.batch import broadcast_params
from gyrowave.solvers.solve import (
    SolverSettings,
    first_window_sample,
    summarize_window,
    window_times,
)

# (omega [rad/s], B_g [N m s], spin [rpm]): mild, the headline, the stiff corner
CELLS = np.array([(0.88, 0.1, 5000.0), (4.76, 0.3, 30000.0), (5.7, 10.0, 40000.0)])


def _runs(table, per_step: bool):
    # The hand loop's window reductions and one step, and ExpRK4's: with per_step False on
    # the hand loop's state layout (a tuple) with the tableau once; with per_step True on
    # diffrax's own (one state array) with a tableau from every step's length.
    cfg = load_config(None, SHORT_RUN)
    s = SolverSettings.from_config(cfg)
    sps = broadcast_params(system_params(cfg), {"omega": CELLS[:, 0],
                                                "pto_damping": CELLS[:, 1],
                                                "spin_rpm": CELLS[:, 2]})
    h, n = s.dt / s.substeps, (s.n_out - 1) * s.substeps
    i0 = s.window_start
    k = jnp.asarray(np.arange(i0, s.n_out) * s.substeps, float)  # the samples' steps
    t_out = jnp.asarray(np.arange(i0, s.n_out), float) * s.dt
    save_ts = s.duration * (k / n)  # on ConstantStepSize's step times, t_k = T k / n

    def one(sp):
        mp = resolve(sp, table)
        i_w = first_window_sample(window_times(mp.omega, s.duration, s.average_from)[0], s)
        y0 = initial_state(mp)
        out = dict(hand=expint.integrate(mp, s.dt, s.substeps, s.n_out, i_w)[0])
        if per_step:
            sol = diffrax.diffeqsolve(
                diffrax.ODETerm(vector_field), diffrax_exp.ExpRK4(constant_step=False), 0.0,
                s.duration, h, y0, mp, saveat=diffrax.SaveAt(ts=save_ts),
                stepsize_controller=diffrax.ConstantStepSize(), max_steps=n)
            out["diffrax"] = summarize_window(observed(sol.ys, mp), t_out, mp, i_w - i0)
            out["num_steps"] = sol.stats["num_steps"]
            return out
        # one step: the hand loop's (one output step of one substep) and the solver's
        solver, term = diffrax_exp.ExpRK4(), diffrax_exp.split_term()
        y = tuple(y0[m] for m in range(y0.shape[0]))
        state = solver.init(term, 0.0, h, y, mp)
        out["step"] = jnp.stack(solver.step(term, 0.0, h, y, mp, state, False)[0])
        out["hand_step"] = expint.integrate(mp, h, 1, 2, 1)[0]["y_end"]
        save = lambda t, y, args: observed(jnp.stack(y), args)  # noqa: E731
        sol = diffrax_exp.solve(mp, y0, h, n, diffrax.SaveAt(ts=save_ts, fn=save), "constant")
        out["diffrax"] = summarize_window(sol.ys, t_out, mp, i_w - i0)
        return out

    with jax.enable_x64(True):
        return jax.device_get(jax.jit(jax.vmap(one))(sps)), n


@pytest.fixture(scope="module")
def runs(table):
    return _runs(table, per_step=False)


def _assert_agree(out):
    hand, other = out["hand"], out["diffrax"]
    assert set(hand) == set(other)
    for key in hand:
        np.testing.assert_allclose(other[key], hand[key], rtol=1e-12, atol=1e-300,
                                   err_msg=key)
    # and the run is not trivial: every cell harvests in its window, two of them > 1 J
    absorbed = hand["y_end"][:, 6] - hand["y_start"][:, 6]  # [J]
    assert np.all(absorbed > 0) and np.all(absorbed[1:] > 1.0), absorbed


def test_one_step_is_the_hand_loops_to_the_bit(runs):
    out, _ = runs
    np.testing.assert_array_equal(out["step"], out["hand_step"])
    assert np.all(out["step"][:, 3] != 0.0)  # it moved: the forcing drives beta_dot


def test_a_short_run_agrees_with_the_hand_loop_to_rounding(runs):
    """1 200 steps of h = 1/60 s: the window's end states, extrema and sums agree to
    1e-12 relative (measured: a few 1e-14; ConstantStepSize's step times, T k / n, and
    the hand loop's, k h, differ in their last bits)."""
    _assert_agree(runs[0])


@pytest.mark.long
def test_the_per_step_tableau_on_diffraxs_own_layout_agrees_too(table):
    """ExpRK4(constant_step=False) on one state array (diffrax's usual layout): the tableau
    from every step's own length t1 - t0 (which differs from h in its last bits) gives the
    same window to 1e-12, in the same 1 200 steps. 9-18 s here: a program of its own."""
    out, n = _runs(table, per_step=True)
    _assert_agree(out)
    assert np.all(out["num_steps"] == n)


def test_an_unknown_controller_is_refused():
    with pytest.raises(ValueError, match="controller"):
        diffrax_exp.solve(None, jnp.zeros(9), 0.1, 10, diffrax.SaveAt(t1=True), "pid")
