"""The hydrodynamic table: shipped default, CSV export/import, range checks, provenance."""


import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gyrowave.cli import main
from gyrowave.config import ConfigError, load_config
from gyrowave.hydro.table import (
    COLUMNS,
    ROLL_COLUMNS,
    HydroTable,
    default_provenance,
    default_table,
    from_columns,
    load_table,
    read_csv,
    write_csv,
)


def test_shipped_table_covers_the_required_range(table):
    cols = table.to_columns()
    assert table.omega_range == (0.2, 16.0)
    assert len(cols["omega"]) >= 60
    # the two bands: 0.2-8 rad/s as computed first, 8.25-16 rad/s the extension
    from gyrowave.hydro import bem

    np.testing.assert_array_equal(cols["omega"], bem.DEFAULT_OMEGAS)
    # wide enough for the radiation fit: B55 at the top below 1e-3 of its peak (it decays
    # like exp(-2 k d), k = omega^2 / g)
    b = cols["radiation_damping"]
    assert b[-1] < 1e-3 * b.max() and np.argmax(b) < len(b) // 2
    assert np.all(np.diff(cols["omega"]) > 0)
    assert np.all(cols["radiation_damping"] >= 0)
    prov = default_provenance()
    assert prov["capytaine_version"] and prov["nb_panels"] > 500
    assert prov["inputs"]["submergence_m"] == load_config().hydro.submergence


def test_shipped_table_physics(table):
    """Independent sanity limits: a slender body's pitch added mass is close to the
    strip-theory value rho * pi r^2 * L^3 / 12 (2-D circle added mass rho pi r^2 per metre),
    minus end effects; excitation and damping vanish in the long-wave limit."""
    c = table.to_columns()
    r, length, rho = 0.243 / 2, 2.0, 1025.0
    strip = rho * np.pi * r**2 * length**3 / 12
    assert 0.6 * strip < c["added_mass"][0] < strip
    assert c["radiation_damping"][0] < 1e-6 * c["radiation_damping"].max()
    assert c["excitation_amplitude"][0] < 1e-3 * c["excitation_amplitude"].max()
    # the paper's Fig. 5: the excitation (a = 0.1 m) peaks at a few 10s of N m near 5 rad/s
    i = np.argmax(c["excitation_amplitude"])
    assert 4.0 < c["omega"][i] < 5.5 and 50 < 0.1 * c["excitation_amplitude"][i] < 150


def test_export_cli_writes_exact_columns_and_round_trips(tmp_path, table, capsys):
    out = tmp_path / "t.csv"
    assert main(["hydro", "export", "--out", str(out)]) == 0
    assert "122 frequencies, 0.2 to 16 rad/s" in capsys.readouterr().out
    lines = [ln for ln in out.read_text().splitlines() if not ln.startswith("#")]
    assert lines[0] == ",".join(table.columns)
    back = read_csv(out)
    for c in table.columns:
        a, b = np.asarray(getattr(back, c)), np.asarray(getattr(table, c))
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-15 * max(1.0, np.abs(b).max()))
    # a user's CSV is a valid table source
    cfg = load_config(None, [f"hydro.source={out}"])
    assert load_table(cfg).omega_range == table.omega_range


def test_interpolation_is_inside_only(table):
    """Inside the range the table is the not-a-knot cubic spline (scipy's CubicSpline, an
    independent implementation, on the same nodes; B55 as log B against log omega); outside NaN in
    jitted code and ConfigError at the edge."""
    from scipy.interpolate import CubicSpline

    from gyrowave.hydro.table import LOG_FLOOR

    a55, b55, amp, ph = table.at(jnp.asarray(4.0))
    cols = table.to_columns()
    w = cols["omega"]
    assert float(a55) == pytest.approx(float(CubicSpline(w, cols["added_mass"])(4.0)),
                                       rel=1e-12)
    b = cols["radiation_damping"]
    floor = LOG_FLOOR * b.max()
    spl = CubicSpline(np.log(w), np.log(b + floor))
    assert float(b55) == pytest.approx(float(np.exp(spl(np.log(4.0))) - floor), rel=1e-12)
    with jax.enable_x64(True):
        outside = eqx.filter_jit(lambda t, w: t.at(w))(table, jnp.asarray(16.5))
    assert all(np.isnan(float(v)) for v in outside)
    # the ends are inside (clipped evaluation, no NaN) and give the nodes
    ends = [float(v) for v in table.at(jnp.asarray(16.0))]
    assert ends[0] == pytest.approx(cols["added_mass"][-1], rel=1e-12)
    with pytest.raises(ConfigError, match=r"wave.omega = 0.1 rad/s is outside .* 0.2 to 16"):
        table.check_omega(0.1)


