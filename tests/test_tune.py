"""The PTO tuner (gyrowave.tune): bounds, gradients, the optimiser against exact optima.

Oracles: the linear gyroscope theory's impedance match (shared/design/physics.md section 3:
B_g* = h^2 B55 / |Z_i|^2, h*^2 = |Z_i|^2 [omega J - K / omega] / Im Z_i, reaching the
absorption limit |F5|^2 / (8 B55)); central finite differences of the same lane; the cube's
best cells; gyrowave.simulate at the tuned point.
"""

from __future__ import annotations

import math

import h5py
import numpy as np
import pytest
from conftest import compiled_during

from gyrowave.config import ConfigError, load_config
from gyrowave.tuning import (
    Limit,
    TuneSettings,
    parse_limit,
    parse_tune,
    tune,
)

# Small waves, the linear spring, and a PTO inertia large enough (J = 0.0534 kg m^2) that a
# matching spin exists: omega J > K / omega. At 1 mm the precession reached 0.4 rad at
# omega = 4 rad/s, K = 0.6 N m and the power at the analytic optimum was only 72 % of the
# limit (sin beta is not 1 there); at 0.1 mm it stays within 0.04 rad everywhere here.
LINEAR = ["wave.amplitude=0.0001", "pto.restoring_law='linear'", "pto.inertia=0.05",
          "simulation.duration=80", "simulation.average_from=40", "simulation.ramp=10"]
LINEAR_BOUNDS = {"pto.damping": (1e-3, 10.0), "flywheel.spin_rpm": (2000.0, 40000.0)}


def linear_optimum(cfg, table):
    """(spin [rpm], B_g [N m s], |F5|^2 / (8 B55) [W]) of the linear theory at cfg."""
    w, k = cfg.wave.omega, cfg.pto.restoring_coefficient
    a55, b55, amp, _ = (float(v) for v in table.at(w))
    zi = b55 + 1j * (w * (cfg.auv.pitch_inertia + a55) - cfg.auv.pitch_restoring / w)
    j = cfg.flywheel.transverse_inertia + cfg.pto.inertia
    h2 = abs(zi) ** 2 * (w * j - k / w) / zi.imag
    assert h2 > 0, "no matching spin at this case"
    rpm = math.sqrt(h2) / (cfg.flywheel.spin_inertia * 2 * math.pi / 60)
    return rpm, h2 * b55 / abs(zi) ** 2, (cfg.wave.amplitude * amp) ** 2 / (8 * b55)


def _linear_start(omega, k, table):
    """(start config, spin [rpm], B_g [N m s], limit [W]): the linear case at (omega, K),
    started far from its analytic optimum (a decade off in damping, a factor of two in spin)."""
    cfg = load_config(overrides=[*LINEAR, f"wave.omega={omega}",
                                 f"pto.restoring_coefficient={k}"])
    rpm, bg, bound = linear_optimum(cfg, table)
    return cfg.replace(**{"pto.damping": 10 * bg, "flywheel.spin_rpm": 2 * rpm}), rpm, bg, bound


def _tune_linear(omega, k, table):
    start, rpm, bg, bound = _linear_start(omega, k, table)
    return tune(start, tune=LINEAR_BOUNDS, settings={"iterations": 60}), rpm, bg, bound


def _check_linear(result, rpm, bg, bound):
    assert result.stop_reason == "converged", result.reason
    # small waves indeed: the precession stays within a few degrees of upright
    run = __import__("gyrowave").simulate(result.config).summary
    assert run["precession_max"] - math.pi / 2 < 0.07
    assert result.trustworthy
    # >= 98 % of the limit; above 100 % by at most the finite window's ripple (0.5 %)
    assert 0.98 * bound <= result.mean_power <= 1.005 * bound
    assert abs(result["pto.damping"] / bg - 1) < 0.03
    assert abs(result["flywheel.spin_rpm"] / rpm - 1) < 0.03


@pytest.fixture(scope="module")
def linear_free(table):
    """The unlimited mean-power tuner on the linear case at omega 4.76 rad/s, K 0.5 N m from
    far away, shared by the linear-theory, rms and limit tests: (result, spin [rpm], B_g
    [N m s], limit [W], the start config, gyrowave simulate's summary at the result)."""
    from gyrowave.study.run import simulate

    start, rpm, bg, bound = _linear_start(4.76, 0.5, table)
    result = tune(start, tune=LINEAR_BOUNDS, settings={"iterations": 60})
    return result, rpm, bg, bound, start, simulate(result.config).summary


def test_linear_theory_one_case(linear_free):
    result, rpm, bg, bound, _, _ = linear_free
    _check_linear(result, rpm, bg, bound)
    assert result.iterations > 3  # it had to travel


def test_warm_up_compiles_what_the_tune_calls(table):
    """tuner.warm_up compiles the forward-mode evaluation ahead (one new program), and the
    tune of the same problem then compiles none: it finds it. (Short runs of their own,
    so that nothing else in the suite has compiled this program. Counted by JAX's compile
    log: the stored program, gyrowave.solvers.programs, is compiled under its own name.)"""
    from gyrowave.tuning import tuner

    cfg = load_config(overrides=[*LINEAR, "simulation.duration=24", "simulation.average_from=12",
                                 "wave.omega=4.76"])
    # its program: lowered (exported, then the stored module) and compiled
    assert compiled_during(lambda: tuner.warm_up(cfg, LINEAR_BOUNDS, lanes=1), "evaluate_batch")
    results = []
    assert compiled_during(lambda: results.append(
        tune(cfg, tune=LINEAR_BOUNDS, settings={"iterations": 2})), "evaluate_batch") == []
    assert np.isfinite(results[0].mean_power)


@pytest.mark.slow
@pytest.mark.parametrize("omega", [4.4, 4.76, 5.5])
@pytest.mark.parametrize("k", [0.1, 0.6])
def test_linear_theory(omega, k, table):
    _check_linear(*_tune_linear(omega, k, table))


