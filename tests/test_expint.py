"""The default integrator: fixed-step exponential Runge-Kutta (gyrowave.solvers.expint), and the
fast sin/cos it relies on (gyrowave.solvers.fastmath).

Checked against independent things: exact phi-functions in 120-digit arithmetic, numpy's
sin/cos, the tight adaptive solve (tsit5 at rtol 1e-11, itself checked against SciPy in
test_verification), the energy identity of the conservative coupling, and the order of
convergence the scheme must show.
"""

import math
from decimal import Decimal, localcontext

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import random_cells
from hypothesis import HealthCheck, assume, given, settings

import gyrowave
from gyrowave import fastmath
from gyrowave.config import ConfigError, load_config
from gyrowave.edge import check_cells, derived, system_params
from gyrowave.physics.model import (
    BETA_DOT,
    N_STATE,
    damping_rate,
    initial_state,
    resolve,
    vector_field,
)
from gyrowave.solvers.batch import broadcast_params, solve_batch
from gyrowave.solvers.expint import phi_functions
from gyrowave.solvers.resolution import MAX_PHASE_PER_STEP, check_resolution
from gyrowave.solvers.solve import (
    AUDIT_LIMIT,
    STATUS_INACCURATE,
    STATUS_OK,
    STORED_STATUSES,
    SolverSettings,
)

# (omega [rad/s], B_g [N m s], spin [rpm]): mild, the headline, the stiff corner, and the
# cells where the paper grid's exprk4 error is largest (high frequency, spin and damping)
CELLS = [(0.88, 0.1, 5000.0), (4.76, 0.3, 30000.0), (5.7, 10.0, 40000.0),
         (4.72, 2.3, 40000.0), (5.7, 1.43, 40000.0), (2.0, 10.0, 5000.0)]
MILD, HEADLINE, STIFF = 0, 1, 2


def _exact_phi(k: int, z: float) -> float:
    # phi_k(z) = (e^z - sum_{j<k} z^j / j!) / z^k in 120 digits
    with localcontext() as ctx:
        ctx.prec = 120  # e^z - partial sum cancels to z^k: 1e-36 at z = -1e-12
        zd = Decimal(z)
        partial = sum(zd**j / math.factorial(j) for j in range(k))
        return float((zd.exp() - partial) / zd**k)


@pytest.mark.parametrize("z", [-1e-12, -1e-6, -0.3, -0.999, -1.0, -1.001, -3.0, -73.5, -1e4])
def test_phi_functions_match_exact_values(z):
    with jax.enable_x64(True):
        got = [float(v) for v in phi_functions(jnp.float64(z))]
    for k, g in enumerate(got, start=1):
        assert g == pytest.approx(_exact_phi(k, z), rel=4e-15, abs=0), (k, z)


def test_phi_functions_at_zero_are_the_taylor_coefficients():
    with jax.enable_x64(True):
        got = [float(v) for v in phi_functions(jnp.float64(0.0))]
    assert got == [1.0, 0.5, 1.0 / 6.0]


def test_fast_sincos_matches_numpy():
    rng = np.random.default_rng(1)
    x = np.concatenate([np.linspace(-20.0, 20.0, 400_001), rng.uniform(-1e4, 1e4, 200_000),
                        rng.uniform(-fastmath.MAX_ARG, fastmath.MAX_ARG, 200_000),
                        np.arange(-64, 65) * np.pi / 4])
    with jax.enable_x64(True):
        s, c = (np.asarray(v) for v in jax.jit(fastmath.sincos)(x))
    assert np.max(np.abs(s - np.sin(x))) <= 2.3e-16
    assert np.max(np.abs(c - np.cos(x))) <= 2.3e-16
    with jax.enable_x64(True):
        big = np.asarray(fastmath.sincos(np.array([2.0 * fastmath.MAX_ARG, np.inf, np.nan])))
    assert np.all(np.isnan(big))


def test_vector_field_is_linear_in_the_precession_rate_at_the_damping_rate(table):
    """The integrator's assumption: d(beta_ddot)/d(beta_dot) = -B_g / J everywhere."""
    cfg = load_config(None, ["pto.damping=2.3", "flywheel.spin_rpm=40000"])
    with jax.enable_x64(True):
        mp = resolve(system_params(cfg), table)
        rng = np.random.default_rng(0)
        for _ in range(5):
            y = initial_state() + jnp.asarray(rng.normal(size=N_STATE))
            jac = jax.jacfwd(lambda y: vector_field(1.3, y, mp))(y)
            hess = jax.hessian(lambda y: vector_field(1.3, y, mp)[BETA_DOT])(y)
            assert float(jac[BETA_DOT, BETA_DOT]) == pytest.approx(-float(damping_rate(mp)),
                                                                   rel=1e-14)
            assert float(jnp.max(jnp.abs(hess[BETA_DOT]))) == 0.0


