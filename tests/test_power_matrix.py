"""Power matrices (gyrowave.study.power_matrix) and scatter tables (gyrowave.study.scatter):
the reduction over seeds against an independent computation, excluded cells counted, the
site's mean power and annual energy, the Tp -> Te conversion, the CLI and the figure, bad
input refused. Fast: cubes written from known arrays, no solve."""

import math
import statistics
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import write_cube as write_any_cube

from gyrowave.cli import main
from gyrowave.config import ConfigError
from gyrowave.study import power_matrix as pmx
from gyrowave.study.scatter import read_scatter, write_scatter

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = ROOT / "gyrowave" / "data" / "scatter_example.csv"
HS = [0.075, 0.125, 0.175]
TP = [2.0, 2.5, 3.0, 3.5]
SEEDS = [0, 1, 2, 3]
DAMPING = [0.3, 1.0]
JONSWAP = '[wave]\nspectrum = "jonswap"\ngamma = 3.3\n'


def write_cube(path, axes, arrays, config=JONSWAP):
    """tests/conftest.py's cube from known arrays, of a JONSWAP sea unless ``config``."""
    return write_any_cube(path, axes, arrays, config)


@pytest.fixture
def known(tmp_path):
    """A cube over (pto.damping, Hs, seed, Tp) from known arrays: some cells failed, some
    outside the model, one not computed."""
    rng = np.random.default_rng(18)
    shape = (len(DAMPING), len(HS), len(SEEDS), len(TP))
    power = rng.uniform(0.01, 1.0, shape)
    status = np.zeros(shape, np.int8)
    status[0, 0, 1, 0] = 1  # solver failure
    status[0, 0, 2, 0] = 4  # inaccurate
    status[1, 2, :, 3] = 5  # outside the model: every seed
    status[1, 1, 0, 2] = 5
    status[0, 2, 3, 1] = -1  # not computed
    power[(status >= 1) & (status <= 4)] = np.nan  # failed cells hold NaN, as in a cube
    power[status == -1] = np.nan
    axes = [("pto.damping", DAMPING), ("wave.significant_height", HS), ("wave.seed", SEEDS),
            ("wave.peak_period", TP)]
    path = write_cube(tmp_path / "cube.h5", axes, {"mean_power": power, "status": status})
    return path, power, status


def _oracle(power, status):
    """The tables per (damping, Hs, Tp) by plain Python over the seed axis (axis 2)."""
    out = {k: np.full((len(DAMPING), len(HS), len(TP)), np.nan) for k in pmx.POWER_TABLES}
    counts = {k: np.zeros((len(DAMPING), len(HS), len(TP)), int) for k in pmx.COUNT_TABLES}
    for d in range(len(DAMPING)):
        for i in range(len(HS)):
            for j in range(len(TP)):
                ok = [float(power[d, i, s, j]) for s in range(len(SEEDS))
                      if status[d, i, s, j] == 0]
                st = [int(status[d, i, s, j]) for s in range(len(SEEDS))]
                counts["count"][d, i, j] = len(ok)
                counts["failed"][d, i, j] = sum(1 <= s <= 4 for s in st)
                counts["outside_model"][d, i, j] = st.count(5)
                counts["not_computed"][d, i, j] = st.count(-1)
                if ok:
                    out["mean_power"][d, i, j] = statistics.fmean(ok)
                    out["min_power"][d, i, j] = min(ok)
                    out["max_power"][d, i, j] = max(ok)
                if len(ok) > 1:
                    out["std_power"][d, i, j] = statistics.stdev(ok)
    return out, counts


def test_the_reduction_over_seeds_matches_an_independent_computation(known):
    path, power, status = known
    pm = pmx.power_matrix(path)  # damping kept, seeds reduced
    assert list(pm.kept) == ["pto.damping"] and pm.n_seeds == 4
    tables, counts = _oracle(power, status)
    for name, want in tables.items():
        np.testing.assert_allclose(pm.tables[name], want, rtol=1e-13, atol=0, equal_nan=True)
    for name, want in counts.items():
        np.testing.assert_array_equal(pm.tables[name], want)
    # every cell accounted for, once
    total = sum(pm.tables[k].sum() for k in pmx.COUNT_TABLES)
    assert total == power.size
    # a selection is the slice of the kept result
    one = pmx.power_matrix(path, select={"pto.damping": 1.0})
    assert not one.kept and one.select == {"pto.damping": 1.0}
    np.testing.assert_array_equal(one.tables["mean_power"], pm.tables["mean_power"][1])