def test_bounds_refused():
    cfg = load_config()
    with pytest.raises(ConfigError, match="pto.damping"):
        parse_tune(["pto.damping=10:0.1"], cfg)
    with pytest.raises(ConfigError, match="pto.damping.*out of range"):
        parse_tune(["pto.damping=-1:10"], cfg)
    with pytest.raises(ConfigError, match="flywheel.spin_rpm.*out of range"):
        parse_tune({"flywheel.spin_rpm": (1000.0, 2e6)}, cfg)
    with pytest.raises(ConfigError, match="hydro.submergence"):
        parse_tune(["hydro.submergence=0.2:0.4"], cfg)
    with pytest.raises(ConfigError, match="KEY=LOW:HIGH"):
        parse_tune(["pto.damping=3"], cfg)
    t = parse_tune(["pto.damping=0.1:10", "flywheel.spin_rpm=5000:40000",
                    "pto.inertia=0.001:0.01", "pto.restoring_coefficient=0:10"], cfg)
    assert [x.log for x in t] == [True, False, False, False]
    # the reparameterisation keeps every u inside the bounds, and round-trips
    import jax.numpy as jnp

    for x in t:
        for u in (-40.0, -3.0, 0.0, 2.5, 40.0):
            v = float(x.to_physical(jnp.asarray(u)))
            assert x.lo <= v <= x.hi
        mid = 0.5 * (x.lo + x.hi)
        assert float(x.to_physical(jnp.asarray(x.to_internal(mid)))) == pytest.approx(mid)


def test_limits_and_settings_refused():
    assert parse_limit("peak_power<=200") == Limit("peak_power", True, 200.0)
    assert parse_limit("precession_min>=0.6") == Limit("precession_min", False, 0.6)
    with pytest.raises(ConfigError, match="mean_power"):
        parse_limit("mean_power<=2")
    with pytest.raises(ConfigError, match="METRIC<=VALUE"):
        parse_limit("peak_power=2")
    with pytest.raises(ConfigError, match="tune.iteration"):
        TuneSettings.from_mapping({"iteration": 3})
    with pytest.raises(ConfigError, match="tune.iterations"):
        TuneSettings.from_mapping({"iterations": 2.5})
    assert TuneSettings.from_mapping({"iterations": 7}).iterations == 7
    # from Python the messages name the keyword arguments (the CLI's: tests/test_api.py)
    with pytest.raises(ConfigError, match=r"outside tune\['pto.damping'\] = \(1, 10\)"):
        tune(None, tune=["pto.damping=1:10"])  # the default 0.3 N m s lies outside
    with pytest.raises(ConfigError, match=r"limits \(peak_power\): given 2 times"):
        tune(None, tune=["pto.damping=0.1:10"], limits=["peak_power<=200", "peak_power>=1"])


def _tune_linear_cli(tmp_path, table, *options):
    """``gyrowave tune`` on the linear case at omega 4.76 rad/s, K 0.5 N m from far away
    (as :func:`_linear_start`), with ``options``: (exit status, TUNE.h5, spin [rpm], B_g
    [N m s], limit [W])."""
    from gyrowave.cli import main

    start, rpm, bg, bound = _linear_start(4.76, 0.5, table)
    toml = tmp_path / "lin.toml"
    toml.write_text("[tune]\niterations = 60\n")
    out = tmp_path / "t.h5"
    sets = [a for s in LINEAR + ["wave.omega=4.76", "pto.restoring_coefficient=0.5",
                                 f"pto.damping={start.pto.damping!r}",
                                 f"flywheel.spin_rpm={start.flywheel.spin_rpm!r}"]
            for a in ("--set", s)]
    rc = main(["tune", str(toml), *sets, "--tune", "pto.damping=0.001:10",
               "--tune", "flywheel.spin_rpm=2000:40000", *options, "--out", str(out)])
    return rc, out, rpm, bg, bound


def _rerun(attrs):
    """gyrowave simulate by the record's documented ``rerun`` command."""
    from gyrowave.study.run import simulate

    rerun = attrs["rerun"].split()
    assert rerun[:2] == ["gyrowave", "simulate"]
    return simulate(None, [rerun[i + 1] for i, w in enumerate(rerun) if w == "--set"])


def test_cli_record_and_rerun(tmp_path, table):
    """gyrowave tune writes TUNE.h5 as documented; its rerun command reproduces the power."""
    rc, out, _, _, _ = _tune_linear_cli(tmp_path, table)
    assert rc == 0
    with h5py.File(out) as f:
        a = dict(f.attrs)
        assert a["status"] == "complete"
        assert a["stop_reason"] == "converged" and a["converged"] and a["trustworthy"]
        h = f["history_objective"][()]
        assert h.shape[1] == 1 and h.shape[0] == a["iterations"] + 1  # row 0: the start
        assert f["history_pto.damping"].dims[0][0].name == "/iteration"
    run = _rerun(a)
    # the same lane: the tuned point's power, as simulate measures it, bit for bit
    assert run.summary["mean_power"] == pytest.approx(a["mean_power"], rel=1e-12)
    assert run.config.pto.damping == a["pto.damping"]


