"""Results outside the model (gyrowave.solve.outside_model, docs/theory.md section 3.6): a
hull angle above ``simulation.max_hull_angle`` or a precession leaving (0, pi) gets the
status STATUS_OUTSIDE_MODEL, keeps its metrics, and is used as a result by no map, best
cell, summary or tuner start. And the viscous roll damping ``auv.roll_damping_ratio``."""

from __future__ import annotations

import json
import math

import h5py
import numpy as np
import pytest

import gyrowave
from gyrowave.solve import STATUS_OK, STATUS_OUTSIDE_MODEL, outside_model, outside_reason

# Short runs: the headline cell pitches 4.0 deg at a = 0.1 m (0.4 deg at 0.01 m), so a bound
# of 2 deg puts a = 0.1 m outside the model and a = 0.01, 0.02 m inside.
SHORT = {"simulation.duration": 40.0, "simulation.average_from": 20.0,
         "simulation.ramp": 10.0}
BOUND_DEG = 2.0
AMPLITUDES = [0.01, 0.02, 0.1]  # m
DAMPINGS = [0.3, 1.0]  # N m s


def test_outside_model_rule():
    """The rule on plain numbers: pitch or roll above the bound, or beta at 0 or pi."""
    inside = {"pitch_amplitude": math.radians(9.9), "roll_amplitude": 0.0,
              "precession_min": 0.01, "precession_max": math.pi - 0.01}
    assert not outside_model(inside, 10.0)
    assert outside_reason(inside, 10.0) == ""
    for key, value, words in (("pitch_amplitude", math.radians(31.0), "pitch 31 deg > 10 deg"),
                              ("roll_amplitude", math.radians(12.0), "roll 12 deg > 10 deg"),
                              ("precession_min", -0.2, "precession -0.2 rad <= 0"),
                              ("precession_max", 3.5, "precession 3.5 rad >= pi")):
        bad = {**inside, key: value}
        assert outside_model(bad, 10.0)
        assert outside_reason(bad, 10.0) == words
    # a cube made before roll_amplitude existed: roll counts 0
    old = {k: v for k, v in inside.items() if k != "roll_amplitude"}
    assert not outside_model(old, 10.0)


def test_simulate_outside_the_model_keeps_its_metrics():
    inside = gyrowave.simulate(None, SHORT)
    assert inside.summary["status"] == STATUS_OK
    pitch = inside.summary["pitch_amplitude"]
    assert math.radians(BOUND_DEG) < pitch < math.radians(10.0)  # 4.0 deg
    assert inside.summary["roll_amplitude"] == 0.0  # the 1-DOF model holds roll at 0
    r = gyrowave.simulate(None, {**SHORT, "simulation.max_hull_angle": BOUND_DEG})
    assert r.summary["status"] == STATUS_OUTSIDE_MODEL
    assert not r.ok
    # kept, bit for bit: the status marks them
    for key in ("mean_power", "pitch_amplitude", "precession_max"):
        assert r.summary[key] == inside.summary[key]
    line = r.summary_line()
    assert (f"OUTSIDE THE MODEL (pitch {math.degrees(pitch):.3g} deg > 2 deg; not a result)"
            in line)


@pytest.fixture(scope="module")
def cube_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("validity") / "cube.h5"
    gyrowave.sweep(None, {"wave.amplitude": AMPLITUDES, "pto.damping": DAMPINGS}, out=path,
                   overrides={**SHORT, "simulation.max_hull_angle": BOUND_DEG},
                   progress=False)
    return path


def test_sweep_cube_marks_and_keeps_cells_outside(cube_path):
    ds = gyrowave.open_cube(cube_path)
    status = ds["status"].transpose("wave.amplitude", "pto.damping").values
    np.testing.assert_array_equal(status[:2], STATUS_OK)
    np.testing.assert_array_equal(status[2], STATUS_OUTSIDE_MODEL)
    power = ds["mean_power"].transpose("wave.amplitude", "pto.damping").values
    assert np.all(np.isfinite(power))  # kept
    assert np.all(power[2] > power[1])  # the largest powers are the cells outside
    pitch = ds["pitch_amplitude"].transpose("wave.amplitude", "pto.damping").values
    assert np.all(pitch[2] > math.radians(BOUND_DEG)) and np.all(pitch[:2] < math.radians(1))
    with h5py.File(cube_path, "r") as f:
        codes = json.loads(f.attrs["status_codes"])
        assert codes[str(STATUS_OUTSIDE_MODEL)] == "outside the model"
        assert codes["-1"] == "not computed"
    # the summary: counted apart from failures; the best cell is a result
    from gyrowave.study.sweeper import summarize, summary_line

    s = summarize(cube_path)
    assert s["outside_model"] == 2 and s["failed"] == {} and s["ok"] == 4
    assert s["best"]["at"]["wave.amplitude"] == 0.02
    assert s["best"]["mean_power"] == pytest.approx(float(np.max(power[1])), rel=0, abs=0)
    line = summary_line(s, cube_path)
    assert "0 failed" in line and "2 OUTSIDE THE MODEL" in line
    # a resume of the finished cube computes nothing and changes no status
    gyrowave.sweep(None, {"wave.amplitude": AMPLITUDES, "pto.damping": DAMPINGS},
                   out=cube_path, overrides={**SHORT, "simulation.max_hull_angle": BOUND_DEG},
                   progress=False, resume=True)
    again = gyrowave.open_cube(cube_path)
    np.testing.assert_array_equal(again["status"].values, ds["status"].values)