def test_failed_and_outside_cells_are_excluded_and_counted_never_averaged(known):
    path, power, status = known
    pm = pmx.power_matrix(path, select={"pto.damping": 0.3})
    # two of the four seeds failed in this bin: the mean is the other two's, count 2
    assert pm.tables["count"][0, 0] == 2 and pm.tables["failed"][0, 0] == 2
    assert pm.tables["mean_power"][0, 0] == pytest.approx(np.mean(power[0, 0, [0, 3], 0]),
                                                          rel=1e-14)
    pm1 = pmx.power_matrix(path, select={"pto.damping": 1.0})
    # outside the model: the cube keeps its metrics, the matrix never uses them
    assert pm1.tables["outside_model"][2, 3] == 4 and pm1.tables["count"][2, 3] == 0
    assert np.isnan(pm1.tables["mean_power"][2, 3])
    assert pm1.tables["mean_power"][1, 2] == pytest.approx(
        np.mean(power[1, 1, 1:, 2]), rel=1e-14)
    assert pm1.tables["mean_power"][1, 2] != pytest.approx(np.mean(power[1, 1, :, 2]))
    # a corrupt cube (status ok, no number) is refused
    bad = np.array(power)
    bad[tuple(np.argwhere(status == 0)[0])] = np.nan
    write_cube(path.parent / "bad.h5", [("pto.damping", DAMPING), ("wave.significant_height", HS),
                                        ("wave.seed", SEEDS), ("wave.peak_period", TP)],
               {"mean_power": bad, "status": status})
    with pytest.raises(ConfigError, match="corrupt"):
        pmx.power_matrix(path.parent / "bad.h5")


def _site_oracle(mean, hs, te, rows):
    """Sum over the scatter's rows of P x occurrence, each row's bin holding at most one
    matrix value (low <= v < high), occurrence normalised; and the uncovered share."""
    total = sum(r[4] for r in rows)
    p = unc = 0.0
    for h_lo, h_hi, t_lo, t_hi, occ in rows:
        hit = [(i, j) for i, h in enumerate(hs) for j, t in enumerate(te)
               if h_lo <= h < h_hi and t_lo <= t < t_hi and math.isfinite(mean[i][j])]
        if hit:
            p += mean[hit[0][0]][hit[0][1]] * occ / total
        else:
            unc += occ / total
    return p, unc


def test_site_mean_power_and_annual_energy_tp_cube_te_scatter(known, tmp_path):
    path, _, _ = known
    pm = pmx.power_matrix(path, select={"pto.damping": 1.0})
    factor = 0.8255 + 0.03852 * 3.3 - 0.005537 * 3.3**2 + 0.0003154 * 3.3**3  # ITTC Te/Tp
    te = [t * factor for t in TP]
    he, tedges = [0.05, 0.1, 0.15, 0.2], [1.5, 2.0, 2.5, 3.0, 3.5]
    occ = np.array([[1.0, 2.0, 3.0, 0.0], [4.0, 0.0, 5.0, 6.0], [7.0, 8.0, 9.0, 10.0]])  # hours
    write_scatter(tmp_path / "s.csv", he, tedges, occ, "energy_period", ["source: a test"])
    rows = [(he[i], he[i + 1], tedges[j], tedges[j + 1], occ[i, j])
            for i, j in zip(*np.nonzero(occ))]
    site = pmx.power_matrix(path, select={"pto.damping": 1.0}, scatter=tmp_path / "s.csv").site
    want, unc = _site_oracle(pm.tables["mean_power"].tolist(), HS, te, rows)
    assert "Te = 0.90365 Tp" in site.conversion
    np.testing.assert_allclose(site.periods, te, rtol=1e-14)
    assert float(site.mean_power) == pytest.approx(want, rel=1e-13)
    assert float(site.uncovered) == pytest.approx(unc, rel=1e-13)
    assert unc > 0 and str(site.kind) == "lower bound"  # the bin outside the model, Te 3.2
    assert float(site.annual_energy_wh) == pytest.approx(8766.0 * want, rel=1e-13)
    out = pmx.power_matrix(path, select={"pto.damping": 1.0}, scatter=tmp_path / "s.csv")
    text = "\n".join(out.lines())
    assert f">= {want:.4g} W" in text and "lower bound" in text and "kWh" in text
    out.to_hdf5(tmp_path / "pm.h5")
    back = pmx.read_power_matrix(tmp_path / "pm.h5")
    assert back["attrs"]["site_mean_power"] == pytest.approx(want, rel=1e-15)
    assert back["attrs"]["annual_energy"] == pytest.approx(8766.0 * want, rel=1e-15)
    assert back["attrs"]["units_annual_energy"] == "Wh"
    assert back["attrs"]["site_kind"] == "lower bound"
    assert back["attrs"]["config"] == JONSWAP
    np.testing.assert_array_equal(back["tables"]["count"], pm.tables["count"])
    import xarray as xr  # the tables' axes are dimension scales named by their keys

    with xr.open_dataset(tmp_path / "pm.h5", engine="h5netcdf") as ds:
        assert ds["mean_power"].dims == ("wave.significant_height", "wave.peak_period")
        assert ds["mean_power"].attrs["units"] == "W"
        np.testing.assert_array_equal(ds["wave.peak_period"].values, TP)