@pytest.mark.slow
def test_rms_power_linear_theory_cli(tmp_path, table, linear_free, capsys):
    """--objective rms_power end to end. rms_power is sqrt(mean of P^2) over the window,
    P = B_g beta_dot^2 (gyrowave.solvers.solve.statistics). In linear theory beta_dot is a sinusoid,
    so P = B_g A^2 sin^2: mean A^2 B_g / 2, mean square 3 A^4 B_g^2 / 8, and
    rms = sqrt(3/2) mean exactly. The rms optimum is then the mean-power optimum (the
    analytic one), at sqrt(3/2) |F5|^2 / (8 B55). The record holds the rms objective, as
    gyrowave simulate measures it at the tuned point."""
    rc, out, rpm, bg, bound = _tune_linear_cli(tmp_path, table, "--objective", "rms_power")
    assert rc == 0
    line = capsys.readouterr().out
    with h5py.File(out) as f:
        a = dict(f.attrs)
        last = f["history_objective"][-1, 0]
    assert a["objective"] == "rms_power"
    assert a["stop_reason"] == "converged" and a["trustworthy"]
    run = _rerun(a).summary
    # the premise: a sinusoidal precession at the tuned point (ratio within 0.5 %)
    assert run["rms_power"] / run["mean_power"] == pytest.approx(math.sqrt(1.5), rel=5e-3)
    # the objective is the rms, as simulate measures it (the same lane; the issue asks 1 %)
    assert a["objective_value"] == pytest.approx(run["rms_power"], rel=1e-12)
    assert last == a["objective_value"]
    assert a["mean_power"] == pytest.approx(run["mean_power"], rel=1e-12)
    # the analytic optimum, as for the mean power (_check_linear's tolerances)
    assert 0.98 <= a["objective_value"] / (math.sqrt(1.5) * bound) <= 1.005
    assert 0.98 * bound <= a["mean_power"] <= 1.005 * bound
    assert abs(a["pto.damping"] / bg - 1) < 0.03
    assert abs(a["flywheel.spin_rpm"] / rpm - 1) < 0.03
    # and the mean-power tuner's optimum from the same start
    free = linear_free[0]
    for key in LINEAR_BOUNDS:
        assert a[key] == pytest.approx(free[key], rel=3e-3)
    # the summary line names the objective and gives the mean power's share of the limit
    assert "rms_power" in line
    assert f"{a['mean_power'] / a['power_bound']:.1%} of the absorption limit" in line


@pytest.mark.slow
def test_rms_and_mean_optima_part_when_nonlinear(table):
    """At 1 cm waves (the linear case otherwise) the precession swings about 1 rad each way,
    P is no longer a pure sin^2 and rms / mean leaves sqrt(3/2): the two optima part (B_g by
    about 3 %). Each tuner must then find more of its own objective than the other's
    optimum gives, as gyrowave simulate measures both points."""
    from gyrowave.study.run import simulate

    cfg = load_config(overrides=[*LINEAR, "wave.omega=4.76", "pto.restoring_coefficient=0.5",
                                 "wave.amplitude=0.01"])
    rpm, bg, _ = linear_optimum(cfg, table)  # near the optima: a start, not an oracle
    start = cfg.replace(**{"pto.damping": bg, "flywheel.spin_rpm": rpm})
    runs = {}
    for objective in ("mean_power", "rms_power"):
        r = tune(start, tune=LINEAR_BOUNDS, objective=objective, settings={"iterations": 60})
        assert r.stop_reason == "converged" and r.trustworthy, r.reason
        runs[objective] = (r, simulate(r.config).summary)
        assert r.objective == pytest.approx(runs[objective][1][objective], rel=1e-12)
    (rm, sm), (rr, sr) = runs["mean_power"], runs["rms_power"]
    assert sm["precession_max"] - math.pi / 2 > 0.5  # nonlinear indeed
    assert abs(sm["rms_power"] / sm["mean_power"] / math.sqrt(1.5) - 1) > 0.01
    assert abs(rr["pto.damping"] / rm["pto.damping"] - 1) > 0.01
    # each wins on its own objective, by far more than the optima's convergence error
    # (both stationary to ~1e-8 relative; measured margins 5.1e-4 and 5.9e-4)
    assert sm["mean_power"] > (1 + 1e-4) * sr["mean_power"]
    assert sr["rms_power"] > (1 + 1e-4) * sm["rms_power"]


# Five cells over the paper's ranges and the stiff corner (B_g = 10 N m s at 40 000 rpm:
# the damping rate B_g / J is 1 470 1/s there), short runs; the bounds leave every cell inside.
GRAD_CELLS = [(4.76, 0.3, 30000.0), (2.0, 1.0, 10000.0), (5.5, 0.1, 5000.0),
              (3.5, 3.0, 20000.0), (4.76, 10.0, 40000.0), (1.2, 0.5, 25000.0)]
SHORT = ["simulation.duration=40", "simulation.average_from=20", "simulation.ramp=10"]


def _grad_setup(table, cells, limits=()):
    import jax
    import jax.numpy as jnp

    from gyrowave.edge import system_params
    from gyrowave.solvers.batch import broadcast_params
    from gyrowave.solvers.solve import SolverSettings
    from gyrowave.tuning import Problem

    cfg = load_config(overrides=SHORT)
    tuned = parse_tune({"pto.damping": (0.05, 20.0), "flywheel.spin_rpm": (4000.0, 45000.0)},
                       cfg)
    cells = np.asarray(cells)
    sps = broadcast_params(system_params(cfg), {"omega": cells[:, 0],
                                                "pto_damping": cells[:, 1],
                                                "spin_rpm": cells[:, 2]})
    problem = Problem(tuned=tuned, settings=SolverSettings.from_config(cfg),
                      objective="mean_power", limits=tuple(limits), smoothing=5e-3)
    u = np.stack([t.to_internal(cells[:, j + 1]) for j, t in enumerate(tuned)], axis=1)
    args = (jax.tree.map(jnp.asarray, sps), table, jnp.ones(len(cells)), None, None)
    return problem, u, args


