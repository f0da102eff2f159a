"""Whole-period statistics windows, the power drift and the steady start (docs/theory.md
section 4, "Statistics" and "Settling").

The window of every cell is the largest even number 2m of wave periods after
``simulation.average_from`` (``solve.window_times``), its ends solved for exactly; its two
halves (m periods each) give ``power_drift``. ``simulation.start = "steady"`` starts from
the linear steady state of pitch and precession. Each number here is checked against
something computed independently: a 2x2 complex solve written again with numpy, the SciPy
reference (gyrowave.solvers.reference), or the run's own time series.
"""

import h5py
import numpy as np
import pytest

import gyrowave
from gyrowave.cli import main
from gyrowave.config import ConfigError, load_config
from gyrowave.edge import system_params
from gyrowave.physics.model import mechanical_energy, resolve
from gyrowave.solvers.reference import reference_solve
from gyrowave.solvers.solve import not_settled, window_times

LOW = {"wave.omega": 1.5, "pto.damping": 0.1, "flywheel.spin_rpm": 40000.0}


def test_window_is_an_even_number_of_whole_periods():
    for omega in (0.88, 1.5, 4.76, 5.7):
        t_w, t_m, n = (float(v) for v in window_times(omega, 200.0, 100.0))
        period = 2 * np.pi / omega
        assert n % 2 == 0 and n >= 2
        assert t_w >= 100.0 and t_w - period * 2 < 100.0  # the most that fits after 100 s
        np.testing.assert_allclose(200.0 - t_w, n * period, rtol=1e-12)
        np.testing.assert_allclose(t_m - t_w, 200.0 - t_m, rtol=1e-12)
    # fewer than two periods after average_from: the window as given, flagged by 0 periods
    t_w, t_m, n = (float(v) for v in window_times(1.0, 20.0, 15.0))
    assert (t_w, t_m, n) == (15.0, 17.5, 0.0)


def _linear_steady_power(cfg, table):
    # the linearised coupled pair written again (numpy, small angles, linear spring at
    # beta = pi/2): mean PTO power 1/2 B_g omega^2 |X|^2 of the steady state
    mp = resolve(system_params(cfg), table)
    w, h, s = float(mp.omega), float(mp.momentum), float(mp.coupling_sign)
    a = np.array([[float(mp.restoring) - w**2 * float(mp.inertia) + 1j * w * float(mp.damping),
                   -1j * w * h],
                  [-1j * w * s * h, float(mp.restoring_coefficient)
                   - w**2 * float(mp.gimbal_inertia) + 1j * w * float(mp.pto_damping)]])
    phi, x = np.linalg.solve(a, [float(mp.excitation) * np.exp(1j * float(mp.phase)), 0.0])
    return 0.5 * float(mp.pto_damping) * w**2 * abs(x) ** 2


def test_whole_period_mean_equals_the_linear_steady_mean(table):
    """A linear case (linear spring, a 0.1 mm wave: the angles are ~1e-4 rad, so the
    nonlinear terms are ~1e-8 of the linear ones), started in its steady state: the mean
    over whole periods equals the analytic mean to 2e-6. A window [100, 200] s of 74.7
    periods, as the statistics were before, is off by the 2 omega ripple: 1.0e-3."""
    over = {"pto.restoring_law": "linear", "wave.amplitude": 1e-4, "simulation.start": "steady",
            "simulation.substeps": 12}
    r = gyrowave.simulate(None, over)
    exact = _linear_steady_power(load_config(None, [f"{k}={v}" for k, v in over.items()]),
                                 table)
    assert r.summary["window_periods"] == 74
    assert abs(r.mean_power / exact - 1) < 2e-6
    # the partial-period window of the old rule, from the same run's series (Simpson)
    from scipy.integrate import simpson

    t, p = r.t, r.power
    old = simpson(p[t >= 100.0], x=t[t >= 100.0]) / 100.0
    assert abs(old / exact - 1) > 5e-4


def test_transient_share_vanishes_in_a_periodic_state():
    """The headline case is periodic by 100 s; over [100, 200] s its stored energy still
    changed by 1.8 % of the harvest (the window's phase, not a transient): over whole
    periods the share is below 1e-6."""
    r = gyrowave.simulate(None, {})
    s = r.summary
    assert abs(s["transient_share"]) < 1e-6 and abs(s["power_drift_share"]) < 1e-6
    assert not not_settled(s["transient_share"], s["power_drift_share"])
    # the old window's share, from the run's own series: E(200) - E(100) over the harvest
    from scipy.integrate import simpson

    mp = resolve(system_params(r.config), gyrowave.load_table(r.config))
    ys = np.column_stack([r.pitch, r.pitch_rate, r.precession, r.precession_rate])
    e = np.asarray(mechanical_energy(ys, mp))
    win = r.t >= 100.0
    old = (e[-1] - e[win][0]) / simpson(r.power[win], x=r.t[win])
    assert 0.015 < old < 0.021


