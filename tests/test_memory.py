"""Radiation with memory (simulation.radiation = 'state-space'; docs/theory.md section 12).

The Cummins equation with its convolution replaced by the table's state-space fit
(gyrowave.hydro.radiation): checked against the constant-coefficient model and the linear
steady state at the wave frequency, against the Cummins equation integrated directly (a
numpy time-stepper with the convolution done by quadrature), by the energy identity of
the vector field and the trajectory's audit, and at the configuration edge.
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gyrowave.config import ConfigError, load_config
from gyrowave.edge import check_cells, choose_step, solver_settings, system_params
from gyrowave.hydro import radiation as rad
from gyrowave.hydro.table import (
    COLUMNS,
    HydroTable,
    RadiationMemory,
    for_radiation,
    load_table,
    radiation_fit,
    with_radiation_memory,
)
from gyrowave.physics.model import (
    initial_state,
    mechanical_energy,
    memory_slots,
    n_states,
    resolve,
    vector_field,
)
from gyrowave.physics.steady import linear_steady_amplitudes, steady_radiation, steady_start_state
from gyrowave.solvers import expint
from gyrowave.solvers.batch import broadcast_params, solve_batch

# [rad/s]: the wave band of the table's use (0.88-5.7 rad/s, periods 1.1-7.1 s) end to end,
# its worst points for the fit (1.5, 4: the largest power errors of the order-4 fit) and 7
OMEGAS = np.array([0.88, 1.5, 2.5, 4.0, 4.76, 5.7, 7.0])
AMPLITUDE = 0.01  # [m]: the linear regime (the sin(beta) terms off by < 1e-3 in power)


def _cfg(**kv):
    return load_config(None, {"simulation.radiation": "state-space", **kv})


def _linear_power(mp):
    """Mean PTO power [W] of the linear steady state: B_g omega^2 |X|^2 / 2."""
    _, x = linear_steady_amplitudes(mp)
    return 0.5 * float(mp.pto_damping) * float(mp.omega) ** 2 * abs(complex(x)) ** 2


@pytest.fixture(scope="module")
def ss_table(table):
    return with_radiation_memory(table)


@pytest.fixture(scope="module")
def regular(table):
    """A regular wave of AMPLITUDE at each of OMEGAS from rest (the default 200 s, ramp
    40 s, statistics from 100 s), through both radiation models: one compiled call each."""
    out = {}
    for mode in ("constant", "state-space"):
        cfg = load_config(None, {"simulation.radiation": mode, "wave.amplitude": AMPLITUDE})
        t, sp = for_radiation(table, cfg), system_params(cfg)
        res = solve_batch(broadcast_params(sp, {"omega": OMEGAS}), t, solver_settings(cfg))
        mps = [resolve(dataclasses.replace(sp, omega=np.float64(w)), t, np) for w in OMEGAS]
        out[mode] = dict(res=res, mps=mps, linear=np.array([_linear_power(m) for m in mps]))
    return out


def test_state_space_lanes_carry_the_memory_states(ss_table):
    mp = resolve(system_params(_cfg()), ss_table)
    fit = radiation_fit(ss_table)
    assert mp.radiation_order == fit.order >= 2  # 8 for the shipped table
    assert n_states(mp) == 9 + fit.order
    assert memory_slots(mp) == slice(9, 9 + fit.order)
    assert float(mp.inertia) == pytest.approx(15.8106 + rad.default_a_inf()["a_inf_kg_m2"])
    roll = resolve(system_params(_cfg(**{"auv.roll": True})), ss_table)
    assert n_states(roll) == 11 + fit.order
    assert memory_slots(roll) == slice(11, 11 + fit.order)
    # the fit is computed once per table content
    assert radiation_fit(ss_table) is fit
    assert radiation_fit(HydroTable(**{c: getattr(ss_table, c) for c in COLUMNS},
                                    source="default")) is fit


def test_regular_wave_reaches_the_fitted_models_steady_state(regular):
    """From rest, the state-space solve settles on the linear steady state of the fitted
    radiation (I55 + A_fit(omega), B_fit(omega), :func:`steady_radiation`), as the constant
    model settles on the table's: within 1e-3 in mean power at every frequency, the
    residual being the sin(beta) nonlinearity (the same in both models) and the transient
    left at 200 s."""
    for mode in ("constant", "state-space"):
        r = regular[mode]
        assert np.all(r["res"]["status"] == 0)
        np.testing.assert_allclose(r["res"]["mean_power"], r["linear"], rtol=1e-3)


def test_regular_wave_differs_from_the_constant_model_by_the_fit_error_only(regular):
    """The two solves differ by what the fit's A and B at omega predict (the two linear
    steady states' ratio), to 5e-5: the time-domain memory adds nothing else."""
    ratio = regular["state-space"]["res"]["mean_power"] / regular["constant"]["res"]["mean_power"]
    predicted = regular["state-space"]["linear"] / regular["constant"]["linear"]
    np.testing.assert_allclose(ratio, predicted, rtol=5e-5)


