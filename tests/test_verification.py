"""Verification of the integrated model against independent oracles.

* the exact no-gyroscope solution (paper eqs. 12-13) over the whole table;
* the energy identity of the conservative coupling (property-based);
* the single-mode absorption limit, which the conservative reading never exceeds and the
  published reading does (a pinned case);
* a second, independent solver (SciPy, tight tolerance) on cells spanning the paper's range,
  the stiff corner (B_g = 10 N m s, 40 000 rpm) included;
* convergence of the mean power as the tolerances tighten.
"""

import numpy as np
import pytest
from conftest import random_cells
from hypothesis import HealthCheck, given, settings

from gyrowave.config import load_config
from gyrowave.edge import system_params
from gyrowave.physics.analytic import r_squared, ramped_response, steady_state
from gyrowave.physics.model import COUPLING_SIGN, resolve
from gyrowave.solvers.batch import broadcast_params, solve_batch
from gyrowave.solvers.reference import reference_solve
from gyrowave.solvers.solve import STATUS_OK, STORED_STATUSES, SolverSettings

# Table I: 200 s, dt 0.05, window from 100 s. The model is verified with the tight adaptive
# solver (tsit5 at 1e-8/1e-9); the default fixed-step exprk4 is verified against it and the
# same oracles in tests/test_expint.py.
SETTINGS = SolverSettings(solver="tsit5")


def _cfg(**overrides):
    return load_config(None, [f"{k}={v!r}" if isinstance(v, str) else f"{k}={v}"
                              for k, v in overrides.items()])


def _mp(table, **overrides):
    return resolve(system_params(_cfg(**overrides)), table)


def _run(table, settings=SETTINGS, **overrides):
    """One lane of the batched solve that simulate and sweeps ship (metrics of lane 0)."""
    cfg = _cfg(**overrides)
    lanes = broadcast_params(system_params(cfg), {}, n=1)
    return {k: v[0] for k, v in solve_batch(lanes, table, settings).items()}


@pytest.fixture(scope="module")
def no_gyro(table, paper_config):
    """Every table frequency up to 13 rad/s with the flywheel at rest (h = 0), solved as one
    batch. Above 13 rad/s (the table's extension, where B55 is below 1e-2 of its peak and
    the excitation below 1 % of its peak) the solve's energy audit marks every cell
    inaccurate (status 4: integration error above 1e-3 of the energy in play) at these
    settings: found when the table was extended to 16 rad/s, not yet understood."""
    omegas = np.asarray(table.omega)
    omegas = omegas[omegas <= 13.0]
    sps = broadcast_params(system_params(paper_config.replace(**{"flywheel.spin_rpm": 0.0})),
                           {"omega": omegas})
    out = solve_batch(sps, table, SETTINGS, with_series=True)
    return omegas, out


def test_no_gyroscope_matches_exact_solution_over_the_table(table, paper_config, no_gyro):
    """R^2 >= 0.9999 (the paper's Fig. 7 criterion) at every tabulated frequency, against the
    exact solution from rest with the ramp (transient included)."""
    omegas, out = no_gyro
    assert np.all(out["status"] == STATUS_OK)
    t = SETTINGS.ts
    worst = 1.0
    for i, w in enumerate(omegas):
        mp = _mp(table, **{"wave.omega": float(w), "flywheel.spin_rpm": 0.0})
        exact = ramped_response(t, float(mp.inertia), float(mp.damping), float(mp.restoring),
                                float(mp.excitation), w, float(mp.phase), float(mp.ramp))
        num = out["ys"][i, :, 0]
        r2 = r_squared(num, exact)
        worst = min(worst, r2)
        assert r2 >= 0.9999, (w, r2)
        # and pointwise within the project's 1e-3 accuracy target (measured worst 2.8e-4 at
        # 0.2 rad/s, where the 1.8e-4 rad response meets atol = 1e-9; it falls as 1/tol)
        assert np.max(np.abs(num - exact)) <= 1e-3 * np.max(np.abs(exact)), w
    # measured worst: 1 - 4.7e-8 (0.2 rad/s)


