"""``gyrowave summary`` / ``gyrowave.summary``: a table with units of any result file, read
generically from the file; and the result objects in a notebook (short repr, HTML table,
tab completion, a point tune's scalars, errors in the API's words)."""

import csv
import json
import shutil

import h5py
import numpy as np
import pytest
from conftest import SHORT_RUN, TUNE_BOUNDS

import gyrowave
from gyrowave.cli import main
from gyrowave.config import ConfigError


def _best_per_omega(path):
    """The best ok cell per ω of a cube, computed here with h5py (the oracle)."""
    with h5py.File(path) as f:
        keys = json.loads(f.attrs["swept_keys"])
        p = np.where(f["status"][()] == 0, f["mean_power"][()], np.nan)
        axes = {k: f[k][()] for k in keys}
    out = []
    for i in range(p.shape[0]):
        j = np.unravel_index(np.nanargmax(p[i]), p[i].shape)
        out.append((float(np.nanmax(p[i])), {k: axes[k][jj] for k, jj in zip(keys[1:], j)}))
    return out


def test_cube_best_cell_per_axis_value(cube3, tmp_path):
    s = gyrowave.summary(cube3, per="wave.omega", csv=tmp_path / "t.csv")
    expected = _best_per_omega(cube3)
    assert len(s.rows) == 2 == len(expected)
    for row, (power, at) in zip(s.rows, expected):
        cell = dict(zip(s.columns, row))
        assert cell["mean_power"] == power
        assert cell["pto.damping"] == at["pto.damping"]
        assert cell["flywheel.spin_rpm"] == at["flywheel.spin_rpm"]
        assert cell["share_of_limit"] == pytest.approx(power / cell["power_bound"], rel=1e-12)
        assert cell["status"] == "ok" and cell["cells"] == "6 ok"
    units = dict(zip(s.columns, s.units))
    assert units["mean_power"] == "W" and units["wave.omega"] == "rad/s"
    assert units["pto.damping"] == "N m s" and units["precession_min"] == "rad"
    with open(tmp_path / "t.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0][:4] == ["wave.omega [rad/s]", "pto.damping [N m s]",
                           "flywheel.spin_rpm [rpm]", "mean_power [W]"]
    assert float(rows[1][3]) == expected[0][0]  # full precision
    text = str(s)
    assert "mean_power" in text and "[W]" in text and "best cell" in s.title
    whole = gyrowave.summary(cube3)  # no per: the one best cell of the cube
    assert whole.column("mean_power") == [max(p for p, _ in expected)]


def test_cube_metrics_and_status_codes_are_read_from_the_file(cube3, tmp_path):
    """A metric and a status code the summary has never heard of appear, with the file's
    unit and text (as other metrics and codes will be added to the engine)."""
    path = tmp_path / "more.h5"
    shutil.copy(cube3, path)
    with h5py.File(path, "r+") as f:
        # (a name no engine metric has: power_drift, once this test's example, now is one)
        d = f.create_dataset("power_trend", data=np.full(f["mean_power"].shape, 0.25))
        d.attrs["units"] = "W/s"
        codes = json.loads(f.attrs["status_codes"])
        codes["9"] = "outside the model"
        f.attrs["status_codes"] = json.dumps(codes)
        st = f["status"][()]
        st[0, 0, 0] = 9
        f["status"][...] = st
    s = gyrowave.summary(path, per="wave.omega")
    units = dict(zip(s.columns, s.units))
    assert units["power_trend"] == "W/s" and s.column("power_trend") == [0.25, 0.25]
    assert units["power_drift"] == "W"  # the engine's own metric, with its own unit
    assert s.column("cells")[0] == "5 ok, 1 outside the model"


