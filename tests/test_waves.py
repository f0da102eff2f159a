"""Irregular seas (issue 18, foundation): spectra, their moments, periodic records.

Oracles: MHKiT 1.1.2 (``mhkit.wave.resource``, the IEC TS 62600 formulas in f [Hz]) for
S, Hm0, Te, J and the Te -> Tp fit; closed forms of the Bretschneider spectrum; SciPy's
adaptive quadrature for the JONSWAP integrals; brute-force numpy sums for the records.
"""

import math
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import quad

from gyrowave.config import ConfigError
from gyrowave.waves import records as rc
from gyrowave.waves import spectra as sp

CASES = [(0.3, 2.5, 3.3), (0.1, 1.2, 1.0), (1.5, 8.0, 7.0), (0.2, 4.0, 2.0)]  # Hs, Tp, gamma


@pytest.fixture(scope="module")
def mhkit_resource():
    return pytest.importorskip("mhkit.wave.resource")


def _mhkit_values(frame):
    return np.asarray(frame).reshape(-1)


# ---- spectra against MHKiT ----------------------------------------------------------------

@pytest.mark.parametrize("hs,tp,gamma", CASES)
def test_spectra_match_mhkit(mhkit_resource, hs, tp, gamma):
    """S(omega) = S_MHKiT(f) / (2 pi) at f = omega / (2 pi), JONSWAP and Bretschneider."""
    f = np.linspace(0.01, 3.0, 600)
    omega = 2 * np.pi * f
    js = _mhkit_values(mhkit_resource.jonswap_spectrum(f.copy(), tp, hs, gamma))
    pm = _mhkit_values(mhkit_resource.pierson_moskowitz_spectrum(f.copy(), tp, hs))
    np.testing.assert_allclose(np.asarray(sp.jonswap(omega, hs, tp, gamma)), js / (2 * np.pi),
                               rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(np.asarray(sp.bretschneider(omega, hs, tp)), pm / (2 * np.pi),
                               rtol=1e-12, atol=1e-300)
    assert np.max(js) > 0 and np.max(pm) > 0


@pytest.mark.parametrize("hs,tp,gamma", CASES)
def test_moments_hm0_te_flux_match_mhkit(mhkit_resource, hs, tp, gamma):
    """On a record's grid: m0 = Hm0^2 / 16 and Hm0, Te and the deep-water J as MHKiT's."""
    grid = rc.frequency_grid(0.05, 12.0, components=400)
    omega = grid.omega
    s = sp.jonswap(omega, hs, tp, gamma)
    f = omega / (2 * np.pi)
    s_f = np.asarray(s) * 2 * np.pi
    import pandas as pd

    frame = pd.DataFrame({"S": s_f}, index=pd.Index(f, name="Frequency"))
    df = grid.d_omega / (2 * np.pi)
    m0 = float(sp.moment(omega, s, grid.d_omega, 0))
    m_1 = float(sp.moment(omega, s, grid.d_omega, -1))
    hm0_mhkit = float(_mhkit_values(mhkit_resource.significant_wave_height(
        frame, frequency_bins=np.full(f.size, df)))[0])
    te_mhkit = float(_mhkit_values(mhkit_resource.energy_period(
        frame, frequency_bins=np.full(f.size, df)))[0])
    j_mhkit = float(_mhkit_values(mhkit_resource.energy_flux(frame, h=100.0, deep=True))[0])
    hm0 = float(sp.significant_height(m0))
    assert hm0 == pytest.approx(hm0_mhkit, rel=1e-12)
    assert m0 == pytest.approx(hm0_mhkit**2 / 16, rel=1e-12)
    assert float(sp.energy_period(m_1, m0)) == pytest.approx(te_mhkit, rel=1e-12)
    assert float(sp.energy_flux(m_1)) == pytest.approx(j_mhkit, rel=1e-12)
    # the record carries the same m0: sum a_k^2 / 2
    rec = rc.record(grid, s, seed=3)
    assert float(rc.discretised_m0(rec)) == pytest.approx(m0, rel=1e-13)


@pytest.mark.parametrize("gamma", [1.0, 2.0, 3.3, 5.0, 7.0])
def test_energy_period_to_peak_period_matches_mhkit(mhkit_resource, gamma):
    te = 6.5
    tp_mhkit = float(mhkit_resource.energy_period_to_peak_period(te, gamma))
    assert float(sp.peak_period_from_energy_period(te, gamma)) == pytest.approx(tp_mhkit,
                                                                                rel=1e-14)


# ---- closed forms and quadrature, independent of MHKiT ------------------------------------

def test_bretschneider_closed_forms():
    """m0 = Hs^2/16, Te = (4/5)^(1/4) Gamma(5/4) Tp, J = rho g^2 Hs^2 Te / (64 pi) exactly for
    the continuous spectrum; a fine grid to 100 omega_p reaches them to its tail (1e-8)."""
    hs, tp = 0.7, 3.0
    wp = 2 * np.pi / tp
    d = wp / 2000
    omega = np.arange(1, 200_001) * d
    s = sp.bretschneider(omega, hs, tp)
    m0 = float(sp.moment(omega, s, d, 0))
    m_1 = float(sp.moment(omega, s, d, -1))
    te = float(sp.energy_period(m_1, m0))
    assert m0 == pytest.approx(hs**2 / 16, rel=2e-8)
    assert te == pytest.approx(sp.BRETSCHNEIDER_TE_OVER_TP * tp, rel=2e-8)
    j = sp.RHO_SEA * sp.G_STANDARD**2 * hs**2 * sp.BRETSCHNEIDER_TE_OVER_TP * tp / (64 * np.pi)
    assert float(sp.energy_flux(m_1)) == pytest.approx(j, rel=2e-8)
    assert sp.BRETSCHNEIDER_TE_OVER_TP == pytest.approx(0.857222, abs=1e-6)


@pytest.mark.parametrize("gamma", [1.0, 2.0, 3.3, 5.0, 7.0])
def test_jonswap_shape_integral_against_scipy(gamma):
    """I(gamma) (Simpson on two panels) against SciPy's adaptive quadrature of S_J / (Hs^2/16)
    over (0, inf); 4x the nodes moves it by round-off only."""
    def f(w):
        return float(sp.bretschneider(w, 4.0, 1.0) * sp.peak_enhancement(w, 1.0, gamma))
    wp = 2 * np.pi
    ref = sum(quad(f, a, b, limit=400, epsabs=1e-15, epsrel=1e-13)[0]
              for a, b in [(1e-3, wp), (wp, 5 * wp), (5 * wp, np.inf)])
    got = float(sp.jonswap_shape_integral(gamma))
    assert got == pytest.approx(ref, rel=1e-12)
    assert float(sp.jonswap_shape_integral(gamma, nodes=8001)) == pytest.approx(got, rel=1e-13)


def test_iec_normalisation_error_and_exact_option():
    """The IEC C(gamma) gives Hm0 +0.12 % at gamma 3.3 and -0.88 % at 7 (theory.md section 11);
    "exact" gives m0 = Hs^2 / 16 on a fine grid."""
    assert float(sp.iec_normalisation_error(3.3)) == pytest.approx(0.00121, abs=1e-5)
    assert float(sp.iec_normalisation_error(7.0)) == pytest.approx(-0.00881, abs=1e-5)
    assert float(sp.iec_normalisation_error(1.0)) == 0.0
    assert float(sp.iec_normalisation_error(2.0)) == pytest.approx(-0.00109, abs=1e-5)
    assert abs(float(sp.iec_normalisation_error(5.0))) < 5e-6
    hs, tp = 0.5, 2.0
    wp = 2 * np.pi / tp
    d = wp / 4000
    omega = np.arange(1, 400_001) * d
    for gamma in (2.0, 3.3, 7.0):
        m0 = float(sp.moment(omega, sp.jonswap(omega, hs, tp, gamma, "exact"), d, 0))
        # the grid stops at 100 omega_p: the tail beyond holds (5/4) C 1e-8 of m0
        assert m0 == pytest.approx(hs**2 / 16, rel=2e-8)
        m0_iec = float(sp.moment(omega, sp.jonswap(omega, hs, tp, gamma), d, 0))
        assert 4 * math.sqrt(m0_iec) / hs - 1 == pytest.approx(
            float(sp.iec_normalisation_error(gamma)), abs=1e-8)
    with pytest.raises(ConfigError, match="normalisation"):
        sp.jonswap(omega, hs, tp, 3.3, "goda")


@pytest.mark.parametrize("gamma", [1.0, 2.0, 3.3, 5.0, 7.0])
def test_energy_period_conversion_accuracy(gamma):
    """A JONSWAP sea built from Te through the ITTC fit has Te within 0.19 % (the fit's
    worst, at gamma = 1, against the exact 0.85722; theory.md section 11)."""
    te = 3.0
    tp = float(sp.peak_period_from_energy_period(te, gamma))
    wp = 2 * np.pi / tp
    d = wp / 4000
    omega = np.arange(1, 400_001) * d
    s = sp.jonswap(omega, 0.4, tp, gamma)
    te_got = float(sp.energy_period(sp.moment(omega, s, d, -1), sp.moment(omega, s, d, 0)))
    assert abs(te_got / te - 1) < 1.9e-3
    # the fit's error F / (Te/Tp exact) - 1, theory.md section 11's table
    fit_error = {1.0: 0.0018, 2.0: -0.0007, 3.3: 0.0004, 5.0: -0.0001, 7.0: 0.0008}
    assert te / te_got - 1 == pytest.approx(fit_error[gamma], abs=5e-5)
    exact = {1.0: 0.85722, 2.0: 0.88354, 3.3: 0.90330, 5.0: 0.91919, 7.0: 0.93123}
    assert te_got / tp == pytest.approx(exact[gamma], abs=5e-6)
    if gamma == 1.0:
        assert te_got / tp == pytest.approx(sp.BRETSCHNEIDER_TE_OVER_TP, rel=2e-8)


def test_spectra_vmap_over_sea_states():
    omega = jnp.linspace(0.2, 8.0, 50)
    hs = jnp.array([0.1, 0.3, 0.5])
    tp = jnp.array([1.5, 2.5, 4.0])
    gamma = jnp.array([1.0, 3.3, 7.0])
    batched = jax.vmap(lambda h, t, g: sp.jonswap(omega, h, t, g))(hs, tp, gamma)
    for i in range(3):
        # to round-off (XLA fuses the batched and the single evaluation differently)
        np.testing.assert_allclose(np.asarray(batched[i]),
                                   np.asarray(sp.jonswap(omega, hs[i], tp[i], gamma[i])),
                                   rtol=1e-12, atol=0)


def test_check_sea_state_errors():
    assert sp.check_sea_state(0.3, peak_period=2.5, gamma=3.3) == 2.5
    tp = sp.check_sea_state(0.3, energy_period=2.2, gamma=3.3)
    assert tp == pytest.approx(2.2 / 0.9036526, rel=1e-6)
    with pytest.raises(ConfigError, match="wave.significant_height"):
        sp.check_sea_state(0.0, peak_period=2.5, gamma=3.3)
    with pytest.raises(ConfigError, match="exactly one of wave.peak_period"):
        sp.check_sea_state(0.3, peak_period=2.5, energy_period=2.2, gamma=3.3)
    with pytest.raises(ConfigError, match="wave.peak_period = -1"):
        sp.check_sea_state(0.3, peak_period=-1.0, gamma=3.3)
    with pytest.raises(ConfigError, match="wave.gamma = None; accepted .* 1 to 7"):
        sp.check_sea_state(0.3, peak_period=2.5)
    with pytest.raises(ConfigError, match="wave.gamma = 8"):
        sp.check_sea_state(0.3, peak_period=2.5, gamma=8.0)
    with pytest.raises(ConfigError, match="takes none"):
        sp.check_sea_state(0.3, peak_period=2.5, gamma=2.0, spectrum_name="bretschneider")
    with pytest.raises(ConfigError, match="wave.spectrum = 'pm'"):
        sp.check_sea_state(0.3, peak_period=2.5, spectrum_name="pm")
    with pytest.raises(ConfigError, match="needs wave.gamma"):
        sp.spectrum("jonswap", 1.0, 0.3, 2.5)


# ---- the grid and the records --------------------------------------------------------------

def test_frequency_grid_whole_cycles_and_errors():
    grid = rc.frequency_grid(0.2, 8.0, components=150)
    assert grid.components == 150
    cycles = grid.omega * grid.repeat_period / (2 * np.pi)
    np.testing.assert_allclose(cycles, np.round(cycles), rtol=0, atol=1e-9)
    assert grid.omega[0] >= 0.2 and grid.omega[-1] <= 8.0 * (1 + 1e-12)
    by_period = rc.frequency_grid(0.2, 8.0, repeat_period=100.0)
    assert by_period.omega[0] >= 0.2 and by_period.omega[-1] <= 8.0
    assert by_period.omega[0] - by_period.d_omega < 0.2
    assert by_period.omega[-1] + by_period.d_omega > 8.0
    with pytest.raises(ConfigError, match="wave.omega_min"):
        rc.frequency_grid(0.0, 8.0, components=10)
    with pytest.raises(ConfigError, match="wave.omega_max"):
        rc.frequency_grid(2.0, 1.0, components=10)
    with pytest.raises(ConfigError, match="wave.components = 2.5"):
        rc.frequency_grid(0.2, 8.0, components=2.5)
    with pytest.raises(ConfigError, match="exactly one"):
        rc.frequency_grid(0.2, 8.0, components=10, repeat_period=50.0)
    with pytest.raises(ConfigError, match="puts no component"):
        rc.frequency_grid(1.0, 1.1, repeat_period=5.0)


def _sea(components=120, seed=7, cell=0):
    grid = rc.frequency_grid(0.2, 8.0, components=components)
    return grid, rc.sea_record(grid, "jonswap", 0.15, 2.5, 3.3, seed=seed, cell=cell)


def test_seeds_reproduce_exactly_and_differ():
    grid, a = _sea(seed=7)
    _, b = _sea(seed=7)
    _, c = _sea(seed=8)
    _, d = _sea(seed=7, cell=1)
    np.testing.assert_array_equal(np.asarray(a.phase), np.asarray(b.phase))
    np.testing.assert_array_equal(np.asarray(a.amplitude), np.asarray(c.amplitude))
    for other in (c, d):
        assert np.all(np.asarray(a.phase) != np.asarray(other.phase))
    assert np.all((np.asarray(a.phase) >= 0) & (np.asarray(a.phase) < 2 * np.pi))
    # uniform phases: mean of cos over 120 components is small, not a constant
    assert abs(float(jnp.mean(jnp.cos(a.phase)))) < 0.3
    with pytest.raises(ConfigError, match="wave.seed"):
        rc.check_seed(-1)
    with pytest.raises(ConfigError, match="wave.seed"):
        rc.check_seed(1.5)
    assert rc.check_seed(2**32 - 1) == 2**32 - 1


def test_phase_of_a_component_does_not_depend_on_the_grid():
    """Phase of component k depends on (seed, cell, k) only: two grids sharing k agree."""
    g1 = rc.frequency_grid(0.2, 8.0, repeat_period=100.0)
    g2 = rc.frequency_grid(1.0, 5.0, repeat_period=100.0)
    p1 = np.asarray(rc.phases(5, 2, g1.k))
    p2 = np.asarray(rc.phases(5, 2, g2.k))
    np.testing.assert_array_equal(p1[g2.k_first - g1.k_first:g2.k_last - g1.k_first + 1], p2)


def test_cell_record_does_not_depend_on_its_chunk():
    """vmap over cells in chunks of 1, 3 and 8 (different positions) gives bit-identical
    phases, elevations and troughs for each cell."""
    grid = rc.frequency_grid(0.2, 8.0, components=100)
    s = sp.jonswap(jnp.asarray(grid.omega), 0.15, 2.5, 3.3)
    cells = jnp.arange(8)

    @jax.jit
    def batch(seed, cell_ids):
        def one(cell):
            r = rc.record(grid, s, seed, cell)
            return r.phase, rc.elevation(r, jnp.linspace(0, 30, 64)), rc.deepest_trough(r)
        return jax.vmap(one)(cell_ids)

    full = batch(11, cells)
    for size in (1, 3):
        for start in range(0, 8, size):
            part = batch(11, cells[start:start + size])
            for a, b in zip(part, full):
                np.testing.assert_array_equal(np.asarray(a), np.asarray(b[start:start + size]))
    single = rc.record(grid, s, 11, 5)  # unbatched, unjitted
    np.testing.assert_array_equal(np.asarray(single.phase), np.asarray(full[0][5]))


def test_record_mean_square_is_exact_over_the_repeat_period():
    """Over T_r the mean of eta^2 = sum a_k^2 / 2 and the mean of eta = 0, to round-off
    (whole cycles; direct sums on n > 2 k_last points); not so over a non-whole window."""
    grid, r = _sea(components=150, seed=2)
    n = 2 * grid.k_last + 7
    t = np.arange(n) * grid.repeat_period / n
    eta = np.asarray(rc.elevation(r, t))
    m0 = float(rc.discretised_m0(r))
    assert np.mean(eta**2) == pytest.approx(m0, rel=1e-12)
    assert abs(np.mean(eta)) < 1e-14
    t_off = np.linspace(0, 0.77 * grid.repeat_period, n, endpoint=False)
    eta_off = np.asarray(rc.elevation(r, t_off))
    assert abs(np.mean(eta_off**2) / m0 - 1) > 1e-6
    # the FFT samples are the direct sums
    np.testing.assert_allclose(np.asarray(rc.elevation_on_period(r, 2048)),
                               np.asarray(rc.elevation(r, np.arange(2048) * grid.repeat_period
                                                       / 2048)), rtol=0, atol=1e-14)


def test_discretised_hm0_converges_to_the_band_integral():
    """Hm0 of the discretised JONSWAP (Hs 0.3 m, Tp 2.5 s, gamma 3.3, 0.2..8 rad/s) against
    SciPy's integral over the same band: 1.6 % off at 10 components, < 0.01 % from 100 (the
    table in theory.md section 11); the band misses the tail above 8 rad/s, -0.40 % in Hm0,
    (5/8) C (omega_p / omega_max)^4 to leading order."""
    hs, tp, gamma = 0.3, 2.5, 3.3
    def f(w):
        return float(sp.jonswap(w, hs, tp, gamma))
    wp = 2 * np.pi / tp
    band = quad(f, 0.2, wp, limit=400, epsabs=1e-16)[0] + quad(f, wp, 8.0, limit=400,
                                                              epsabs=1e-16)[0]
    hm0_band = 4 * math.sqrt(band)
    errs = {}
    for n in (10, 100, 150, 400):
        grid = rc.frequency_grid(0.2, 8.0, components=n)
        hm0 = float(rc.discretised_significant_height(rc.sea_record(grid, "jonswap", hs, tp,
                                                                    gamma)))
        errs[n] = hm0 / hm0_band - 1
    assert errs[10] == pytest.approx(-0.01645, abs=5e-5)
    for n in (100, 150, 400):
        assert abs(errs[n]) < 1e-4
    hm0_full = hs * (1 + float(sp.iec_normalisation_error(gamma)))
    tail = 0.625 * float(sp.iec_normalisation(gamma)) * (wp / 8.0) ** 4
    assert hm0_band / hm0_full - 1 == pytest.approx(-tail, rel=0.02)


def test_gradients_of_discretised_hm0_against_finite_differences():
    grid = rc.frequency_grid(0.2, 8.0, components=150)
    w = jnp.asarray(grid.omega)

    def hm0(hs, tp, gamma):
        r = rc.record(grid, sp.jonswap(w, hs, tp, gamma), seed=0)
        return rc.discretised_significant_height(r)

    x = (0.3, 2.5, 3.3)
    grads = jax.grad(hm0, argnums=(0, 1, 2))(*x)
    for i, g in enumerate(grads):
        h = 1e-6 * x[i]
        up = list(x)
        dn = list(x)
        up[i] += h
        dn[i] -= h
        fd = (float(hm0(*up)) - float(hm0(*dn))) / (2 * h)
        assert float(g) == pytest.approx(fd, rel=1e-6)
        assert np.isfinite(float(g))
    assert float(grads[0]) == pytest.approx(float(hm0(*x)) / 0.3, rel=1e-12)  # linear in Hs
    # finite where S underflows to 0 (a short Tp: S(0.2 rad/s) = 0 exactly)
    g_short = jax.grad(lambda tp: hm0(0.3, tp, 3.3))(0.8)
    assert np.isfinite(float(g_short))


def test_excitation_moment_against_the_regular_wave_and_the_table(table):
    """A record's M(t) is the sum of the table's regular-wave moments a_k |X5| cos(...)."""
    grid, r = _sea(components=60, seed=4)
    exc = rc.excitation_coefficients(table, grid)
    t = np.linspace(0.0, 17.0, 41)
    got = np.asarray(rc.excitation_moment(r, exc, t))
    # independent: scipy's not-a-knot spline of the table's complex X5 (the interpolant of
    # gyrowave.hydro.table's module docstring), then the regular-wave moment of each
    # component, summed
    from scipy.interpolate import CubicSpline

    cols = table.to_columns()
    x5 = cols["excitation_amplitude"] * np.exp(1j * cols["excitation_phase"])
    x5_k = (CubicSpline(cols["omega"], x5.real)(grid.omega)
            + 1j * CubicSpline(cols["omega"], x5.imag)(grid.omega))
    a, phi = np.asarray(r.amplitude), np.asarray(r.phase)
    want = np.zeros_like(t)
    for k in range(grid.components):
        want += a[k] * abs(x5_k[k]) * np.cos(grid.omega[k] * t + phi[k] + np.angle(x5_k[k]))
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.max(np.abs(want)))
    n = 1024
    np.testing.assert_allclose(np.asarray(rc.excitation_on_period(r, exc, n)),
                               np.asarray(rc.excitation_moment(r, exc, np.arange(n)
                                                               * grid.repeat_period / n)),
                               rtol=0, atol=1e-11 * np.max(np.abs(want)))
    lo, hi = table.omega_range
    outside = rc.frequency_grid(0.2, hi + 1.0, components=60)
    with pytest.raises(ConfigError, match="outside the hydrodynamic table"):
        rc.excitation_coefficients(table, outside)
    below = rc.frequency_grid(lo / 2, 3.0, components=60)
    with pytest.raises(ConfigError, match="no extrapolation"):
        rc.excitation_coefficients(table, below)