def test_regular_wave_within_half_a_percent_of_the_constant_model(regular):
    """The issue's proof: the state-space model reaches the constant-coefficient steady
    state at each frequency within 0.5 % in mean power."""
    ratio = regular["state-space"]["res"]["mean_power"] / regular["constant"]["res"]["mean_power"]
    np.testing.assert_allclose(ratio, 1.0, rtol=5e-3)


def test_energy_audit_closes_and_the_radiated_energy_is_the_fits_damping(regular):
    """The audit closes with memory as without (|integration_error| < 1e-4); over a
    settled whole-period window (|transient_share| < 1e-4: from 4 rad/s up; below, the
    lightly damped pitch has not settled at 200 s, 4 % of the harvest still in transit at
    0.88 rad/s) the memory stores nothing net, so the radiated energy D (the integral of
    c.x phi_dot; from the identity, D = W - E_pto - Delta E) is what B_fit(omega)
    dissipates: mean B_fit omega^2 |Phi|^2 / 2."""
    for mode in ("constant", "state-space"):
        assert np.all(np.abs(regular[mode]["res"]["integration_error"]) < 1e-4)
    res, mps = regular["state-space"]["res"], regular["state-space"]["mps"]
    settled = np.abs(res["transient_share"]) < 1e-4
    assert np.array_equal(settled, OMEGAS >= 4.0)
    span = 200.0 - np.array([_window_start(w) for w in OMEGAS])
    radiated = res["wave_work"] / span - res["mean_power"] * (1 + res["transient_share"])
    expected = []
    for mp in mps:
        phi, _ = linear_steady_amplitudes(mp)
        _, b = steady_radiation(mp, np)
        expected.append(0.5 * float(b) * float(mp.omega) ** 2 * abs(complex(phi)) ** 2)
    # 2e-3: the sin(beta) terms move this amplitude's response off the linear state by
    # up to 1.4e-3 in D (at 4.76 rad/s; 7.5e-4 in mean power, in both models alike)
    np.testing.assert_allclose(radiated[settled], np.array(expected)[settled], rtol=2e-3)


def _window_start(omega, duration=200.0, average_from=100.0):
    # the whole-period window of gyrowave.solvers.solve.window_times
    period = 2 * np.pi / omega
    m = np.floor((duration - average_from) / (2 * period) * (1 + 1e-12))
    return duration - 2 * m * period