def test_run_file_and_the_cli(tmp_path, capsys, cube3):
    run = gyrowave.simulate(None, SHORT_RUN)
    path = tmp_path / "run.h5"
    run.to_hdf5(path)
    s = gyrowave.summary(path)
    cell = dict(zip(s.columns, s.rows[0]))
    for k in ("mean_power", "rms_power", "peak_power", "power_bound", "energy_residual"):
        assert cell[k] == run.summary[k], k
    assert cell["status"] == "ok" and cell["wave.omega"] == 4.76
    assert str(gyrowave.summary(run)) == str(s).replace("run.h5", "RunResult")
    assert main(["summary", str(cube3), "--per", "wave.omega", "--csv",
                 str(tmp_path / "c.csv")]) == 0
    out = capsys.readouterr().out
    assert "wave.omega" in out and "[W]" in out and (tmp_path / "c.csv").exists()
    assert main(["summary", str(cube3), "--per", "pto.dampin"]) == 2
    err = capsys.readouterr().err
    assert "--per pto.dampin: not an axis" in err and "wave.omega" in err
    assert main(["summary", str(path), "--per", "wave.omega"]) == 2
    assert "run file (one cell)" in capsys.readouterr().err
    assert main(["summary", str(tmp_path / "none.h5")]) == 2
    assert "no such file" in capsys.readouterr().err
    with pytest.raises(ConfigError, match=r"^per = pto.dampin: not an axis"):
        gyrowave.summary(cube3, per="pto.dampin")


def test_tune_records(tune_records):
    point = gyrowave.summary(tune_records["point"])
    assert len(point.rows) == 1
    cell = dict(zip(point.columns, point.rows[0]))
    with h5py.File(tune_records["point"]) as f:
        assert cell["mean_power"] == f.attrs["mean_power"]
        assert cell["pto.damping"] == f.attrs["pto.damping"]
    units = dict(zip(point.columns, point.units))
    assert units["pto.damping"] == "N m s" and units["mean_power"] == "W"
    sched = gyrowave.summary(tune_records["schedule"], per="wave.omega")
    with h5py.File(tune_records["schedule"]) as f:
        assert sched.column("wave.omega") == list(f["wave.omega"][()])
        assert sched.column("mean_power") == list(f["mean_power"][()])
        spin = f["flywheel.spin_rpm"][()]
        assert sched.column("cube_best") == list(f["cube_best"][()])
    assert dict(zip(sched.columns, sched.units))["cube_best"] == "W"
    lo, hi = TUNE_BOUNDS["flywheel.spin_rpm"]
    for v, note in zip(spin, sched.column("on a bound")):  # the bound named where it is met
        on = abs(v - hi) <= 1e-6 * hi
        assert ("flywheel.spin_rpm at its upper bound 40000" in note) == on
    with pytest.raises(ConfigError, match="over wave.omega"):
        gyrowave.summary(tune_records["schedule"], per="pto.damping")


@pytest.fixture(scope="module")
def point_tune():
    return gyrowave.tune(None, {**SHORT_RUN, "pto.damping": 1.0, "flywheel.spin_rpm": 30000.0},
                         tune=TUNE_BOUNDS, settings={"iterations": 2, "starts": 1})


def test_result_objects_in_a_notebook(point_tune):
    run = gyrowave.simulate(None, SHORT_RUN)
    assert repr(run) == f"<RunResult: {run.summary_line()}>" and len(repr(run)) < 400
    html = run._repr_html_()
    assert "<table>" in html and "mean_power" in html and "W" in html
    assert {"mean_power", "power_bound", "precession", "power"} <= set(dir(run))
    r = point_tune
    for k in ("objective", "mean_power", "power_bound"):
        assert isinstance(getattr(r, k), float), k
    assert isinstance(r.values["pto.damping"], float) and r["pto.damping"] == r.values[
        "pto.damping"]
    assert isinstance(r.stop_reason, str) and isinstance(r.converged, bool)
    assert isinstance(r.iterations, int) and isinstance(r.limits_met, bool)
    assert repr(r) == f"<TuneResult: {r.summary_line()}>"
    assert "<table>" in r._repr_html_() and "pto.damping" in r._repr_html_()
    g = r.grouped()
    assert g.mean_power.shape == (1,) and g.stop_reason == [r.stop_reason]