def test_a_covered_site_is_exact_and_a_same_key_scatter_is_not_converted(tmp_path):
    hs, te = [0.1, 0.2], [1.5, 2.5]
    power = np.array([[[0.1, 0.3], [0.2, 0.4]], [[0.5, 0.7], [0.6, 0.8]]])  # (Hs, Te, seed)
    axes = [("wave.significant_height", hs), ("wave.energy_period", te), ("wave.seed", [1, 2])]
    cube = write_cube(tmp_path / "c.h5", axes, {"mean_power": power,
                                                "status": np.zeros(power.shape, np.int8)})
    write_scatter(tmp_path / "s.csv", [0.05, 0.15, 0.25], [1.0, 2.0, 3.0],
                  [[0.1, 0.2], [0.3, 0.4]])
    pm = pmx.power_matrix(cube, scatter=tmp_path / "s.csv")
    want = 0.2 * 0.1 + 0.3 * 0.2 + 0.6 * 0.3 + 0.7 * 0.4
    assert pm.site.conversion == "" and str(pm.site.kind) == "complete"
    assert float(pm.site.mean_power) == pytest.approx(want, rel=1e-14)
    assert float(pm.site.annual_energy_wh) == pytest.approx(8766 * want, rel=1e-14)
    assert not any(">=" in line for line in pm.lines())


def test_the_shipped_scatter_sums_to_one_and_its_tool_remakes_it(tmp_path):
    sc = read_scatter(SHIPPED)
    assert sc.total == pytest.approx(1.0, abs=1e-8)
    assert sc.period_key == "wave.energy_period"
    assert any(c.startswith("source:") for c in sc.comments)
    assert np.allclose(np.diff(sc.height_edges), 0.05) and np.allclose(np.diff(sc.period_edges),
                                                                       0.25)
    out = tmp_path / "again.csv"
    subprocess.run([sys.executable, str(ROOT / "tools" / "make_scatter_table.py"), "--out",
                    str(out)], check=True, capture_output=True, cwd=ROOT)
    assert out.read_text() == SHIPPED.read_text()


@pytest.mark.parametrize("body, match", [
    ("significant_height_low,significant_height_high,occurrence\n0,1,1\n", "period bins"),
    ("significant_height_low,significant_height_high,energy_period_low,energy_period_high,"
     "occurrence\n0,0.1,1,2,-1\n", "occurrence"),
    ("significant_height_low,significant_height_high,energy_period_low,energy_period_high,"
     "occurrence\n0,0.1,1,2,1\n0,0.1,1,2,1\n", "listed twice"),
    ("significant_height_low,significant_height_high,energy_period_low,energy_period_high,"
     "occurrence\n0,0.1,1,2,1\n0.2,0.3,1,2,1\n", "tile"),
    ("significant_height_low,significant_height_high,energy_period_low,energy_period_high,"
     "occurrence\n0,0.1,1,two,1\n", "line 2"),
    ("significant_height_low,significant_height_high,energy_period_low,energy_period_high,"
     "occurrence\n0,0.1,1,2,0\n", "sum to 0"),
])
def test_a_malformed_scatter_is_refused_naming_the_file(tmp_path, body, match):
    p = tmp_path / "bad.csv"
    p.write_text(body)
    with pytest.raises(ConfigError, match=match) as e:
        read_scatter(p)
    assert "bad.csv" in str(e.value)