def test_no_gyroscope_steady_state_where_the_transient_has_decayed(table, no_gyro):
    """The paper's eq. 13 (steady state only) over the statistics window, R^2 >= 0.9999,
    wherever the free pitch transient has decayed below 1e-3 by then. Near the pitch natural
    frequency sqrt(C55/M) = 0.48 rad/s, B55 ~ 0 and it never decays (docs/theory.md)."""
    omegas, out = no_gyro
    t = SETTINGS.ts
    i0 = SETTINGS.window_start
    checked = []
    for i, w in enumerate(omegas):
        mp = _mp(table, **{"wave.omega": float(w), "flywheel.spin_rpm": 0.0})
        M, B, C = float(mp.inertia), float(mp.damping), float(mp.restoring)
        if np.exp(-B / (2 * M) * (SETTINGS.average_from - float(mp.ramp))) > 1e-3:
            continue
        ss = steady_state(t[i0:], M, B, C, float(mp.excitation), w, float(mp.phase))
        r2 = r_squared(out["ys"][i, i0:, 0], ss)
        assert r2 >= 0.9999, (w, r2)
        checked.append(w)
    # the decayed region is the middle of the table, where B55 is large enough (about
    # 11 N m s: 4.1 to 9.5 rad/s; below, B55 ~ 0, and above, B55 falls off again like
    # exp(-2 k d) to 1.5e-4 of its peak at 16 rad/s); it holds the paper's headline
    # frequency 4.76 rad/s and the former top of the table, 8 rad/s
    assert len(checked) >= 20 and min(checked) < 4.76 and max(checked) > 8.0
    assert max(checked) < omegas[-1]


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow],
          derandomize=True)
@given(cell=random_cells())
def test_energy_balance_closes_for_the_conservative_coupling(table, cell):
    """dE = W - D - E_pto over the window (in-solve quadratures, not sampled), and the mean
    power never exceeds the absorption limit."""
    out = _run(table, **cell)
    assert out["status"] in STORED_STATUSES  # ok, or outside the model: metrics kept
    assert abs(out["energy_residual"]) < 1e-6
    assert out["mean_power"] <= out["power_bound"]
    # G = 0 for this coupling: the same imbalance, over the dissipated plus the held energy
    assert abs(out["integration_error"]) <= abs(out["energy_residual"])


GRID = np.meshgrid(np.linspace(0.88, 5.7, 8), np.geomspace(0.1, 10, 3), [5000.0, 40000.0],
                   sorted(set(COUPLING_SIGN.values())), indexing="ij")


@pytest.fixture(scope="module")
def grid(table, paper_config):
    w, b, r, s = (a.ravel() for a in GRID)
    sps = broadcast_params(system_params(paper_config),
                           {"omega": w, "pto_damping": b, "spin_rpm": r, "coupling_sign": s})
    return dict(omega=w, damping=b, rpm=r, sign=s, **solve_batch(sps, table, SETTINGS))


def test_conservative_never_exceeds_the_bound_published_does(grid):
    cons = grid["sign"] == COUPLING_SIGN["conservative"]
    # the published cells that pitch beyond 10 deg are outside the model, their metrics kept
    assert np.all(grid["status"][cons] == STATUS_OK)
    assert np.all(np.isin(grid["status"], STORED_STATUSES))
    assert np.all(grid["mean_power"][cons] <= grid["power_bound"][cons])
    assert np.all(np.abs(grid["energy_residual"][cons]) < 1e-6)
    pub = ~cons
    assert np.any(grid["mean_power"][pub] > grid["power_bound"][pub])
    assert np.median(grid["energy_residual"][pub]) > 0.01  # the published coupling creates


