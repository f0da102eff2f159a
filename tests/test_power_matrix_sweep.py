"""End to end: a tiny sweep over Hs x Tp x 2 seeds of an irregular sea -> gyrowave
power-matrix with the example scatter -> gyrowave plot power-matrix; the matrix against
the cube it came from, read independently with h5py."""

import h5py
import numpy as np
import pytest

import gyrowave
from gyrowave.cli import main
from gyrowave.config import all_keys, load_config

pytestmark = pytest.mark.skipif("wave.significant_height" not in all_keys(),
                                reason="irregular seas not wired into the config yet")

HS = [0.1, 0.15]
TP = [2.0, 2.5]
SEEDS = [1, 2]
SEA = {"wave.spectrum": "jonswap", "wave.gamma": 3.3, "wave.significant_height": 0.1,
       "wave.peak_period": 2.5, "wave.components": 40, "simulation.duration": 80.0,
       "simulation.average_from": 40.0, "simulation.ramp": 10.0,
       # an irregular sea needs the radiation with memory (where it is a key)
       **({"simulation.radiation": "state-space"} if "simulation.radiation" in all_keys()
          else {})}


@pytest.fixture(scope="module")
def sea_cube(tmp_path_factory):
    out = tmp_path_factory.mktemp("sea") / "matrix.h5"
    gyrowave.sweep(axes={"wave.significant_height": HS, "wave.peak_period": TP,
                         "wave.seed": SEEDS},
                   config=load_config(None, SEA), out=out, progress=False)
    return out


def test_sweep_to_power_matrix_to_plot(sea_cube, tmp_path, capsys):
    pm_path, fig = tmp_path / "pm.h5", tmp_path / "pm.png"
    assert main(["power-matrix", str(sea_cube), "--scatter", "example", "--out",
                 str(pm_path)]) == 0
    text = capsys.readouterr().out
    assert "site mean power" in text and "kWh" in text
    with h5py.File(sea_cube, "r") as f:
        keys = [k for k, _ in __import__("json").loads(f.attrs["sweep"])["axes"]]
        p = np.where(f["status"][()] == 0, f["mean_power"][()], np.nan)
    p = np.moveaxis(p, [keys.index(k) for k in ("wave.significant_height",
                                                 "wave.peak_period", "wave.seed")], [0, 1, 2])
    with h5py.File(pm_path, "r") as f:
        mean, count = f["mean_power"][()], f["count"][()]
        site, energy = f.attrs["site_mean_power"], f.attrs["annual_energy"]
        occ = f["occurrence"][()]
    np.testing.assert_allclose(mean, np.nanmean(p, axis=2), rtol=1e-13)
    np.testing.assert_array_equal(count, np.isfinite(p).sum(axis=2))
    assert site == pytest.approx(np.nansum(mean * occ), rel=1e-13)
    assert energy == pytest.approx(8766.0 * site, rel=1e-13)
    assert main(["plot", "power-matrix", str(pm_path), "--out", str(fig)]) == 0
    assert fig.stat().st_size > 10_000


@pytest.mark.slow  # a compile of the tuner over two realisations a lane
def test_a_schedule_over_hs_whose_objective_is_the_mean_over_seeds(sea_cube):
    """gyrowave tune --from the sea cube --per wave.significant_height at one Tp: each
    group's objective is the mean over the cube's seeds of the same cells, which plain
    solves of each seed reproduce; the cube's best cell there is the seeds' mean too."""
    from gyrowave.study.run import simulate
    from gyrowave.tuning import tune

    r = tune(None, {"wave.peak_period": TP[1]}, tune={"pto.damping": (0.1, 10.0)},
             source=sea_cube, per="wave.significant_height", settings={"iterations": 3})
    assert list(r.per[1]) == HS and list(r.seeds) == SEEDS
    assert "mean over wave.seed 1, 2" in r.lines()[1]
    g = 1
    runs = [simulate(r.configs[g].replace(**{"wave.seed": s})).summary["mean_power"]
            for s in SEEDS]
    assert r.objective[g] == pytest.approx(np.mean(runs), rel=1e-12)
    assert abs(runs[1] / runs[0] - 1) > 1e-4  # the seeds differ: the mean is a mean
    with h5py.File(sea_cube, "r") as f:  # the cube at (Hs, Tp) over seeds, its base B_g
        cell = f["mean_power"][g, 1, :]
    assert r.cube_best[g] == pytest.approx(np.mean(cell), rel=1e-13)
    assert r.objective[g] >= r.cube_best[g]