def test_deepest_trough_against_brute_force():
    """min eta by FFT + Newton equals a 400 000-point direct search over T_r (to its
    resolution) and is never above it; the issue's Hs 0.3 m sea uncovers the default hull."""
    for seed in range(2):
        grid, r = _sea(components=120, seed=seed)
        t = np.linspace(0, grid.repeat_period, 400_001)
        dense = min(np.min(np.sum(np.asarray(r.amplitude) * np.cos(
            grid.omega * tt[:, None] + np.asarray(r.phase)), axis=1))
            for tt in np.array_split(t, 100))
        trough = float(rc.deepest_trough(r))
        assert trough <= dense + 1e-13
        assert trough == pytest.approx(dense, abs=1e-7)
    clearance = 0.3 - 0.243 / 2
    grid = rc.frequency_grid(0.2, 8.0, components=200)
    big = [rc.sea_record(grid, "jonswap", 0.3, 2.5, 3.3, seed=s) for s in range(5)]
    assert all(bool(rc.uncovers_hull(b, clearance)) for b in big)
    small = rc.sea_record(grid, "jonswap", 0.05, 2.5, 3.3, seed=0)
    assert not bool(rc.uncovers_hull(small, clearance))


def test_documented_trough_statistics_of_the_issue_sea():
    """theory.md section 11: Hs 0.3 m, Tp 2.5 s, gamma 3.3, 200 components, seeds 0..19: the
    deepest trough is 0.63 to 1.15 Hm0 (mean 0.82), so Hs < 0.156 m for all 20 to pass."""
    grid = rc.frequency_grid(0.2, 8.0, components=200)
    assert grid.repeat_period == pytest.approx(161.1, abs=0.05)
    s = sp.jonswap(jnp.asarray(grid.omega), 0.3, 2.5, 3.3)
    troughs = jax.jit(jax.vmap(lambda seed: rc.deepest_trough(rc.record(grid, s, seed))))(
        jnp.arange(20))
    hm0 = float(rc.discretised_significant_height(rc.record(grid, s, 0)))
    ratio = -np.asarray(troughs) / hm0
    assert ratio.min() == pytest.approx(0.631, abs=5e-4)
    assert ratio.max() == pytest.approx(1.148, abs=5e-4)
    assert ratio.mean() == pytest.approx(0.816, abs=5e-4)
    clearance = 0.3 - 0.243 / 2
    assert clearance / (ratio.max() * hm0 / 0.3) == pytest.approx(0.156, abs=5e-4)
    assert np.all(-np.asarray(troughs) > clearance)