def test_gradients_match_finite_differences(table):
    """d mean_power / d u by forward mode against central differences of the same lane at
    six cells (the stiff corner included), with a step-size study; a failed lane (a
    frequency outside the table: NaN, status 2) leaves the other lanes' gradients as they
    are without it; and the same lanes split over threads (gyrowave.tuning.evaluate: calls of 8
    lanes on a thread each) give the same float64 numbers as one call."""
    import jax
    import jax.numpy as jnp

    from gyrowave.tuning import evaluate

    cells = [*GRAD_CELLS, (20.0, 1.0, 20000.0)]  # last: omega outside the table
    problem, u, args = _grad_setup(table, cells)
    _, aux = evaluate(problem, jnp.asarray(u), args)
    ad = np.asarray(aux["grad_objective_u"])
    p0 = np.asarray(aux["objective"])
    assert np.isnan(p0[-1]) and aux["status"][-1] != 0 and np.all(np.isnan(ad[-1]))
    assert np.all(np.isfinite(ad[:-1]))
    steps = [1e-2, 1e-3, 1e-4, 1e-5]
    err = np.zeros((len(steps), len(cells) - 1, 2))
    for si, h in enumerate(steps):
        for j in range(2):
            e = np.zeros_like(u)
            e[:, j] = h
            fp = np.asarray(evaluate(problem, jnp.asarray(u + e), args)[1]["objective"])
            fm = np.asarray(evaluate(problem, jnp.asarray(u - e), args)[1]["objective"])
            fd = (fp - fm) / (2 * h)
            err[si, :, j] = (np.abs(fd - ad[:, j]) / np.maximum(np.abs(ad[:, j]), 1e-3 * p0))[:-1]
    # the study: the truncation error falls with the step (O(h^2): 1e-2 -> 1e-3 by >= 30x
    # wherever it is above rounding), and at the best step AD and FD agree to 1e-6
    best = err.min(axis=0)
    assert np.all(best < 1e-6), err
    big = err[0] > 1e-7
    assert np.all(err[1][big] < err[0][big] / 30), err
    # the failed lane poisons nothing: the same cells with a valid last lane
    problem, u2, args2 = _grad_setup(table, [*GRAD_CELLS, GRAD_CELLS[0]])
    _, aux2 = evaluate(problem, jnp.asarray(u2), args2)
    np.testing.assert_allclose(np.asarray(aux2["grad_objective_u"])[:-1], ad[:-1], rtol=1e-13)
    np.testing.assert_allclose(np.asarray(aux2["objective"])[:-1], p0[:-1], rtol=1e-13)
    # twice the lanes: two calls of 8, on two threads where there are two CPUs
    twice = (jax.tree.map(lambda a: jnp.concatenate([a, a]), args2[0]), args2[1],
             jnp.concatenate([args2[2], args2[2]]), *args2[3:])
    # with x64 off globally, as for a user of gyrowave.tune (the suite turns it on):
    # enable_x64 is per thread, so the pool threads must enable it themselves
    u4 = jnp.asarray(np.concatenate([u2, u2]))  # float64, made while x64 is on
    jax.config.update("jax_enable_x64", False)
    try:
        _, aux3 = evaluate(problem, u4, twice)
    finally:
        jax.config.update("jax_enable_x64", True)
    assert aux3["grad_objective_u"].dtype == np.float64
    for half in (slice(None, len(u2)), slice(len(u2), None)):
        np.testing.assert_allclose(np.asarray(aux3["grad_objective_u"])[half],
                                   np.asarray(aux2["grad_objective_u"]), rtol=1e-13)


def test_smooth_limits_bound_the_sampled_extrema(table):
    """Every metric, both directions (`<=` and `>=`): the smooth extremum the augmented
    Lagrangian sees lies on the safe side of the sampled one (the metric as gyrowave
    simulate measures it), within `smoothing` of the limit's scale. So meeting the smooth
    limit meets the measured one, and a binding limit is met tightly. (A `>=` limit on a
    maximum, or `<=` on a minimum, once took the other extremum: precession_max >= VALUE
    constrained the minimum.) Two cells of the paper's regime, 40 s runs, one compile."""
    import jax
    import jax.numpy as jnp

    from gyrowave.tuning.lane import ARG_AXES

    values = {"peak_power": 10.0, "pitch_amplitude": 0.1, "precession_max": math.pi / 2 + 1,
              "precession_min": math.pi / 2 - 1}
    limits = [Limit(m, upper, v) for upper in (True, False) for m, v in values.items()]
    problem, u, args = _grad_setup(table, GRAD_CELLS[:2], limits)
    args = (*args[:3], jnp.zeros((len(u), len(limits))), 10.0)
    _, aux = jax.jit(jax.vmap(problem._evaluate, in_axes=(0, ARG_AXES)))(jnp.asarray(u), args)
    # the gimbal swings by far more than the smoothing: the wrong extremum would show
    swing = np.asarray(aux["limit_precession_max"] - aux["limit_precession_min"])
    assert np.all(swing > 10 * problem.smoothing)
    for k, lim in enumerate(limits):
        sampled = np.asarray(aux[f"limit_{lim.metric}"])
        # the smooth value from its relative violation (lim.violation inverted)
        g = np.asarray(aux["violation"])[:, k] * lim.scale
        smooth = lim.value + g if lim.upper else lim.value - g
        safe = (smooth - sampled) * (1 if lim.upper else -1)  # >= 0: on the safe side
        assert np.all(safe >= 0), (lim, smooth, sampled)
        assert np.all(safe <= problem.smoothing * lim.scale * (1 + 1e-9)), (lim, smooth, sampled)


CUBE_TOML = """
[simulation]
duration = 60.0
average_from = 30.0
ramp = 10.0
[sweep.axes]
"wave.omega" = [3.0, 4.76]
"pto.damping" = { start = 0.1, stop = 10.0, num = 5, spacing = "log" }
"flywheel.spin_rpm" = [5000.0, 15000.0, 25000.0, 35000.0]
"""
CUBE_BOUNDS = {"pto.damping": (0.1, 10.0), "flywheel.spin_rpm": (5000.0, 35000.0)}


@pytest.fixture(scope="module")
def small_cube(tmp_path_factory):
    """The paper's regime (0.1 m waves, sine law), 2 x 5 x 4 cells of 60 s."""
    from gyrowave.study.grid import load_sweep
    from gyrowave.study.sweeper import run_sweep

    d = tmp_path_factory.mktemp("cube")
    (d / "c.toml").write_text(CUBE_TOML)
    cfg, spec = load_sweep(d / "c.toml")
    run_sweep(cfg, spec, d / "c.h5", progress=False)
    return d / "c.h5", d / "c.toml"


