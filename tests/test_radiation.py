"""The radiation-with-memory fit (gyrowave.hydro.radiation): numpy/scipy only, no JAX."""

from importlib import resources

import numpy as np
import pytest
from scipy import linalg, signal

from gyrowave.hydro import radiation as rad

# A known passive kernel: a sum of two second-order sections c s / (s^2 + 2 z w s + w^2)
# (each has Re K = 2 c z w w'^2 / |D|^2 >= 0), order 4, K(0) = 0, relative degree 1.
SECTIONS = ((30.0, 0.25, 3.0), (12.0, 0.15, 6.5))  # (c [N m], zeta [-], omega_n [rad/s])
A_INF = 10.0  # [kg m^2]


def _synthetic_k(omega):
    s = 1j * np.asarray(omega)
    return sum(c * s / (s**2 + 2 * z * wn * s + wn**2) for c, z, wn in SECTIONS)


def _synthetic_poles():
    p = []
    for _, z, wn in SECTIONS:
        p += [-z * wn + 1j * wn * np.sqrt(1 - z**2), -z * wn - 1j * wn * np.sqrt(1 - z**2)]
    return np.array(sorted(p, key=lambda x: x.imag))


def _synthetic_impulse(t):
    """Analytic inverse Laplace transform of the sections (independent of the realisation)."""
    out = np.zeros_like(t)
    for c, z, wn in SECTIONS:
        sig, wd = z * wn, wn * np.sqrt(1 - z**2)
        out += c * np.exp(-sig * t) * (np.cos(wd * t) - sig / wd * np.sin(wd * t))
    return out


def _shipped_table():
    with resources.files("gyrowave.data").joinpath("hydro_default.csv").open() as fh:
        d = np.genfromtxt(fh, delimiter=",", names=True, comments="#")
    return d["omega"], d["added_mass"], d["radiation_damping"]


@pytest.fixture(scope="module")
def synthetic():
    w = np.linspace(0.2, 8.0, 80)
    k = _synthetic_k(w)
    return w, A_INF + k.imag / w, k.real


@pytest.fixture(scope="module")
def shipped_fit():
    w, a, b = _shipped_table()
    return rad.fit_radiation(w, a, b, rad.default_a_inf()["a_inf_kg_m2"])


