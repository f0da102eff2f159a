"""The three readings of eq. 9 side by side (docs/theory.md section 3.4).

The literal reading, (I_g - I_zz) beta_ddot + B_g beta_dot + C_g = - h phi_dot sin(beta),
has J = 0 for Table I and is integrated in its first-order form. Checked here against the
independent SciPy implementation (gyrowave.solvers.reference), by its own energy audit (passive:
the coupling does no work), against the absorption limit, and at the edge (a negative
inertia and a zero damping refused).
"""

import numpy as np
import pytest

from gyrowave.config import ConfigError, load_config
from gyrowave.edge import system_params
from gyrowave.physics.model import precession_rate, resolve, vector_field
from gyrowave.solvers.batch import broadcast_params, solve_batch
from gyrowave.solvers.reference import reference_solve
from gyrowave.solvers.solve import STATUS_OK, SolverSettings

# (omega [rad/s], B_g [N m s], spin [rpm]): the headline case, the limit-breaking cell of
# the published reading, the low-frequency cell, and the fastest first-order rates of the
# paper grid ((c + h^2/M)/B_g up to 126.7 1/s, h * rate = 2.11 at the default step 1/60 s,
# converged table; 124.5 and 2.08 with the 1 080-panel one).
CELLS = [(4.76, 0.3, 30000.0), (5.7, 1.0, 40000.0), (0.88, 0.1, 40000.0),
         (4.72, 0.1, 40000.0), (5.7, 0.1, 40000.0)]
EXPRK4 = SolverSettings(substeps=3)  # the default step for every reading but published
TSIT5 = SolverSettings(solver="tsit5")


def _cfg(coupling="literal", **kv):
    return load_config(None, [f"simulation.coupling={coupling}",
                              *(f"{k}={v}" for k, v in kv.items())])


def _batch(table, settings, coupling="literal", cells=CELLS):
    c = np.array(cells)
    sps = broadcast_params(system_params(_cfg(coupling)),
                           {"omega": c[:, 0], "pto_damping": c[:, 1], "spin_rpm": c[:, 2]})
    return solve_batch(sps, table, settings)


@pytest.fixture(scope="module")
def literal(table):
    return {"exprk4": _batch(table, EXPRK4), "tsit5": _batch(table, TSIT5)}


@pytest.fixture(scope="module")
def references(table):
    out = []
    for w, bg, rpm in CELLS:
        mp = resolve(system_params(_cfg(**{"wave.omega": w, "pto.damping": bg,
                                           "flywheel.spin_rpm": rpm})), table)
        out.append(reference_solve(mp, 200.0, 0.05, 100.0, rtol=1e-10, atol=1e-11))
    return out


def test_table_i_gives_the_first_order_form(table):
    sp = system_params(_cfg())
    assert sp.first_order and float(sp.pto_inertia - sp.transverse_inertia) == 0.0
    mp = resolve(sp, table)
    assert float(mp.gimbal_inertia) == 0.0
    # the printed equation with J = 0: B_g beta_dot + C_g = - h phi_dot sin(beta)
    y = np.array([0.01, 0.2, 1.3, 0.0, 0, 0, 0, 0, 0])
    bd = float(precession_rate(y, mp))
    lhs = float(mp.pto_damping) * bd + (-5.0 * np.cos(1.3))
    assert lhs == pytest.approx(-float(mp.momentum) * 0.2 * np.sin(1.3), rel=1e-13)
    f = np.asarray(vector_field(3.0, y, mp))
    assert f[2] == pytest.approx(bd, rel=1e-15) and f[3] == 0.0  # slot 3 not integrated
    assert not system_params(_cfg("conservative")).first_order


@pytest.mark.parametrize("solver", ["exprk4", "tsit5"])
def test_literal_first_order_agrees_with_the_reference(literal, references, solver):
    """Mean and rms power, roll moment and drive power rms against SciPy (rtol 1e-10).

    exprk4 at its default step: mean and rms power within 5e-4 (measured worst 7.0e-5 in
    mean power, at 4.72/0.1/40 000: as accurate as the conservative reading's exprk4,
    3.7e-4 at 5.7/1/40 000); the roll moment and drive power rms within 2e-3 (measured
    1.0e-3, roll moment at the fastest first-order rate, 5.7/0.1/40 000, h lambda 2.11;
    2.8e-4 at 4.72/0.1/40 000). Tsit5 within 1e-6 in the quadratures; the sampled rms
    values (trapezoidal rule on the 0.05 s output grid) within 1e-4 (measured sampling
    error <= 3.1e-5 on these cells, both readings)."""
    out = literal[solver]
    assert np.all(out["status"] == STATUS_OK)
    for i, ref in enumerate(references):
        for k in ("mean_power", "rms_power", "roll_moment_rms", "drive_power_rms"):
            if solver == "exprk4":
                rel = 5e-4 if k in ("mean_power", "rms_power") else 2e-3
            else:
                rel = 1e-6 if k in ("mean_power", "rms_power") else 1e-4
            assert out[k][i] == pytest.approx(ref[k], rel=rel), (CELLS[i], k)