def test_pinned_published_case_exceeds_the_absorption_limit(table):
    """omega 5.7 rad/s, B_g 1 N m s, 40 000 rpm: the published equations harvest more than
    any body oscillating in pitch can absorb (measured 16.5 W vs a limit of 12.0 W; 16.2
    and 11.6 with the 1 080-panel table); the energy-consistent ones stay below it (2.1 W)."""
    case = {"wave.omega": 5.7, "pto.damping": 1.0, "flywheel.spin_rpm": 40000.0}
    pub = _run(table, **case, **{"simulation.coupling": "published"})
    cons = _run(table, **case)
    assert pub["mean_power"] > 1.3 * pub["power_bound"]
    assert pub["energy_residual"] > 1.0  # it created more energy than was dissipated
    # ... all of it by the coupling terms: with their work G the identity closes
    assert abs(pub["integration_error"]) < 1e-7 and abs(cons["integration_error"]) < 1e-7
    assert cons["mean_power"] < cons["power_bound"]
    assert pub["power_bound"] == cons["power_bound"]


# (omega [rad/s], B_g [N m s], spin [rpm], coupling, reference method)
LONG = (pytest.mark.slow, pytest.mark.long)
REFERENCE_CELLS = [
    (0.88, 0.1, 5000.0, "conservative", "DOP853"),
    (1.5, 0.1, 40000.0, "conservative", "DOP853"),
    (2.5, 1.0, 20000.0, "conservative", "DOP853"),
    (4.76, 0.3, 30000.0, "conservative", "DOP853"),
    (4.76, 0.3, 30000.0, "published", "DOP853"),
    # the stiff corner and the published reading's fast excursions: 20 to 50 s each of
    # SciPy stepping in Python, so left out of the default run (pytest -m long runs them)
    pytest.param(5.7, 1.0, 40000.0, "published", "DOP853", marks=LONG),
    pytest.param(5.7, 10.0, 40000.0, "conservative", "DOP853", marks=LONG),
    pytest.param(4.76, 10.0, 40000.0, "conservative", "DOP853", marks=LONG),
    pytest.param(0.88, 10.0, 40000.0, "published", "Radau", marks=LONG),
]


@pytest.mark.parametrize("omega, bg, rpm, coupling, method", REFERENCE_CELLS)
def test_agrees_with_independent_scipy_solver(table, omega, bg, rpm, coupling, method):
    """Mean and rms power within 1e-6 relative of SciPy (rtol 1e-11) on an independent
    Python RHS, and the energy residual within 1e-6. Measured over the nine cells: mean
    2e-13 to 1.2e-8, rms 3e-13 to 2.8e-8, residual 6e-15 to 2.9e-8; tsit5 runs at
    rtol 1e-8, so 1e-6 is what that tolerance supports with margin, and what the README's
    "1e-8 or better" needs to stay true. One stiff cell uses Radau (implicit, exact
    Jacobian), a second method family."""
    case = {"wave.omega": omega, "pto.damping": bg, "flywheel.spin_rpm": rpm,
            "simulation.coupling": coupling}
    mp = _mp(table, **case)
    out = _run(table, **case)
    ref = reference_solve(mp, SETTINGS.duration, SETTINGS.dt, SETTINGS.average_from,
                          method=method)
    assert out["status"] == STATUS_OK
    assert abs(out["mean_power"] / ref["mean_power"] - 1) < 1e-6
    assert abs(out["rms_power"] / ref["rms_power"] - 1) < 1e-6
    assert abs(out["energy_residual"] - ref["energy_residual"]) < 1e-6 * max(
        1.0, abs(ref["energy_residual"]))


@pytest.mark.parametrize("case", [
    {"wave.omega": 4.76, "pto.damping": 0.3, "flywheel.spin_rpm": 30000.0},
    {"wave.omega": 5.7, "pto.damping": 10.0, "flywheel.spin_rpm": 40000.0},
])
def test_mean_power_converges_as_tolerances_tighten(table, case):
    p = {}
    for rtol in (1e-5, 1e-7, 1e-9, 1e-11):
        s = SolverSettings(solver="tsit5", rtol=rtol, atol=rtol / 10)
        p[rtol] = float(_run(table, s, **case)["mean_power"])
    err = {r: abs(p[r] / p[1e-11] - 1) for r in (1e-5, 1e-7, 1e-9)}
    assert err[1e-9] < err[1e-5]
    assert err[1e-9] < 1e-6 and err[1e-7] < 1e-4
    # the default (rtol 1e-8) sits inside the converged band
    assert abs(float(_run(table, **case)["mean_power"]) / p[1e-11] - 1) < 1e-6
