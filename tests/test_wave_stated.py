"""A regular wave stated as ``wave.height`` H [m] and ``wave.period`` T [s]: the same run as
``wave.amplitude`` a = H / 2 and ``wave.omega`` 2 pi / T, one key of each pair, refusals in
the unit the user gave, and the stated keys as sweep axes."""

import math

import numpy as np
import pytest

import gyrowave
from gyrowave.cli import main
from gyrowave.config import Config, ConfigError, config_from_toml, load_config

# short runs: the mapping is under test, not the physics (the same compiled lane as test_api)
SHORT = {"simulation.duration": 20.0, "simulation.average_from": 10.0, "simulation.ramp": 5.0}
H, T = 0.17, 1.4  # a 0.085 m amplitude, omega 4.488 rad/s: inside the shipped table


def _same_wave(cfg: Config, amplitude: float, omega: float) -> None:
    assert cfg.wave.amplitude == amplitude and cfg.wave.omega == omega


def test_height_and_period_resolve_in_every_form(tmp_path):
    """A file, --set text, a dict of overrides and Config.replace give a = H/2 and omega =
    2 pi / T, the stated values kept beside them, and the resolved TOML reads back."""
    a, w = H / 2, 2 * math.pi / T
    assert abs(w * T - 2 * math.pi) < 1e-15 and 2 * a == H
    p = tmp_path / "w.toml"
    p.write_text(f"[wave]\nheight = {H!r}\nperiod = {T!r}\n")
    forms = [load_config(p), load_config(None, [f"wave.height={H}", f"wave.period={T}"]),
             load_config(None, {"wave.height": H, "wave.period": T}),
             Config().replace(**{"wave.height": H, "wave.period": T}),
             gyrowave.load_config(None, {"wave.height": H, "wave.period": T})]
    for cfg in forms:
        _same_wave(cfg, a, w)
        assert (cfg.wave.height, cfg.wave.period) == (H, T)
        assert cfg == forms[0]
        text = cfg.to_toml()
        assert f"amplitude = {a!r}" in text and f"omega = {w!r}" in text
        assert f"height = {H!r}" in text and f"period = {T!r}" in text
        assert config_from_toml(text) == cfg
        # the same text as a file the user passes back in: it agrees exactly, so accepted
        p.write_text(text)
        assert load_config(p) == cfg
    plain = load_config(None, {"wave.amplitude": a, "wave.omega": w})
    assert (plain.wave.height, plain.wave.period) == (None, None)
    assert "height" not in plain.to_toml() and "period" not in plain.to_toml()
    assert config_from_toml(plain.to_toml()) == plain


def test_one_pair_mixed_with_the_other():
    cfg = load_config(None, {"wave.height": H, "wave.omega": 3.0})
    _same_wave(cfg, H / 2, 3.0)
    assert cfg.wave.period is None and cfg.wave.height == H


def test_a_later_layer_replaces_the_pair(tmp_path):
    """The command line wins over the file: a stated key there replaces the file's resolved
    key, and a resolved key there drops the file's stated one."""
    p = tmp_path / "w.toml"
    p.write_text("[wave]\nomega = 4.76\namplitude = 0.1\n")
    cfg = load_config(p, [f"wave.period={T}", f"wave.height={H}"])
    _same_wave(cfg, H / 2, 2 * math.pi / T)
    p.write_text(f"[wave]\nperiod = {T}\nheight = {H}\n")
    cfg = load_config(p, ["wave.omega=3.0"])
    _same_wave(cfg, H / 2, 3.0)
    assert cfg.wave.period is None and cfg.wave.height == H
    again = cfg.replace(**{"wave.amplitude": 0.05})
    assert again.wave.height is None and again.wave.amplitude == 0.05


@pytest.mark.parametrize("given, keys", [
    ({"wave.height": 0.2, "wave.amplitude": 0.2},
     ("wave.height = 0.2 m", "wave.amplitude = 0.2 m")),
    ({"wave.period": 5.0, "wave.omega": 4.76}, ("wave.period = 5 s", "wave.omega = 4.76 rad/s")),
])
def test_both_keys_of_a_pair_are_refused_naming_both(tmp_path, given, keys):
    p = tmp_path / "w.toml"
    p.write_text("[wave]\n" + "".join(f"{k.split('.')[1]} = {v}\n" for k, v in given.items()))
    for load in (lambda: load_config(None, given), lambda: load_config(p),
                 lambda: load_config(None, [f"{k}={v}" for k, v in given.items()]),
                 lambda: Config().replace(**given)):
        with pytest.raises(ConfigError) as err:
            load()
        msg = str(err.value)
        assert all(k in msg for k in keys) and "give one of them" in msg, msg