# ---- the "file" spectrum --------------------------------------------------------------------

def test_spectrum_csv_reads_both_conventions(tmp_path):
    omega = np.linspace(0.2, 8.0, 40)
    s = np.asarray(sp.jonswap(omega, 0.3, 2.5, 3.3))
    p1 = tmp_path / "omega.csv"
    p1.write_text("# a JONSWAP, Hs 0.3 m\nomega [rad/s],S [m^2 s/rad]\n"
                  + "".join(f"{float(w)!r},{float(v)!r}\n" for w, v in zip(omega, s)))
    p2 = tmp_path / "f.csv"
    p2.write_text("f [Hz],S [m^2/Hz]\n" + "".join(
        f"{float(w) / (2 * np.pi)!r},{float(v) * 2 * np.pi!r}\n" for w, v in zip(omega, s)))
    for p in (p1, p2):
        w_got, s_got = rc.read_spectrum_csv(p)
        np.testing.assert_allclose(w_got, omega, rtol=1e-15)
        np.testing.assert_allclose(s_got, s, rtol=1e-15)
    grid = rc.frequency_grid(0.2, 8.0, components=30)
    interp = np.asarray(rc.file_spectrum(*rc.read_spectrum_csv(p1), grid.omega))
    np.testing.assert_allclose(interp, np.interp(grid.omega, omega, s), rtol=1e-14)
    wide = rc.frequency_grid(0.1, 8.0, repeat_period=60.0)  # first component 0.105 rad/s
    with pytest.raises(ConfigError, match="outside the spectrum file"):
        rc.file_spectrum(*rc.read_spectrum_csv(p1), wide.omega)