def test_from_cube_refuses_contradictions(tmp_path):
    """A CONFIG or --set that contradicts the cube is refused naming the key; agreeing
    values and a value of a cube axis (a slice) pass the check."""
    from gyrowave.solvers.solve import SolverSettings
    from gyrowave.study import cube
    from gyrowave.study.grid import load_sweep

    (tmp_path / "c.toml").write_text(CUBE_TOML)
    cfg, spec = load_sweep(tmp_path / "c.toml")
    path = tmp_path / "empty.h5"
    cube.create(path, cfg, spec, SolverSettings.from_config(cfg), 1, "default", None)
    kw = dict(tune=CUBE_BOUNDS, source=path)
    with pytest.raises(ConfigError, match="wave.amplitude.*contradicts the cube"):
        tune(None, ["wave.amplitude=0.15"], **kw)
    with pytest.raises(ConfigError, match="simulation.duration.*contradicts"):
        tune(None, ["simulation.duration=200"], **kw)
    with pytest.raises(ConfigError, match="wave.omega.*not a value of the cube axis"):
        tune(None, ["wave.omega=4.0"], **kw)
    with pytest.raises(ConfigError, match="cube axis wave.omega is neither tuned"):
        tune(None, ["wave.amplitude=0.1"], **kw)  # agrees; but omega is left open
    with pytest.raises(ConfigError, match="per='pto.inertia': not an axis"):
        tune(None, per="pto.inertia", **kw)
    # agreeing: the cube's own file, its [sweep] section ignored; a slice of omega. Gets
    # past every check to the cells, which this empty cube has not computed.
    with pytest.raises(ConfigError, match="no computed cell"):
        tune(tmp_path / "c.toml", ["wave.omega=4.76"], **kw)


@pytest.mark.slow
def test_from_cube_beats_best_cell_confirmed_by_simulate(small_cube):
    from gyrowave.study import cube
    from gyrowave.study.run import simulate

    path, toml = small_cube
    c = cube.read(path)
    best_cell = np.nanmax(c["data"]["mean_power"][1])  # omega = 4.76 slice
    result = tune(toml, ["wave.omega=4.76"], tune=CUBE_BOUNDS, source=path)
    assert result.cube_best == best_cell
    assert result.mean_power >= best_cell
    run = simulate(result.config)
    assert run.summary["mean_power"] == pytest.approx(result.mean_power, rel=1e-12)
    assert result.converged, result.stop_reason


@pytest.mark.slow
def test_schedule_beats_every_best_cell(small_cube, tmp_path):
    import xarray as xr

    from gyrowave.cli import main

    path, _ = small_cube
    out = tmp_path / "s.h5"
    assert main(["tune", "--from", str(path), "--per", "wave.omega",
                 "--tune", "pto.damping=0.1:10", "--tune", "flywheel.spin_rpm=5000:35000",
                 "--out", str(out)]) == 0
    ds = xr.open_dataset(out, engine="h5netcdf")
    best = np.nanmax(np.where(xr.open_dataset(path, engine="h5netcdf")["status"] == 0,
                              xr.open_dataset(path, engine="h5netcdf")["mean_power"], np.nan),
                     axis=(1, 2))
    assert list(ds["mean_power"].dims) == ["wave.omega"]
    np.testing.assert_array_equal(ds["wave.omega"].values, [3.0, 4.76])
    assert np.all(ds["mean_power"].values >= best)
    np.testing.assert_array_equal(ds["cube_best"].values, best)
    assert np.all(ds["pto.damping"].values <= 10.0) and np.all(ds["pto.damping"] >= 0.1)


@pytest.mark.slow
def test_limits_binding_and_not(linear_free):
    """A binding peak_power limit is met at the result as gyrowave simulate measures it
    (to 1 %) with less power than the unlimited optimum; limits that do not bind, a `<=`
    and a `>=` one, leave the result where the unlimited tuner puts it."""
    from gyrowave.study.run import simulate

    free, _, _, _, cfg, unlimited = linear_free
    limit = 0.6 * unlimited["peak_power"]
    bound = tune(cfg, tune=LINEAR_BOUNDS, limits=[f"peak_power<={limit}"],
                 settings={"iterations": 60})
    assert bound.limits_met and bound.converged, bound.stop_reason
    run = simulate(bound.config).summary
    assert run["peak_power"] <= 1.01 * limit
    assert run["peak_power"] >= 0.95 * limit  # it binds: the optimum sits at the limit
    assert run["mean_power"] < 0.99 * unlimited["mean_power"]
    # the unlimited precession stays within 0.012 rad of upright (pi/2): an end stop 1.07
    # rad below it, and a pitch limit of 1 rad, are far away
    loose = tune(cfg, tune=LINEAR_BOUNDS, limits=["pitch_amplitude<=1.0", "precession_min>=0.5"],
                 settings={"iterations": 60})
    assert loose.limit_values["pitch_amplitude"] < 0.1
    assert loose.limit_values["precession_min"] > 1.5
    for key in LINEAR_BOUNDS:
        assert loose[key] == pytest.approx(free[key], rel=1e-6)


