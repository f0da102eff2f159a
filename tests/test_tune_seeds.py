"""The tuner over a cube's realisations (``wave.seed``): the objective is the mean over the
seeds of the same cells, checked against plain solves of each realisation."""

import numpy as np
import pytest
from conftest import SHORT_RUN

import gyrowave
from gyrowave.config import ConfigError
from gyrowave.study.run import simulate
from gyrowave.tuning import source, tune, tuner


@pytest.fixture(scope="module")
def amplitude_cube(tmp_path_factory):
    """B_g x a (two amplitudes standing in for two realisations of one sea), short runs."""
    out = tmp_path_factory.mktemp("seeds") / "cube.h5"
    gyrowave.sweep(axes={"pto.damping": {"start": 0.3, "stop": 3.0, "num": 3,
                                         "spacing": "log"},
                         "wave.amplitude": [0.05, 0.1]},
                   out=out, overrides={**SHORT_RUN, "wave.omega": 4.76}, progress=False)
    return out


def test_the_objective_is_the_mean_over_the_seed_axis(amplitude_cube, monkeypatch):
    """The averaging is generic over the axis the tuner calls the seed axis: with
    wave.amplitude in that role, each lane is two solves and its objective their mean,
    which plain solves at the result reproduce; the cube's best cell is the mean over the
    axis too."""
    monkeypatch.setattr(source, "SEED_KEY", "wave.amplitude")
    monkeypatch.setattr(tuner, "SEED_KEY", "wave.amplitude")
    r = tune(None, tune={"pto.damping": (0.3, 3.0)}, source=amplitude_cube,
             settings={"iterations": 3, "starts": 1})
    assert list(r.seeds) == [0.05, 0.1]
    bg = float(r.values["pto.damping"])
    runs = [simulate(r.config.replace(**{"pto.damping": bg, "wave.amplitude": a}))
            .summary["mean_power"] for a in (0.05, 0.1)]
    assert r.objective == pytest.approx(np.mean(runs), rel=1e-12)
    assert r.mean_power == pytest.approx(np.mean(runs), rel=1e-12)
    c = gyrowave.open_cube(amplitude_cube)
    assert float(r.cube_best) == pytest.approx(float(c.mean_power.mean("wave.amplitude").max()),
                                               rel=1e-14)
    assert r.objective >= r.cube_best
    with pytest.raises(ConfigError, match="averaged over"):
        tune(None, tune={"wave.amplitude": (0.05, 0.1)}, source=amplitude_cube,
             settings={"iterations": 1, "starts": 1}, overrides={"pto.damping": 0.3})
    with pytest.raises(ConfigError, match="objective"):
        tune(None, tune={"pto.damping": (0.3, 3.0)}, source=amplitude_cube,
             objective="rms_power", settings={"iterations": 1, "starts": 1})
