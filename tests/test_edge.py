"""The configuration edge (gyrowave.edge): one check for `simulate` and sweeps, and the
command line's handling of bad input, files and bugs.

Oracles: the derived quantities against numpy from the table's columns; the resolution
boundary at omega = 5.7 rad/s solved for in closed form; every refusal read for the key,
the accepted range and (for a sweep's cell) the cell's values.
"""

import inspect
import math

import h5py
import numpy as np
import pytest
from scipy.interpolate import CubicSpline

import gyrowave
from gyrowave import edge
from gyrowave.cli import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERNAL, main
from gyrowave.config import ConfigError, load_config
from gyrowave.edge import system_params
from gyrowave.solvers.batch import broadcast_params
from gyrowave.solvers.resolution import DEFAULT_STEP, MAX_PHASE_PER_STEP
from gyrowave.solvers.solve import STATUS_OUTSIDE_MODEL, SolverSettings
from gyrowave.study.grid import load_sweep
from gyrowave.study.run import RunResult, precession_note
from gyrowave.study.sweeper import plan_sweep

# Short runs: every simulate below shares this compiled shape (80 output steps).
SHORT = {"simulation.duration": 4.0, "simulation.average_from": 2.0, "simulation.ramp": 1.0}
SHORT_SET = [f"{k}={v}" for k, v in SHORT.items()]


def _sweep_file(tmp_path, axes: str):
    p = tmp_path / "sweep.toml"
    p.write_text(f"[sweep.axes]\n{axes}\n")
    return p


def test_derived_quantities_match_numpy_from_the_table(table):
    """M, J, h, B_g/J and the coupled frequency from the columns of the table by hand."""
    omegas = np.array([0.88, 2.5, 4.76, 5.7])
    rpm = np.array([5000.0, 20000.0, 30000.0, 40000.0])
    cfg = load_config()
    cells = broadcast_params(system_params(cfg), {"omega": omegas, "spin_rpm": rpm})
    d = edge.derived(cells, table)
    # the table's interpolant: the not-a-knot cubic spline (scipy's, independent)
    m = cfg.auv.pitch_inertia + CubicSpline(np.asarray(table.omega),
                                            np.asarray(table.added_mass))(omegas)
    j = cfg.flywheel.transverse_inertia + cfg.pto.inertia
    h = cfg.flywheel.spin_inertia * rpm * 2 * np.pi / 60
    np.testing.assert_allclose(d["inertia"], m, rtol=1e-14)
    np.testing.assert_allclose(d["gimbal_inertia"], j, rtol=1e-14)
    np.testing.assert_allclose(d["momentum"], h, rtol=1e-14)
    np.testing.assert_allclose(d["damping_rate"], cfg.pto.damping / j, rtol=1e-14)
    np.testing.assert_allclose(d["coupled"],
                               np.sqrt((cfg.pto.restoring_coefficient + h**2 / m) / j),
                               rtol=1e-14)
    np.testing.assert_array_equal(d["wave"], omegas)
    # law 'none' has no PTO spring: only the gyroscopic stiffness is left
    none = broadcast_params(system_params(cfg.replace(**{"pto.restoring_law": "none"})),
                            {"omega": omegas, "spin_rpm": rpm})
    np.testing.assert_allclose(edge.derived(none, table)["coupled"], np.sqrt(h**2 / m / j),
                               rtol=1e-14)


@pytest.mark.parametrize("law", ["sine", "none"])
def test_resolve_over_numpy_is_the_integrators_resolve(table, law):
    """The edge checks what is integrated: resolve over numpy (the edge's, compiling
    nothing) gives the coefficients resolve over jax.numpy gives the integrator, over random
    cells, to rounding; outside the table both are NaN."""
    import jax

    from gyrowave.physics.model import resolve

    rng = np.random.default_rng(3)
    n = 64
    values = {"omega": rng.uniform(0.1, 8.5, n), "pto_damping": 10 ** rng.uniform(-1, 1, n),
              "spin_rpm": rng.uniform(0, 80000, n), "pitch_inertia": rng.uniform(1, 30, n),
              "transverse_inertia": rng.uniform(0, 0.01, n),
              "pto_inertia": rng.uniform(0.001, 0.01, n),
              "spin_inertia": rng.uniform(0.001, 0.01, n),
              "restoring_coefficient": rng.uniform(0, 10, n)}
    cfg = load_config(None, {"pto.restoring_law": law})
    cells = broadcast_params(system_params(cfg), values)
    edge_mp = edge.resolved(cells, table)
    with jax.enable_x64(True):
        mp = resolve(cells, table)
    assert np.isnan(edge_mp.inertia).any() and (~np.isnan(edge_mp.inertia)).sum() > n // 2
    for (path, a), b in zip(jax.tree_util.tree_leaves_with_path(edge_mp),
                            jax.tree_util.tree_leaves(mp)):
        np.testing.assert_allclose(a, np.asarray(b), rtol=1e-14, atol=1e-300,
                                   err_msg=jax.tree_util.keystr(path))