@pytest.mark.slow
def test_lower_limit_binds(linear_free):
    """A `>=` limit that binds: an end stop below upright, precession_min >= pi/2 - X, with
    X 60 % of the unlimited optimum's swing below upright. At the result the minimum that
    gyrowave simulate measures satisfies the stop and lies within 1 % of it (of X, the
    limit's scale: the smooth minimum sits below the sampled one by at most 2 %), and the
    power is below the unlimited optimum.

    Twice, one compile: at the fixture's interior optimum; and with a quarter of the spin
    inertia (the matching spin, 4 x 13 100 rpm, lies beyond the 40 000 rpm bound) and three
    times the wave, where both optima sit on the spin bound. A start stopped at a bound once
    sat out the multipliers' later rounds and ended 19 % of X past the stop."""
    from gyrowave.study.run import simulate

    free, _, _, _, cfg, unlimited = linear_free
    x = 0.6 * (math.pi / 2 - unlimited["precession_min"])
    stop = math.pi / 2 - x
    on_bound = cfg.replace(**{"flywheel.spin_inertia": 0.001, "wave.amplitude": 0.0003})
    for start, stop_reason in ((cfg, "converged"), (on_bound, "bound")):
        if start is on_bound:
            free = tune(start, tune=LINEAR_BOUNDS, settings={"iterations": 60})
            assert free.stop_reason == "bound" and free["flywheel.spin_rpm"] > 39990
            unlimited = simulate(free.config).summary
            assert math.pi / 2 - unlimited["precession_min"] > 1.5 * x  # the stop cuts in
        bound = tune(start, tune=LINEAR_BOUNDS, limits=[f"precession_min>={stop!r}"],
                     settings={"iterations": 60})
        # the reason describes the returned point: the final iterate's, or the best
        # feasible point seen before it (whose line then names the final iterate's reason)
        assert bound.limits_met and (bound.stop_reason == stop_reason or (
            bound.stop_reason.startswith("best feasible point seen")
            and f"final iterate: {stop_reason}" in bound.stop_reason)), bound.stop_reason
        run = simulate(bound.config).summary
        assert bound.limit_values["precession_min"] == run["precession_min"]
        assert stop <= run["precession_min"] <= stop + 0.01 * x
        assert run["mean_power"] < 0.99 * unlimited["mean_power"]


@pytest.mark.slow
def test_roughness_check_fires_on_a_rough_case():
    """Big waves (0.17 m, the largest the hull's submergence accepts) with no PTO spring
    and light damping: the gimbal tumbles, the mean power
    jumps under a change of 1e-5 in u (the paper's sensitive, nonlinear regime, its
    Fig. 8d). The tuner must say so instead of reporting an optimum.

    With a pitch limit it violates (the hull pitches 0.16 rad): the augmented Lagrangian
    runs more rounds, in which the stopped start takes no step. It must keep its values
    (they once came back as zeros, outside the bounds, with the limit "met")."""
    bounds = {"pto.damping": (0.05, 10.0), "flywheel.spin_rpm": (5000.0, 40000.0)}
    result = tune(None, ["simulation.duration=60", "simulation.average_from=30",
                         "simulation.ramp=10", "wave.amplitude=0.17", "pto.restoring_law='none'",
                         "pto.damping=0.06", "flywheel.spin_rpm=35000"],
                  tune=bounds, limits=["pitch_amplitude<=0.01"],
                  settings={"iterations": 2, "check_every": 1})
    assert not result.trustworthy
    assert result.stop_reason == "untrustworthy gradient"
    assert "noisy" in result.reason or "disagrees" in result.reason
    assert "UNTRUSTWORTHY" in result.summary_line()
    h, stopped = result.history, result.iterations  # the row where it stopped (0: start)
    assert h["objective"].shape[0] > stopped + 2  # rounds without a step followed
    for key, (lo, hi) in bounds.items():
        assert lo <= result[key] <= hi
        np.testing.assert_array_equal(h[key][stopped:, 0, 0], result[key])
    np.testing.assert_array_equal(h["objective"][stopped:, 0, 0], result.objective)
    assert result.objective > 0
    assert result.limit_values["pitch_amplitude"] > 0.1
    assert not result.limits_met and "LIMITS NOT MET" in result.summary_line()


@pytest.mark.slow
def test_adaptive_solver_gradient_forward_mode():
    """tsit5 through diffrax.ForwardMode: the tuner's gradient agrees with a central
    difference of gyrowave.simulate (an independent path: the plain batched solve)."""
    from gyrowave.study.run import simulate

    sets = ["simulation.duration=10", "simulation.average_from=5", "simulation.ramp=2",
            "simulation.solver='tsit5'", "simulation.rtol=1e-10", "simulation.atol=1e-12",
            "pto.damping=1.0", "flywheel.spin_rpm=20000"]
    r = tune(None, sets, tune={"pto.damping": (0.5, 2.0)}, settings={"iterations": 0})
    g = r.history["grad_pto.damping"][0, 0, 0]
    h = 1e-4
    fp, fm = (simulate(None, [*sets, f"pto.damping={1.0 + s}"]).summary["mean_power"]
              for s in (h, -h))
    assert g == pytest.approx((fp - fm) / (2 * h), rel=1e-5)


# ---------------------------------------------------------------- issue 16: limits, bounds,
# stated waves


def _cube_arrays(path, *keys):
    """cube datasets with failed cells (status not ok) as NaN, as numpy arrays."""
    from gyrowave.solvers.solve import STATUS_OK
    from gyrowave.study import cube

    c = cube.read(path)
    ok = c["data"]["status"] == STATUS_OK
    return c, [np.where(ok, np.asarray(c["data"][k], dtype=float), np.nan) for k in keys]