def test_power_map_draws_cells_outside_apart(cube_path):
    from gyrowave.plots.maps import power_map

    fig = power_map(cube_path, x="wave.amplitude", y="pto.damping")
    d = fig.gyrowave_data
    values, outside = d["values"][0], d["outside_model"][0]  # (damping, amplitude)
    np.testing.assert_array_equal(outside[:, 2], True)
    assert not outside[:, :2].any()
    assert np.all(np.isnan(values[:, 2])) and np.all(np.isfinite(values[:, :2]))
    legends = [t.get_text() for lg in [*fig.legends, *(a.get_legend() for a in fig.axes)]
               if lg is not None for t in lg.get_texts()]
    assert any(t.startswith("outside the model") and "2 of 6 cells" in t for t in legends), \
        legends
    assert "wave.amplitude = 0.02" in fig._suptitle.get_text()  # the best cell is a result


def test_tuner_starts_only_from_cells_inside(cube_path):
    from gyrowave.tuner import TuneSettings
    from gyrowave.tuner_source import plan_from_cube

    plan = plan_from_cube(cube_path, None, [], ["wave.amplitude=0.01:0.1"], "pto.damping",
                          "mean_power", TuneSettings())
    assert np.all(plan.starts <= 0.02)  # never the cells outside, though they harvest more
    ds = gyrowave.open_cube(cube_path)
    best = ds["mean_power"].sel({"wave.amplitude": 0.02}).transpose("pto.damping").values
    np.testing.assert_array_equal(plan.cube_best, best)


def test_tuned_result_outside_the_model_is_reported():
    """The power grows as a^2: the tuner runs to the bound a = 0.1 m, 4 deg of pitch, beyond
    the 2 deg bound: the result says so (the iterations themselves run unchecked)."""
    result = gyrowave.tune(None, [*(f"{k}={v}" for k, v in SHORT.items()),
                                  "wave.amplitude=0.02", f"simulation.max_hull_angle={BOUND_DEG}"],
                           tune=["wave.amplitude=0.01:0.1"], settings={"iterations": 8})
    assert result["wave.amplitude"] > 0.09
    assert result.outside_model is True  # a point tune: one group, its fields scalars
    assert "OUTSIDE THE MODEL" in result.summary_line()
    inside = gyrowave.tune(None, [*(f"{k}={v}" for k, v in SHORT.items()), "wave.amplitude=0.02"],
                           tune=["wave.amplitude=0.01:0.1"], settings={"iterations": 8})
    assert inside.outside_model is False
    assert "OUTSIDE" not in inside.summary_line()


# ---- auv.roll_damping_ratio -------------------------------------------------------------

def _decay(zeta: float):
    """Free roll decay from theta = 0.1 rad, no wave, no spin: the roll equation alone
    R theta'' + B44_total theta' + C44 theta = 0 of model.vector_field (SciPy, tight)."""
    import jax
    from scipy.integrate import solve_ivp

    from gyrowave.config import load_config
    from gyrowave.hydro.table import load_table
    from gyrowave.model import ROLL, ROLL_RATE, initial_state, resolve, system_params, vector_field

    cfg = load_config(None, ["auv.roll=true", "flywheel.spin_rpm=0", "wave.amplitude=0",
                             f"auv.roll_damping_ratio={zeta}"])
    table = load_table(cfg)
    with jax.enable_x64(True):
        mp = resolve(system_params(cfg), table)
        y0 = np.asarray(initial_state(mp).at[ROLL].set(0.1))

        def rhs(t, y):
            return np.asarray(vector_field(t, y, mp))

        peak = lambda t, y: y[ROLL_RATE]  # noqa: E731
        peak.direction = -1.0  # theta_dot falls through 0: a maximum of theta
        sol = solve_ivp(rhs, (0.0, 12.0), y0, method="DOP853", rtol=1e-11, atol=1e-13,
                        events=peak)
        a44, b44 = (float(v) for v in table.roll_at(mp.omega))
    peaks = sol.y_events[0][:, ROLL]
    return peaks, mp, a44, b44


@pytest.mark.parametrize("zeta", [0.02, 0.1])
def test_roll_damping_ratio_free_decay(zeta):
    """The logarithmic decrement of the free roll decay gives the damping ratio:
    zeta_measured = delta / sqrt(4 pi^2 + delta^2) = zeta + B44 / (2 sqrt(C44 R)), the key's
    viscous share plus the radiation's (0.3 % at most on the shipped table)."""
    peaks, mp, a44, b44 = _decay(zeta)
    assert len(peaks) >= 5
    delta = np.log(peaks[:-1] / peaks[1:])
    measured = delta / np.sqrt(4 * np.pi**2 + delta**2)
    r = 0.62 + a44  # I44 + A44
    radiation = b44 / (2 * math.sqrt(9.4137 * r))
    assert 0 <= radiation < 0.003
    np.testing.assert_allclose(measured, zeta + radiation, rtol=1e-6)


def test_roll_damping_ratio_zero_is_radiation_only():
    """zeta = 0 adds exactly nothing: the roll damping is the table's B44, bit for bit."""
    peaks, mp, a44, b44 = _decay(0.0)
    assert float(mp.roll_damping) == b44
    assert float(mp.roll_inertia) == 0.62 + a44