@pytest.mark.parametrize("body,match", [
    ("omega,S\n1,2\n2,3\n", r"line 1: header is omega,S; expected omega \[rad/s\]"),
    ("omega [rad/s],S [m^2 s/rad]\n1,2\n0.5,3\n", r"line 3: .*must increase strictly"),
    ("omega [rad/s],S [m^2 s/rad]\n1,2\n2,-3\n", r"line 3: S \[m\^2 s/rad\] = -3; accepted"),
    ("omega [rad/s],S [m^2 s/rad]\n1,2\n2,abc\n", r"line 3: not numbers"),
    ("omega [rad/s],S [m^2 s/rad]\n1,2,3\n", r"line 2: 3 value\(s\)"),
    ("omega [rad/s],S [m^2 s/rad]\n0,2\n1,3\n", r"line 2: omega \[rad/s\] = 0"),
    ("omega [rad/s],S [m^2 s/rad]\n1,nan\n2,1\n", r"line 2: .* = nan"),
    ("omega [rad/s],S [m^2 s/rad]\n1,2\n", r"at least 2 rows"),
    ("# only a comment\n", r"empty spectrum file"),
])
def test_spectrum_csv_errors_name_file_and_line(tmp_path, body, match):
    p = tmp_path / "sea.csv"
    p.write_text(body)
    with pytest.raises(ConfigError, match=match) as e:
        rc.read_spectrum_csv(p)
    assert str(p) in str(e.value)