def test_limit_never_worse_than_the_best_feasible_cell(cube3):
    """Issue 16 point 3. A peak-power limit that the cube's best cell at 4.76 rad/s misses
    (half its peak) while other cells there meet it: the tuner, given few iterations, must
    still return at every frequency a point that meets the limit (as gyrowave simulate
    measures it) with at least the best feasible cell's power -- it used to start from the
    infeasible best cell and end on it, or on a bound, missing the limit. A key on a bound
    is reported exactly on it and named; each frequency's line says what the limit reads;
    the schedule figure draws the limit and the best *feasible* cell."""
    from conftest import TUNE_BOUNDS

    from gyrowave.plots.tuning import schedule
    from gyrowave.study.run import simulate
    from gyrowave.tuning import BOUND_MARGIN

    c, (mean, peak) = _cube_arrays(cube3, "mean_power", "peak_power")
    best = np.unravel_index(np.nanargmax(mean[1]), mean[1].shape)
    limit = float(0.5 * peak[1][best])
    feasible = np.where(peak <= limit * 1.01, mean, np.nan)  # "met to 1 %"
    assert np.all(np.isfinite(feasible).any(axis=(1, 2)))  # a feasible cell everywhere
    assert np.nanmax(feasible[1]) < mean[1][best]  # the best cell is not one
    result = tune(None, tune=TUNE_BOUNDS, source=cube3, per="wave.omega",
                  limits=[f"peak_power<={limit!r}"],
                  settings={"iterations": 3, "limit_rounds": 2})
    best_feasible = np.nanmax(feasible, axis=(1, 2))
    np.testing.assert_array_equal(result.cube_best, best_feasible)
    assert all(result.limits_met), result.lines()
    assert np.all(result.objective >= best_feasible), (result.objective, best_feasible)
    lines = result.lines()
    on_bound = 0
    for g, cfg in enumerate(result.configs):
        run = simulate(cfg).summary
        assert run["peak_power"] <= 1.01 * limit, (g, run["peak_power"], limit)
        assert run["mean_power"] == pytest.approx(result.mean_power[g], rel=1e-9)
        assert run["peak_power"] == pytest.approx(result.limit_values["peak_power"][g],
                                                  rel=1e-9)
        line = lines[1 + g]
        assert line.lstrip().startswith(f"wave.omega = {c['axes']['wave.omega'][g]:g} rad/s")
        assert f"peak_power {run['peak_power']:.4g} W (<= {limit!r} met" in line
        for t in result.tuned:
            x = float(result.values[t.key][g])
            assert t.lo <= x <= t.hi
            s = float(t.unit_coordinate(x))
            if s < BOUND_MARGIN or s > 1 - BOUND_MARGIN:  # reported on the bound, exactly
                bound = t.lo if s < 0.5 else t.hi
                assert x == bound, (t.key, x)
                side = "lower" if s < 0.5 else "upper"
                assert f"{t.key} {x:.5g} (at its {side} bound {bound:g})" in line
                on_bound += 1
            else:
                assert f"{t.key} {x:.5g}" in line
                assert f"{t.key} {x:.5g} (at its" not in line
    assert on_bound  # the unlimited frequency's spin sits on 40 000 rpm
    fig = schedule(result)
    power = fig.axes[len(result.tuned)]
    labels = {ln.get_label(): ln for ln in power.get_lines()}
    assert f"limit peak power <= {limit:.4g} W" in labels
    assert np.all(np.asarray(labels[f"limit peak power <= {limit:.4g} W"].get_ydata()) == limit)
    np.testing.assert_array_equal(labels["tuned peak power"].get_ydata(),
                                  result.limit_values["peak_power"])
    np.testing.assert_array_equal(labels["best feasible cube cell (mean power)"].get_ydata(),
                                  best_feasible)
    # a value that misses the limit is named, with what the limit read there
    import dataclasses

    over = 1.5 * limit
    missed = dataclasses.replace(result, limits_met=np.array([True, False]),
                                 limit_values={"peak_power": np.array([0.5 * limit, over])})
    assert (f"; limits missed at wave.omega = 4.76 (peak_power {over:.4g} W misses <= "
            f"{limit!r}) [LIMITS NOT MET]") in missed.summary_line()
    assert missed.lines()[2].endswith("[LIMIT NOT MET]")
    assert "[LIMIT NOT MET]" not in missed.lines()[1]


def test_bounds_map_exactly():
    """A key put on its bound (u = +-ON_BOUND_U) is the bound to the last bit, for log and
    linear keys alike: exp(log LOW + 1 (log HIGH - log LOW)) and LOW + (HIGH - LOW) miss
    HIGH by an ulp below it, where the clip did not catch them (40 000 rpm read 39 999.96
    where a start on the bound sat START_MARGIN inside it)."""
    from gyrowave.tuning import ON_BOUND_U, Tuned

    bounds = [(0.1, 10.0, True), (0.3, 7.0, True), (1e-3, 10.0, True), (0.7, 3.1, False),
              (5000.0, 40000.0, False), (0.1, 0.7, False)]
    for lo, hi, log in bounds:
        t = Tuned("pto.damping", "pto_damping", lo, hi, log)
        assert float(t.to_physical(ON_BOUND_U)) == hi, (lo, hi)
        assert float(t.to_physical(-ON_BOUND_U)) == lo, (lo, hi)
        assert t.describe_bound(hi) == f"at its upper bound {hi:g}"
        assert t.describe_bound(float(np.nextafter(hi, 0))) == ""


def test_schedule_over_stated_periods(tmp_path):
    """Issue 16 point 4. A cube swept over wave.period, with wave.height an axis of one value
    (fixed without --set), feeds a schedule --per wave.period: the model reads omega = 2 pi
    / T, each line and the record state the wave as given (T beside omega, H), every tuned
    power at least the cube's best cell at that period and equal to gyrowave simulate's at
    the result. A point tune from a slice says T and H beside omega in its summary line."""
    from conftest import SHORT_RUN, TUNE_BOUNDS

    import gyrowave
    from gyrowave.study.run import simulate
    from gyrowave.tuning.record import read

    path = tmp_path / "periods.h5"
    periods = [2.0, 1.32]
    gyrowave.sweep(axes={"wave.period": periods, "wave.height": [0.3],
                         "pto.damping": [0.3, 3.0], "flywheel.spin_rpm": [20000.0, 40000.0]},
                   out=path, overrides=SHORT_RUN, progress=False)
    _, (mean,) = _cube_arrays(path, "mean_power")
    best = np.nanmax(mean, axis=(1, 2, 3))
    result = tune(None, tune=TUNE_BOUNDS, source=path, per="wave.period",
                  settings={"iterations": 2, "starts": 1})
    assert result.per[0] == "wave.period"
    np.testing.assert_array_equal(result.per[1], periods)
    lines = result.lines()
    for g, period in enumerate(periods):
        w = result.configs[g].wave
        assert (w.period, w.height) == (period, 0.3)
        assert w.omega == 2 * math.pi / period and w.amplitude == 0.15
        assert lines[1 + g].lstrip().startswith(
            f"wave.period = {period:g} s (omega {2 * math.pi / period:.4g} rad/s, H = 0.3 m): ")
        assert result.mean_power[g] >= best[g]
        assert simulate(result.configs[g]).summary["mean_power"] == pytest.approx(
            result.mean_power[g], rel=1e-9)
    result.to_hdf5(tmp_path / "s.h5")
    rec = read(tmp_path / "s.h5")
    np.testing.assert_array_equal(rec["data"]["wave.period"], periods)
    with h5py.File(tmp_path / "s.h5") as f:
        assert f["wave.period"].attrs["units"] == "s"
        assert list(f["mean_power"].dims[0].keys()) == ["wave.period"]
    point = tune(None, ["wave.period=2"], tune=TUNE_BOUNDS, source=path,
                 settings={"iterations": 1, "starts": 1})
    assert f" at omega {math.pi:.4g} rad/s (T = 2 s), H = 0.3 m: " in point.summary_line()