@pytest.mark.parametrize("given, fragment", [
    ({"wave.period": float("nan")}, "wave.period = nan: not a finite number; accepted: > 0 s"),
    (["wave.period=inf"], "wave.period = inf: not a finite number"),
    (["wave.height=-inf"], "wave.height = -inf: not a finite number"),
    ({"wave.period": None}, "wave.period = None: expected a number (> 0 s)"),
    ({"wave.period": 0.0}, "wave.period = 0.0 is out of range; accepted: > 0 s"),
    ({"wave.height": -0.1}, "wave.height = -0.1 is out of range; accepted: >= 0 m"),
    # a subnormal period: omega = 2 pi / T overflows, named as the key given
    ({"wave.period": 1e-320}, "wave.period = 1e-320 s gives wave.omega = 2 pi / T = inf"),
    # the trough clearance 0.3 - 0.243/2 = 0.1785 m, as a height: < 0.357 m
    ({"wave.height": 0.36}, "wave.height = 0.36 m: the wave trough, H/2 below the mean "
                            "surface, would uncover the hull"),
])
def test_bad_stated_values_are_refused_with_the_key(given, fragment):
    with pytest.raises(ConfigError) as err:
        load_config(None, given)
    assert fragment in str(err.value)
    if given == {"wave.height": 0.36}:
        assert f"accepted: < {2 * (0.3 - 0.243 / 2):g} m" in str(err.value)


@pytest.mark.parametrize("period", [40.0, 0.35])
def test_a_period_outside_the_table_is_refused_in_seconds(table, capsys, tmp_path, period):
    """The table's omega range 0.2 to 16 rad/s as periods 2 pi / 16 to 2 pi / 0.2 s."""
    lo, hi = table.omega_range
    accepted = f"accepted: {2 * math.pi / hi:g} to {2 * math.pi / lo:g} s"
    assert accepted == "accepted: 0.392699 to 31.4159 s"  # the range key_info documents
    assert "0.393 to 31.4 s" in gyrowave.config.key_info("wave.period")["doc"]
    with pytest.raises(ConfigError) as err:
        gyrowave.simulate(None, {**SHORT, "wave.period": period})
    assert f"wave.period = {period:g} s is outside the hydrodynamic table" in str(err.value)
    assert accepted in str(err.value) and "accepted: 0.2 to 16 rad/s" not in str(err.value)
    rc = main(["simulate", "--set", f"wave.period={period}", "--out", str(tmp_path / "r.h5")])
    line = capsys.readouterr().err
    assert rc == 2 and line.count("\n") == 1 and accepted in line
    with pytest.raises(ConfigError, match=r'sweep.axes."wave.period" = 40 s is outside .* '
                                          + accepted):
        gyrowave.sweep(axes={"wave.period": [1.0, 40.0]}, overrides=SHORT, progress=False)


@pytest.fixture(scope="module")
def runs():
    stated = gyrowave.simulate(None, {**SHORT, "wave.height": H, "wave.period": T})
    plain = gyrowave.simulate(None, {**SHORT, "wave.amplitude": H / 2,
                                     "wave.omega": 2 * math.pi / T})
    return stated, plain


def test_simulate_stated_equals_simulate_resolved(runs, tmp_path):
    """Bit for bit: the model sees the same amplitude and omega. The run file keeps the
    stated values beside the resolved ones and reads back to the same config."""
    stated, plain = runs
    assert stated.mean_power > 0
    for m in ("mean_power", "rms_power", "peak_power", "precession_max"):
        assert stated.summary[m] == plain.summary[m], m
    np.testing.assert_array_equal(stated.series["pitch"], plain.series["pitch"])
    path = tmp_path / "run.h5"
    stated.to_hdf5(path)
    ds = gyrowave.open_run(path)
    back = config_from_toml(ds.attrs["config"])
    assert back == stated.config and (back.wave.height, back.wave.period) == (H, T)
    assert back.wave.omega == 2 * math.pi / T