@pytest.mark.parametrize("n", [2, 3, 4, 5, 17])
def test_spline_is_scipys_not_a_knot_spline_in_numpy_and_jax(n):
    """``spline`` (Hermite form, dense slope solve, numpy or jax.numpy) equals scipy's
    CubicSpline (not-a-knot; a parabola through 3 nodes, a line through 2) on uneven
    nodes; its jax derivative in omega equals scipy's; it passes through the nodes."""
    from scipy.interpolate import CubicSpline

    from gyrowave.hydro.spline import spline

    rng = np.random.default_rng(n)
    x = np.sort(rng.uniform(0.2, 8.0, n))
    y = rng.normal(size=n)
    xe = np.linspace(x[0], x[-1], 41)
    ref = CubicSpline(x, y) if n > 2 else (lambda v, nu=0: np.interp(v, x, y) if nu == 0
                                           else np.full_like(v, (y[1] - y[0]) / (x[1] - x[0])))
    np.testing.assert_allclose(spline(x, y, xe, np), ref(xe), rtol=0, atol=1e-12)
    np.testing.assert_allclose(spline(x, y, x, np), y, rtol=0, atol=1e-12)
    got = spline(jnp.asarray(x), jnp.asarray(y), jnp.asarray(xe))
    np.testing.assert_allclose(np.asarray(got), ref(xe), rtol=0, atol=1e-12)
    inner = xe[1:-1]
    d = jax.vmap(jax.grad(lambda v: spline(jnp.asarray(x), jnp.asarray(y), v)))(
        jnp.asarray(inner))
    np.testing.assert_allclose(np.asarray(d), ref(inner, 1), rtol=1e-9, atol=1e-9)


def test_numpy_and_jax_interpolation_agree(table):
    """The configuration edge's numpy image (``xp=np``) gives the integrator's numbers."""
    w = np.linspace(0.2, 8.0, 157)
    for a, b in zip(table.at(w, np), table.at(jnp.asarray(w)), strict=True):
        np.testing.assert_allclose(a, np.asarray(b), rtol=1e-13, atol=1e-300)
    for a, b in zip(table.roll_at(w, np), table.roll_at(jnp.asarray(w)), strict=True):
        np.testing.assert_allclose(a, np.asarray(b), rtol=1e-13, atol=1e-300)