@pytest.mark.slow
def test_limit_result_near_a_bound_is_on_it_and_its_reason_is_its_own(tmp_path, capsys):
    """Issue 16 review of point 3, the reviewer's case: 3 omega x B_g [0.3, 1, 3, 10] x 2
    spins at H = 0.3 m, peak_power <= 10. At 4.76 rad/s the best feasible iterate sat
    1.5e-6 below the damping bound of 10 (its power 1.3e-6 higher there than on it): it
    was printed "pto.damping 10" yet held 9.999985, not named, and the summary's "on a
    bound" stayed empty; the stop reason was the final iterate's ("bound") though the
    result was an earlier point. Every key within BOUND_MARGIN of a bound must now be on
    it exactly and named in the line and the summary; a result that is the best feasible
    point seen says so (and what the final iterate was), "bound" only where a key is."""
    import gyrowave
    from gyrowave.report import summary
    from gyrowave.study.run import simulate
    from gyrowave.tuning import BOUND_MARGIN

    path = tmp_path / "cube.h5"
    gyrowave.sweep(axes={"wave.omega": [3.5, 4.19, 4.76], "pto.damping": [0.3, 1, 3, 10],
                         "flywheel.spin_rpm": [20000, 40000]},
                   overrides={"wave.height": 0.3}, out=path, progress=False)
    result = tune(None, tune={"pto.damping": (0.1, 10.0), "flywheel.spin_rpm": (5000, 40000)},
                  source=path, per="wave.omega", limits=["peak_power<=10"], progress=False)
    lines = result.lines()
    table = summary(result)
    named = table.column("on a bound")
    seen = 0
    on = 0
    for g in range(3):
        keys_on = []
        for t in result.tuned:
            x = float(result.values[t.key][g])
            s = float(t.unit_coordinate(x))
            if s < BOUND_MARGIN or s > 1 - BOUND_MARGIN:
                b, side = (t.lo, "lower") if s < 0.5 else (t.hi, "upper")
                if x != b:  # left inside only where the bound is worse, as simulate says
                    there = simulate(result.configs[g].replace(**{t.key: b})).summary
                    assert (there["mean_power"] < (1 - 1e-5) * result.mean_power[g]
                            or there["peak_power"] > 10.1), (g, t.key, x)
                    assert f"{t.key} {b:g} " not in lines[1 + g]  # not printed as b
                    assert f"{t.key} at its" not in named[g]
                    continue
                assert f"{t.key} {b:g} (at its {side} bound {b:g})" in lines[1 + g]
                assert f"{t.key} at its {side} bound {b:g}" in named[g]
                keys_on.append(t.key)
        on += len(keys_on)
        reason = result.stop_reason[g]
        if result.best_seen[g] >= 0:
            seen += 1
            assert reason.startswith(f"best feasible point seen, iteration "
                                     f"{int(result.best_seen[g])} (final iterate: ")
            assert int(result.best_seen[g]) <= int(result.iterations[g])
        if reason == "bound":
            assert keys_on, (g, lines[1 + g])
        assert reason in lines[1 + g]
    # the case happens: best-seen results, and a key on a bound (one since the spline table
    # and whole-period windows, two before)
    assert seen and on >= 1
    # the 4.76 rad/s damping sat 1.5e-6 below 10 (measured): it is now on it
    assert result.values["pto.damping"][2] == 10.0


def test_iterations_count_the_setting_and_values_print_exactly():
    """Issue 16 review, point 5. tune.iterations = 3 is three value + gradient solves after
    the start: the progress hook's count reaches 3 (the bar's total), the result says
    "after 3 iterations" (it said 4, and 11 for 10: the pass that steps from the start's
    own evaluation was counted), the history holds the start and those 3. A tuned value
    prints in the bounds' style: 100000, not 1e+05; one within a digit of a bound that it
    is not exactly is not printed as the bound."""
    import dataclasses

    from conftest import SHORT_RUN

    from gyrowave.tuning import Tuned, value_text

    seen = []
    result = tune(None, SHORT_RUN, tune={"pto.damping": (0.1, 10.0)},
                  settings={"iterations": 3, "check_every": 0},
                  progress=lambda it, active, aux: seen.append(it))
    assert result.stop_reason == "iteration limit", result.summary_line()
    assert result.iterations == 3 and max(seen) == 3
    assert " after 3 iterations, " in result.summary_line()
    assert result.history["objective"].shape[0] == 4  # the start, then 3
    spin = Tuned("flywheel.spin_rpm", "spin_rpm", 5000.0, 100000.0, False)
    on = dataclasses.replace(result, tuned=(spin,), values={spin.key: 100000.0})
    assert on.values_text() == "flywheel.spin_rpm 100000 (at its upper bound 100000)"
    damping = Tuned("pto.damping", "pto_damping", 0.1, 10.0, True)
    assert value_text(9.99998503, damping) == "9.99999"
    assert value_text(10.0, damping) == "10" and value_text(5.73358548, damping) == "5.7336"
    assert value_text(36725.449, spin) == "36725" and value_text(1.234e-5) == "0.00001234"