def test_api_errors_name_keyword_arguments(tmp_path, capsys):
    with pytest.raises(ConfigError) as e:
        gyrowave.tune(None, tune={"pto.damping": (10, 0.1)})
    assert str(e.value).startswith("tune['pto.damping'] = (10, 0.1): low must be < high")
    assert "--" not in str(e.value)
    with pytest.raises(ConfigError, match=r"^per='wave.omega': needs source=CUBE.h5"):
        gyrowave.tune(None, tune={"pto.damping": (0.1, 10)}, per="wave.omega")
    with pytest.raises(ConfigError, match=r"^objective='max'"):
        gyrowave.tune(None, tune={"pto.damping": (0.1, 10)}, objective="max")
    # the command line keeps its flags
    assert main(["tune", "--tune", "pto.damping=10:0.1", "--out", str(tmp_path / "t.h5")]) == 2
    assert "--tune pto.damping=10:0.1: LOW must be < HIGH" in capsys.readouterr().err


def test_summary_csv_errors_name_csv(cube3, tmp_path, capsys):
    """Issue 16 review of point 9: a --csv in a folder that does not exist, or one that
    exists, is refused naming --csv (it said --out); from Python, csv= in a missing folder
    is a ConfigError naming csv = (it was a bare FileNotFoundError), before any work."""
    missing = tmp_path / "nodir" / "out.csv"
    assert main(["summary", str(cube3), "--csv", str(missing)]) == 2
    err = capsys.readouterr().err
    assert f"--csv {missing}: folder {missing.parent} does not exist" in err
    assert "--out" not in err
    there = tmp_path / "t.csv"
    there.write_text("x\n")
    assert main(["summary", str(cube3), "--csv", str(there)]) == 2
    err = capsys.readouterr().err
    assert f"--csv {there} exists; pass --overwrite to replace it" in err
    assert "--out" not in err
    assert main(["summary", str(cube3), "--csv", str(there), "--overwrite"]) == 0
    assert there.read_text().startswith("wave.omega [rad/s]")
    with pytest.raises(ConfigError, match=rf"^csv = '{missing}': folder {missing.parent} "
                                          "does not exist"):
        gyrowave.summary(cube3, csv=missing)
    with pytest.raises(ConfigError, match=r"^csv = .*: is a folder"):
        gyrowave.summary(cube3, csv=tmp_path)


def test_runs_and_sweeps_echo_the_wave_as_stated(tmp_path, capsys):
    """Issue 16 review of point 4: a run given wave.period = 2 and wave.height = 0.3 said
    "omega 3.14159 rad/s" alone in its summary line, its repr, `gyrowave summary` and a
    sweep's line; each now states T and H beside omega (one helper,
    gyrowave.config.wave_text, as the tuner's lines)."""
    import math

    sets = [f"{k}={v}" for k, v in SHORT_RUN.items()] + ["wave.period=2", "wave.height=0.3"]
    run = gyrowave.simulate(None, sets)
    assert run.config.wave.omega == 2 * math.pi / 2 and run.config.wave.amplitude == 0.15
    stated = f"omega {math.pi:g} rad/s (T = 2 s), H = 0.3 m, B_g "
    assert run.summary_line().startswith(stated)
    assert repr(run).startswith(f"<RunResult: {stated}")
    path = tmp_path / "run.h5"
    assert main(["simulate", *sum((["--set", s] for s in sets), []), "--out", str(path)]) == 0
    assert capsys.readouterr().out.startswith(stated)
    assert main(["summary", str(path)]) == 0
    assert capsys.readouterr().out.startswith(
        f"run.h5: a run file (one trajectory), omega {math.pi:g} rad/s (T = 2 s), H = 0.3 m\n")
    # a run stated by amplitude and omega keeps them
    plain = gyrowave.simulate(None, [f"{k}={v}" for k, v in SHORT_RUN.items()])
    assert plain.summary_line().startswith("omega 4.76 rad/s, a = 0.1 m, B_g ")
    # a sweep over omega with wave.height fixed: its line states H at the best cell
    ds = gyrowave.sweep(axes={"wave.omega": [4.0, 4.76]},
                        overrides={**SHORT_RUN, "wave.height": 0.3}, progress=False)
    line = ds.attrs["summary_line"]
    assert " at wave.omega=" in line and "(H = 0.3 m; absorption limit there " in line, line
