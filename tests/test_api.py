"""The notebook-facing API: gyrowave.sweep / open_cube / open_run and the public surface."""

import subprocess
import sys

import h5py
import numpy as np
import pytest

import gyrowave
from gyrowave.api import InputFileError

# short runs: the API is under test, not the physics (compiles once for the module)
SHORT = {"simulation.duration": 20.0, "simulation.average_from": 10.0, "simulation.ramp": 5.0}
AXES = {"wave.omega": [4.2, 4.76], "pto.damping": {"start": 0.3, "stop": 3.0, "num": 3,
                                                   "spacing": "log"}}


@pytest.fixture(scope="module")
def in_memory():
    return gyrowave.sweep(axes=AXES, overrides=SHORT, progress=False)


def test_sweep_in_memory_has_the_axes_and_the_cells_of_simulate(in_memory):
    ds = in_memory
    assert list(ds["mean_power"].dims) == ["wave.omega", "pto.damping"]
    np.testing.assert_array_equal(ds["wave.omega"].values, [4.2, 4.76])
    np.testing.assert_allclose(ds["pto.damping"].values, np.geomspace(0.3, 3.0, 3))
    assert ds["mean_power"].attrs["units"] == "W"
    assert np.all(ds["status"].values == gyrowave.STATUS_OK)
    # one cell against an independent path, the single-run API (same compiled lane)
    r = gyrowave.simulate(None, {**SHORT, "wave.omega": 4.76,
                                 "pto.damping": float(ds["pto.damping"].values[1])})
    assert ds["mean_power"].values[1, 1] == r.mean_power
    assert "6 cells, 0 failed" in ds.attrs["summary_line"]


def test_sweep_to_a_file_returns_the_file_content(in_memory, tmp_path):
    out = tmp_path / "cube.h5"
    ds = gyrowave.sweep(None, AXES, out=out, overrides=SHORT, progress=False)
    with h5py.File(out, "r") as f:
        np.testing.assert_array_equal(f["mean_power"][()], ds["mean_power"].values)
    np.testing.assert_array_equal(ds["mean_power"].values, in_memory["mean_power"].values)
    again = gyrowave.open_cube(out)
    np.testing.assert_array_equal(again["rms_power"].values, ds["rms_power"].values)


def test_sweep_reads_the_axes_of_a_config_file(tmp_path):
    toml = tmp_path / "s.toml"
    toml.write_text('[simulation]\nduration = 20.0\naverage_from = 10.0\nramp = 5.0\n'
                    '[sweep.axes]\n"wave.omega" = [4.2, 4.76]\n'
                    '"pto.damping" = { start = 0.3, stop = 3.0, num = 3, spacing = "log" }\n')
    ds = gyrowave.sweep(toml, progress=False)
    assert ds["mean_power"].shape == (2, 3)


def test_sweep_axes_as_overrides_in_either_form(in_memory):
    """``sweep.axes.*`` overrides: a mapping value taken as it is, or --set text."""
    as_dict = gyrowave.sweep(overrides={**SHORT, "sweep.axes.wave.omega": [4.2, 4.76],
                                        "sweep.axes.pto.damping": AXES["pto.damping"]},
                             progress=False)
    as_text = gyrowave.sweep(overrides=[*(f"{k}={v}" for k, v in SHORT.items()),
                                        "sweep.axes.wave.omega=[4.2, 4.76]",
                                        'sweep.axes.pto.damping={ start = 0.3, stop = 3.0, '
                                        'num = 3, spacing = "log" }'], progress=False)
    for ds in (as_dict, as_text):
        np.testing.assert_array_equal(ds["mean_power"].values, in_memory["mean_power"].values)


def test_sweep_refuses_bad_input_with_one_line():
    with pytest.raises(gyrowave.ConfigError, match="sweep axis 'wave.omgea'.*wave.omega"):
        gyrowave.sweep(axes={"wave.omgea": [1.0]})
    with pytest.raises(gyrowave.ConfigError, match="unknown setting.*chunksize"):
        gyrowave.sweep(axes={"wave.omega": [1.0]}, chunksize=4)
    # issue 16 point 5: config keys given as set= (the CLI's --set) are pointed to
    # overrides=, with the caller's own key as the example
    with pytest.raises(gyrowave.ConfigError, match=r"unknown setting\(s\) set; a config key "
                                                   r"goes in overrides= \(overrides="
                                                   r"\{'wave.height': 0.3\}\)"):
        gyrowave.sweep(axes={"wave.omega": [1.0]}, set={"wave.height": 0.3})
    # an override of a key an axis sets in every cell would be lost: refused, as --set is
    with pytest.raises(gyrowave.ConfigError, match=r"overrides\['wave.omega'\]: 'wave.omega' "
                                                   r"is also a sweep axis.*axes\['wave.omega'\]"):
        gyrowave.sweep(axes={"wave.omega": [4.2, 4.76]}, overrides={"wave.omega": 3.0})
    with pytest.raises(gyrowave.ConfigError, match=r"overrides\['wave.omega'\]: the sweep axis "
                                                   r"'wave.period' replaces it in every cell"):
        gyrowave.sweep(axes={"wave.period": [1.2, 1.4]}, overrides=["wave.omega=3.0"])


def test_open_run_has_t_as_its_dimension(tmp_path):
    r = gyrowave.simulate(None, {**SHORT, "flywheel.spin_rpm": 20000.0})
    path = tmp_path / "run.h5"
    r.to_hdf5(path)
    ds = gyrowave.open_run(path)
    assert ds["precession"].dims == ("t",)
    np.testing.assert_array_equal(ds["t"].values, r.t)
    np.testing.assert_array_equal(ds["power"].values, r.power)
    assert ds["power"].attrs["units"] == "W" and ds["t"].attrs["units"] == "s"
    assert ds.attrs["mean_power"] == r.mean_power
    assert "[wave]" in ds.attrs["config"]


def test_wrong_files_get_one_clear_line(tmp_path, in_memory):
    missing = tmp_path / "nope.h5"
    with pytest.raises(InputFileError, match=r"nope.h5: no such file; expected a gyrowave "
                                             r"sweep cube"):
        gyrowave.open_cube(missing)
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"not hdf5 at all")
    with pytest.raises(InputFileError, match="junk.h5: not a readable HDF5 file"):
        gyrowave.open_run(junk)
    cube = tmp_path / "c.h5"
    in_memory.to_netcdf(cube, engine="h5netcdf")  # a cube's content, re-written: still a cube
    with pytest.raises(InputFileError, match="c.h5: is a sweep cube; expected a gyrowave "
                                             "run file"):
        gyrowave.open_run(cube)
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = [1.0]
    with pytest.raises(InputFileError, match="an HDF5 file of another kind"):
        gyrowave.open_cube(other)


def test_public_surface_is_lazy_and_complete():
    """Importing gyrowave loads no JAX (the CLI configures it first); every name resolves."""
    code = ("import sys, gyrowave; assert 'jax' not in sys.modules; "
            "names = [n for n in gyrowave.__all__ if n != '__version__']; "
            "[getattr(gyrowave, n) for n in names]; "
            "import gyrowave.api, gyrowave.study.sweeper; "
            "assert gyrowave.sweep is gyrowave.api.sweep; "
            "assert gyrowave.STATUS_OK == 0 and gyrowave.NOT_COMPUTED == -1; print('ok')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.stdout.strip() == "ok", out.stderr
    for name in ("simulate", "sweep", "load_sweep", "open_cube", "open_run", "HydroTable",
                 "load_table", "load_config", "STATUS_OK", "STATUS_INACCURATE"):
        assert name in gyrowave.__all__