def test_bad_cubes_and_mismatched_scatters_are_refused(known, tmp_path):
    path, power, status = known
    other = write_cube(tmp_path / "omega.h5", [("wave.omega", [1.0, 2.0])],
                       {"mean_power": np.ones(2), "status": np.zeros(2, np.int8)})
    with pytest.raises(ConfigError, match=r"no wave\.significant_height \[m\] and no "
                       r"wave\.peak_period or wave\.energy_period \[s\] axis"):
        pmx.power_matrix(other)
    with pytest.raises(ConfigError, match="not a value"):
        pmx.power_matrix(path, select={"pto.damping": 0.5})
    with pytest.raises(ConfigError, match="not an axis"):
        pmx.power_matrix(path, select={"pto.inertia": 0.5})
    far = tmp_path / "far.csv"
    write_scatter(far, [1.0, 1.5], [5.0, 6.0], [[1.0]])
    with pytest.raises(ConfigError, match="bins do not match"):
        pmx.power_matrix(path, select={"pto.damping": 1.0}, scatter=far)
    wide = tmp_path / "wide.csv"  # one Hs bin holds all three Hs values
    write_scatter(wide, [0.0, 1.0], [1.0, 4.0], [[1.0]])
    with pytest.raises(ConfigError, match="fall in one Hm0 bin"):
        pmx.power_matrix(path, select={"pto.damping": 1.0}, scatter=wide)
    coarse = tmp_path / "coarse.csv"  # Te 2.71 and 3.16 s (Tp 3, 3.5) in the third bin
    write_scatter(coarse, [0.05, 0.1, 0.15, 0.2], [1.0, 2.0, 2.5, 3.5], np.ones((3, 3)))
    with pytest.raises(ConfigError, match=r"\(converted\) 2\.7109\d and 3\.1627\d fall in one "
                       r"Te bin \[2\.5, 3\.5\)"):
        pmx.power_matrix(path, select={"pto.damping": 1.0}, scatter=coarse)
    nogamma = write_cube(tmp_path / "ng.h5", [("wave.significant_height", HS),
                                              ("wave.peak_period", TP)],
                         {"mean_power": np.ones((3, 4)), "status": np.zeros((3, 4), np.int8)},
                         config="[wave]\n")
    with pytest.raises(ConfigError, match="wave.gamma"):
        pmx.power_matrix(nogamma, scatter=SHIPPED)
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"not hdf5 at all")
    with pytest.raises(ConfigError, match="not a readable HDF5 file"):
        pmx.power_matrix(junk)


def test_cli_prints_writes_and_plots(known, tmp_path, capsys):
    path, _, _ = known
    out = tmp_path / "pm.h5"
    rc = main(["power-matrix", str(path), "--select", "pto.damping=1", "--scatter",
               "example", "--out", str(out)])
    text = capsys.readouterr().out
    assert rc == 0 and out.exists()
    assert "mean power [W]" in text and "site mean power" in text and "Wh" in text
    assert "Te = 0.90365 Tp" in text
    assert main(["power-matrix", str(path), "--out", str(out)]) == 2  # exists
    assert "--overwrite" in capsys.readouterr().err
    assert main(["power-matrix", str(path), "--select", "pto.damping"]) == 2
    assert "KEY=VALUE" in capsys.readouterr().err
    fig = tmp_path / "pm.png"
    assert main(["plot", "power-matrix", str(out), "--out", str(fig)]) == 0
    assert fig.stat().st_size > 10_000
    assert main(["plot", "power-matrix", str(path), "--out", str(fig)]) == 2  # a cube
    assert "not a power matrix" in capsys.readouterr().err
    kept = tmp_path / "kept.h5"
    assert main(["power-matrix", str(path), "--out", str(kept)]) == 0
    assert "at pto.damping = 0.3" in capsys.readouterr().out
    assert main(["plot", "power-matrix", str(kept), "--out", str(fig)]) == 2
    assert "--select" in capsys.readouterr().err