@pytest.fixture(scope="module")
def cells(table):
    cfg = load_config(None)
    c = np.array(CELLS)
    sps = broadcast_params(system_params(cfg), {"omega": c[:, 0], "pto_damping": c[:, 1],
                                                 "spin_rpm": c[:, 2]})
    ref = solve_batch(sps, table, SolverSettings(solver="tsit5", rtol=1e-11, atol=1e-12))
    assert np.all(ref["status"] == STATUS_OK)
    runs = {n: solve_batch(sps, table, SolverSettings(substeps=n)) for n in (1, 2, 3, 4)}
    return ref, runs


def test_default_step_is_within_1e3_of_the_tight_adaptive_solve(cells):
    ref, runs = cells
    out = runs[3]
    assert np.all(out["status"] == STATUS_OK)
    for key in ("mean_power", "rms_power", "peak_power"):
        err = np.abs(out[key] / ref[key] - 1)
        assert np.max(err) < 1e-3, (key, err)
    for key in ("precession_min", "precession_max", "pitch_amplitude"):
        np.testing.assert_allclose(out[key], ref[key], rtol=2e-4)
    assert np.all(out["num_steps"] == 3 * 4000)


def test_order_of_convergence(cells):
    """Order 4 where the damping is mild (a classical RK4 there); at the stiff corner the
    explicit gyroscopic coupling (|h| / J ~ 2 500 1/s) costs orders: measured 2.2."""
    ref, runs = cells
    err = {n: np.abs(runs[n]["mean_power"] / ref["mean_power"] - 1) for n in (2, 4)}
    order = np.log2(err[2] / err[4])
    assert order[MILD] > 3.5 and order[HEADLINE] > 3.5, order
    assert order[STIFF] > 1.8, order


def _explicit_rk4(mp, h: float, n: int):
    """Classical RK4 on the model's vector field at the fixed step h [s], n steps from rest:
    what exprk4 would be without its exact treatment of the damping term."""

    def step(y, i):
        t = jnp.asarray(i, dtype=float) * h
        k1 = vector_field(t, y, mp)
        k2 = vector_field(t + h / 2, y + h / 2 * k1, mp)
        k3 = vector_field(t + h / 2, y + h / 2 * k2, mp)
        k4 = vector_field(t + h, y + h * k3, mp)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return y, y[BETA_DOT]

    with jax.enable_x64(True):
        _, rates = jax.jit(lambda: jax.lax.scan(step, initial_state(), jnp.arange(n)))()
    return np.asarray(rates)


def test_stable_far_beyond_the_explicit_limit(cells, table):
    """One step per output step, h = 0.05 s, at the stiff corner: lambda h = 73.5 for the
    resolved cell, where an explicit RK4 step must keep lambda h < 2.79. Classical RK4 on
    the same vector field at that step blows up within the first 10 s; exprk4 stays finite
    and within 1e-3 of the tight solve."""
    ref, runs = cells
    h = 0.05
    omega, bg, rpm = CELLS[STIFF]
    cfg = load_config(None, [f"wave.omega={omega}", f"pto.damping={bg}",
                             f"flywheel.spin_rpm={rpm}"])
    with jax.enable_x64(True):
        mp = resolve(system_params(cfg), table)
        lam_h = h * float(damping_rate(mp))
    assert lam_h == pytest.approx(73.5, abs=0.1)
    rates = _explicit_rk4(mp, h, 200)
    assert not np.all(np.isfinite(rates)) or np.max(np.abs(rates)) > 1e10
    out = runs[1]
    assert np.all(out["status"] == STATUS_OK)
    assert abs(out["mean_power"][STIFF] / ref["mean_power"][STIFF] - 1) < 1e-3


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow],
          derandomize=True)
@given(cell=random_cells(pto_inertia_min=0.003))
def test_energy_balance_closes_at_the_default_step(table, cell):
    """For the conservative coupling the residual is pure integration error (at most 3.9e-5
    on the paper grid): wherever the resolution guard accepts the step it is within the
    audit's limit, and where it is above 1e-5, at twice the substeps it falls as exprk4's
    fourth order says (by 16x; at least 8x asked).

    The guard reads the linear frequencies, so a cell whose precession swings across most of
    the gimbal's range sits nearer the limit: (4 rad/s, B_g 0.1, 34 096 rpm, a 0.156 m, sine
    law 0.5, J 0.003) has 1.00e-4 at 3 substeps, 5.8e-6 at 6 (the same mean power to 4
    digits)."""
    cfg = load_config(None).replace(**cell)
    try:
        check_cells(system_params(cfg), table, SolverSettings(), "conservative")
    except ConfigError:
        assume(False)
    sps = broadcast_params(system_params(cfg), {}, n=1)
    out = solve_batch(sps, table, SolverSettings())
    # integrated well: ok, or outside the model (a random cell may pitch beyond 10 deg),
    # whose metrics are kept
    assert out["status"][0] in STORED_STATUSES
    assert abs(out["energy_residual"][0]) < AUDIT_LIMIT
    assert out["mean_power"][0] <= out["power_bound"][0]
    res = abs(out["energy_residual"][0])
    if res > 1e-5:  # below, terms of up to ~1e-7 that do not scale with h^4 show
        fine = solve_batch(sps, table, SolverSettings(substeps=2 * SolverSettings().substeps))
        assert abs(fine["energy_residual"][0]) < res / 8, (res, fine["energy_residual"][0])