def test_power_drift_against_the_time_series():
    """power_drift from the integrated quadrature against Simpson's rule over the run's
    power samples, with T = 2 s a whole number of output steps (the halves fall on
    samples; dt = 0.01 s so that Simpson's rule resolves the transient's fast coupled
    oscillation). A short run right after its ramp, far from settled (its stored energy
    changes by 13 % of the harvest; the halves' means by 0.02 %)."""
    from scipy.integrate import simpson

    r = gyrowave.simulate(None, {"wave.period": 2.0, "pto.damping": 10.0,
                                 "flywheel.spin_rpm": 5000.0, "simulation.duration": 30.0,
                                 "simulation.average_from": 6.0, "simulation.ramp": 6.0,
                                 "simulation.dt": 0.01})
    s = r.summary
    assert s["window_periods"] == 12  # 24 s after 6 s: 2 x 6 periods
    t, p = r.t, r.power

    def mean(a, b):
        k = (t >= a - 1e-9) & (t <= b + 1e-9)
        return simpson(p[k], x=t[k]) / (b - a)

    first, second = mean(6.0, 18.0), mean(18.0, 30.0)
    # the quadrature and the samples carry the integrator's error differently (~1e-6)
    np.testing.assert_allclose(s["mean_power"], mean(6.0, 30.0), rtol=1e-5)
    np.testing.assert_allclose(s["power_drift"], second - first, rtol=1e-3)
    np.testing.assert_allclose(s["power_drift_share"], (second - first) / s["mean_power"],
                               rtol=1e-3)
    assert abs(s["power_drift_share"]) > 1e-4 and s["transient_share"] > 0.05
    assert "NOT SETTLED" in r.summary_line() and "simulation.start = 'steady'" in \
        r.summary_line()


def test_power_drift_and_window_against_the_reference(table):
    """The SciPy reference (its own window, solved for at t_w and t_m) at a cell whose
    periods do not fall on the output grid: drift, share and mean power agree."""
    r = gyrowave.simulate(None, LOW)
    ref = reference_solve(resolve(system_params(r.config), table), 200.0, 0.05, 100.0,
                          rtol=1e-10, atol=1e-11)
    s = r.summary
    assert s["window_periods"] == ref["window_periods"] == 22
    np.testing.assert_allclose(s["mean_power"], ref["mean_power"], rtol=2e-5)
    np.testing.assert_allclose(s["power_drift"], ref["power_drift"], rtol=1e-3)
    np.testing.assert_allclose(s["transient_share"], ref["transient_share"], rtol=1e-3)


def test_short_window_says_it_is_not_whole_periods():
    r = gyrowave.simulate(None, {"wave.omega": 1.0, "simulation.duration": 20.0,
                                 "simulation.average_from": 15.0, "simulation.ramp": 5.0})
    assert r.summary["window_periods"] == 0
    assert "NOT WHOLE PERIODS" in r.summary_line()


@pytest.mark.slow
def test_steady_start_settles_with_the_long_run_power(table):
    """At (1.5 rad/s, 0.1 N m s, 40 000 rpm) the rest start's share is +0.46 % (the
    ramp-excited free pitch mode, 0.49 rad/s, is still being harvested); from the linear
    steady state it is below 1e-4, and the mean power is that of the periodic state: the
    SciPy reference's own steady start run 1 000 s, over its last whole periods (whose
    drift shows it periodic)."""
    rest = gyrowave.simulate(None, LOW).summary
    steady = gyrowave.simulate(None, {**LOW, "simulation.start": "steady"}).summary
    assert abs(rest["transient_share"]) > 3e-3
    assert abs(steady["transient_share"]) < 1e-4
    assert abs(steady["power_drift_share"]) < 1e-5
    cfg = load_config(None, [f"{k}={v}" for k, v in LOW.items()])
    ref = reference_solve(resolve(system_params(cfg), table), 1000.0, 0.05, 800.0,
                          rtol=1e-10, atol=1e-11, start="steady")
    assert abs(ref["power_drift_share"]) < 1e-5
    np.testing.assert_allclose(steady["mean_power"], ref["mean_power"], rtol=2e-5)


def test_steady_start_from_the_cli(tmp_path):
    out = tmp_path / "steady.h5"
    args = ["simulate", "--set", "simulation.start=steady"]
    for k, v in LOW.items():
        args += ["--set", f"{k}={v}"]
    assert main([*args, "--out", str(out)]) == 0
    with h5py.File(out, "r") as f:
        assert 'start = "steady"' in f.attrs["config"]
        assert f.attrs["solver_start"] == "steady"
        assert abs(f.attrs["transient_share"]) < 1e-4
        # no ramp: the forcing is at full amplitude from t = 0, and the state is the
        # linear steady state there (the pitch is not at rest)
        assert f["pitch"][0] != 0.0


def test_bad_start_is_refused_naming_the_key(capsys):
    with pytest.raises(ConfigError, match=r"simulation.start = 'stedy': accepted: one of "
                                          r"'rest', 'steady'"):
        load_config(None, ["simulation.start=stedy"])
    assert main(["simulate", "--set", "simulation.start=1", "--out", "x.h5"]) != 0
    assert "simulation.start = 1: expected a string" in capsys.readouterr().err


def test_steady_start_without_a_steady_state_is_refused():
    """Spin 0 and no PTO damping, the spring tuned to omega^2 J: the precession is an
    undamped oscillator at resonance, so the 2x2 system is singular."""
    cfg = load_config(None)
    j = cfg.flywheel.transverse_inertia + cfg.pto.inertia
    over = {"flywheel.spin_rpm": 0.0, "pto.damping": 0.0, "pto.restoring_law": "linear",
            "pto.restoring_coefficient": cfg.wave.omega**2 * j, "simulation.start": "steady"}
    with pytest.raises(ConfigError, match="simulation.start = 'steady'.*no steady state"):
        gyrowave.simulate(None, over)
    gyrowave.simulate(None, {**over, "simulation.start": "rest",
                             "simulation.duration": 4.0, "simulation.average_from": 2.0,
                             "simulation.ramp": 1.0})  # the rest start is fine
