"""Tests of :mod:`gyrowave.hydro.bem` (Capytaine pitch hydrodynamics of the capsule hull).

The checks compare with results obtained independently of the code under test: exact
geometry (capsule volume, exact Froude-Krylov integral), classical potential-flow
results (sphere, Lamb's prolate-spheroid coefficients), an energy identity (Haskind) and
a direct time-domain pressure integration; plus regression checks of the shipped table
(coarse and full recomputation). Tolerances are set from measured mesh convergence
(numbers quoted next to each test; Capytaine 3.0.0).

The default (not ``slow``) part runs in about 20 s on 2 cores once Numba's cache is warm;
the ``slow`` tests (``pytest -m slow``) take about 75 s.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

cpt = pytest.importorskip("capytaine")
xr = pytest.importorskip("xarray")

from gyrowave.hydro import bem  # noqa: E402

L, D, S, VCG, LCG = 2.0, 0.243, 0.3, 0.133, 1.0  # Table I hull, default submergence
R = D / 2
RHO, G = 1025.0, 9.81
CAPSULE_VOLUME = math.pi * R**2 * (L - D) + 4.0 / 3.0 * math.pi * R**3

#: Shipped-table grid nodes used by the coarse run (0.50 ... 7.01 rad/s); on the nodes
#: the table's interpolation is exact, so only the mesh differs.
COARSE_IDX = [3, 10, 20, 28, 36, 42, 48, 54, 60, 69]


def _wrap(angle):
    return np.angle(np.exp(1j * np.asarray(angle)))


def _polygons(mesh):
    """Faces of a Capytaine mesh as vertex-index lists (triangles are padded in 3.0)."""
    out = []
    for f in np.asarray(mesh.faces):
        f = list(f)
        while len(f) > 3 and f[-1] == f[-2]:
            f.pop()
        out.append(f)
    return out


# --------------------------------------------------------------------------- mesh


@pytest.mark.parametrize("h", [0.08, 0.04])
def test_mesh_is_closed_consistently_oriented_and_outward(h):
    """Merged mesh: every directed edge appears once and its reverse once (closed,
    orientable, consistently oriented), Euler characteristic V - E + F = 2 (a sphere's
    topology), no edge longer than ``panel_size`` (the docstring's promise), and every
    face normal points away from the hull axis (from the nearest point of the segment
    joining the cap centres: radial on the cylinder, from the cap centre on the caps)."""
    sym = bem.capsule_mesh(L, D, S, panel_size=h)
    mesh = sym.merged()
    assert isinstance(sym, cpt.ReflectionSymmetricMesh)
    assert mesh.nb_faces == sym.nb_faces

    v = np.asarray(mesh.vertices)
    directed = {}
    lengths = []
    for f in _polygons(mesh):
        for a, b in zip(f, f[1:] + f[:1]):
            directed[(a, b)] = directed.get((a, b), 0) + 1
            lengths.append(np.linalg.norm(v[a] - v[b]))
    assert max(directed.values()) == 1, "an edge is used twice in the same direction"
    missing = [e for e in directed if (e[1], e[0]) not in directed]
    assert not missing, f"{len(missing)} boundary edges: the mesh is not closed"
    n_edges = len(directed) // 2
    assert len(v) - n_edges + mesh.nb_faces == 2
    assert max(lengths) <= h * (1 + 1e-12)

    c = np.asarray(mesh.faces_centers)
    n = np.asarray(mesh.faces_normals)
    half_cyl = L / 2 - R
    axis_pt = np.stack([np.clip(c[:, 0], -half_cyl, half_cyl), 0 * c[:, 0],
                        np.full(len(c), -S)], axis=1)
    out = c - axis_pt
    cosine = np.einsum("ij,ij->i", n, out) / np.linalg.norm(out, axis=1)
    assert np.all(cosine > 0.9), f"min cos(normal, outward) = {cosine.min():.3f}"
    # the symmetric mesh (what the solver sees) carries the same normals
    np.testing.assert_allclose(np.sort(np.asarray(sym.faces_normals), axis=0),
                               np.sort(n, axis=0), atol=1e-12)


def test_mesh_volume_converges_to_exact_capsule_volume():
    """Volume vs the exact V = pi r^2 (L - D) + 4/3 pi r^3.

    The mesh is inscribed (all vertices on the exact surface), so it is smaller: a
    cross-section with n = 2 ceil(pi r / h) sides has the area ratio
    sin(2 pi/n)/(2 pi/n) >= 1 - (h/r)^2/6, and the caps lose about as much again on
    their meridian, hence 0 < 1 - V_mesh/V <= (h/r)^2/3. Measured deficit: 6.98 %
    (h = 0.08), 1.84 % (0.04), 0.46 % (0.02): second order, checked below. Capytaine's
    ``volume`` is also checked against the divergence theorem (1/3) sum(c.n A), which
    is negative if the normals point inward.
    """
    deficits = []
    for h in (0.08, 0.04, 0.02):
        mesh = bem.capsule_mesh(L, D, S, panel_size=h)  # symmetric: what the solver uses
        c, n, a = (np.asarray(x) for x in (mesh.faces_centers, mesh.faces_normals,
                                           mesh.faces_areas))
        v_div = np.sum(np.einsum("ij,ij->i", c, n) * a) / 3.0
        assert v_div == pytest.approx(mesh.volume, rel=1e-10)
        deficit = 1.0 - mesh.volume / CAPSULE_VOLUME
        assert 0.0 < deficit <= (h / R) ** 2 / 3.0, (h, deficit)
        deficits.append(deficit)
    orders = np.log2(np.array(deficits[:-1]) / np.array(deficits[1:]))
    assert np.all((orders > 1.7) & (orders < 2.3)), orders
    assert deficits[1] < 0.02  # the default panel size: 1.84 %


def test_shipped_table_panel_count_matches_mesh():
    """The provenance's meshes (1080, 2184, 4320 panels and the 8624-panel check) are this
    mesher's, with the areas it records."""
    from gyrowave.hydro.table import default_provenance

    prov = default_provenance()
    inp = prov["inputs"]
    conv = prov["convergence"]
    ext = conv["extension"]
    assert [m["nb_panels"] for m in ext["meshes"] + [ext["check_mesh"]]] == [
        m["nb_panels"] for m in conv["meshes"] + [conv["check_mesh"]]]
    for m in conv["meshes"] + [conv["check_mesh"]]:
        mesh = bem.capsule_mesh(inp["length_m"], inp["diameter_m"], inp["submergence_m"],
                                panel_size=m["panel_size_m"])
        assert mesh.nb_faces == m["nb_panels"]
        assert mesh.merged().faces_areas.sum() == pytest.approx(m["area_m2"], rel=1e-12)
    assert [m["nb_panels"] for m in conv["meshes"]] == [1080, 2184, 4320]
    assert conv["meshes"][0]["panel_size_m"] == bem.DEFAULT_PANEL_SIZE


# ------------------------------------------------------------------ shipped table


def test_shipped_b55_nonnegative_and_smooth():
    """B55 >= 0 (radiated power), -> 0 at low frequency, and free of spikes.

    Smoothness, on each evenly spaced run of the table (0.2-8 rad/s 0.0987 rad/s apart,
    8.25-13.5 rad/s 0.25 apart, 13.625-16 rad/s 0.125 apart) and across the joins: (i) the
    second differences stay
    below 3 % of max B55 (measured 1.07 %, at the peak near 5.5 rad/s); (ii) no point
    departs from the cubic through its four neighbours (i-2, i-1, i+1, i+2, on the
    non-uniform grid across the join) by more than 0.2 % of max B55 (measured 0.023 %): a
    one-point spike of that size, e.g. an irregular frequency or a failed solve, would
    fail. A55 is held to the same rules (measured 0.29 % and 0.004 %).
    """
    from gyrowave.hydro.table import default_table

    t = default_table()
    w = np.asarray(t.omega, dtype=float)
    B = np.asarray(t.radiation_damping, dtype=float)
    A = np.asarray(t.added_mass, dtype=float)
    n_low = len(bem.LOW_OMEGAS)
    assert len(w) == n_low + len(bem.HIGH_OMEGAS)
    assert w[0] == pytest.approx(0.2) and w[-1] == pytest.approx(16.0)
    assert np.all(B >= 0.0)
    assert B[0] < 1e-6 * B.max()
    assert np.all(A > 0.0)
    for y, name in ((B, "B55"), (A, "A55")):
        scale = np.abs(y).max()
        step = np.diff(w)
        cuts = np.flatnonzero(np.abs(np.diff(step)) > 1e-9) + 1
        for band in np.split(y, cuts + 1):
            d2 = band[2:] - 2 * band[1:-1] + band[:-2]
            assert np.abs(d2).max() <= 0.03 * scale, name
        resid = []
        for i in range(2, len(y) - 2):
            idx = [i - 2, i - 1, i + 1, i + 2]
            p = np.polyfit(w[idx], y[idx], 3)
            resid.append(y[i] - np.polyval(p, w[i]))
        worst = int(np.argmax(np.abs(resid)))
        assert abs(resid[worst]) <= 2e-3 * scale, f"{name} spike at {w[worst + 2]:.3f} rad/s"


# --------------------------------------------------- unbounded fluid: exact results


@pytest.fixture(scope="module")
def sphere_runs():
    """A capsule with length == diameter is a sphere (r = 0.25 m, panel_size 0.04 m,
    800 panels), here in unbounded fluid (``free_surface=np.inf``)."""
    r, h = 0.25, 0.04
    kw = dict(length=2 * r, diameter=2 * r, lcg_from_bow=r, panel_size=h, rho=RHO,
              free_surface=np.inf, allow_sphere=True)
    out = {"r": r, "h": h}
    out["centre"] = bem.compute_dataset([1.0], submergence=0.5, vcg_from_top=r, **kw)
    out["offset"] = bem.compute_dataset([3.0, 1.0], submergence=0.5, vcg_from_top=r + 0.1,
                                        **kw)
    out["offset_deep"] = bem.compute_dataset([1.0], submergence=3.0, vcg_from_top=r + 0.1,
                                             **kw)
    body = cpt.FloatingBody(mesh=bem.capsule_mesh(2 * r, 2 * r, 0.5, panel_size=h),
                            dofs={}, name="sphere")
    body.add_translation_dof(direction=(1.0, 0.0, 0.0), name="Surge")
    pb = cpt.RadiationProblem(body=body, free_surface=np.inf, water_depth=np.inf,
                              omega=1.0, radiating_dof="Surge", rho=RHO)
    out["A11"] = cpt.BEMSolver(method=bem.DEFAULT_METHOD).solve(pb).added_mass["Surge"]
    return out


def _a55(ds, omega=1.0):
    da = ds["added_mass"].sel(radiating_dof="Pitch", influenced_dof="Pitch", omega=omega)
    return float(da.values.squeeze())


def test_sphere_pitch_about_centre_has_no_added_mass(sphere_runs):
    """A sphere rotating about its centre displaces no fluid: A55 = 0 exactly. The
    faceted mesh leaves 1.8e-6 rho V r^2 (the fluid sphere's own moment of inertia is
    0.4 rho V r^2); required < 1e-4. No radiation damping without a free surface."""
    r = sphere_runs["r"]
    ds = sphere_runs["centre"]
    V = 4 / 3 * math.pi * r**3
    assert abs(_a55(ds)) < 1e-4 * RHO * V * r**2
    assert float(ds["radiation_damping"].values.squeeze()) == 0.0
    assert ds.attrs["gyrowave_free_surface"] == np.inf


def test_sphere_pitch_about_offset_point_and_surge_added_mass(sphere_runs):
    """Rotation about a point a distance d below the centre is, for the fluid, rotation
    about the centre (no added mass) plus a translation d*theta: A55 = d^2 A11.
    Checked against Capytaine's surge A11 on the same mesh (measured agreement 5e-5,
    required 1e-3), and A11 against the exact sphere value A11 = rho V / 2 = 2/3 pi rho
    r^3 (Lamb, Hydrodynamics, sec. 92): measured +3.0 % at 800 panels (+4.1 % with
    Capytaine's own ``mesh_sphere`` at 800 panels, +2.2 % at 3200: the constant-panel
    method converges like O(h)), required 4.5 %.

    An unbounded fluid is invariant under translation: the axis depth must not change
    anything, nor does the frequency without a free surface (Capytaine ignores a
    ``free_surface`` key in a test matrix and then solves *with* a free surface at
    z = 0: the old compute_dataset moved A55 by 2.6 % at 0.5 m depth and gave B55 > 0).
    """
    r = sphere_runs["r"]
    d = 0.1
    V = 4 / 3 * math.pi * r**3
    A11 = sphere_runs["A11"]
    a55 = _a55(sphere_runs["offset"])
    assert a55 == pytest.approx(d**2 * A11, rel=1e-3)
    assert A11 == pytest.approx(0.5 * RHO * V, rel=0.045)
    assert _a55(sphere_runs["offset_deep"]) == pytest.approx(a55, rel=1e-9)
    offset = sphere_runs["offset"]
    np.testing.assert_array_equal(offset["omega"].values, [1.0, 3.0])  # sorted
    assert _a55(offset, 3.0) == pytest.approx(a55, rel=1e-9)
    assert np.all(offset["radiation_damping"].values == 0.0)


def _lamb_prolate(aspect):
    """Lamb's (Hydrodynamics, 6th ed., sec. 373) added-mass coefficients of a prolate
    spheroid of semi-axes a > b = c, e = sqrt(1 - b^2/a^2):
    alpha0 = 2 (1 - e^2)/e^3 (atanh(e) - e), beta0 = 1/e^2 - (1 - e^2)/e^3 atanh(e);
    k1 = alpha0/(2 - alpha0) (axial), k2 = beta0/(2 - beta0) (transverse),
    k' = e^4 (beta0 - alpha0) / ((2 - e^2) (2 e^2 - (2 - e^2)(beta0 - alpha0)))
    (rotation about a transverse axis, times the fluid's moment of inertia
    rho V (a^2 + b^2)/5). For a/b = 4: k1 = 0.0816, k2 = 0.860, k' = 0.608 (Lamb's table).
    """
    e = math.sqrt(1 - 1 / aspect**2)
    at = math.atanh(e)
    a0 = 2 * (1 - e**2) / e**3 * (at - e)
    b0 = 1 / e**2 - (1 - e**2) / e**3 * at
    k1 = a0 / (2 - a0)
    k2 = b0 / (2 - b0)
    kp = e**4 * (b0 - a0) / ((2 - e**2) * (2 * e**2 - (2 - e**2) * (b0 - a0)))
    return k1, k2, kp


def _spheroid_added_masses(a, b, n_meridian, n_azimuth):
    """Capytaine added masses (unbounded fluid) of a prolate spheroid, axis along x,
    centred at the origin: meridian cut in equal arc lengths, surface of revolution."""
    t = np.linspace(0.0, math.pi, 4001)
    ds_dt = np.hypot(a * np.sin(t), b * np.cos(t))
    s = np.concatenate([[0.0], np.cumsum(0.5 * (ds_dt[1:] + ds_dt[:-1]) * np.diff(t))])
    tt = np.interp(np.linspace(0.0, s[-1], n_meridian + 1), s, t)
    profile = np.stack([b * np.sin(tt), 0 * tt, -a * np.cos(tt)], axis=1)
    profile[[0, -1], 0] = 0.0
    mesh = cpt.RotationSymmetricMesh.from_profile_points(profile, n=n_azimuth).merged()
    mesh = mesh.rotated_y(math.pi / 2)  # axis of revolution z -> x
    body = cpt.FloatingBody(mesh=mesh, dofs={}, name="spheroid")
    body.add_translation_dof(direction=(1.0, 0.0, 0.0), name="Surge")
    body.add_translation_dof(direction=(0.0, 0.0, 1.0), name="Heave")
    body.add_rotation_dof(rotation_center=(0.0, 0.0, 0.0), direction=(0.0, 1.0, 0.0),
                          name="Pitch")
    solver = cpt.BEMSolver()
    out = {}
    for dof in ("Surge", "Heave", "Pitch"):
        pb = cpt.RadiationProblem(body=body, free_surface=np.inf, water_depth=np.inf,
                                  omega=1.0, radiating_dof=dof, rho=RHO)
        out[dof] = solver.solve(pb).added_mass[dof]
    return out, mesh.nb_faces


def _spheroid_errors(n_meridian, n_azimuth, aspect=4.0, b=0.25):
    a = aspect * b
    V = 4 / 3 * math.pi * a * b * b
    k1, k2, kp = _lamb_prolate(aspect)
    exact = {"Surge": k1 * RHO * V, "Heave": k2 * RHO * V,
             "Pitch": kp * RHO * V * (a * a + b * b) / 5}
    got, n = _spheroid_added_masses(a, b, n_meridian, n_azimuth)
    return {k: got[k] / exact[k] - 1 for k in exact}, n


def test_lamb_coefficients_formula():
    """The formulas above reproduce Lamb's tabulated values (a/b = 4 and the sphere
    limit k1 = k2 = 1/2, k' -> 0)."""
    k1, k2, kp = _lamb_prolate(4.0)
    assert (k1, k2, kp) == pytest.approx((0.082, 0.860, 0.608), abs=1e-3)
    k1, k2, kp = _lamb_prolate(1.0001)
    assert (k1, k2) == pytest.approx((0.5, 0.5), abs=1e-3) and kp < 1e-3


def test_prolate_spheroid_pitch_added_mass_against_lamb():
    """Pitch (transverse rotation) added mass of a 4:1 prolate spheroid in unbounded
    fluid vs Lamb's k'. Measured errors (1440 panels): pitch +4.8 %, heave +4.8 %,
    surge +1.6 %, decreasing like O(h) (2560 panels: +3.7 %, +3.7 %, +1.6 %, see the
    slow test); required 7 %. A rotation about the wrong axis (k' vs k2: 30 %), the
    wrong centre or a missing factor would fail."""
    err, n = _spheroid_errors(60, 24)
    assert n == 1440
    for dof, e in err.items():
        assert abs(e) < 0.07, (dof, e)


# --------------------------------------------- free-surface runs vs the shipped table


@pytest.fixture(scope="module")
def coarse_table():
    """The default hull at panel_size 0.08 m (280 panels) on 10 shipped grid nodes."""
    omegas = bem.DEFAULT_OMEGAS[COARSE_IDX]
    ds = bem.compute_dataset(omegas, panel_size=0.08)
    assert ds.attrs["gyrowave_nb_panels"] == 280
    return bem.table_from_dataset(ds)


def test_coarse_run_reproduces_shipped_table(coarse_table):
    """A 280-panel run (h = 0.08 m, direct method) against the shipped converged table
    read through ``default_table().at`` at the same frequencies.

    Measured differences on these nodes: A55 -1.2 ... -2.0 % (+0.5 % at 6.9 rad/s), B55
    -5.8 ... -8.5 %, |F5| -2.2 ... -5.1 % except -12.4 % in the notch of |F5| at
    7.01 rad/s, phase <= 0.031 rad; the direct method converges from below (1080 panels:
    A55 up to -0.7 %, B55 -1.5 to -2.4 %, |F5| -1.3 % at 4.74 rad/s). Required: A55
    within 2.5 %, B55 between -10 % and 0 (where it exceeds 1e-8 of its peak),
    |dF5| <= 6 % |F5| + 1.5 % max|F5|, |d phase| <= 0.04 rad. This catches a shipped
    table made for another hull, CoG, wave heading (following waves flip the phase) or
    convention.
    """
    from gyrowave.hydro.table import default_table

    t = default_table()
    c = coarse_table
    w = c["omega"]
    A, B, F, P = (np.asarray(x, dtype=float) for x in t.at(w))
    np.testing.assert_allclose(c["added_mass"], A, rtol=0.025)
    big = B > 1e-8 * np.asarray(t.radiation_damping).max()
    assert big.sum() >= 9
    dB = c["radiation_damping"][big] / B[big] - 1
    assert np.all((dB > -0.10) & (dB < 0)), dB
    Fmax = np.asarray(t.excitation_amplitude).max()
    assert np.all(np.abs(c["excitation_amplitude"] - F) <= 0.06 * F + 0.015 * Fmax)
    assert np.all(np.abs(_wrap(c["excitation_phase"] - P)) <= 0.04)


@pytest.mark.parametrize("panel_size, tol", [(0.08, 0.03), pytest.param(
    0.04, 0.01, marks=pytest.mark.slow)])
def test_haskind_relation_for_b55(panel_size, tol):
    """Energy check of B55 against the excitation (Haskind-Newman relation, infinite
    depth, 3-D): B55 = k / (8 pi rho g c_g) * integral_0^{2 pi} |X5(beta)|^2 d beta with
    c_g = g / (2 omega), X5 the pitch excitation per metre of wave amplitude for waves
    travelling toward beta (J. N. Newman 1962, "The exciting forces on fixed bodies in
    waves", J. Ship Res. 6). Trapezoidal rule on 16 headings (16 vs 32 headings agree
    to 1e-5 up to 6 rad/s). The project's (direct) method; measured B_Haskind/B55 - 1:
    -1.7 % (h = 0.08, all frequencies within 0.11 %), -0.54 % (h = 0.04): a consistent
    discretisation bias shrinking with h (Capytaine's indirect method: -5.9 % and
    -3.5 %). Required: |ratio - 1| < 3 % (1 % at 0.04) and the same ratio at every
    frequency within 0.5 % (a spike would not be).
    """
    body = bem.pitch_body(L, D, S, VCG, LCG, panel_size=panel_size)
    omegas = np.array([2.5, 4.0, 5.0, 6.0])
    beta = np.arange(16) * 2 * math.pi / 16
    tm = xr.Dataset(coords={"omega": omegas, "radiating_dof": ["Pitch"],
                            "wave_direction": beta, "water_depth": [np.inf],
                            "rho": [RHO], "g": [G]})
    ds = cpt.BEMSolver(method=bem.DEFAULT_METHOD).fill_dataset(tm, body, progress_bar=False)
    B = ds["radiation_damping"].sel(radiating_dof="Pitch", influenced_dof="Pitch")
    B = np.asarray(B.values).reshape(len(omegas))
    X = ds["excitation_force"].sel(influenced_dof="Pitch").transpose("omega",
                                                                     "wave_direction", ...)
    X = np.asarray(X.values).reshape(len(omegas), len(beta))
    k = omegas**2 / G
    cg = G / (2 * omegas)
    b_haskind = k / (8 * math.pi * RHO * G * cg) * np.mean(np.abs(X) ** 2, axis=1) * 2 * math.pi
    ratio = b_haskind / B
    assert np.all(np.abs(ratio - 1) < tol), ratio
    assert np.ptp(ratio) < 0.005, ratio


# ----------------------------------------------- NetCDF round trip and phase rule

#: A non-default hull position: deeper axis and CoG 0.01 m ahead of mid-length (so the
#: pitch moment mixes the lever of the vertical force and that of the horizontal one,
#: 0.0115 m: phases far from 0 and pi), for the phase test and the geometry check.
RT = dict(submergence=0.35, lcg_from_bow=0.99, panel_size=0.08)
RT_OMEGAS = [0.4, 1.0, 5.5]


@pytest.fixture(scope="module")
def small_ds():
    return bem.compute_dataset(RT_OMEGAS, **RT)


def test_netcdf_round_trip_and_load_table(small_ds, tmp_path):
    """compute_dataset -> write_netcdf -> table.read_netcdf gives table_from_dataset of
    the in-memory dataset; load_table accepts the file for a config with the same hull
    and refuses one whose hydro.submergence differs, naming the key."""
    from gyrowave.config import ConfigError, load_config
    from gyrowave.hydro.table import load_table, read_netcdf

    path = bem.write_netcdf(small_ds, tmp_path / "hydro.nc")
    expected = bem.table_from_dataset(small_ds)
    table, attrs = read_netcdf(path)
    got = table.to_columns()
    for key in bem.TABLE_KEYS:
        if key == "excitation_phase":
            assert np.all(np.abs(_wrap(got[key] - expected[key])) < 1e-12)
        else:
            np.testing.assert_allclose(got[key], expected[key], rtol=1e-12, atol=0)
    assert attrs["gyrowave_submergence_m"] == 0.35
    assert attrs["gyrowave_lcg_from_bow_m"] == 0.99
    assert attrs["gyrowave_nb_panels"] == 280
    # Capytaine's own reader agrees (complex values merged back).
    back = bem.read_netcdf(path)
    np.testing.assert_allclose(back["excitation_force"].values,
                               small_ds["excitation_force"].values, rtol=1e-12)

    same = load_config(None, [f"hydro.source={path}", "hydro.submergence=0.35",
                              "auv.lcg_from_bow=0.99"])
    loaded = load_table(same).to_columns()
    np.testing.assert_allclose(loaded["added_mass"], expected["added_mass"], rtol=1e-12)
    other = load_config(None, [f"hydro.source={path}", "auv.lcg_from_bow=0.99"])
    assert other.hydro.submergence == 0.3
    with pytest.raises(ConfigError, match=r"hydro\.submergence"):
        load_table(other)


def _time_domain_pitch_moment(mesh, omega, cog, n_t=32):
    """Froude-Krylov pitch moment of a unit head wave, integrated in the time domain.

    Incident pressure (head waves toward -x, crest at x = 0 at t = 0, deep water):
    p = rho g e^{kz} cos(omega t + k x); moment about the CoG
    M_y(t) = sum_panels ((r - r_G) x (-p n dS))_y. Returns (amplitude, phase, residual)
    of the fit M(t) = amplitude cos(omega t + phase).
    """
    k = omega**2 / G
    c, n, a = (np.asarray(x) for x in (mesh.faces_centers, mesh.faces_normals,
                                       mesh.faces_areas))
    lever = c - cog
    arm = lever[:, 2] * n[:, 0] - lever[:, 0] * n[:, 2]  # ((r - r_G) x n)_y
    t = np.arange(n_t) / n_t * 2 * math.pi / omega
    p = RHO * G * np.exp(k * c[:, 2])[None, :] * np.cos(omega * t[:, None] + k * c[None, :, 0])
    M = -(p * (arm * a)[None, :]).sum(axis=1)
    C = 2 * np.mean(M * np.cos(omega * t))
    Sn = 2 * np.mean(M * np.sin(omega * t))
    amp, phase = math.hypot(C, Sn), math.atan2(-Sn, C)
    resid = np.abs(M - amp * np.cos(omega * t + phase)).max() / np.abs(M).max()
    return amp, phase, resid


def _exact_fk_pitch_moment(omega, submergence, cog):
    """Exact Froude-Krylov pitch moment of the exact capsule (no mesh).

    By the divergence theorem M = -int_V (r - r_G) x grad p dV, so with
    p = rho g e^{kz} cos(omega t + kx), M_y = Re(M^ e^{i omega t}) with
    M^ = rho g k int dx e^{ikx} [ (x - x_G) S0 - i ((z_c - z_G) S0 + S1) ] e^{k z_c},
    S0 = int_disc e^{k eta} dA = 2 pi R I1(kR)/k, S1 = int_disc eta e^{k eta} dA
    = 2 pi R^2 I2(kR)/k over the cross-section of radius R(x) centred on the axis
    z = z_c. Both are functions of R^2, smooth in x: Gauss-Legendre is exact to
    round-off on the cylinder and on each cap. Returns (|M^|, arg M^).
    """
    from scipy.special import iv

    k = omega**2 / G
    h = L / 2 - R
    zc = -submergence
    xg, _, zg = cog
    xq, wq = np.polynomial.legendre.leggauss(80)

    def piece(x0, x1):
        x = 0.5 * (x1 - x0) * xq + 0.5 * (x1 + x0)
        rad2 = np.clip(R**2 - np.maximum(np.abs(x) - h, 0.0) ** 2, 0.0, None)
        rad = np.sqrt(rad2)
        s0 = 2 * math.pi * rad * iv(1, k * rad) / k
        s1 = 2 * math.pi * rad2 * iv(2, k * rad) / k
        f = ((x - xg) * s0 - 1j * ((zc - zg) * s0 + s1)) * np.exp(1j * k * x)
        return 0.5 * (x1 - x0) * np.sum(wq * f)

    m = RHO * G * k * math.exp(k * zc) * (piece(-L / 2, -h) + piece(-h, h) + piece(h, L / 2))
    return abs(m), float(np.angle(m))


def test_excitation_phase_convention_froude_krylov(small_ds):
    """excitation_phase is right for M(t) = a |F| cos(omega t + phase), wave elevation
    a cos(omega t) at x = 0, positive pitch = rotation about +y.

    Capytaine's Froude-Krylov pitch moment, converted by table_from_dataset's rule
    (phase = -arg F; the FK part alone fed as excitation), must equal the time-domain
    integral of the incident pressure over the same panels (independent of Capytaine's
    complex-amplitude and dof conventions) to round-off, at 0.4 rad/s (long waves,
    kL = 0.03), 1 and 5.5 rad/s (kL = 6.2), for a CoG 0.01 m ahead of the crest line
    x = 0 (exact phases -2.562, 2.044, 1.573 rad). The time-domain integral itself is
    checked against the exact capsule integral (see the next test for its convergence):
    amplitude -6.8 ... -8.2 % on this 280-panel mesh (required 10 %), phase
    <= 0.007 rad (required 0.01 rad).
    Long-wave sanity: under a crest the deep-water pressure pushes the hull down
    (F_z = -rho g k V a), and the buoyancy lever of this force about a CoG ahead of it
    gives a bow-up (negative) moment: phase near +-pi at 0.4 rad/s.
    """
    cog = bem.centre_of_gravity(L, D, RT["submergence"], VCG, RT["lcg_from_bow"])
    assert cog[0] == pytest.approx(0.01)
    fk = small_ds.drop_vars("excitation_force")
    fk["diffraction_force"] = 0.0 * fk["diffraction_force"]
    cols = bem.table_from_dataset(fk)
    mesh = bem.capsule_mesh(L, D, RT["submergence"], panel_size=RT["panel_size"])
    for i, w in enumerate(RT_OMEGAS):
        amp, phase, resid = _time_domain_pitch_moment(mesh, w, cog)
        assert resid < 1e-10
        assert cols["excitation_amplitude"][i] == pytest.approx(amp, rel=1e-9)
        assert abs(_wrap(cols["excitation_phase"][i] - phase)) < 1e-9
        ex_amp, ex_phase = _exact_fk_pitch_moment(w, RT["submergence"], cog)
        assert abs(_wrap(phase - ex_phase)) < 0.01, (w, phase, ex_phase)
        assert amp == pytest.approx(ex_amp, rel=0.10)
        # the check discriminates: the opposite rule (phase = +arg F) would be off by
        # 2 |phase| (mod 2 pi) >= 1.1 rad here
        assert abs(_wrap(2 * ex_phase)) > 1.0
    assert abs(_wrap(cols["excitation_phase"][0] - math.pi)) < math.pi / 2


def test_time_domain_fk_converges_to_exact_integral():
    """The panel integral used above converges to the exact one at second order
    (amplitude errors at h = 0.08, 0.04, 0.02: -6.8/-8.2/-6.8 %, -1.8/-2.3/-1.8 %,
    -0.44/-0.58/-0.45 % at 0.4/1/5.5 rad/s: each halving of h divides them by 3.6-4.0;
    phase errors 0.007, 0.0025, 0.0006 rad)."""
    cog = bem.centre_of_gravity(L, D, RT["submergence"], VCG, RT["lcg_from_bow"])
    errs = []
    for h in (0.08, 0.04, 0.02):
        mesh = bem.capsule_mesh(L, D, RT["submergence"], panel_size=h)
        row = []
        for w in RT_OMEGAS:
            amp, phase, _ = _time_domain_pitch_moment(mesh, w, cog, n_t=16)
            ex_amp, ex_phase = _exact_fk_pitch_moment(w, RT["submergence"], cog)
            row.append(abs(amp / ex_amp - 1))
            assert abs(_wrap(phase - ex_phase)) < 0.02 * (h / 0.08) ** 2
        errs.append(row)
    errs = np.array(errs)
    assert np.all(errs[2] < 0.006)
    ratios = errs[:-1] / errs[1:]
    assert np.all((ratios > 3) & (ratios < 5)), ratios


# ------------------------------------------------------------------- bad inputs


@pytest.mark.parametrize("kwargs, match", [
    (dict(submergence=D / 2), "fully submerged"),
    (dict(submergence=0.05), "fully submerged"),
    (dict(submergence=-0.3), "fully submerged"),
    (dict(length=0.2), "diameter < length"),
    (dict(length=D), "diameter < length"),  # config's rule: a sphere hull is refused too
    (dict(method="galerkin"), "method must be one of"),
    (dict(free_surface=1.0), "free_surface"),
])
def test_bad_geometry_is_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        bem.compute_dataset([1.0], **kwargs)


@pytest.mark.parametrize("omegas", [[-1.0], [1.0, -2.0], [0.0], [], [np.nan], [[1.0, 2.0]]])
def test_bad_frequencies_are_refused(omegas):
    with pytest.raises(ValueError, match="positive frequencies"):
        bem.compute_dataset(omegas)


# ----------------------------------------------------------------------- slow


@pytest.mark.slow
def test_prolate_spheroid_converges_towards_lamb():
    """Refining the spheroid mesh (1440 -> 2560 panels) brings pitch and heave closer to
    Lamb (measured +4.8 % -> +3.7 %), below 4.5 %."""
    coarse, _ = _spheroid_errors(60, 24)
    fine, n = _spheroid_errors(80, 32)
    assert n == 2560
    for dof in ("Heave", "Pitch"):
        assert abs(fine[dof]) < abs(coarse[dof]) and abs(fine[dof]) < 0.045, (dof, fine)
    assert abs(fine["Surge"]) < 0.03


@pytest.mark.slow
def test_shipped_table_is_the_richardson_extrapolation_of_two_meshes():
    """Recompute two of the shipped frequencies (3.95 and 4.94 rad/s) on the two finest
    meshes of the provenance (0.028 and 0.02 m, direct method, Pitch and Roll) and
    extrapolate with the recorded order: the shipped A55, B55, A44, B44 and complex X5
    (about 1 min on 2 cores). Tolerance 1e-6: Capytaine's threaded assembly may sum in
    another order on another machine, 1e3 below the remaining mesh error. Also: the
    0.02 m values lie between the 0.028 m ones and the extrapolation (monotone
    convergence), and Capytaine's default indirect method on the 0.02 m mesh is still
    2-5 % above the extrapolation (the reason for the direct one)."""
    from gyrowave.hydro.convergence import effective_size, richardson
    from gyrowave.hydro.table import default_provenance, default_table

    conv = default_provenance()["convergence"]
    t = default_table().to_columns()
    idx = [38, 48]
    w = bem.DEFAULT_OMEGAS[idx]
    runs, hs = [], []
    for m in conv["meshes"][1:]:
        ds = bem.compute_dataset(w, panel_size=m["panel_size_m"], roll=True)
        assert ds.attrs["gyrowave_nb_panels"] == m["nb_panels"]
        hs.append(effective_size(ds.attrs["gyrowave_mesh_area_m2"], m["nb_panels"]))
        runs.append(bem.table_from_dataset(ds))
    cols = {"A55": "added_mass", "B55": "radiation_damping", "A44": "roll_added_mass",
            "B44": "roll_radiation_damping"}
    for col, key in cols.items():
        p = conv["columns"][col]["order_used"]
        ext = richardson(runs[0][key], runs[1][key], hs[0], hs[1], p)
        np.testing.assert_allclose(ext, t[key][idx], rtol=1e-6)
        assert np.all((runs[1][key] - ext) * (runs[0][key] - runs[1][key]) > 0), col
    x = [r["excitation_amplitude"] * np.exp(1j * r["excitation_phase"]) for r in runs]
    ext = richardson(x[0], x[1], hs[0], hs[1], conv["columns"]["X5"]["order_used"])
    x_ship = t["excitation_amplitude"][idx] * np.exp(1j * t["excitation_phase"][idx])
    np.testing.assert_allclose(np.abs(ext - x_ship), 0, atol=1e-6 * np.abs(x_ship).max())
    ind = bem.table_from_dataset(bem.compute_dataset(
        w, panel_size=conv["meshes"][2]["panel_size_m"], method="indirect"))
    for key in ("added_mass", "radiation_damping"):
        rel = ind[key] / t[key][idx] - 1
        assert np.all((rel > 0.01) & (rel < 0.06)), (key, rel)


@pytest.mark.slow
@pytest.mark.long
def test_interpolation_between_nodes_against_capytaine():
    """Capytaine (1080 panels, direct) at five midpoints between shipped nodes (1.04,
    2.03, 3.01 rad/s, where B55 ~ omega^8 and linear interpolation was 13 %, 3 % and 1.1 %
    off; 5.48, its peak; 6.57, near the notch of |X5|) and at the nodes either side: the
    midpoint values are those the provenance's reference was built from (to 1e-6), and with
    the table's mesh correction (shipped / 1080-panel at the two nodes, linearly between
    them: independent of the tool's spline of it) every coefficient is within 0.5 % of the
    table's interpolant (A55, B55, A44, B44, the complex X5), where the linear one is 13 %
    off in B55 at 1.04 rad/s. About 60 s on 2 loaded cores (15 solves)."""
    import jax.numpy as jnp

    from gyrowave.hydro.table import default_provenance, default_table

    table = default_table()
    ref = default_provenance()["interpolation"]["reference"]
    w = bem.DEFAULT_OMEGAS
    ks = [8, 18, 28, 53, 64]
    mid = 0.5 * (w[ks] + w[np.add(ks, 1)])
    omegas = np.sort(np.concatenate([mid, w[ks], w[np.add(ks, 1)]]))
    run = bem.table_from_dataset(bem.compute_dataset(omegas, panel_size=0.04, roll=True))
    assert np.allclose(run["omega"], omegas, rtol=1e-12)

    def cols(t, sl=slice(None)):
        x5 = t["excitation_amplitude"][sl] * np.exp(1j * t["excitation_phase"][sl])
        return {"A55": t["added_mass"][sl], "B55": t["radiation_damping"][sl],
                "A44": t["roll_added_mass"][sl], "B44": t["roll_radiation_damping"][sl],
                "X5": x5}

    def where(x):
        return np.array([int(np.argmin(np.abs(omegas - v))) for v in x])

    got = cols(run, where(mid))
    lo, hi = cols(run, where(w[ks])), cols(run, where(w[np.add(ks, 1)]))
    ship = table.to_columns()
    s_lo, s_hi = cols(ship, np.asarray(ks)), cols(ship, np.add(ks, 1))
    a55, b55, amp, ph = table.at(jnp.asarray(mid))
    a44, b44 = table.roll_at(jnp.asarray(mid))
    interp = {"A55": a55, "B55": b55, "A44": a44, "B44": b44,
              "X5": np.asarray(amp) * np.exp(1j * np.asarray(ph))}
    for col, g in got.items():
        stored = np.asarray(ref["coarse_mesh"][col])[ks]
        stored = stored[:, 0] + 1j * stored[:, 1] if col == "X5" else stored
        np.testing.assert_allclose(np.abs(g - stored), 0, atol=1e-6 * np.abs(stored).max())
        if col == "X5":
            corrected = g + 0.5 * ((s_lo[col] - lo[col]) + (s_hi[col] - hi[col]))
        else:
            corrected = g * 0.5 * (s_lo[col] / lo[col] + s_hi[col] / hi[col])
        rel = np.abs(np.asarray(interp[col]) - corrected) / np.abs(corrected)
        assert np.all(rel <= 0.005), (col, rel)
    b_lin = 0.5 * (s_lo["B55"][0] + s_hi["B55"][0])
    b_ref = got["B55"][0] * 0.5 * (s_lo["B55"][0] / lo["B55"][0] + s_hi["B55"][0] / hi["B55"][0])
    assert b_lin / b_ref - 1 > 0.1  # the former linear interpolation at 1.04 rad/s


def test_complex_interpolation_across_the_zero_of_x5_against_capytaine():
    """Capytaine at 0.348 rad/s, between the shipped nodes 0.2987 and 0.3975 rad/s where
    X5 changes sign (almost imaginary: phase -pi/2 below, +pi/2 above), against the
    table interpolated from the two nodes computed on the same mesh (280 panels): the
    complex interpolation gets the phase (+pi/2), where the former amplitude-and-phase
    interpolation gave a phase near 0. The amplitude of a straight line through the zero
    is 0.0133 N m/m against Capytaine's 0.0058 (X5 curves there): an error of 1e-5 of the
    peak |X5| (900 N m/m); required < 2e-5 of the peak."""
    import jax.numpy as jnp

    from gyrowave.hydro.table import from_columns

    w = bem.DEFAULT_OMEGAS[[1, 2]]
    nodes = bem.table_from_dataset(bem.compute_dataset(w, panel_size=0.08))
    mid = bem.table_from_dataset(bem.compute_dataset([0.348], panel_size=0.08))
    assert np.allclose(np.abs(nodes["excitation_phase"]), np.pi / 2, atol=1e-3)
    assert np.sign(nodes["excitation_phase"]).tolist() == [-1, 1]
    amp, phase = (float(v) for v in from_columns(nodes, "nodes").at(jnp.asarray(0.348))[2:])
    assert phase == pytest.approx(mid["excitation_phase"][0], abs=0.01)
    assert phase == pytest.approx(np.pi / 2, abs=0.01)
    assert abs(amp - mid["excitation_amplitude"][0]) < 0.02  # N m/m
    old = np.interp(0.348, w, np.unwrap(nodes["excitation_phase"]))
    assert abs(old) < 0.5


@pytest.mark.slow
def test_hydro_compute_a_inf_is_the_shipped_one_on_the_same_mesh(tmp_path, capsys):
    """`gyrowave hydro compute` on the default hull and mesh (0.04 m, 1080 panels) at two
    frequencies and omega = inf: its A_inf is the shipped record's 1080-panel value (the
    same solve, to Capytaine's summation order on another machine, 1e-9), below the
    extrapolated A_inf by the recorded change (a single mesh is low), and above its own A55
    at 8 and 16 rad/s (A55 rises toward A_inf from below at the top). About 10 s."""
    from gyrowave.cli import main
    from gyrowave.config import load_config
    from gyrowave.hydro import radiation
    from gyrowave.hydro.table import load_a_inf, load_table

    out = tmp_path / "d.nc"
    assert main(["hydro", "compute", "--omegas", "8,16", "--out", str(out)]) == 0
    cfg = load_config(None, [f"hydro.source={out}"])
    got = load_a_inf(cfg)["a_inf_kg_m2"]
    rec = radiation.default_a_inf()["record"]["A55"]
    assert got == pytest.approx(rec["meshes_kg_m2"][0], rel=1e-9)
    assert got < rec["value_kg_m2"]
    assert 1 - got / rec["value_kg_m2"] == pytest.approx(
        rec["max_rel_change_coarsest_mesh_to_extrapolated"], abs=1e-6)
    t = load_table(cfg).to_columns()
    assert t["added_mass"][0] < got and t["added_mass"][1] < got


def test_hydro_compute_cli_and_the_readme_recipe(tmp_path, capsys):
    """`gyrowave hydro compute` for another submergence (coarse mesh, 3 frequencies, about
    2 s), then the README's recipe: the table is used with BOTH --set's; with the config
    still at 0.3 m it is refused with a message naming both ways out. The dataset has the
    roll coefficients (A44, B44) and A_inf (omega = inf, the same mesh: attribute
    gyrowave_a_inf_kg_m2, read back by load_a_inf; above A55 at 3 rad/s, where the hull at
    0.5 m is deep enough for A55 to have hardly started its dip); the frequencies and the
    file suffix are checked."""
    from gyrowave.cli import main
    from gyrowave.config import ConfigError, load_config
    from gyrowave.hydro.table import A_INF_ATTR, load_a_inf, load_table

    out = tmp_path / "h.nc"
    sets = ["--set", "hydro.submergence=0.5", "--set", "hydro.panel_size=0.12"]
    assert main(["hydro", "compute", *sets, "--omegas", "1:3:3", "--out", str(out)]) == 0
    assert "3 frequencies 1 to 3 rad/s and omega = inf" in capsys.readouterr().out
    cfg = load_config(None, ["hydro.submergence=0.5", f"hydro.source={out}"])
    t = load_table(cfg)
    assert t.omega_range == (1.0, 3.0) and t.has_roll
    a_inf = load_a_inf(cfg)
    assert a_inf["a_inf_kg_m2"] == bem.read_netcdf(out).attrs[A_INF_ATTR]
    assert 0 < a_inf["a_inf_kg_m2"] and A_INF_ATTR in a_inf["source"]
    assert np.all(np.asarray(t.added_mass) > 0) and np.all(np.asarray(t.roll_added_mass) > 0)
    with pytest.raises(ConfigError, match=r"--set hydro.submergence=0.5\), or compute"):
        load_table(load_config(None, [f"hydro.source={out}"]))
    assert main(["hydro", "compute", *sets, "--omegas", "1:3:3", "--out", str(out)]) == 2
    assert "exists; pass --overwrite" in capsys.readouterr().err
    assert main(["hydro", "compute", "--omegas", "3,1", "--out", str(tmp_path / "x.nc")]) == 2
    assert "strictly increasing" in capsys.readouterr().err
    assert main(["hydro", "compute", "--out", str(tmp_path / "x.csv")]) == 2
    assert "written as .nc" in capsys.readouterr().err
