"""`gyrowave simulate` and `gyrowave.simulate`: the run file and the result object."""

import dataclasses
import datetime

import h5py
import numpy as np
import pytest

import gyrowave
from gyrowave.cli import main
from gyrowave.config import ConfigError, config_from_toml
from gyrowave.solvers.solve import METRIC_UNITS, METRICS
from gyrowave.study.run import RunResult

HEADLINE = ["wave.omega=4.76", "pto.damping=0.3", "flywheel.spin_rpm=30000"]
HEADLINE_DICT = {"wave.omega": 4.76, "pto.damping": 0.3, "flywheel.spin_rpm": 30000.0}


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "run.h5"
    args = ["simulate"]
    for item in HEADLINE:
        args += ["--set", item]
    assert main([*args, "--out", str(out)]) == 0
    return out


def test_run_file_schema(run_file):
    with h5py.File(run_file, "r") as f:
        units = {k: f[k].attrs["units"] for k in f}
        assert units == {"t": "s", "pitch": "rad", "pitch_rate": "rad/s", "precession": "rad",
                         "precession_rate": "rad/s", "power": "W"}
        t = f["t"][()]
        assert t[0] == 0 and t[-1] == 200 and np.allclose(np.diff(t), 0.05)
        assert all(f[k].shape == t.shape for k in f)
        a = f.attrs
        for k in ("mean_power", "rms_power", "peak_power", "power_bound", "energy_residual"):
            assert np.isfinite(a[k]), k
        assert a["status"] == 0 and a["gyrowave_version"] == gyrowave.__version__
        assert a["solver_solver"] == "exprk4" and a["solver_substeps"] == 3
        cfg = config_from_toml(a["config"])
        assert (cfg.wave.omega, cfg.pto.damping, cfg.flywheel.spin_rpm) == (4.76, 0.3, 30000.0)


# Every attribute the README (Results) and gyrowave.study.run's docstring document for a run file.
DOCUMENTED_ATTRS = {
    *METRICS, "status", "status_text", "num_steps", "config", "gyrowave_version",
    "hydro_source", "created", "precession_note",
    *(f"units_{k}" for k in METRIC_UNITS),
    *(f"solver_{k}" for k in ("duration", "dt", "average_from", "solver", "rtol", "atol",
                              "max_steps", "substeps")),
}


def test_every_documented_attribute_reads_back(run_file):
    """Each documented attribute is there with a value that means what the docs say, and
    the file reads back into the same result (RunResult.from_hdf5)."""
    r = gyrowave.simulate(overrides=HEADLINE_DICT)
    with h5py.File(run_file, "r") as f:
        a = dict(f.attrs)
    assert DOCUMENTED_ATTRS <= set(a), DOCUMENTED_ATTRS - set(a)
    for k in METRICS:
        np.testing.assert_array_equal(a[k], r.summary[k], err_msg=k)  # bit for bit (NaN: NaN)
    assert a["status"] == 0 and a["status_text"] == "ok" and a["num_steps"] == 3 * 4000
    assert a["hydro_source"] == "default" and a["precession_note"] == ""
    assert {k: a[f"units_{k}"] for k in METRIC_UNITS} == METRIC_UNITS
    assert a["units_mean_power"] == "W" and a["units_precession_min"] == "rad"
    created = datetime.datetime.fromisoformat(a["created"])
    assert created.tzinfo is not None
    assert abs((datetime.datetime.now(datetime.UTC) - created).total_seconds()) < 3600
    # every setting, but the chaos indicator's only when on (a file without it is as before)
    assert {k.removeprefix("solver_"): a[k] for k in a if k.startswith("solver_")} == \
        {k: v for k, v in dataclasses.asdict(r.solver).items() if k != "lyapunov" or v}
    assert config_from_toml(a["config"]) == r.config
    back = RunResult.from_hdf5(run_file)
    np.testing.assert_equal(back.summary, {k: r.summary[k] for k in back.summary})  # NaN: NaN
    assert set(back.summary) == {*METRICS, "status", "num_steps"}
    assert back.config == r.config and back.solver == r.solver
    assert back.hydro_source == "default" and back.version == gyrowave.__version__


def test_run_file_summary_is_consistent_with_its_series(run_file):
    """The summary comes from in-solve quadratures; the stored series must agree with it."""
    with h5py.File(run_file, "r") as f:
        t, power, rate = f["t"][()], f["power"][()], f["precession_rate"][()]
        a = dict(f.attrs)
    np.testing.assert_allclose(power, 0.3 * rate**2, rtol=1e-14)
    # the window: the whole wave periods (window_periods of them, 2 pi / 4.76 s each) that
    # end at 200 s, the most after 100 s
    t_w = 200.0 - a["window_periods"] * 2 * np.pi / 4.76
    assert 100.0 <= t_w < 100.0 + 2 * 2 * np.pi / 4.76
    w = t >= t_w - 1e-9
    trapezoid = np.trapezoid(power[w], t[w]) / (t[w][-1] - t[w][0])
    assert abs(trapezoid / a["mean_power"] - 1) < 1e-2  # sampling at dt vs exact quadrature
    assert a["peak_power"] == pytest.approx(power[w].max(), rel=1e-12)
    assert a["rms_power"] >= a["mean_power"]
    assert a["mean_power"] < a["power_bound"]
    # conservative coupling: the residual is integration error, at most 3.9e-5 for the
    # default exprk4 over the paper grid (1.5e-5 here; tsit5 at 1e-8 gives 2e-9)
    assert abs(a["energy_residual"]) < 1e-4


def test_python_api_equals_the_cli_file(run_file):
    r = gyrowave.simulate(overrides=HEADLINE_DICT)
    back = RunResult.from_hdf5(run_file)
    assert r.ok and back.ok
    assert r.mean_power == back.mean_power  # same compiled solve, bit for bit
    np.testing.assert_array_equal(r.precession, back.precession)
    assert f"mean power {r.mean_power:.4g} W" in r.summary_line()


def test_published_coupling_is_selectable():
    """The published reading at the headline case: its automatic step (12 substeps), the
    created energy the README and docs/theory.md section 4 state (85 % of the dissipated),
    and all of it the coupling's work (the accuracy audit closes)."""
    from test_documented_numbers import HEADLINE_PUBLISHED_RESIDUAL

    r = gyrowave.simulate(overrides={"simulation.coupling": "published", **HEADLINE_DICT})
    assert r.ok and r.solver.substeps == 12 and r.config.simulation.coupling == "published"
    assert r.energy_residual == pytest.approx(HEADLINE_PUBLISHED_RESIDUAL, abs=0.005)
    assert abs(r.integration_error) < 1e-5


def test_corrupt_run_file_is_refused(tmp_path):
    p = tmp_path / "bad.h5"
    p.write_bytes(b"not hdf5")
    with pytest.raises(ConfigError, match="not a gyrowave run file"):
        RunResult.from_hdf5(p)
    with h5py.File(p, "w") as f:  # HDF5, but not a run file (e.g. a bare cube)
        f.create_dataset("t", data=[0.0])
    with pytest.raises(ConfigError, match="not a gyrowave run file"):
        RunResult.from_hdf5(p)
