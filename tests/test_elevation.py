"""A measured elevation as the sea (wave.spectrum = 'file' with a 't [s],eta [m]' CSV;
gyrowave/waves/elevation.py, docs/file-formats.md, docs/theory.md section 11): its FFT over
the file's length gives back the components it was made of, its Hm0, and in the solve the
cell of the record it was sampled from; bad files are refused naming the file and the rule."""

from __future__ import annotations

import math

import jax
import numpy as np
import pytest

from gyrowave import edge, sea
from gyrowave.config import ConfigError, load_config
from gyrowave.hydro.table import load_table
from gyrowave.physics.model import resolve
from gyrowave.solvers.batch import broadcast_params, solve_batch
from gyrowave.waves import elevation, records

jax.config.update("jax_enable_x64", True)

# the sea of tests/test_sea.py: 40 components on 0.2..8 rad/s, T_r = 32.2 s, 90 s runs
SEA = ["wave.spectrum=jonswap", "wave.significant_height=0.05", "wave.peak_period=2.5",
       "wave.gamma=3.3", "wave.components=40", "simulation.duration=90",
       "simulation.average_from=20", "simulation.ramp=10", "simulation.radiation=state-space"]
RUN = [k for k in SEA if k.startswith("simulation.")]


def _write(path, t, eta, header="t [s],eta [m]"):
    path.write_text("# a test record\n" + header + "\n" + "".join(
        f"{float(a)!r},{float(b)!r}\n" for a, b in zip(t, eta)))
    return path


def _file_cfg(path, *more):
    return load_config(None, ["wave.spectrum=file", f"wave.spectrum_file={str(path)!r}",
                              *RUN, *more])


def _synthesised(amp, phase, k, t_r, n, mean=0.0):
    t = np.arange(n) * (t_r / n)
    w = np.asarray(k) * 2 * np.pi / t_r
    return t, mean + (amp * np.cos(np.outer(t, w) + phase)).sum(axis=1)


def test_the_fft_gives_back_the_components_and_the_files_hm0():
    """Known components (amplitudes, phases) sampled over one repeat period (with a mean
    offset): the record's a_k, phi_k are them (to round-off); its Hm0 = 4 sqrt(sum a_k^2/2)
    is the file's 4 sqrt(m0), m0 the variance (Parseval), where the band holds every bin,
    and falls short by exactly the bins a narrower band leaves out."""
    rng = np.random.default_rng(5)
    t_r, n, dt = 25.6, 512, 0.05  # T_r = 512 x 0.05 s; Nyquist 62.8 rad/s
    k = np.arange(3, 41)  # 0.74 .. 9.8 rad/s
    amp = rng.uniform(0.001, 0.02, k.size)
    phase = rng.uniform(-np.pi, np.pi, k.size)
    t, eta = _synthesised(amp, phase, k, t_r, n, mean=0.013)
    rec = elevation.elevation_record(t, eta, 0.2, 12.0, dt)
    assert rec.grid.repeat_period == t_r
    assert rec.sample_spacing == pytest.approx(dt, rel=1e-12)
    assert rec.mean == pytest.approx(0.013, abs=1e-15)
    held = np.isin(rec.grid.k, k)
    np.testing.assert_allclose(rec.amplitude[held], amp, rtol=1e-12)
    np.testing.assert_allclose(np.angle(np.exp(1j * (rec.phase[held] - phase))), 0.0,
                               atol=1e-12)
    assert np.all(rec.amplitude[~held] < 1e-15)  # the empty bins of the band
    # the densities the solve takes give the amplitudes back (a = sqrt(2 S d_omega))
    np.testing.assert_allclose(np.asarray(records.amplitudes(rec.density, rec.grid.d_omega)),
                               rec.amplitude, rtol=1e-14)
    hm0_file = 4 * math.sqrt(np.var(eta))
    assert rec.file_significant_height == pytest.approx(hm0_file, rel=1e-14)
    assert 4 * math.sqrt(np.sum(rec.amplitude**2) / 2) == pytest.approx(hm0_file, rel=1e-12)
    narrow = elevation.elevation_record(t, eta, 2.0, 8.0, dt)
    kept = np.isin(k, narrow.grid.k)
    assert 0 < kept.sum() < k.size
    assert np.sum(narrow.amplitude**2) == pytest.approx(np.sum(amp[kept] ** 2), rel=1e-12)
    assert narrow.file_significant_height == rec.file_significant_height


@pytest.fixture(scope="module")
def table():
    return load_table(load_config(None, SEA))


@pytest.fixture(scope="module")
def sampled(table, tmp_path_factory):
    """The elevation of test_sea's JONSWAP cell (seed 0), sampled at simulation.dt over its
    repeat period and written to a CSV, and that cell's ModelParams."""
    cfg = load_config(None, SEA)
    sp = edge.system_params(cfg)
    mp = resolve(sp, table)
    t_r, k_first, k_last = sp.sea_grid
    n = int(round(t_r / cfg.simulation.dt))
    t, eta = _synthesised(np.asarray(mp.sea_wave_amplitude), np.asarray(mp.sea_wave_phase),
                          np.arange(k_first, k_last + 1), t_r, n)
    path = _write(tmp_path_factory.mktemp("eta") / "eta.csv", t, eta)
    return cfg, mp, path, eta