@pytest.fixture(scope="module")
def stated_cube(tmp_path_factory):
    out = tmp_path_factory.mktemp("cube") / "stated.h5"
    axes = {"wave.period": [1.2, T], "wave.height": [0.1, H]}
    return out, axes, gyrowave.sweep(axes=axes, out=out, overrides=SHORT, progress=False)


def test_stated_keys_as_sweep_axes(stated_cube, runs):
    """The cube's coordinates are the periods [s] and heights [m]; each cell is the cell of
    omega = 2 pi / T, a = H / 2 (against a cube over omega and amplitude, and simulate)."""
    out, axes, ds = stated_cube
    assert list(ds["mean_power"].dims) == ["wave.period", "wave.height"]
    assert ds["wave.period"].attrs["units"] == "s" and ds["wave.height"].attrs["units"] == "m"
    np.testing.assert_array_equal(ds["wave.period"].values, axes["wave.period"])
    resolved = gyrowave.sweep(axes={"wave.omega": [2 * math.pi / t for t in axes["wave.period"]],
                                    "wave.amplitude": [h / 2 for h in axes["wave.height"]]},
                              overrides=SHORT, progress=False)
    for m in ("mean_power", "rms_power", "status"):
        np.testing.assert_array_equal(ds[m].values, resolved[m].values)
    assert ds["mean_power"].values[1, 1] == runs[0].mean_power
    # the cube's config: the swept keys and the omega/amplitude they replace commented out
    text = ds.attrs["config"]
    assert '# omega: replaced by the axis "wave.period"' in text
    assert '# period: swept, see the axis "wave.period"' in text
    assert "\nomega =" not in text and "\nperiod =" not in text
    assert config_from_toml(text).simulation.duration == 20.0
    # a resume of the finished cube accepts the same config (nothing left to compute)
    again = gyrowave.sweep(axes=axes, out=out, overrides=SHORT, progress=False, resume=True)
    np.testing.assert_array_equal(again["mean_power"].values, ds["mean_power"].values)


def test_stated_axis_refusals(stated_cube, tmp_path):
    from gyrowave.study.grid import load_sweep

    with pytest.raises(ConfigError, match='sweep axes "wave.period" and "wave.omega" are both '
                                          'given; sweep one of them'):
        gyrowave.sweep(axes={"wave.omega": [4.0], "wave.period": [1.4]}, progress=False)
    p = tmp_path / "s.toml"
    p.write_text('[sweep.axes]\n"wave.period" = [1.2, 1.4]\n')
    with pytest.raises(ConfigError, match="--set wave.omega=...: the sweep axis 'wave.period' "
                                          "replaces it in every cell"):
        load_sweep(p, ["wave.omega=4.0"])
    # a cell refused by the edge is named as its wave was stated too (the period it swept)
    with pytest.raises(ConfigError, match=r"at cell \(pto.damping = 0.1, wave.omega = 5.23599 "
                                          r"\(wave.period = 1.2\)\)"):
        gyrowave.sweep(axes={"wave.period": [1.2, 1.4], "pto.damping": [0.1, 1.0]},
                       overrides={"flywheel.spin_rpm": 90000.0, "simulation.substeps": 3},
                       progress=False)
    with pytest.raises(ConfigError, match=r"wave.height = 0.4 m: the wave trough"):
        gyrowave.sweep(axes={"wave.height": [0.1, 0.4]}, progress=False)
    # a schedule over a stated key (per="wave.period") is accepted since issue 16 (point 4;
    # tests/test_tune.py::test_schedule_over_stated_periods); the tuned keys are the model's
    with pytest.raises(ConfigError, match=r"tune\[.wave.period.\]: not a tunable key"):
        gyrowave.tune(None, SHORT, tune={"wave.period": (1.0, 2.0)})


def test_the_tuner_rerun_command_repeats_a_stated_wave():
    """The record's rerun command lists every key that differs from the defaults: the
    resolved omega beside the stated period, which agree exactly and so are accepted."""
    import shlex

    from gyrowave.tuning.record import rerun_command

    cfg = load_config(None, {**SHORT, "wave.height": H, "wave.period": T})
    words = shlex.split(rerun_command(cfg))
    sets = [words[i + 1] for i, w in enumerate(words) if w == "--set"]
    assert f"wave.period={T!r}" in sets and f"wave.omega={2 * math.pi / T!r}" in sets
    assert load_config(None, sets) == cfg