def test_checking_cells_compiles_nothing(table):
    """The edge runs per block of a sweep's cells: no JAX compilation on the way (eager
    JAX ops compiled 0.6 to 1.5 s per new block shape)."""
    import jax

    compiles = []
    jax.monitoring.register_event_duration_secs_listener(
        lambda name, secs, **kw: compiles.append(name)
        if name == "/jax/core/compile/backend_compile_duration" else None)
    for n in (7, 11):
        cells = broadcast_params(system_params(load_config()), {"omega": np.linspace(3, 5, n)})
        edge.check_cells(cells, table, SolverSettings(), "conservative")
    assert compiles == []


def test_check_resolution_has_no_default_coupling():
    """A caller that forgets the coupling must get an error, not the conservative cap."""
    from gyrowave.solvers.resolution import check_resolution

    params = inspect.signature(check_resolution).parameters
    assert params["coupling"].default is inspect.Parameter.empty
    freqs = {"wave": np.array(4.76), "coupled": np.array(35.6)}
    with pytest.raises(TypeError):
        check_resolution(freqs, 0.05, 3)  # the missing coupling argument is the test
    check_resolution(freqs, 0.05, 3, "conservative")
    with pytest.raises(ConfigError, match="coupling = 'published'.*substeps >= 12"):
        check_resolution(freqs, 0.05, 3, "published")
    with pytest.raises(ConfigError, match="simulation.coupling = 'paper'"):
        check_resolution(freqs, 0.05, 3, "paper")