def test_an_elevation_file_is_the_record_it_was_sampled_from(table, sampled):
    """The elevation file's cell: the same grid, amplitudes, phases and excitation as the
    spectrum's record (seed 0) it was sampled from, and its Hm0 target 4 sqrt(m0) of the
    file: the cell the solve integrates is that record's (its solve: the long test below)."""
    cfg, named, path, eta = sampled
    assert sea.file_kind(path) == "elevation"
    fcfg = _file_cfg(path)
    sp = edge.system_params(fcfg)
    assert sp.sea_grid == edge.system_params(cfg).sea_grid
    f = resolve(sp, table)
    a = np.asarray(named.sea_wave_amplitude)
    np.testing.assert_allclose(f.sea_wave_amplitude, a, rtol=1e-12, atol=1e-15 * a.max())
    d = np.angle(np.exp(1j * (np.asarray(f.sea_wave_phase) - np.asarray(named.sea_wave_phase))))
    assert np.abs(d[a > 1e-6 * a.max()]).max() < 1e-9  # the CSV's 17 digits of eta
    np.testing.assert_allclose(f.sea_amplitude, named.sea_amplitude, rtol=1e-12,
                               atol=1e-15 * float(np.max(named.sea_amplitude)))
    assert float(f.sea_target_height) == pytest.approx(4 * math.sqrt(np.var(eta)), rel=1e-12)


@pytest.mark.long
def test_an_elevation_files_solve_is_the_spectrum_records(table, sampled):
    """The solve of both cells (two compiled programs: the files' structure is static; ~1
    min of CPU): the same mean power and realised Hm0, which is the file's 4 sqrt(m0)."""
    cfg, _, path, eta = sampled
    fcfg = _file_cfg(path)
    out = {}
    for name, c in (("spectrum", cfg), ("file", fcfg)):
        p = edge.prepare(c, table)
        out[name] = solve_batch(broadcast_params(p.params, {}, n=1), table, p.settings)
        assert out[name]["status"][0] == 0
    assert out["file"]["mean_power"][0] == pytest.approx(out["spectrum"]["mean_power"][0],
                                                        rel=1e-9)
    assert out["file"]["hm0_record"][0] == pytest.approx(out["spectrum"]["hm0_record"][0],
                                                        rel=1e-12)
    assert out["file"]["hm0_record"][0] == pytest.approx(4 * math.sqrt(np.var(eta)), rel=1e-12)


def _good(n=644, dt=0.05):
    t = np.arange(n) * dt
    return t, 0.02 * np.cos(2 * np.pi * 7 * t / (n * dt))


@pytest.mark.parametrize("edit, match", [
    (lambda t, e: (np.r_[t[:10], t[10] + 0.01, t[11:]], e),
     r"eta\.csv, line 13: t = 0\.51 s is off the uniform sampling.*nothing is resampled"),
    (lambda t, e: (t, np.r_[e[:4], np.nan, e[5:]]), r"eta\.csv, line 7: eta \[m\] = nan; "
                                                    r"accepted: finite"),
    (lambda t, e: (t[:5], e[:5]), r"eta\.csv: 5 sample\(s\); .*at least 8"),
    (lambda t, e: (t[:643], e[:643]), r"eta\.csv: its length .*643 x 0\.05 s = 32\.15 s.*"
                                      r"not a whole even number of simulation\.dt"),
])
def test_bad_elevation_files_are_refused_naming_the_rule(tmp_path, edit, match):
    t, eta = edit(*_good())
    path = _write(tmp_path / "eta.csv", t, eta)
    with pytest.raises(ConfigError, match=match):
        edge.system_params(_file_cfg(path))


def test_elevation_rules_of_the_band_the_run_and_the_keys(tmp_path):
    t, eta = _good(n=644, dt=0.05)
    coarse = _write(tmp_path / "coarse.csv", t[::10], eta[::10])  # dt 0.5 s: Nyquist 6.28
    with pytest.raises(ConfigError, match=r"wave\.omega_max = 8 rad/s reaches the Nyquist "
                                          r"frequency pi / dt = 6\.28"):
        edge.system_params(_file_cfg(coarse))
    good = _write(tmp_path / "good.csv", t, eta)
    with pytest.raises(ConfigError, match=r"simulation\.duration = 40 s cannot hold .*"
                                          r"T_r = 32\.2 s.*>= 52\.2 s"):
        edge.system_params(_file_cfg(good, "simulation.duration=40"))
    for key in ("wave.components=50", "wave.seed=3"):
        with pytest.raises(ConfigError, match=key.split("=")[0].replace(".", r"\.")
                           + r".*sets its record's components"):
            _file_cfg(good, key)
    wrong = _write(tmp_path / "wrong.csv", t, eta, header="time,eta")  # read as a spectrum
    with pytest.raises(ConfigError, match=r"wrong\.csv, line 2: header is time,eta; "
                                          r"expected omega \[rad/s\]"):
        edge.system_params(_file_cfg(wrong, "wave.components=10"))


def test_the_spectrum_entry_point_refuses_an_elevation_file(tmp_path):
    good = _write(tmp_path / "eta.csv", *_good())
    with pytest.raises(ConfigError, match=r"eta\.csv is a measured elevation.*elevation_record"):
        records.sea_state_record("file", spectrum_file=good, omega_min=0.2, omega_max=8.0,
                                 components=40)