def test_recovers_a_known_rational_kernel(synthetic):
    w, a, b = synthetic
    # A target only an exact fit meets: orders 2 and 3 cannot, order 4 is the kernel itself.
    fit = rad.fit_radiation(w, a, b, A_INF, r2_target=1 - 1e-12)
    assert fit.order == 4
    assert [h[0] for h in fit.history] == [2, 3, 4]
    np.testing.assert_allclose(fit.poles, _synthetic_poles(), rtol=1e-9)
    assert fit.r2_added_mass > 1 - 1e-13 and fit.r2_damping > 1 - 1e-13
    # The realisation's K(jw), off the fitted grid and beyond it, is the kernel's.
    wt = np.geomspace(0.01, 100.0, 301)
    np.testing.assert_allclose(fit.transfer(wt), _synthetic_k(wt), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(fit.added_mass(wt), A_INF + _synthetic_k(wt).imag / wt,
                               rtol=1e-9)
    # K(0) = 0 and strictly proper: no constant term in s N(s), degree n - 1.
    assert fit.numerator[-1] == 0.0 and fit.numerator.size == fit.order
    assert fit.min_real_part >= 0
    t = np.linspace(0.0, 15.0, 301)
    np.testing.assert_allclose(fit.impulse_response(t), _synthetic_impulse(t), rtol=0,
                               atol=1e-9 * np.abs(_synthetic_impulse(t)).max())


def test_realisation_is_real_modal(synthetic):
    """A is block diagonal, one [[sigma, w], [-w, sigma]] block per pole pair (by modulus),
    zero outside the blocks the solve's products skip; each block's b and c have equal
    norms; and it realises the fitted kernel (its Hankel singular values, which do not
    depend on the realisation, are the companion form's)."""
    w, a, b = synthetic
    fit = rad.fit_radiation(w, a, b, A_INF, r2_target=1 - 1e-12)
    assert fit.blocks == (2, 2)
    poles = _synthetic_poles()
    for i, p in enumerate(sorted(poles[poles.imag > 0], key=abs)):
        blk = fit.A[2 * i:2 * i + 2, 2 * i:2 * i + 2]
        np.testing.assert_allclose(blk, [[p.real, p.imag], [-p.imag, p.real]], rtol=1e-9)
        assert np.linalg.norm(fit.B[2 * i:2 * i + 2]) == pytest.approx(
            np.linalg.norm(fit.C[0, 2 * i:2 * i + 2]), rel=1e-12)
    assert np.all(fit.A[:2, 2:] == 0) and np.all(fit.A[2:, :2] == 0)
    wc = linalg.solve_continuous_lyapunov(fit.A, -fit.B @ fit.B.T)
    wo = linalg.solve_continuous_lyapunov(fit.A.T, -fit.C.T @ fit.C)
    hsv = np.sort(np.sqrt(np.linalg.eigvals(wc @ wo).real))[::-1]
    a_c, b_c, c_c, _ = signal.tf2ss(fit.numerator, fit.denominator)
    wc_c = linalg.solve_continuous_lyapunov(a_c, -b_c @ b_c.T)
    wo_c = linalg.solve_continuous_lyapunov(a_c.T, -c_c.T @ c_c)
    hsv_c = np.sort(np.sqrt(np.linalg.eigvals(wc_c @ wo_c).real))[::-1]
    np.testing.assert_allclose(hsv, hsv_c, rtol=1e-8)
    np.testing.assert_allclose(fit.transfer(w), np.polyval(fit.numerator, 1j * w)
                               / np.polyval(fit.denominator, 1j * w), rtol=1e-10)


def test_cosine_transform_is_exact_for_piecewise_linear_damping():
    # A hat B(w) = max(0, 1 - |w - w0| / d) on three nodes: its cosine transform is
    # d cos(w0 t) sinc^2(d t / 2) for every t, long times included (where a trapezoid rule
    # on these nodes would be wrong by O(1)).
    w0, d = 5.0, 0.7
    w = np.array([1.0, w0 - d, w0, w0 + d, 9.0])
    b = np.array([0.0, 0.0, 1.0, 0.0, 0.0])
    t = np.concatenate([[0.0, 1e-7, 1e-3], np.linspace(0.01, 200.0, 2001)])
    exact = 2 / np.pi * d * np.cos(w0 * t) * np.sinc(d * t / (2 * np.pi)) ** 2
    got = rad.impulse_response_from_damping(w, b, t, tail="none")
    np.testing.assert_allclose(got, exact, rtol=0, atol=1e-12)


def test_cosine_transform_of_a_known_damping():
    # B of the synthetic kernel on a wide fine grid; beyond 400 rad/s the inverse-square tail
    # is the kernel's own asymptote (Re K ~ 2 c z w_n / w^2), so only the piecewise-linear
    # quadrature error remains: about (h^2/12) int |B''| ~ 1e-5 of max K at h = 0.01 rad/s.
    w = np.concatenate([np.arange(0.01, 20.0, 0.01), np.geomspace(20.0, 400.0, 3000)[1:]])
    t = np.linspace(0.0, 15.0, 151)
    k_num = rad.impulse_response_from_damping(w, _synthetic_k(w).real, t)
    k_exact = _synthetic_impulse(t)
    np.testing.assert_allclose(k_num, k_exact, rtol=0, atol=1e-4 * np.abs(k_exact).max())
    # Truncating instead (tail="none") loses (2/pi) int_400^inf B dw, about 2 sum(c z w_n)
    # / (pi * 400) at t = 0: the tail option is what closes it.
    k_cut = rad.impulse_response_from_damping(w, _synthetic_k(w).real, [0.0], tail="none")
    lost = 2 * sum(2 * c * z * wn for c, z, wn in SECTIONS) / (np.pi * 400.0)
    assert k_exact[0] - k_cut[0] == pytest.approx(lost, rel=1e-2)


def test_shipped_table_fit_meets_the_target_and_is_passive(shipped_fit):
    fit = shipped_fit
    assert 2 <= fit.order <= rad.MAX_ORDER
    assert fit.r2_added_mass >= 0.99 and fit.r2_damping >= 0.99
    assert np.all(fit.poles.real < 0)
    # Passivity, independently of the fit's own grid: Re K from the realisation on a
    # different, denser grid.
    wt = np.geomspace(1e-3, 1e4, 20001)
    assert fit.damping(wt).min() >= -1e-9 * 45.0
    # The fitted R^2 recomputed here from the realisation (not the fit's polynomials).
    w, a, b = _shipped_table()
    assert rad.r_squared(a, fit.added_mass(w)) == pytest.approx(fit.r2_added_mass, abs=1e-9)
    assert rad.r_squared(b, fit.damping(w)) == pytest.approx(fit.r2_damping, abs=1e-9)


def test_impulse_response_of_the_table_matches_the_realisation(shipped_fit):
    fit = shipped_fit
    w, _, b = _shipped_table()
    # The table stops at 16 rad/s, where B is 1.5e-4 of its peak; beyond it take the fit's
    # own B (to 400 rad/s, then its inverse-square asymptote). The two K(t) then differ
    # only through the fit's error on the table's range, bounded by
    # (2/pi) int_0^w_N |B_table - B_fit| dw (|cos| <= 1).
    w_tail = np.geomspace(w[-1], 400.0, 4000)[1:]
    w_ext = np.concatenate([w, w_tail])
    b_ext = np.concatenate([b, fit.damping(w_tail)])
    t = np.linspace(0.0, 20.0, 401)
    k_num = rad.impulse_response_from_damping(w_ext, b_ext, t)
    k_fit = fit.impulse_response(t)
    wf = np.linspace(0.0, w[-1], 40001)
    b_lin = np.interp(wf, np.r_[0.0, w], np.r_[0.0, b])
    bound = 2 / np.pi * np.trapezoid(np.abs(b_lin - fit.damping(wf)), wf)
    # the check has teeth: 6.2 % of max K (over 0-16 rad/s; 3.5 % when the table stopped at
    # 8 rad/s and the fit's B stood for the rest)
    assert bound < 0.07 * np.abs(k_fit).max()
    assert np.abs(k_num - k_fit).max() <= bound


def test_impossible_target_raises_naming_order_and_r2():
    w, a, b = _shipped_table()
    with pytest.raises(rad.RadiationFitError) as err:
        rad.fit_radiation(w, a, b, rad.default_a_inf()["a_inf_kg_m2"], r2_target=0.99999,
                          max_order=3)
    msg = str(err.value)
    assert "order 2: R^2(A) = " in msg and "order 3: R^2(A) = " in msg
    assert "0.99999" in msg and "rad/s" in msg


def test_non_passive_fit_is_refused():
    # The shipped table at order 5, its numerator fitted without the passivity constraint,
    # has Re K < 0 (by 0.26 N m s near 1.5 rad/s): refused.
    w, a, b = _shipped_table()
    with pytest.raises(rad.RadiationFitError, match=r"order 5: .*NOT passive"):
        rad.fit_radiation(w, a, b, rad.default_a_inf()["a_inf_kg_m2"], min_order=5,
                          max_order=5, r2_target=0.99, enforce_passivity=False)


def test_passivity_is_enforced_and_holds_off_the_enforcement_grid():
    """The same order with the constraint: passive on a denser, different grid than the
    one it was enforced on, at a small cost in R^2 (the closest passive numerator)."""
    w, a, b = _shipped_table()
    a_inf = rad.default_a_inf()["a_inf_kg_m2"]
    free = rad.fit_radiation(w, a, b, a_inf, min_order=5, max_order=5, r2_target=1e-9,
                             passivity_tol=np.inf, enforce_passivity=False)
    held = rad.fit_radiation(w, a, b, a_inf, min_order=5, max_order=5, r2_target=0.99)
    np.testing.assert_allclose(held.poles, free.poles, rtol=1e-12)  # only N moves
    wt = np.geomspace(1e-3, 1e4, 30001)
    assert free.damping(wt).min() < -0.2
    assert held.damping(wt).min() >= -1e-9 * b.max()
    assert 0 < free.r2_damping - held.r2_damping < 3e-3


def test_bad_input_is_refused():
    w, a, b = _shipped_table()
    with pytest.raises(ValueError, match="r2_target"):
        rad.fit_radiation(w, a, b, 20.0, r2_target=1.5)
    with pytest.raises(ValueError, match="strictly increasing"):
        rad.fit_radiation(w[::-1], a, b, 20.0)
    with pytest.raises(ValueError, match="tail"):
        rad.impulse_response_from_damping(w, b, [0.0], tail="exp")


def test_radiation_module_imports_no_jax():
    import subprocess
    import sys

    code = ("import sys, gyrowave, gyrowave.hydro.radiation; "
            "print(sorted(m for m in ('jax', 'equinox', 'diffrax') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "[]"


def test_a_inf_agrees_with_the_trend_of_the_table():
    # Independent of Capytaine's omega = inf solve: the A_inf that the table's A(w) and B(w)
    # prefer under the fit's structure (A -> A_inf like 1/w^2) is the one maximising R^2 at
    # a near-exact order (8: R^2 = 1 - 9.8e-5). With the table to 16 rad/s it agrees with
    # the shipped one (Richardson-extrapolated, +-0.033 %) to 0.05 % (measured: 20.4346 kg
    # m^2, 0.03 % above; orders 6 and 10 give 20.4782 and 20.4187). Before the extension
    # (0.2-8 rad/s, A_inf from one coarse mesh) it was 1 %.
    from scipy.optimize import minimize_scalar

    w, a, b = _shipped_table()

    def worst_r2(a_inf):
        fit = rad.fit_radiation(w, a, b, a_inf, min_order=8, max_order=8, r2_target=1e-9,
                                passivity_tol=np.inf)
        return -min(fit.r2_added_mass, fit.r2_damping)

    best = minimize_scalar(worst_r2, bounds=(17.0, 24.0), method="bounded",
                           options={"xatol": 1e-3})
    stored = rad.default_a_inf()["a_inf_kg_m2"]
    assert -best.fun > 0.9999
    assert best.x == pytest.approx(stored, rel=5e-4)


def test_theory_section_12_quotes_the_fit(shipped_fit):
    """The numbers docs/theory.md section 12 states about the shipped table's fit."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "theory.md").read_text()
    sec = text[text.index("## 12. Radiation with memory"):]
    fit = shipped_fit
    table_rows = {h[0]: h for h in fit.history}
    assert f"$A_\\infty$ = {fit.a_inf:.3f} kg m²" in sec
    for n, r2a, r2b, *_ in table_rows.values():
        assert f"| {n} | " in sec and f"{r2a:.5f}" in sec and f"{r2b:.5f}" in sec
    assert f"The accepted fit has order {fit.order}." in sec
    for p in fit.poles[fit.poles.imag > 0]:
        assert f"${p.real:.3f} \\pm {p.imag:.3f}j$" in sec
        assert f"$\\omega_n$ {abs(p):.2f} rad/s" in sec
    assert f"$K(t=0)$ = {fit.impulse_response([0.0])[0]:.1f} N m" in sec
    w, a, b = _shipped_table()
    for tail in ("none", "inverse-square"):
        k0 = rad.impulse_response_from_damping(w, b, [0.0], tail=tail)[0]
        assert f"{k0:.1f} N m" in sec


def test_impulse_response_of_a_repeated_pole(synthetic):
    # A Jordan block (eigenvectors singular) takes the matrix-exponential path:
    # K(s) = 1 / (s + 1)^2, K(t) = t exp(-t).
    import dataclasses

    w, a, b = synthetic
    fit = rad.fit_radiation(w, a, b, A_INF, r2_target=1 - 1e-12)
    jordan = dataclasses.replace(fit, order=2, A=np.array([[-1.0, 1.0], [0.0, -1.0]]),
                                 B=np.array([[0.0], [1.0]]), C=np.array([[1.0, 0.0]]))
    t = np.linspace(0.0, 10.0, 41)
    np.testing.assert_allclose(jordan.impulse_response(t), t * np.exp(-t), atol=1e-12)


def test_the_shipped_fit_is_the_fit_of_the_shipped_table(table, monkeypatch):
    """The fit stored beside the shipped table (done offline: tools/make_radiation_fit.py)
    is what fitting the table as shipped gives, and radiation_fit reads it instead of
    fitting; a table that differs from the shipped one is fitted, never served it."""
    from gyrowave.hydro import radiation, shipped_fit
    from gyrowave.hydro import table as table_mod

    a_inf = table_mod.radiation_a_inf(table)
    cols = [np.asarray(getattr(table, c), np.float64)
            for c in ("omega", "added_mass", "radiation_damping")]
    stored = shipped_fit.shipped_fit(shipped_fit.table_key(*cols, a_inf), cols[0])
    assert stored is not None, "the stored fit is stale: python tools/make_radiation_fit.py"
    fresh = radiation.fit_radiation(*cols, a_inf)
    assert (stored.order, stored.blocks, stored.history) == \
        (fresh.order, fresh.blocks, fresh.history)
    # 1e-9: the stored record is exact on the machine that made it (JSON keeps every bit);
    # another machine's BLAS and LAPACK may differ in the last bits of the refit
    for name in ("A", "B", "C", "numerator", "denominator", "poles"):
        a, b = getattr(stored, name), getattr(fresh, name)
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12 * np.abs(b).max(), err_msg=name)
    w = np.linspace(0.2, 16.0, 200)
    np.testing.assert_allclose(stored.transfer(w), fresh.transfer(w), rtol=1e-9)
    assert (stored.r2_added_mass, stored.r2_damping) == pytest.approx(
        (fresh.r2_added_mass, fresh.r2_damping), abs=1e-12)

    def no_fitting(*args, **kw):
        raise AssertionError("the shipped table was fitted at run time")

    monkeypatch.setattr(table_mod, "_FITS", {})
    monkeypatch.setattr(radiation, "fit_radiation", no_fitting)
    np.testing.assert_array_equal(table_mod.radiation_fit(table).A, stored.A)
    changed = shipped_fit.table_key(cols[0], cols[1] * (1 + 1e-12), cols[2], a_inf)
    assert shipped_fit.shipped_fit(changed, cols[0]) is None