def test_zero_precession_inertia_is_refused_by_simulate(tmp_path, capsys):
    overrides = ["flywheel.transverse_inertia=0", "pto.inertia=0"]
    with pytest.raises(ConfigError, match=r"flywheel.transverse_inertia \+ pto.inertia = 0 \+ 0 "
                                          r"kg m\^2 must be > 0"):
        gyrowave.simulate(None, overrides)
    args = [x for o in overrides for x in ("--set", o)]
    assert main(["simulate", *args, "--out", str(tmp_path / "r.h5")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "must be > 0" in err


@pytest.mark.parametrize("solver", ["exprk4", "tsit5"])
def test_a_sweep_cell_with_zero_precession_inertia_is_refused_naming_it(tmp_path, capsys,
                                                                         solver):
    """Issue 10 item 4: each axis is valid alone, one combination is J = 0. Before, exprk4
    ended in an OverflowError from math.ceil(inf) and tsit5 spent 2e6 steps on it."""
    p = _sweep_file(tmp_path, '"flywheel.transverse_inertia" = [0.0, 0.0034]\n'
                              '"pto.inertia" = [0.0, 0.0034]')
    cfg, spec = load_sweep(p, [f"simulation.solver='{solver}'", *SHORT_SET])
    with pytest.raises(ConfigError) as err:
        plan_sweep(cfg, spec)
    assert str(err.value).startswith("cell (flywheel.transverse_inertia = 0, pto.inertia = 0): "
                                     "flywheel.transverse_inertia + pto.inertia = 0 + 0 kg m^2 "
                                     "must be > 0")
    rc = main(["sweep", str(p), "--set", f"simulation.solver='{solver}'", "--out",
               str(tmp_path / "c.h5"), "--quiet"])
    out = capsys.readouterr().err
    assert rc == EXIT_BAD_INPUT and out.count("\n") == 1 and "Traceback" not in out
    assert "cell (flywheel.transverse_inertia = 0, pto.inertia = 0)" in out


def test_a_sweep_cell_outside_the_table_is_refused_naming_it(table):
    cfg = load_config()
    cells = broadcast_params(system_params(cfg), {"omega": np.array([4.0, 17.0]),
                                                  "pto_damping": np.array([0.3, 1.0])})
    with pytest.raises(ConfigError, match=r"^cell \(pto.damping = 1, wave.omega = 17 "
                                          r"\(wave.period = 0.369599\)\): "
                                          r"wave.omega = 17 rad/s is outside the hydrodynamic "
                                          r"table \(default\); accepted: 0.2 to 16 rad/s"):
        edge.check_cells(cells, table, SolverSettings(), "conservative")


def _resolution_limit_rpm(table, omega: float) -> float:
    """The spin [rpm] at which the coupled frequency sqrt((c + h^2/M)/J) reaches
    MAX_PHASE_PER_STEP / h_step for the default step, in closed form."""
    cfg = load_config()
    step = cfg.simulation.dt / math.ceil(cfg.simulation.dt / DEFAULT_STEP["conservative"] - 1e-9)
    m = cfg.auv.pitch_inertia + float(CubicSpline(np.asarray(table.omega),
                                                  np.asarray(table.added_mass))(omega))
    j = cfg.flywheel.transverse_inertia + cfg.pto.inertia
    f = MAX_PHASE_PER_STEP / step
    h = math.sqrt((f**2 * j - cfg.pto.restoring_coefficient) * m)
    return h / cfg.flywheel.spin_inertia * 60 / (2 * math.pi)


def test_resolution_boundary_through_simulate_and_plan_sweep(table, tmp_path):
    """At omega = 5.7 rad/s the guard accepts 71 500 rpm and refuses 72 000 (README: "about
    72 000 rpm"; 72 500 and 73 000 with the table shipped before the converged one, whose
    A55 was 5 % high), the closed-form boundary lying between; simulate and plan_sweep draw
    the same line: with simulation.substeps = 3 given, a refusal; with 0 (automatic, issue
    16) 3 substeps up to the line and 4 beyond it, said in one line."""
    limit = _resolution_limit_rpm(table, 5.7)
    assert 71500 < limit < 72000, limit
    base = {**SHORT, "wave.omega": 5.7}
    three = ["simulation.substeps=3"]
    assert gyrowave.simulate(None, {**base, "flywheel.spin_rpm": 71500.0}).solver.substeps == 3
    with pytest.raises(ConfigError, match=r"simulation.substeps = 3: the coupled "
                                          r"precession-pitch frequency reaches 66.\d rad/s"):
        gyrowave.simulate(None, {**base, "flywheel.spin_rpm": 72000.0,
                                 "simulation.substeps": 3})
    assert gyrowave.simulate(None, {**base, "flywheel.spin_rpm": 72000.0}).solver.substeps == 4
    p = _sweep_file(tmp_path, '"flywheel.spin_rpm" = [40000.0, 71500.0]')
    cfg, spec = load_sweep(p, ["wave.omega=5.7", *SHORT_SET])
    plan = plan_sweep(cfg, spec)
    assert plan.settings.substeps == 3 and plan.step_note == ""
    p = _sweep_file(tmp_path, '"flywheel.spin_rpm" = [40000.0, 71500.0, 72000.0]')
    cfg, spec = load_sweep(p, ["wave.omega=5.7", *SHORT_SET, *three])
    with pytest.raises(ConfigError, match=r"reaches 66.\d rad/s at cell \(flywheel.spin_rpm = "
                                          r"72000\).*set simulation.substeps >= 4"):
        plan_sweep(cfg, spec)
    # the advised setting is accepted, and automatic substeps pick it
    plan_sweep(*load_sweep(p, ["wave.omega=5.7", "simulation.substeps=4", *SHORT_SET]))
    plan = plan_sweep(*load_sweep(p, ["wave.omega=5.7", *SHORT_SET]))
    assert plan.settings.substeps == 4
    assert plan.step_note.startswith("simulation.substeps = 0 (automatic): 4 exprk4 substeps")
    assert "at (flywheel.spin_rpm = 72000)" in plan.step_note


def test_wave_amplitude_must_leave_the_hull_submerged(tmp_path):
    """The trough (a below the surface) must stay above the hull top, submergence - D/2
    = 0.3 - 0.1215 = 0.1785 m deep by default."""
    with pytest.raises(ConfigError, match=r"wave.amplitude = 2 m: the wave trough would uncover "
                                          r"the hull .* accepted: < 0.1785 m"):
        load_config(None, {"wave.amplitude": 2.0})
    assert load_config(None, {"wave.amplitude": 0.178}).wave.amplitude == 0.178
    with pytest.raises(ConfigError, match="accepted: < 0.1785 m"):
        load_config(None, {"wave.amplitude": 0.1785})
    p = _sweep_file(tmp_path, '"wave.amplitude" = [0.1, 2.0]')
    with pytest.raises(ConfigError, match="wave.amplitude = 2 m: the wave trough"):
        load_sweep(p)


def test_a_failed_run_says_what_to_change(tmp_path, table):
    """wave.amplitude = 100 m (the hull 200 m deep, so accepted; a table without
    provenance): the audit fails and the summary line names the settings to change."""
    from gyrowave.hydro.table import write_csv

    write_csv(table, tmp_path / "t.csv")
    r = gyrowave.simulate(None, {"hydro.source": str(tmp_path / "t.csv"),
                                 "hydro.submergence": 200.0, "wave.amplitude": 100.0})
    assert not r.ok
    line = r.summary_line()
    assert "FAILED (inaccurate (energy audit)); " in line
    assert "simulation.substeps" in line and "simulation.solver = 'tsit5'" in line
    assert "wave.amplitude" in line


@pytest.mark.long  # 20-35 s: its own compile (the cheap check of the same: tests/test_sea.py)
def test_a_sea_whose_trough_uncovers_the_hull_is_computed_and_marked(tmp_path, capsys):
    """A single irregular run whose record's deepest trough reaches the hull's top (Hs 0.3
    m, seed 0; the issue's sea with 40 components): computed, stored with status 5 and the
    reason (the trough's depth and the clearance submergence - D/2), a warning, exit 1, as
    a regular run beyond simulation.max_hull_angle and as a sweep's cell."""
    out = tmp_path / "sea.h5"
    sets = ["wave.spectrum=jonswap", "wave.significant_height=0.3", "wave.peak_period=2.5",
            "wave.gamma=3.3", "wave.components=40", "simulation.duration=40",
            "simulation.average_from=5", "simulation.ramp=5",
            "simulation.radiation=state-space"]
    assert main(["simulate", *(a for k in sets for a in ("--set", k)), "--out", str(out)]
                ) == EXIT_FAILED
    text = capsys.readouterr()
    with h5py.File(out, "r") as f:
        a = dict(f.attrs)
    clearance = 0.3 - 0.243 / 2  # hydro.submergence - auv.diameter / 2, the defaults
    assert a["status"] == STATUS_OUTSIDE_MODEL and a["status_text"] == "outside the model"
    assert a["hull_clearance"] == pytest.approx(clearance, rel=1e-15)
    assert a["deepest_trough"] >= clearance and np.isfinite(a["mean_power"])  # computed
    assert a["mean_power"] > 0 and np.isfinite(a["net_power"])
    reason = (f"deepest trough {a['deepest_trough']:.4g} m below the mean surface >= the hull "
              f"top's depth hydro.submergence - auv.diameter/2 = {clearance:.4g} m")
    assert a["outside_reason"].startswith(reason)
    assert f"OUTSIDE THE MODEL ({reason}" in text.out and "not a result" in text.out
    assert "gyrowave: warning: the run lies outside the model" in text.err
    assert RunResult.from_hdf5(out).outside_reason() == a["outside_reason"]


def test_a_locked_gimbal_is_reported(tmp_path):
    """pto.restoring_law = 'none': the gimbal drifts to beta = pi (docs/theory.md section 4)
    and absorbs nothing; the summary line and the run file say so. At pi it has left the
    gimbal's range (0, pi): outside the model, its metrics kept (status, exit code 1)."""
    out = tmp_path / "none.h5"
    assert main(["simulate", "--set", "pto.restoring_law='none'", "--out", str(out)]
                ) == EXIT_FAILED
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == STATUS_OUTSIDE_MODEL
        assert f.attrs["status_text"] == "outside the model"
        note = f.attrs["precession_note"]
        assert abs(f.attrs["precession_min"] - np.pi) < 1e-3
        assert f.attrs["mean_power"] < 1e-12
    assert note.startswith("gimbal locked at beta = pi")
    r = RunResult.from_hdf5(out)
    assert r.summary_line().endswith(f"; note: {note}")
    assert "OUTSIDE THE MODEL (precession 3.14 rad >= pi; not a result)" in r.summary_line()
    # the default law holds it: no note
    assert precession_note({"precession_min": 0.96, "precession_max": 2.18}) == ""
    assert "left (0, pi)" in precession_note({"precession_min": -0.5,
                                                           "precession_max": 3.5})


def test_simulate_does_not_replace_an_existing_file(tmp_path, capsys):
    out = tmp_path / "study.h5"
    with h5py.File(out, "w") as f:
        f.attrs["mine"] = 1
    rc = main(["simulate", *[x for s in SHORT_SET for x in ("--set", s)], "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == EXIT_BAD_INPUT and "exists; pass --overwrite to replace it" in err
    with h5py.File(out, "r") as f:
        assert f.attrs["mine"] == 1  # untouched
    rc = main(["simulate", *[x for s in SHORT_SET for x in ("--set", s)], "--out", str(out),
               "--overwrite"])
    assert rc == 0
    with h5py.File(out, "r") as f:
        assert "mine" not in f.attrs and "mean_power" in f.attrs
    assert main(["simulate", "--out", str(tmp_path / "no" / "r.h5")]) == EXIT_BAD_INPUT
    assert "folder" in capsys.readouterr().err


def test_an_hdf5_file_as_config_is_named(tmp_path, capsys):
    p = tmp_path / "run.h5"
    with h5py.File(p, "w") as f:
        f.attrs["x"] = 1
    assert main(["simulate", str(p), "--out", str(tmp_path / "r.h5")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "is an HDF5 file" in err and "expected a TOML configuration file" in err
    (tmp_path / "bin.toml").write_bytes(b"\xff\xfe\x00binary")
    assert main(["simulate", str(tmp_path / "bin.toml"), "--out", str(tmp_path / "r.h5")]) == 2
    assert "is not a text file; expected a TOML configuration file" in capsys.readouterr().err


def test_simulate_says_it_ignores_the_sweep_axes(tmp_path, capsys):
    p = _sweep_file(tmp_path, '"pto.damping" = [0.3, 1.0]')
    p.write_text(p.read_text() + "[simulation]\n" + "\n".join(
        f"{k.split('.')[1]} = {v}" for k, v in SHORT.items()) + "\n")
    assert main(["simulate", str(p), "--out", str(tmp_path / "r.h5")]) == 0
    err = capsys.readouterr().err
    assert "has a [sweep] section; simulate runs its base point only" in err


def test_a_bug_is_not_reported_as_bad_input(tmp_path, capsys, monkeypatch):
    """Only ConfigError and file-system errors are the user's; anything else is ours."""
    import gyrowave.study.run

    def broken(*args, **kwargs):
        raise ValueError("an internal inconsistency")

    monkeypatch.setattr(gyrowave.study.run, "simulate", broken)
    rc = main(["simulate", "--out", str(tmp_path / "r.h5")])
    err = capsys.readouterr().err
    assert rc == EXIT_INTERNAL != EXIT_BAD_INPUT
    assert "Traceback" in err and "ValueError: an internal inconsistency" in err
    assert "internal error" in err and "please report it" in err

    def no_permission(*args, **kwargs):
        raise PermissionError(13, "Permission denied", str(tmp_path / "r.h5"))

    monkeypatch.setattr(gyrowave.study.run, "simulate", no_permission)
    rc = main(["simulate", "--out", str(tmp_path / "r.h5")])
    err = capsys.readouterr().err
    assert rc == EXIT_BAD_INPUT and err.count("\n") == 1
    assert err == f"gyrowave: error: {tmp_path / 'r.h5'}: Permission denied\n"
    assert EXIT_FAILED == 1


def test_a_table_file_that_is_not_netcdf_is_bad_input(tmp_path, capsys):
    """xarray's ValueError for a file that is no NetCDF is the user's input, not a bug."""
    fake = tmp_path / "t.nc"
    fake.write_text("omega,added_mass\n1,2\n")
    rc = main(["simulate", "--set", f"hydro.source={fake}", "--out", str(tmp_path / "r.h5")])
    err = capsys.readouterr().err
    assert rc == EXIT_BAD_INPUT and "Traceback" not in err and err.count("\n") == 1
    assert err.startswith("gyrowave: error: ") and str(fake) in err
