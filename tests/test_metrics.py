"""The assumption metrics of every run and cube (docs/theory.md section 4, "Assumption metrics"):

* ``roll_moment_rms`` [N m]: rms of the roll reaction h beta_dot cos(beta) that the 1-DOF
  model drops (eq. 8, row 1);
* ``drive_power_rms`` [W]: rms of the power h d/dt(phi_dot cos beta) the spin motor
  exchanges with the gimbal to hold psi_dot constant;
* ``transient_share`` [-]: Delta E / (tau mean_power), the change of stored mechanical energy
  over the window relative to the energy harvested in it.

The first two are sampled on the output grid (trapezoidal rule) by the JAX path; the
reference integrates them as exact quadratures from its own equations, so the comparison
checks both the formulas and the sampling error.
"""

import numpy as np
import pytest

from gyrowave.batch import broadcast_params, solve_batch
from gyrowave.config import load_config
from gyrowave.model import resolve, system_params
from gyrowave.reference import reference_solve
from gyrowave.solve import (
    METRIC_UNITS,
    METRICS,
    STATUS_OK,
    TRANSIENT_FLAG,
    SolverSettings,
    not_settled,
)
from gyrowave.study.run import RunResult
from gyrowave.study.sweeper import summary_line

# the headline case, the low-frequency cell whose pitch mode has not decayed by 100 s, and
# the cell whose window gains energy
CELLS = [(4.76, 0.3, 30000.0), (1.5, 0.1, 40000.0), (2.5, 0.3, 20000.0)]
SETTINGS = SolverSettings(substeps=3)


def _case(w, bg, rpm):
    return {"wave.omega": w, "pto.damping": bg, "flywheel.spin_rpm": rpm}


@pytest.fixture(scope="module")
def solved(table):
    c = np.array(CELLS)
    sps = broadcast_params(system_params(load_config(None)),
                           {"omega": c[:, 0], "pto_damping": c[:, 1], "spin_rpm": c[:, 2]})
    out = solve_batch(sps, table, SETTINGS)
    refs = []
    for cell in CELLS:
        cfg = load_config(None, [f"{k}={v}" for k, v in _case(*cell).items()])
        refs.append(reference_solve(resolve(system_params(cfg), table), 200.0, 0.05, 100.0,
                                    rtol=1e-10, atol=1e-11))
    return out, refs


def test_metrics_are_declared_with_units():
    for k, unit in (("roll_moment_rms", "N m"), ("drive_power_rms", "W"),
                    ("transient_share", "1")):
        assert k in METRICS and METRIC_UNITS[k] == unit


def test_metrics_agree_with_the_reference_quadratures(solved):
    """Within 5e-4 (exprk4 at its default step; the sampling alone is <= 3.1e-5, see
    tests/test_readings.py); transient share within 1e-3 absolute; power drift (the
    halves of the same whole-period window, which the reference finds on its own) within
    1e-7 W."""
    out, refs = solved
    assert np.all(out["status"] == STATUS_OK)
    for i, ref in enumerate(refs):
        for k in ("roll_moment_rms", "drive_power_rms"):
            assert out[k][i] == pytest.approx(ref[k], rel=5e-4), (CELLS[i], k)
        assert abs(out["transient_share"][i] - ref["transient_share"]) < 1e-3, CELLS[i]
        assert out["window_periods"][i] == ref["window_periods"], CELLS[i]
        assert abs(out["power_drift"][i] - ref["power_drift"]) < 1e-7, CELLS[i]


def test_measured_values_quoted_in_the_docs(solved):
    """The headline case drops a 7.60 N m rms roll moment and exchanges 6.77 W rms with
    the spin drive against 1.30 W harvested (converged table; 7.55 and 6.72 with the
    1 080-panel one); over whole periods the stored energy of the three cells changes by
    +0.46 % (ω 1.5, the free pitch mode still being harvested), -0.12 % and 0.000 % of the
    harvest (docs/theory.md section 4): none is flagged as not settled."""
    out, _ = solved
    assert out["roll_moment_rms"][0] == pytest.approx(7.60, abs=0.01)
    assert out["drive_power_rms"][0] == pytest.approx(6.77, abs=0.01)
    assert out["drive_power_rms"][0] > 5 * out["mean_power"][0]
    assert out["transient_share"][1] == pytest.approx(0.0046, abs=5e-5)
    assert out["transient_share"][2] == pytest.approx(-0.0012, abs=5e-5)
    assert abs(out["transient_share"][0]) < 1e-6
    assert not np.any(not_settled(out["transient_share"], out["power_drift_share"]))
    assert np.all(np.abs(out["transient_share"]) < TRANSIENT_FLAG)


def test_no_harvest_gives_nan_share_and_a_good_status(table):
    """h = 0: nothing is harvested, the share is undefined (NaN), the run is still ok."""
    sps = broadcast_params(system_params(load_config(None)), {"spin_rpm": np.zeros(3),
                                                             "omega": np.array([1.0, 3.0, 5.0])})
    out = solve_batch(sps, table, SETTINGS)
    assert np.all(out["status"] == STATUS_OK)
    assert np.all(np.isnan(out["transient_share"]))
    assert np.all(out["roll_moment_rms"] == 0) and np.all(out["drive_power_rms"] == 0)


def _result(share, drift=0.0):
    cfg = load_config(None)
    summary = {k: 1.0 for k in METRICS}
    summary.update(status=STATUS_OK, num_steps=1, transient_share=share,
                   power_drift_share=drift)
    return RunResult(cfg, {}, summary, SolverSettings())


def test_run_summary_line_flags_unsettled_cells():
    assert "NOT SETTLED" in _result(-0.18).summary_line()
    assert "-18.0%" in _result(-0.18).summary_line()
    assert "NOT SETTLED" not in _result(0.005).summary_line()
    # the drift alone flags too, and the line gives it and the way forward
    line = _result(0.0, 0.0123).summary_line()
    assert "NOT SETTLED" in line and "+1.23% (power_drift)" in line
    assert "simulation.start = 'steady'" in line
    assert "NOT WHOLE PERIODS" not in line
    assert "NOT WHOLE PERIODS" in RunResult(
        load_config(None), {}, {**_result(0.0).summary, "window_periods": 0.0},
        SolverSettings()).summary_line()


def test_not_settled_criterion():
    share = np.array([0.0, 0.011, -0.011, 0.0, 0.0, np.nan, np.nan])
    drift = np.array([0.0, 0.0, 0.0, 0.011, -0.011, np.nan, 0.02])
    np.testing.assert_array_equal(not_settled(share, drift),
                                  [False, True, True, True, True, False, True])


def test_sweep_summary_line_counts_unsettled_cells():
    base = dict(cells=10, ok=10, failed={}, not_computed=0, wall_s=None, computed=None)
    line = summary_line({**base, "not_settled": 3, "not_settled_drift": 0.0054}, "c.h5")
    assert "3 not settled: their halves' means within 0.54% (power_drift)" in line
    assert "simulation.start = 'steady'" in line
    assert "not settled" not in summary_line({**base, "not_settled": 0}, "c.h5")
    assert "2 averaged over less than two wave periods" in summary_line(
        {**base, "not_whole_periods": 2}, "c.h5")
