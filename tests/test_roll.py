"""The pitch-and-roll model (auv.roll = true; docs/theory.md section 3.5).

Checked against eq. 8 (the gyroscopic moment in matrix form, gyrowave.physics.gyroscope), by the
exact energy identity of the vector field, by the trajectory's energy audit, and against
the independent SciPy implementation, with the roll coefficients of the shipped table.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import gyrowave
from gyrowave.config import ConfigError, load_config
from gyrowave.edge import solver_settings, system_params
from gyrowave.hydro.table import COLUMNS, HydroTable
from gyrowave.physics.derived import roll_frequencies
from gyrowave.physics.gyroscope import moment_matrix_form
from gyrowave.physics.model import (
    ROLL_RATE,
    drive_power,
    initial_state,
    mechanical_energy,
    resolve,
    vector_field,
)
from gyrowave.solvers.batch import broadcast_params, solve_batch
from gyrowave.solvers.reference import reference_solve
from gyrowave.solvers.resolution import roll_substeps
from gyrowave.solvers.solve import STATUS_OK, SolverSettings


@pytest.fixture(scope="module")
def roll_table(table):
    """The shipped table, which carries Capytaine's roll coefficients A44 (0.009-0.013
    kg m^2) and B44 (<= 3.5e-4 of max B55)."""
    assert table.has_roll
    return table


@pytest.fixture(scope="module")
def pitch_only_table(table):
    """The shipped pitch columns without the roll ones (a five-column CSV's table)."""
    return HydroTable(**{c: getattr(table, c) for c in COLUMNS}, source="pitch only")


def _cfg(**kv):
    return load_config(None, ["auv.roll=true", *(f"{k}={v}" for k, v in kv.items())])


def _mp(table, **kv):
    return resolve(system_params(_cfg(**kv)), table)


def _random_states(n, seed=0):
    rng = np.random.default_rng(seed)
    y = np.asarray(initial_state(_Roll)) + rng.normal(size=(n, 11))
    return y


class _Roll:  # initial_state reads only .roll and .friction (the state's size)
    roll = True
    friction = False


def test_couplings_are_those_of_eq8(roll_table):
    """Hull roll and pitch moments are minus eq. 8's rows 1 and 2, the gimbal's gyroscopic
    torque is row 3 less I_zz beta_ddot (constant spin, no yaw), up to the flywheel's own
    transverse-inertia terms I_zz phi_dot beta_dot and I_zz theta_dot beta_dot, which the
    model drops (docs/theory.md section 3.2)."""
    mp = _mp(roll_table, **{"flywheel.spin_rpm": 40000.0})
    h, izz, iyy = float(mp.momentum), 0.0034, 0.004
    psi_dot = h / iyy
    for y in _random_states(5):
        th_dot, ph_dot, beta, bd = y[ROLL_RATE], y[1], y[2], y[3]
        m = np.asarray(moment_matrix_form(beta, bd, 0.0, psi_dot, 0.0, (th_dot, ph_dot, 0.0),
                                          (izz, iyy, izz)))
        # the model's gyroscopic terms, read off the vector field with every other term off
        q = mp.__class__(**{**{k: getattr(mp, k) for k in mp.__dataclass_fields__},
                            "damping": 0.0, "restoring": 0.0, "excitation": 0.0,
                            "pto_damping": 0.0, "restoring_coefficient": 0.0,
                            "roll_damping": 0.0, "roll_restoring": 0.0})
        f = np.asarray(vector_field(1.0, jnp.asarray(y), q))
        pitch = f[1] * float(q.inertia)
        roll = f[ROLL_RATE] * float(q.roll_inertia)
        gimbal = f[3] * float(q.gimbal_inertia)
        np.testing.assert_allclose(pitch, -(m[1] + izz * th_dot * bd), rtol=1e-12)
        np.testing.assert_allclose(roll, -(m[0] - izz * ph_dot * bd), rtol=1e-12)
        np.testing.assert_allclose(gimbal, m[2], rtol=1e-12, atol=1e-12 * abs(h))


def test_energy_identity_holds_pointwise(roll_table):
    """dE/dt along the vector field equals W' - D' - P' exactly (G = 0): the coupling terms
    cancel in the power balance with roll free."""
    mp = _mp(roll_table, **{"flywheel.spin_rpm": 40000.0, "wave.omega": 1.9})
    for y in _random_states(5, seed=1):
        y = jnp.asarray(y)
        f = vector_field(7.3, y, mp)
        de = jnp.dot(jax.grad(lambda z: mechanical_energy(z, mp))(y), f)
        balance = f[4] - f[5] - f[6] + f[8]
        assert float(f[8]) == 0.0
        assert float(de) == pytest.approx(float(balance), rel=1e-12, abs=1e-12)


def test_drive_power_is_the_rate_of_the_spin_momentum(roll_table):
    """drive_power = h d/dt(phi_dot cos beta + theta_dot sin beta), by forward-mode
    differentiation along the vector field."""
    mp = _mp(roll_table)
    for y in _random_states(3, seed=2):
        y = jnp.asarray(y)
        f = vector_field(2.0, y, mp)
        g = jax.grad(lambda z: z[1] * jnp.cos(z[2]) + z[ROLL_RATE] * jnp.sin(z[2]))(y)
        assert float(drive_power(2.0, y, mp)) == pytest.approx(
            float(mp.momentum * jnp.dot(g, f)), rel=1e-12)


# (omega [rad/s], B_g [N m s], spin [rpm]): the headline case, and roll resonance met by
# the 2 omega roll moment (sqrt(C44/R) = 3.86 rad/s)
CELLS = [(4.76, 0.3, 30000.0), (1.93, 0.3, 40000.0)]
EXPRK4 = SolverSettings(substeps=25)  # roll_substeps at 40 000 rpm
TSIT5 = SolverSettings(solver="tsit5")


@pytest.fixture(scope="module")
def solved(roll_table):
    c = np.array(CELLS)
    sps = broadcast_params(system_params(_cfg()), {"omega": c[:, 0], "pto_damping": c[:, 1],
                                                   "spin_rpm": c[:, 2]})
    refs = [reference_solve(_mp(roll_table, **{"wave.omega": w, "pto.damping": b,
                                               "flywheel.spin_rpm": r}),
                            200.0, 0.05, 100.0, rtol=1e-10, atol=1e-11) for w, b, r in CELLS]
    return (solve_batch(sps, roll_table, EXPRK4), solve_batch(sps, roll_table, TSIT5), refs)


def test_roll_conserves_energy(solved):
    """The audit with the extended E and D: Tsit5 closes it to 1e-6 (measured 1.7e-8),
    exprk4 at 25 substeps to 1e-4 (measured 5.5e-5 at the headline case at 10)."""
    ex, ts, refs = solved
    assert np.all(ex["status"] == STATUS_OK) and np.all(ts["status"] == STATUS_OK)
    assert np.all(np.abs(ts["integration_error"]) < 1e-6)
    assert np.all(np.abs(ex["integration_error"]) < 1e-4)
    for ref in refs:
        assert abs(ref["energy_residual"]) < 1e-9
    assert np.all(ts["mean_power"] <= ts["power_bound"])


def test_roll_agrees_with_the_reference(solved):
    """Mean power, roll moment and drive power rms: Tsit5 within 1e-4 (measured 2e-7 in
    mean power; the sampled rms carry the sampling error, <= 4e-3 for the drive power whose
    roll part h theta_ddot sin(beta) has fast components), exprk4 within 5e-4 (measured
    1.3e-4). These two cells converge; some 40 000 rpm cells with roll free are chaotic
    (docs/theory.md section 3.5), where only statistics compare."""
    ex, ts, refs = solved
    for i, ref in enumerate(refs):
        assert ts["mean_power"][i] == pytest.approx(ref["mean_power"], rel=1e-4)
        assert ex["mean_power"][i] == pytest.approx(ref["mean_power"], rel=5e-4)
        for k in ("roll_moment_rms", "drive_power_rms"):
            assert ts[k][i] == pytest.approx(ref[k], rel=5e-3), (CELLS[i], k)
            assert ex[k][i] == pytest.approx(ref[k], rel=5e-3), (CELLS[i], k)


def test_roll_changes_the_harvest_at_the_headline_case(solved, table):
    """Free roll takes the reaction the 1-DOF model drops: at the headline case the
    harvest rises from 1.30 W to 1.79 W (Tsit5, the shipped roll coefficients)."""
    _, ts, _ = solved
    assert ts["mean_power"][0] == pytest.approx(1.7788, rel=1e-3)  # whole periods (1.7840 before)


def test_roll_needs_table_coefficients_and_the_conservative_reading(pitch_only_table):
    with pytest.raises(ConfigError, match="roll coefficients"):
        resolve(system_params(_cfg()), pitch_only_table)
    with pytest.raises(ConfigError, match="auv.roll = true needs simulation.coupling"):
        system_params(_cfg(**{"simulation.coupling": "literal"}))
    with pytest.raises(ConfigError, match="auv.roll"):
        load_config(None, ["auv.roll=1"])


def test_roll_step_resolves_the_roll_precession_oscillation():
    """h / sqrt(R J) = 256 rad/s at 40 000 rpm: 25 substeps at dt 0.05 s (the bound from
    the config alone: no added masses)."""
    # resolved without a table: the added masses left out
    f = roll_frequencies(resolve(system_params(_cfg(**{"flywheel.spin_rpm": 40000.0})), None,
                                 np))
    assert f["roll_coupled"] > 250 and f["roll"] == pytest.approx(np.sqrt(9.4137 / 0.62))
    assert roll_substeps(f, 0.05) == 25
    assert solver_settings(_cfg(**{"flywheel.spin_rpm": 40000.0})).substeps == 25
    assert solver_settings(load_config(None)).substeps == 3  # 1-DOF unchanged
    # the simulation section alone gives the coupling's default; the edge adds the roll step
    assert SolverSettings.from_config(_cfg(**{"flywheel.spin_rpm": 40000.0})).substeps == 3


def test_simulate_with_roll(roll_table):
    r = gyrowave.simulate(None, {"auv.roll": True, "simulation.duration": 20.0,
                                 "simulation.average_from": 10.0, "simulation.ramp": 5.0},
                          table=roll_table)
    assert r.ok
    assert r.summary["roll_moment_rms"] > 0