def test_spectrum_csv_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        rc.read_spectrum_csv(tmp_path / "nope.csv")


def test_import_gyrowave_does_not_import_waves():
    code = "import sys, gyrowave; print('gyrowave.waves' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"


def test_sea_state_record_entry_point(tmp_path, table):
    """The issue's keys: Te converted to Tp, a file spectrum, and the errors naming keys."""
    keys = dict(omega_min=0.2, omega_max=8.0, components=100, table=table)
    grid, a = rc.sea_state_record("jonswap", significant_height=0.1, energy_period=2.2,
                                  gamma=3.3, seed=4, **keys)
    tp = float(sp.peak_period_from_energy_period(2.2, 3.3))
    b = rc.sea_record(grid, "jonswap", 0.1, tp, 3.3, seed=4)
    np.testing.assert_array_equal(np.asarray(a.amplitude), np.asarray(b.amplitude))
    np.testing.assert_array_equal(np.asarray(a.phase), np.asarray(b.phase))
    p = tmp_path / "s.csv"
    w = np.linspace(0.2, 8.0, 300)
    p.write_text("omega [rad/s],S [m^2 s/rad]\n" + "".join(
        f"{float(x)!r},{float(v)!r}\n" for x, v in zip(w, sp.bretschneider(w, 0.1, 2.0))))
    _, c = rc.sea_state_record("file", spectrum_file=p, seed=4, **keys)
    d = rc.sea_record(grid, "bretschneider", 0.1, 2.0, seed=4)
    # linear interpolation between 300 rows (0.026 rad/s apart) moves Hm0 by 7e-6
    np.testing.assert_allclose(float(rc.discretised_significant_height(c)),
                               float(rc.discretised_significant_height(d)), rtol=2e-5)
    with pytest.raises(ConfigError, match="wave.significant_height must not be given"):
        rc.sea_state_record("file", spectrum_file=p, significant_height=0.1, **keys)
    with pytest.raises(ConfigError, match="needs wave.spectrum_file"):
        rc.sea_state_record("file", **keys)
    with pytest.raises(ConfigError, match="wave.spectrum_file is read only"):
        rc.sea_state_record("bretschneider", significant_height=0.1, peak_period=2.0,
                            spectrum_file=p, **keys)
    with pytest.raises(ConfigError, match="wave.spectrum = 'regular'"):
        rc.sea_state_record("regular", **keys)
    with pytest.raises(ConfigError, match="wave.seed"):
        rc.sea_state_record("bretschneider", significant_height=0.1, peak_period=2.0,
                            seed=-3, **keys)
    with pytest.raises(ConfigError, match="outside the hydrodynamic table"):
        rc.sea_state_record("bretschneider", significant_height=0.1, peak_period=2.0,
                            omega_min=0.2, omega_max=17.0, components=50, table=table)