@pytest.mark.parametrize("roll", [False, True])
def test_energy_identity_holds_pointwise_with_memory(ss_table, roll):
    """dE/dt along the vector field (E with I55 + A_inf, the memory states holding no
    mechanical energy) equals W' - D' - P exactly, D' = (c.x) phi_dot (+ B44 theta_dot^2
    with free roll, whose coefficients stay constant), at random states."""
    mp = resolve(system_params(_cfg(**{"flywheel.spin_rpm": 40000.0, "auv.roll": roll})),
                 ss_table)
    rng = np.random.default_rng(3)
    for _ in range(5):
        y = jnp.asarray(np.asarray(initial_state(mp)) + rng.normal(size=n_states(mp)))
        f = vector_field(3.1, y, mp)
        de = jnp.dot(jax.grad(lambda z: mechanical_energy(z, mp))(y), f)
        x = np.asarray(y[memory_slots(mp)])
        d_roll = float(mp.roll_damping * y[10] ** 2) if roll else 0.0
        assert float(f[5]) == pytest.approx(float(np.dot(mp.radiation_c, x) * y[1]) + d_roll,
                                            rel=1e-13)
        assert float(de) == pytest.approx(float(f[4] - f[5] - f[6] + f[8]), rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(f[memory_slots(mp)], mp.radiation_a @ x + mp.radiation_b * y[1],
                                   rtol=1e-13, atol=1e-13)


def _cummins(kernel, m, c, phi0, dt, n):
    """m phi'' + int_0^t K(t - s) phi'(s) ds + c phi = 0, phi(0) = phi0, phi'(0) = 0, on
    t_i = i dt: velocity Verlet (second order), the convolution by the trapezoidal rule on
    the step grid, its last term (K(0) dt/2 phi'_{i+1}) taken implicitly (the scheme is
    linear: solved exactly). Independent of the state-space realisation: only K(t)."""
    k = kernel(np.arange(n + 1) * dt)
    phi, v = np.zeros(n + 1), np.zeros(n + 1)
    phi[0] = phi0
    a = -c * phi0 / m
    k0 = 0.5 * dt * k[0]
    for i in range(n):
        phi[i + 1] = phi[i] + dt * v[i] + 0.5 * dt**2 * a
        w = k[i + 1:0:-1] * v[:i + 1]  # K(t_{i+1} - t_j) v_j, j = 0..i
        part = dt * (w.sum() - 0.5 * w[0])
        v[i + 1] = ((v[i] + 0.5 * dt * (a + (-c * phi[i + 1] - part) / m))
                    / (1 + 0.5 * dt * k0 / m))
        a = (-c * phi[i + 1] - part - k0 * v[i + 1]) / m
    return phi


DECAY_T, DECAY_DT, PHI0 = 30.0, 0.05, 0.05  # [s], [s] output step, [rad]


@pytest.fixture(scope="module")
def decays(ss_table):
    """Radiation alone (h = 0: no spin; no wave): the pitch free decay from phi = 0.05 rad
    of the state-space model (exprk4 at the default step), for the default C55 (natural
    frequency 0.5 rad/s, where B55 ~ 1e-9: the memory acts as added mass only) and for
    C55 = 900 N m/rad (natural frequency ~5 rad/s, near B55's peak: a radiation-damped
    decay to 1 % in 30 s). One compiled program for both."""
    n_out = int(round(DECAY_T / DECAY_DT)) + 1
    run = jax.jit(lambda mp, y0: expint.integrate(mp, DECAY_DT, 3, n_out, 0, True,
                                                  y_init=y0)[1])
    out = {}
    for c55 in (9.4137, 900.0):
        cfg = _cfg(**{"flywheel.spin_rpm": 0.0, "wave.amplitude": 0.0,
                      "auv.pitch_restoring": c55})
        mp = resolve(system_params(cfg), ss_table)
        ys = run(mp, initial_state(mp).at[0].set(PHI0))
        out[c55] = (mp, np.asarray(ys[:, 0]))
    return out


@pytest.mark.parametrize("c55", [9.4137, 900.0])
def test_free_decay_matches_the_convolution_with_the_fits_kernel(decays, ss_table, c55):
    """The state-space decay is the Cummins equation with K(t) = C exp(A t) B
    (RadiationFit.impulse_response) convolved directly: the numpy stepper converges to it
    at second order (the error falls 4x when its step halves) and is within 1e-4 phi0 of
    it at dt = 2.5 ms (its own error there ~4e-5 phi0; exprk4's, 3 vs 12 substeps,
    ~2e-6)."""
    mp, phi_ss = decays[c55]
    fit = radiation_fit(ss_table)
    every = [int(round(DECAY_DT / d)) for d in (0.005, 0.0025)]
    err = [np.abs(_cummins(fit.impulse_response, float(mp.inertia), c55, PHI0, DECAY_DT / e,
                           int(round(DECAY_T * e / DECAY_DT)))[::e] - phi_ss).max() / PHI0
           for e in every]
    assert err[1] < 1e-4
    assert 3.5 < err[0] / err[1] < 4.5


def test_free_decay_matches_the_convolution_with_the_tables_kernel(decays, table):
    """With K(t) = (2/pi) int B cos(w t) dw from the table's own B (and the fit's B beyond
    16 rad/s, where the table's is 1.5e-4 of its peak) the decays differ by the fit's error
    only. At C55 = 900 N m/rad (decay near 5 rad/s) the fit's B is within 0.15 N m s there
    (0.4 % of B55), which moves the decay rate by about as much: within 5 % of phi0
    (measured 0.20 %; 2.7 % with the former order-4 fit). At the default C55 nothing is
    damped and the fit's added mass, 0.028 kg m^2 above the table's at 0.49 rad/s, shifts
    the natural frequency omega_n by dA / 2M: a phase drift of omega_n T dA / 2M over
    T = 30 s (0.52 % of phi0; measured 0.40 %; the former fit: 7.3 % and 6.4 %), the bound
    asserted with 25 % to spare, or 1 % where that is smaller."""
    fit = radiation_fit(with_radiation_memory(table))
    w, b = np.asarray(table.omega), np.asarray(table.radiation_damping)
    w_tail = np.geomspace(w[-1], 400.0, 400)[1:]  # 1 % apart: B_fit is smooth there
    w_ext, b_ext = np.concatenate([w, w_tail]), np.concatenate([b, fit.damping(w_tail)])
    n = int(round(DECAY_T / 0.005))
    kernel = rad.impulse_response_from_damping(w_ext, b_ext, np.arange(n + 1) * 0.005)
    diff = {}
    for c55 in (900.0, 9.4137):
        mp, phi_ss = decays[c55]
        ref = _cummins(lambda t: kernel, float(mp.inertia), c55, PHI0, 0.005, n)[::10]
        diff[c55] = np.abs(ref - phi_ss).max() / PHI0
    assert diff[900.0] < 0.05
    assert np.abs(decays[900.0][1][-100:]).max() < 0.02 * PHI0  # it does decay
    wn = 0.5
    for _ in range(20):  # omega_n^2 (I55 + A(omega_n)) = C55, the table's A
        m = 15.8106 + table.at(wn, np)[0]
        wn = np.sqrt(9.4137 / m)
    drift = wn * DECAY_T * abs(float(fit.added_mass(wn)) - table.at(wn, np)[0]) / (2 * m)
    assert diff[9.4137] < max(1.25 * drift, 0.01)


def test_steady_start_is_the_periodic_state_and_diffrax_agrees(ss_table):
    """simulation.start = 'steady' with memory starts on the linear steady state, memory
    states included (x = Re (i w I - A)^-1 b i w Phi): nothing to settle (the stored
    energy changes by < 1e-6 of the harvest), the mean power that state's; and tsit5
    (diffrax, the same vector field) agrees with exprk4."""
    res = {}
    for solver in ("exprk4", "tsit5"):
        cfg = _cfg(**{"wave.amplitude": AMPLITUDE, "simulation.start": "steady",
                      "simulation.solver": solver, "simulation.duration": 20.0,
                      "simulation.average_from": 5.0, "simulation.ramp": 0.0})
        sp = system_params(cfg)
        res[solver] = solve_batch(broadcast_params(sp, {}, n=1), ss_table, solver_settings(cfg))
        assert res[solver]["status"][0] == 0
    mp = resolve(sp, ss_table)
    y0 = np.asarray(steady_start_state(mp))
    assert np.all(y0[memory_slots(mp)] != 0)
    assert abs(res["exprk4"]["transient_share"][0]) < 1e-4
    assert res["exprk4"]["mean_power"][0] == pytest.approx(_linear_power(mp), rel=1e-3)
    assert res["tsit5"]["mean_power"][0] == pytest.approx(res["exprk4"]["mean_power"][0],
                                                          rel=1e-4)


def test_a_table_without_a_inf_is_refused_naming_it(table):
    user = HydroTable(**{c: getattr(table, c) for c in COLUMNS}, source="user.csv")
    with pytest.raises(ConfigError, match=r"A_inf.*user\.csv.*simulation\.radiation"):
        for_radiation(user, _cfg())
    # the constant model needs none
    assert for_radiation(user, load_config()).memory is None


def test_a_poor_fit_is_refused_naming_the_key(table):
    rng = np.random.default_rng(0)
    cols = {c: np.asarray(getattr(table, c)) for c in COLUMNS}
    cols["radiation_damping"] = cols["radiation_damping"] * (1 + rng.uniform(0, 2, cols[
        "omega"].size))
    noisy = HydroTable(**cols, source="default")
    with pytest.raises(ConfigError, match=r"simulation\.radiation = 'state-space'.*order 2"):
        with_radiation_memory(noisy)


def test_constant_model_ignores_and_drops_a_memory(ss_table):
    t = for_radiation(ss_table, load_config())
    assert t.memory is None
    mp = resolve(system_params(load_config()), ss_table)
    assert mp.radiation_order == 0 and n_states(mp) == 9


def test_a_fast_memory_pole_is_refused_or_resolved(ss_table):
    """The step policy resolves the memory's fastest pole as it does the wave (omega h <=
    1.1): the shipped fit's 10.3 rad/s needs nothing (omega h = 0.17 at 1/60 s); a fit
    with a pole at 200 rad/s is refused at an explicit simulation.substeps = 3 and gets 10
    substeps when automatic."""
    fast = dataclasses.replace(ss_table, memory=RadiationMemory(
        a=np.diag([-20.0, -200.0]), b=np.ones(2), c=np.ones(2),
        a_inf=ss_table.memory.a_inf))
    cfg = _cfg(**{"simulation.substeps": 3})
    sp = system_params(cfg)
    settings = solver_settings(cfg)
    check_cells(sp, ss_table, settings, "conservative")  # the shipped fit: fine
    with pytest.raises(ConfigError, match=r"radiation memory's fastest pole.*200 rad/s"):
        check_cells(sp, fast, settings, "conservative")
    auto = _cfg()
    chosen, note = choose_step(sp, fast, solver_settings(auto), auto)
    assert chosen.substeps == 10 and "radiation memory" in note
    check_cells(sp, fast, chosen, "conservative")


def test_load_table_fits_for_state_space_only():
    assert load_table(load_config()).memory is None
    mem = load_table(_cfg()).memory
    assert mem is not None and mem.order == radiation_fit(load_table(load_config())).order
    assert np.all(np.linalg.eigvals(np.asarray(mem.a)).real < 0)
