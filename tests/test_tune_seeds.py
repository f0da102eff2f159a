"""The tuner over a cube's realisations (``wave.seed``): the objective is the mean over the
seeds of the same cells, checked against plain solves of each realisation."""

import numpy as np
import pytest
from conftest import TUNE_BOUNDS

import gyrowave
from gyrowave.config import ConfigError
from gyrowave.study.run import simulate
from gyrowave.tuning import source, tune, tuner

AXIS = "wave.omega"  # cube3's two frequencies stand in for two realisations of one sea


@pytest.mark.slow  # one compile of the tuner with two realisations a lane (~40 s)
def test_the_objective_is_the_mean_over_the_seed_axis(cube3, monkeypatch):
    """The averaging is generic over the axis the tuner calls the seed axis: with
    cube3's wave.omega in that role, each lane is two solves and its objective their mean,
    which plain solves at the result reproduce; the cube's best cell is the mean over the
    axis too."""
    monkeypatch.setattr(source, "SEED_KEY", AXIS)
    monkeypatch.setattr(tuner, "SEED_KEY", AXIS)
    r = tune(None, tune=TUNE_BOUNDS, source=cube3, settings={"iterations": 3, "starts": 1})
    assert list(r.seeds) == [3.0, 4.76]
    at = {k: float(r.values[k]) for k in TUNE_BOUNDS}
    runs = [simulate(r.config.replace(**at, **{AXIS: w})).summary["mean_power"]
            for w in (3.0, 4.76)]
    assert r.objective == pytest.approx(np.mean(runs), rel=1e-12)
    assert r.mean_power == pytest.approx(np.mean(runs), rel=1e-12)
    assert abs(runs[1] / runs[0] - 1) > 0.1  # the two "seeds" differ: the mean is a mean
    c = gyrowave.open_cube(cube3)
    assert float(r.cube_best) == pytest.approx(float(c.mean_power.mean(AXIS).max()),
                                               rel=1e-14)
    assert r.objective >= r.cube_best
    with pytest.raises(ConfigError, match="averaged over"):
        tune(None, tune={AXIS: (3.0, 4.76), **TUNE_BOUNDS}, source=cube3,
             settings={"iterations": 1, "starts": 1})
    with pytest.raises(ConfigError, match="objective"):
        tune(None, tune=TUNE_BOUNDS, source=cube3, objective="rms_power",
             settings={"iterations": 1, "starts": 1})