def test_a_step_too_coarse_for_the_gyroscopic_oscillation_is_refused(table):
    """An explicit simulation.substeps = 3 at 80 000 rpm is refused naming the value that
    would do; automatic substeps (0) pick that value (issue 16)."""
    from gyrowave.edge import prepare

    cfg = load_config(None, ["flywheel.spin_rpm=80000"])
    freq = float(derived(system_params(cfg), table)["coupled"])
    need = math.ceil(freq * 0.05 / MAX_PHASE_PER_STEP)
    assert freq * 0.05 / 3 > MAX_PHASE_PER_STEP and need > 3
    with pytest.raises(ConfigError, match=rf"simulation.substeps = 3: the coupled precession-pitch "
                                          rf"frequency "
                                          rf"reaches {freq:.3g} rad/s.*set simulation.substeps "
                                          rf">= {need} \(0 chooses it\), or simulation.solver "
                                          rf"= 'tsit5'"):
        gyrowave.simulate(cfg.replace(**{"simulation.substeps": 3}))
    assert prepare(cfg, table).settings.substeps == need
    check_resolution(derived(system_params(cfg), table), 0.05, need, "conservative")
    with pytest.raises(ConfigError, match="simulation.substeps"):
        check_resolution(derived(system_params(cfg), table), 0.05, need - 1, "conservative")


@pytest.mark.slow
def test_accuracy_holds_up_to_the_resolution_limit(table):
    """Spin raised to 71 000 rpm (omega h = 1.09 at the default step, just inside the
    guard; 72 000 rpm with the 1 080-panel table, whose A55 was 5 % high): 15 cells over
    frequency and damping stay within 1e-3 of the tight solve."""
    c = np.array([(w, b, 71000.0) for w in (3.0, 4.7, 5.7) for b in (0.1, 0.3, 1.4, 4.0, 10.0)])
    sps = broadcast_params(system_params(load_config(None)),
                           {"omega": c[:, 0], "pto_damping": c[:, 1], "spin_rpm": c[:, 2]})
    phase = derived(sps, table)["coupled"] * 0.05 / 3
    assert 1.05 < phase.max() <= MAX_PHASE_PER_STEP
    ref = solve_batch(sps, table, SolverSettings(solver="tsit5", rtol=1e-10, atol=1e-11))
    out = solve_batch(sps, table, SolverSettings())
    # measured worst 6.5e-4 (converged table, 71 000 rpm)
    assert np.max(np.abs(out["mean_power"] / ref["mean_power"] - 1)) < 1e-3


# the published coupling's worst cell of the paper grid at h = 1/60 s (5 % off there), the
# headline case, the pinned limit-beating case, the low-frequency claim of the paper
PUBLISHED = [(2.3555102040816327, 0.16237767391887217, 40000.0), (4.76, 0.3, 30000.0),
             (5.7, 1.0, 40000.0), (0.88, 0.1, 40000.0)]


def test_published_coupling_needs_and_gets_a_finer_step(table):
    """The published equations create energy and drive the gimbal harder than the linear
    frequencies say: at h = 1/60 s the worst grid cell is 5 % off, and the energy audit
    (exact for both readings with the coupling's work) marks a cell inaccurate; the
    automatic step for this coupling (1/240 s) is within 1e-3 everywhere; one step per
    output step is caught by the audit, never stored as a number."""
    cfg = load_config(None, ["simulation.coupling='published'"])
    c = np.array(PUBLISHED)
    sps = broadcast_params(system_params(cfg), {"omega": c[:, 0], "pto_damping": c[:, 1],
                                                 "spin_rpm": c[:, 2]})
    ref = solve_batch(sps, table, SolverSettings(solver="tsit5"))
    assert np.all(np.abs(ref["integration_error"]) < 1e-7)
    auto = SolverSettings.from_config(cfg)
    assert auto.substeps == 12
    out = solve_batch(sps, table, auto)
    # integrated well (the published reading's cells may lie outside the model; their
    # metrics are kept)
    assert np.all(np.isin(out["status"], STORED_STATUSES))
    assert np.max(np.abs(out["mean_power"] / ref["mean_power"] - 1)) < 1e-3
    assert np.all(np.abs(out["integration_error"]) < 1e-5)
    coarse = solve_batch(sps, table, SolverSettings(substeps=1))
    assert np.all(coarse["status"] == STATUS_INACCURATE)
    assert np.all(np.isnan(coarse["mean_power"]))
    with pytest.raises(ConfigError, match=r"coupling = 'published'.*substeps >= 12"):
        gyrowave.simulate(cfg, {"simulation.substeps": 3})