def test_literal_is_passive(literal, references):
    """Its own energy audit: E without the precession kinetic energy, G = 0. The balance
    closes (the reference to 1e-11, exprk4 to its integration error) and no cell beats the
    absorption limit."""
    out = literal["tsit5"]
    for ref in references:
        assert abs(ref["energy_residual"]) < 1e-9
    # relative to the energy dissipated, which at 0.88 rad/s is only 6e-4 J: 2e-7 there
    assert np.all(np.abs(out["energy_residual"]) < 1e-6)
    assert np.all(np.abs(out["integration_error"]) < 1e-6)  # measured worst 9.5e-8
    assert np.all(np.abs(literal["exprk4"]["integration_error"]) < 1e-4)
    assert np.all(out["mean_power"] <= out["power_bound"])


def test_literal_headline_numbers(literal):
    """The figures the docs quote (measured on the shipped, converged table, over whole
    periods): 1.254 W at the headline case (1.257 W over the former window [100, 200] s,
    1.248 W with the 1 080-panel table), 2.09 W at the published reading's
    limit-breaking cell, ~6e-6 W at 0.88 rad/s."""
    p = literal["tsit5"]["mean_power"]
    assert p[0] == pytest.approx(1.254, abs=5e-4)
    assert p[1] == pytest.approx(2.089, abs=5e-4)
    assert p[2] < 1e-5


def test_literal_second_order_agrees_with_the_reference(table):
    """I_g > I_zz: the literal reading is second order with J = I_g - I_zz."""
    case = {"wave.omega": 3.0, "pto.damping": 1.0, "flywheel.spin_rpm": 10000.0,
            "pto.inertia": 0.0068}
    sp = system_params(_cfg(**case))
    assert not sp.first_order
    mp = resolve(sp, table)
    assert float(mp.gimbal_inertia) == pytest.approx(0.0034, rel=1e-12)
    out = solve_batch(broadcast_params(sp, {}, n=1), table, TSIT5)
    ref = reference_solve(mp, 200.0, 0.05, 100.0, rtol=1e-10, atol=1e-11)
    assert out["status"][0] == STATUS_OK
    assert out["mean_power"][0] == pytest.approx(ref["mean_power"], rel=1e-6)
    assert abs(out["integration_error"][0]) < 1e-7


def test_negative_literal_inertia_is_refused():
    with pytest.raises(ConfigError, match="pto.inertia - flywheel.transverse_inertia"):
        system_params(_cfg(**{"pto.inertia": 0.001}))
    with pytest.raises(ConfigError, match="pto.damping"):
        system_params(_cfg(**{"pto.damping": 0.0}))
    # the other readings add the inertias: the same values are fine there
    assert system_params(_cfg("conservative", **{"pto.inertia": 0.001})) is not None


def test_simulate_runs_the_literal_reading():
    import gyrowave

    r = gyrowave.simulate(None, {"simulation.coupling": "literal", "simulation.duration": 20.0,
                                 "simulation.average_from": 10.0, "simulation.ramp": 5.0})
    assert r.ok and "literal" in r.summary_line()
    # the series carries beta_dot from the precession equation, not the unused state slot
    assert np.max(np.abs(r.precession_rate)) > 0.1
    np.testing.assert_allclose(r.power, 0.3 * r.precession_rate**2)


def test_first_order_step_guard(table):
    """resolution.check_first_order: the paper grid's fastest first-order cells (B_g 0.1,
    40 000 rpm: (c + h^2/M)/B_g up to 126.7 1/s at 5.7 rad/s, h lambda = 2.11) pass at the
    default step; twice the rate (B_g = 0.05 N m s: h lambda = 4.2, beyond RK4's real
    stability limit 2.79) is refused."""
    from gyrowave.edge import resolved
    from gyrowave.physics.derived import first_order_rate
    from gyrowave.solvers.resolution import check_first_order

    grid = broadcast_params(system_params(_cfg()), {
        "omega": np.linspace(0.88, 5.7, 50), "pto_damping": np.full(50, 0.1),
        "spin_rpm": np.full(50, 40000.0)})
    rates = first_order_rate(resolved(grid, table))
    assert 120 < np.max(rates) < 130
    check_first_order(rates, 0.05, 3)
    with pytest.raises(ConfigError, match="simulation.substeps >= 6"):
        check_first_order(2 * rates, 0.05, 3)
    assert np.all(first_order_rate(resolved(system_params(_cfg("conservative")), table)) == 0)