def test_interpolation_between_nodes_is_within_half_a_percent(table):
    """Every coefficient (A55, B55, |X5| and arg X5 through the complex X5, A44, B44) at
    the 79 midpoints between the shipped nodes, against the Capytaine reference the
    provenance records there (the 1080-panel mesh at the midpoint times the table's mesh
    correction; make_hydro_table.py, recomputed in part by tests/test_hydro_bem.py):
    within 0.5 % wherever the coefficient exceeds the recorded floor (B55, B44: 1e-8 of
    their peaks, from about 0.8 rad/s, and above their peak frequency 1e-2, to about
    13 rad/s; |X5|: 1e-3, leaving out its zero near 0.31 rad/s, where the error is below
    1e-5 of the peak instead), and as recorded. Above about 13 rad/s the dampings (under
    1e-2 of their peaks) carry BEM noise of a few % that no interpolant follows (the tool's
    INTERP_FLOOR_ABOVE_PEAK): there the error is below 5e-5 of the peak (measured 3.9e-5
    for B55, 4.5e-5 for B44). Linear
    interpolation on the same nodes fails it (B55 13 % off at 1.04 rad/s)."""
    interp = default_provenance()["interpolation"]
    ref = interp["reference"]
    mid = np.asarray(ref["omegas"])
    c = table.to_columns()
    assert np.allclose(mid, 0.5 * (c["omega"][1:] + c["omega"][:-1]), rtol=0, atol=1e-12)
    a55, b55, amp, ph = table.at(jnp.asarray(mid))
    a44, b44 = table.roll_at(jnp.asarray(mid))
    got = {"A55": a55, "B55": b55, "A44": a44, "B44": b44,
           "X5": np.asarray(amp) * np.exp(1j * np.asarray(ph))}
    x5 = c["excitation_amplitude"] * np.exp(1j * c["excitation_phase"])
    nodes = {"A55": c["added_mass"], "B55": c["radiation_damping"], "A44":
             c["roll_added_mass"], "B44": c["roll_radiation_damping"], "X5": x5}
    worst_linear = 0.0
    for col, g in got.items():
        r = np.asarray(ref[col])
        r = r[:, 0] + 1j * r[:, 1] if col == "X5" else r
        g = np.asarray(g)
        row = interp["columns"][col]
        big = np.abs(r) >= row["quoted_above_fraction_of_max"] * np.abs(r).max()
        low = big.copy()
        if row["quoted_above_fraction_of_max_above_peak"] is not None:
            past = mid > mid[np.argmax(np.abs(r))]
            big &= ~past | (np.abs(r) >= row["quoted_above_fraction_of_max_above_peak"]
                            * np.abs(r).max())
            noisy = low & ~big
            assert noisy.any() and mid[noisy].min() > 12.5
            assert np.abs(g[noisy] - r[noisy]).max() / np.abs(r).max() <= 5e-5, col
        rel = np.abs(g[big] - r[big]) / np.abs(r[big])
        assert rel.max() <= 0.005, (col, rel.max(), mid[big][np.argmax(rel)])
        assert rel.max() == pytest.approx(row["max_rel_error"], abs=2e-6), col
        below = np.abs(g[~low] - r[~low]).max(initial=0.0) / np.abs(r).max()
        assert below <= 1e-5, (col, below)
        if col == "X5":  # the amplitude and the phase, each
            assert np.abs(np.abs(g[big]) / np.abs(r[big]) - 1).max() <= 0.005
            assert np.abs(np.angle(g[big] / r[big])).max() <= 0.005
        n = nodes[col]
        lin = np.interp(mid, c["omega"], n.real) + (1j * np.interp(mid, c["omega"], n.imag)
                                                    if col == "X5" else 0)
        worst_linear = max(worst_linear, float(np.max(np.abs(lin[big] - r[big])
                                                      / np.abs(r[big]))))
    assert worst_linear > 0.1  # the test can fail: the former linear interpolation does


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("omega,added_mass\n1,2\n", "header is omega,added_mass; expected exactly"),
        (",".join(COLUMNS) + "\n1,2,3,4\n", "every row needs 5 values"),
        (",".join(COLUMNS) + "\n1,2,3,4,x\n2,2,3,4,5\n", "not a numeric table"),
        (",".join(COLUMNS) + "\n2,2,3,4,5\n1,2,3,4,5\n", "strictly increasing"),
        (",".join(COLUMNS) + "\n1,2,-3,4,5\n2,2,3,4,5\n",
         r"radiation_damping must be >= 0 N m s; at omega = 1 rad/s it is -3 N m s"),
        (",".join(COLUMNS) + ",roll_added_mass\n1,2,3,4,5,6\n2,2,3,4,5,6\n",
         "header is .*roll_added_mass; expected exactly"),
        (",".join(COLUMNS + ROLL_COLUMNS) + "\n1,2,3,4,5,1,-1\n2,2,3,4,5,1,1\n",
         "roll_radiation_damping must be >= 0 N m s; at omega = 1 rad/s"),
        (",".join(COLUMNS) + "\n1,2,nan,4,5\n2,2,3,4,5\n", "non-finite"),
        ("", "empty hydrodynamic table"),
    ],
)
def test_corrupt_csv_is_refused(tmp_path, text, fragment):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ConfigError, match=fragment):
        load_table(load_config(None, [f"hydro.source={p}"]))


def test_missing_or_unknown_source(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        load_table(load_config(None, [f"hydro.source={tmp_path / 'nope.csv'}"]))
    p = tmp_path / "t.xlsx"
    p.write_text("x")
    with pytest.raises(ConfigError, match="unknown file type"):
        load_table(load_config(None, [f"hydro.source={p}"]))


def test_default_table_refuses_another_hull():
    for override, key in [("hydro.submergence=0.5", "hydro.submergence"),
                          ("auv.length=2.5", "auv.length"), ("auv.diameter=0.3", "auv.diameter")]:
        with pytest.raises(ConfigError, match=key + r" = .* computed for"):
            load_table(load_config(None, [override]))


def test_write_csv_wraps_the_phase(tmp_path, table):
    p = tmp_path / "t.csv"
    write_csv(table, p)
    phase = np.loadtxt(p, delimiter=",", skiprows=1)[:, 4]
    assert np.all(np.abs(phase) <= np.pi)


def _old_at(table, w):
    """The former interpolation: amplitude and phase (unwrapped) separately, linearly."""
    c = table.to_columns()
    return (np.interp(w, c["omega"], c["excitation_amplitude"]),
            np.interp(w, c["omega"], np.unwrap(c["excitation_phase"])))


def test_excitation_is_interpolated_as_a_complex_value(table):
    """At every midpoint between two nodes, |X5| and arg X5 from ``at`` are those of the
    splines of the real and imaginary parts of X5 (scipy's CubicSpline, independent), not
    splines of the amplitude and the phase."""
    from scipy.interpolate import CubicSpline

    c = table.to_columns()
    w, a, ph = c["omega"], c["excitation_amplitude"], c["excitation_phase"]
    x = a * np.exp(1j * ph)
    mid = 0.5 * (w[1:] + w[:-1])
    amp, phase = (np.asarray(v) for v in table.at(jnp.asarray(mid))[2:])
    xm = CubicSpline(w, x.real)(mid) + 1j * CubicSpline(w, x.imag)(mid)
    np.testing.assert_allclose(amp, np.abs(xm), rtol=1e-12, atol=1e-14 * a.max())
    np.testing.assert_allclose(np.exp(1j * phase), np.exp(1j * np.angle(xm)), atol=1e-9)


def test_phase_across_the_zero_of_the_excitation(table):
    """Near 0.31 rad/s X5 is almost imaginary and changes sign (phase -pi/2 below, +pi/2
    above): at 0.348 rad/s the complex interpolation gives +pi/2, the amplitude that of the
    imaginary part's spline, where the former amplitude-and-phase reading gave a phase near
    0 (the Capytaine check at 0.348 rad/s is in test_hydro_bem.py)."""
    from scipy.interpolate import CubicSpline

    c = table.to_columns()
    i = int(np.searchsorted(c["omega"], 0.348)) - 1
    assert c["excitation_phase"][i] == pytest.approx(-np.pi / 2, abs=1e-3)
    assert c["excitation_phase"][i + 1] == pytest.approx(np.pi / 2, abs=1e-3)
    amp, phase = (float(v) for v in table.at(jnp.asarray(0.348))[2:])
    assert phase == pytest.approx(np.pi / 2, abs=0.01)
    im = c["excitation_amplitude"] * np.sin(c["excitation_phase"])
    assert amp == pytest.approx(float(CubicSpline(c["omega"], im)(0.348)), rel=1e-3)
    assert abs(_old_at(table, 0.348)[1]) < 0.5  # the former reading: wrong by about pi/2


def test_roll_coefficients_are_optional(tmp_path, table):
    """A 7-column table carries A44 and B44 (``roll_at`` interpolates them, NaN outside,
    and they survive a CSV round trip); a 5-column CSV is a valid table without roll data,
    whose ``roll_at`` is refused."""
    c = {k: table.to_columns()[k] for k in COLUMNS}
    c["roll_added_mass"] = 0.0125 + 1e-4 * c["omega"]
    c["roll_radiation_damping"] = 1e-3 * c["omega"] ** 2
    p7 = tmp_path / "seven.csv"
    write_csv(from_columns(c, "seven"), p7)
    table = read_csv(p7)
    assert table.has_roll and table.columns == COLUMNS + ROLL_COLUMNS
    np.testing.assert_array_equal(np.asarray(table.roll_added_mass), c["roll_added_mass"])
    a44, b44 = (float(v) for v in table.roll_at(jnp.asarray(4.0)))
    # both are smooth here: the spline agrees with a straight line to 1e-4
    assert a44 == pytest.approx(np.interp(4.0, c["omega"], c["roll_added_mass"]), rel=1e-4)
    assert b44 == pytest.approx(np.interp(4.0, c["omega"], c["roll_radiation_damping"]),
                                rel=1e-3)
    # B44 = 1e-3 w^2 is a straight line in (log w, log B44), which the spline keeps
    # (the floor, 1e-12 of the peak, shifts it by 1e-12 at most)
    assert b44 == pytest.approx(1e-3 * 4.0**2, rel=1e-10)
    assert all(np.isnan(float(v)) for v in table.roll_at(jnp.asarray(17.0)))
    p = tmp_path / "five.csv"
    five = HydroTable(**{k: getattr(table, k) for k in COLUMNS}, source="five")
    write_csv(five, p)
    assert not read_csv(p).has_roll and read_csv(p).columns == COLUMNS
    with pytest.raises(ConfigError, match="has no roll coefficients"):
        read_csv(p).roll_at(jnp.asarray(4.0))
    with pytest.raises(ConfigError, match="roll columns come together"):
        from_columns({**{k: c[k] for k in COLUMNS}, "roll_added_mass": c["roll_added_mass"]},
                     "x")


def test_b55_round_off_below_zero(table):
    """A B55 within round-off below zero (>= -1e-9 max B55, justified in table.py) reads as
    0; beyond that it is refused naming the frequency and the value."""
    c = {k: v.copy() for k, v in table.to_columns().items()}
    c["radiation_damping"][0] = -1.6e-12
    t = from_columns(c, "x")
    assert float(t.radiation_damping[0]) == 0.0
    c["radiation_damping"][1] = -1e-6
    with pytest.raises(ConfigError, match=r"at omega = 0.298734 rad/s it is -1e-06 N m s"):
        from_columns(c, "x")


def test_geometry_mismatch_names_both_ways_out():
    with pytest.raises(ConfigError) as e:
        load_table(load_config(None, ["hydro.submergence=0.5"]))
    msg = str(e.value)
    assert "--set hydro.submergence=0.3" in msg and "--set hydro.submergence=0.5" in msg
    assert "hydro.source=HYDRO.nc" in msg


def test_export_refuses_another_suffix_and_an_existing_file(tmp_path, capsys):
    nc = tmp_path / "t.nc"
    assert main(["hydro", "export", "--out", str(nc)]) == 2
    assert "written as .csv" in capsys.readouterr().err and not nc.exists()
    out = tmp_path / "t.csv"
    out.write_text("mine")
    assert main(["hydro", "export", "--out", str(out)]) == 2
    assert "exists; pass --overwrite" in capsys.readouterr().err
    assert out.read_text() == "mine"
    assert main(["hydro", "export", "--out", str(out), "--overwrite"]) == 0


def test_export_carries_units_and_provenance(tmp_path):
    out = tmp_path / "t.csv"
    assert main(["hydro", "export", "--out", str(out)]) == 0
    head = [ln for ln in out.read_text().splitlines() if ln.startswith("#")]
    text = "\n".join(head)
    assert "radiation_damping [N m s]" in text and "added_mass [kg m^2]" in text
    assert "capytaine " + default_provenance()["capytaine_version"] in text
    assert "submergence_m=0.3" in text


# ------------------------------------------------------------- convergence (provenance)


def test_observed_order_and_richardson_on_a_known_expansion():
    """f(h) = 3 + 2 h^1.7 - 5 h^3 on unevenly refined meshes: the observed order tends to
    1.7 and the extrapolation to 3 as the meshes shrink (the h^3 term is what is left);
    non-monotone data give NaN, not a number."""
    from gyrowave.hydro.convergence import observed_order, richardson

    def f(h):
        return 3 + 2 * h**1.7 - 5 * h**3

    # measured: p = 1.640 and f_inf - 3 = -7.0e-5 on the coarse meshes, 1.697 and -6.5e-8
    # ten times finer (the h^3 term fades, the extrapolation error falls like h^3)
    for hs, p_tol, f_tol in [((0.04, 0.028, 0.02), 0.08, 1e-4), ((0.004, 0.0028, 0.002),
                                                                 0.005, 1e-7)]:
        p = float(observed_order([f(h) for h in hs], hs))
        assert abs(p - 1.7) < p_tol
        assert abs(richardson(f(hs[1]), f(hs[2]), hs[1], hs[2], p) - 3) < f_tol
    assert np.isnan(observed_order([1.0, 0.5, 0.7], (0.04, 0.028, 0.02)))
    z = richardson(np.array([1 + 1j]), np.array([1 + 0.5j]), 2.0, 1.0, 1.0)
    assert z[0] == pytest.approx(1 + 0j)


@pytest.mark.parametrize("band", ["0.2-8 rad/s", "8.25-16 rad/s"])
def test_shipped_table_convergence_provenance_is_self_consistent(table, band):
    """For each band of the table (0.2-8 rad/s: ``convergence``; its extension to 16 rad/s:
    ``convergence.extension``, every node on the three meshes, the check mesh at 10, 12
    and 14 rad/s) the provenance records three meshes refined in turn and a fourth (the check mesh),
    the order used for each column (the median of the orders observed on the finer triple:
    the asymptotic range), the estimated remaining error (<= 0.5 % for A55, B55 and the
    excitation, the issue's target) and the per-mesh values at the check frequencies:
    from those, the finer triple's orders and the Richardson extrapolation are recomputed
    here and must give the recorded orders and the shipped table's values at those
    frequencies (to 1e-9); the three-mesh extrapolation moved, from the coarse to the
    finer triple, by the recorded amounts, within the recorded error (a recorded bias: one
    sign). The coarse triple's order (about 1.6, what the former table used) is below the
    asymptotic one for B55 and X5."""
    from gyrowave.hydro import hull
    from gyrowave.hydro.convergence import effective_size, observed_order, richardson

    prov = default_provenance()
    conv = prov["convergence"] if band == "0.2-8 rad/s" else prov["convergence"]["extension"]
    meshes = conv["meshes"]
    assert [m["panel_size_m"] for m in meshes] == [0.04, 0.028, 0.02]
    hs = []
    for m in meshes + [conv["check_mesh"]]:
        _, faces, _ = hull.capsule_quarter(2.0, 0.243, m["panel_size_m"])
        assert m["nb_panels"] == 4 * len(faces)  # this mesher's panels, mirrored twice
        assert m["h_eff_m"] == pytest.approx(effective_size(m["area_m2"], m["nb_panels"]),
                                             abs=1e-6)
        hs.append(effective_size(m["area_m2"], m["nb_panels"]))
    assert hs[0] > hs[1] > hs[2] > hs[3]
    err = conv["est_remaining_rel_error"]
    if band == "0.2-8 rad/s":
        assert max(err["A55"], err["B55"], err["X5"]) <= 0.005
    else:  # measured 0.06 %, 0.51 % (the spread of the orders, 1.61-2.34, at 14 rad/s where
        # B55 is 3e-3 of its peak) and 1.33 % (|X5| there is below 25 % of its peak, the
        # coarsest mesh 13 % off it): reported as measured, not a target met
        assert err["A55"] <= 0.005 and err["B55"] <= 0.006 and err["X5"] <= 0.015
    assert prov["inputs"]["method"] == "direct"

    c = table.to_columns()
    samples = conv["samples"]
    idx = [int(np.argmin(np.abs(c["omega"] - w))) for w in samples["omegas"]]
    assert len(idx) >= 3
    shipped = {"A55": c["added_mass"], "B55": c["radiation_damping"],
               "A44": c["roll_added_mass"], "B44": c["roll_radiation_damping"],
               "X5": c["excitation_amplitude"] * np.exp(1j * c["excitation_phase"])}
    for col, ship in shipped.items():
        summary = conv["columns"][col]
        p = summary["order_used"]
        assert 0.5 < p < 4
        vals = [np.asarray(v) for v in samples[col]["meshes"]]
        chk = np.asarray(samples[col]["check_mesh"])
        if col == "X5":
            vals = [v[:, 0] + 1j * v[:, 1] for v in vals]
            chk = chk[:, 0] + 1j * chk[:, 1]
        ext = richardson(vals[1], vals[2], hs[1], hs[2], p)
        np.testing.assert_allclose(np.abs(ext - ship[idx]), 0, atol=1e-9 * np.abs(ship).max())
        # the finer triple's orders, recomputed from the samples
        rows = c["omega"] <= 8.0 if band == "0.2-8 rad/s" else c["omega"] > 8.0
        sig = summary["significant_above_fraction_of_max"] * np.abs(ship[rows]).max()
        q = []
        for part in ([np.real, np.imag] if col == "X5" else [np.real]):
            f = [part(v) for v in (vals[1], vals[2], chk)]
            o = observed_order(f, hs[1:])
            keep = (np.abs(f[-1]) >= sig) & np.isfinite(o) & (np.abs(f[0] - f[2]) >= summary[
                "order_measured_where_meshes_differ_by_at_least"] * np.abs(f[2]))
            q.extend(o[keep])
        np.testing.assert_allclose(sorted(q), sorted(summary["observed_order_check_mesh"]),
                                   atol=1e-4)
        if q:
            assert p == pytest.approx(float(np.median(q)), abs=1e-12)
        else:  # A55, A44 above 8 rad/s: the meshes agree to 1e-3, the first band's order
            assert band != "0.2-8 rad/s" and col in ("A55", "A44")
            assert p == prov["convergence"]["columns"][col]["order_used"]
            assert summary["max_rel_change_coarsest_mesh_to_extrapolated"] < 0.002
        # the three-mesh extrapolation (each frequency its own order; the finest mesh
        # where the order is not measurable) of the coarse and of the finer triple: its
        # move is the recorded bound on the model error, a bias where one-signed
        def three_mesh(f3, hs3, summary=summary):
            out = []
            for part in ([np.real, np.imag] if col == "X5" else [np.real]):
                f = [part(v) for v in f3]
                o = observed_order(f, hs3)
                ok = np.isfinite(o) & (np.abs(f[0] - f[2]) >= summary[
                    "order_measured_where_meshes_differ_by_at_least"] * np.abs(f[2]))
                out.append(np.array([richardson(f[1][k], f[2][k], hs3[1], hs3[2], o[k])
                                     if ok[k] else f[2][k] for k in range(len(ok))]))
            return out[0] + 1j * out[1] if col == "X5" else out[0]

        e_c = three_mesh(vals, hs[:3])
        e_f = three_mesh([vals[1], vals[2], chk], hs[1:])
        big = np.abs(e_f) >= sig
        move = ((np.abs(e_f) - np.abs(e_c)) if col == "X5" else (e_f - e_c))[big] / np.abs(
            e_f[big])
        np.testing.assert_allclose(move, summary["move_of_three_mesh_extrapolation_rel"],
                                   atol=2e-6)
        est = summary["est_remaining_rel_error"]
        assert np.abs(move).max() <= est + 1e-12
        rel = np.abs(ext[big] - e_f[big]) / np.abs(e_f[big])
        assert np.all(rel <= est + 1e-12), (col, rel)
        bias = summary["bias_at_most_rel"]
        if bias is not None:  # one sign: the table is off against the move, at most so far
            assert np.all(np.sign(move) == -np.sign(bias))
            assert abs(bias) == pytest.approx(np.abs(move).max(), abs=1e-5)
        if col in ("B55", "X5"):
            assert summary["observed_order_coarse_triple_median"] < p - 0.2


def test_table_digest_names_the_interpolation(table, monkeypatch):
    """A cube's ``hydro_sha256`` covers how the table is interpolated, not only its
    columns: a cube computed with another interpolant is not taken for this one's."""
    from gyrowave.hydro import table as tb
    from gyrowave.study import sweeper

    before = sweeper.table_digest(table)
    monkeypatch.setattr(tb, "INTERPOLATION", "linear")
    assert sweeper.table_digest(table) != before


def test_a_inf_is_the_richardson_extrapolation_of_its_meshes():
    """The shipped A_inf (``infinite_frequency``, read by radiation.default_a_inf): the
    omega = inf solves on the table's three meshes and its check mesh (the same panel
    counts as the table's), the order observed on the finer triple recomputed from the
    recorded values and used where it agrees with the coarse triple's (A55: 1.38 and 1.49;
    A44, whose meshes differ by 1e-3 only, does not: 0.41 and 1.1, the first band's order
    then), the two finest meshes extrapolated with it; the values converge monotonically,
    and the finer triple's own three-mesh extrapolation is within the recorded error."""
    from gyrowave.hydro import radiation
    from gyrowave.hydro.convergence import effective_size, observed_order, richardson

    prov = default_provenance()
    rec = prov["infinite_frequency"]
    conv = prov["convergence"]
    assert [m["nb_panels"] for m in rec["meshes"]] == [
        m["nb_panels"] for m in conv["meshes"] + [conv["check_mesh"]]]
    hs = [effective_size(m["area_m2"], m["nb_panels"]) for m in rec["meshes"]]
    d = radiation.default_a_inf()
    for col in ("A55", "A44"):
        r = rec[col]
        f = np.asarray(r["meshes_kg_m2"])
        assert np.all(np.diff(f) > 0) or np.all(np.diff(f) < 0)  # monotone in h
        p = float(observed_order(f[1:], hs[1:]))
        q = float(observed_order(f[:3], hs[:3]))
        assert p == pytest.approx(r["observed_order_finer_triple"], abs=1e-9)
        used = p if 1 / 1.5 <= p / q <= 1.5 else conv["columns"][col]["order_used"]
        assert r["order_used"] == pytest.approx(used, abs=1e-12) and 1.0 < used < 3.0
        ext = float(richardson(f[1], f[2], hs[1], hs[2], r["order_used"]))
        assert ext == pytest.approx(r["value_kg_m2"], rel=1e-12)
        three_f = float(richardson(f[2], f[3], hs[2], hs[3], p))
        assert abs(three_f - ext) / ext <= r["est_remaining_rel_error"] + 1e-6
        assert r["est_remaining_rel_error"] < 2e-3
    assert d["a_inf_kg_m2"] == rec["A55"]["value_kg_m2"]
    assert d["roll_a_inf_kg_m2"] == rec["A44"]["value_kg_m2"]


def _kramers_kronig_a_inf(table, omega, top):
    """A_inf implied by the table at ``omega`` [rad/s] through Kramers-Kronig,
    A(w) - A_inf = (2/pi) PV int_0^inf B(v) / (v^2 - w^2) dv, with B = 0 beyond the table's
    ``top`` and below its first node (B55 is 1e-14 of its peak there); the principal value
    by subtracting B(w) / (v^2 - w^2), whose integral is exact."""
    lo = float(table.omega[0])
    nu = np.linspace(lo, top, 400001)
    b = table.interp("radiation_damping", nu, np)
    bw = float(table.interp("radiation_damping", omega, np))
    with np.errstate(divide="ignore", invalid="ignore"):
        g = (b - bw) / (nu**2 - omega**2)
    k = np.isfinite(g)
    g = np.interp(nu, nu[k], g[k])  # the removable point at v = w
    log = np.log(abs((top - omega) / (top + omega))) - np.log(abs((lo - omega) / (lo + omega)))
    pv = np.trapezoid(g, nu) + bw / (2 * omega) * log
    return float(table.interp("added_mass", omega, np)) - 2 / np.pi * pv


def test_a55_tends_to_a_inf_by_kramers_kronig(table):
    """A55 at the table's top is still 2.6 % below A_inf (A(w) - A_inf ~ -K(0) / w^2, K(0) =
    (2/pi) int B: algebraic, not exponential), so the check is the Kramers-Kronig relation
    between the table's A and B, independent of the omega = inf solve: at 10 to 15 rad/s
    the A_inf they imply agrees with the shipped one within the A55 column's remaining
    error plus A_inf's (and it can fail: without the extension, B cut at 8 rad/s, it is
    off by several %)."""
    from gyrowave.hydro import radiation

    a_inf = radiation.default_a_inf()
    prov = default_provenance()
    tol = (prov["convergence"]["extension"]["est_remaining_rel_error"]["A55"]
           + a_inf["est_remaining_rel_error"])
    c = table.to_columns()
    assert c["added_mass"][-1] < a_inf["a_inf_kg_m2"] * (1 - 0.02)
    for w in (10.0, 12.0, 14.0, 15.0):
        implied = _kramers_kronig_a_inf(table, w, 16.0)
        assert implied == pytest.approx(a_inf["a_inf_kg_m2"], rel=tol), w
    cut = _kramers_kronig_a_inf(table, 6.0, 8.0)
    assert abs(cut / a_inf["a_inf_kg_m2"] - 1) > 0.02


def test_export_writes_a_inf_and_the_radiation_fit(tmp_path, capsys):
    """`hydro export` carries A_inf as the comment '# a_inf_kg_m2 = ...' (read back by
    load_a_inf from the CSV as hydro.source), prints the fit's realisation (order, poles,
    R^2, passivity: RadiationFit.summary()) and writes it beside the CSV; a CSV without the
    comment is a table without A_inf (a ConfigError naming the comment when asked), a
    malformed one is refused."""
    import json

    from gyrowave.hydro import radiation
    from gyrowave.hydro.table import load_a_inf

    out = tmp_path / "t.csv"
    assert main(["hydro", "export", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    side = json.loads((tmp_path / "t.radiation.json").read_text())
    c = default_table().to_columns()
    fit = radiation.fit_radiation(c["omega"], c["added_mass"], c["radiation_damping"],
                                  radiation.default_a_inf()["a_inf_kg_m2"])
    want = fit.summary()
    for k in ("order", "a_inf_kg_m2", "r2_added_mass", "r2_damping", "poles_rad_s"):
        assert side[k] == want[k], k
    assert f"radiation fit: order {fit.order}, R^2(A) = {fit.r2_added_mass:.5f}" in printed
    assert f"R^2(B) = {fit.r2_damping:.5f} on 0.2 to 16 rad/s" in printed
    p = fit.poles[0]
    assert f"{p.real:.4g}{p.imag:+.4g}j" in printed
    np.testing.assert_allclose(np.asarray(side["realisation"]["A"]), fit.A, rtol=0, atol=0)
    cfg = load_config(None, [f"hydro.source={out}"])
    assert load_a_inf(cfg)["a_inf_kg_m2"] == radiation.default_a_inf()["a_inf_kg_m2"]
    # without the comment, and with a malformed one
    bare = tmp_path / "bare.csv"
    bare.write_text("\n".join(ln for ln in out.read_text().splitlines()
                              if "a_inf_kg_m2" not in ln) + "\n")
    with pytest.raises(ConfigError, match=r"has no infinite-frequency added mass .*"
                                          r"'# a_inf_kg_m2 = <value>'"):
        load_a_inf(load_config(None, [f"hydro.source={bare}"]))
    assert main(["hydro", "export", "--set", f"hydro.source={bare}", "--out",
                 str(tmp_path / "b2.csv")]) == 0
    assert "no radiation fit" in capsys.readouterr().err
    assert not (tmp_path / "b2.radiation.json").exists()
    bad = tmp_path / "bad.csv"
    bad.write_text("# a_inf_kg_m2 = twenty\n" + bare.read_text())
    with pytest.raises(ConfigError, match=r"bad.csv: '# a_inf_kg_m2 = twenty' is not an"):
        load_a_inf(load_config(None, [f"hydro.source={bad}"]))
