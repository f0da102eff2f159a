"""Irregular seas in the solve (issue 18, docs/theory.md section 11): the [wave] spectrum keys,
the excitation looked up on exprk4's stage grid, the window of whole repeat periods, seeds and
chunks, the trough check, and the linear-regime superposition."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gyrowave import edge, sea
from gyrowave.config import ConfigError, all_keys, load_config
from gyrowave.hydro.table import load_table
from gyrowave.physics.model import (
    resolve,
    sea_omega,
    wave_moment,
    with_samples,
)
from gyrowave.physics.steady import linear_steady_amplitudes
from gyrowave.solvers.batch import broadcast_params, solve_batch
from gyrowave.solvers.solve import SEA_METRICS, sea_window
from gyrowave.solvers.status import STATUS_OUTSIDE_MODEL
from gyrowave.waves import records

jax.config.update("jax_enable_x64", True)

# a short sea: 40 components on 0.2..8 rad/s (T_r = 2 pi 40 / 7.8 = 32.2 s -> 32.2 s), a
# window of two repeat periods after 20 s
# An irregular sea needs the radiation with memory (simulation.radiation = 'state-space',
# helper w18m's key): stated wherever this tree has the key (until both halves of issue 18
# are merged, the constant model carries the sea here)
RADIATION = (["simulation.radiation=state-space"] if "simulation.radiation" in all_keys()
             else [])
SEA = ["wave.spectrum=jonswap", "wave.significant_height=0.05", "wave.peak_period=2.5",
       "wave.gamma=3.3", "wave.components=40", "simulation.duration=90",
       "simulation.average_from=20", "simulation.ramp=10", *RADIATION]


def _cfg(*more):
    return load_config(None, [*SEA, *more])


@pytest.fixture(scope="module")
def table():
    return load_table(_cfg())  # with the radiation state-space fit the sea's model needs


def test_repeat_period_is_whole_even_output_steps_and_the_window_whole_periods():
    cfg = _cfg()
    sp = edge.system_params(cfg)
    t_r, k_first, k_last = sp.sea_grid
    steps = t_r / cfg.simulation.dt
    assert steps == pytest.approx(round(steps), abs=1e-9) and round(steps) % 2 == 0
    assert t_r == pytest.approx(2 * np.pi * 40 / 7.8, abs=cfg.simulation.dt)
    assert k_first * 2 * np.pi / t_r >= 0.2 and k_last * 2 * np.pi / t_r <= 8.0
    settings = edge.solver_settings(cfg)
    mp = resolve(sp, load_table(cfg))
    t_w, t_m, m = sea_window(mp, settings)
    assert m == 2 and t_w >= cfg.simulation.average_from
    assert cfg.simulation.duration - t_w == pytest.approx(m * t_r)
    assert t_m - t_w == pytest.approx(t_r)
    assert (t_w / cfg.simulation.dt) == pytest.approx(round(t_w / cfg.simulation.dt), abs=1e-9)


def test_lookup_equals_the_direct_sum_at_the_stage_times(table):
    cfg = _cfg()
    mp = resolve(edge.system_params(cfg), table)
    h = cfg.simulation.dt / 3
    looked = with_samples(mp, h / 2)
    # stage times t + c h, c in {0, 1/2, 1}, across the first and a later repeat period
    j = np.concatenate([np.arange(0, 50), np.arange(4000, 4100), [5399, 5400, 5401]])
    t = jnp.asarray(j * h / 2)
    direct = jax.vmap(lambda x: wave_moment(x, mp))(t)
    lookup = jax.vmap(lambda x: wave_moment(x, looked))(t)
    scale = float(jnp.max(jnp.abs(direct)))
    assert scale > 0
    assert float(jnp.max(jnp.abs(lookup - direct))) < 1e-12 * scale


def test_seeds_reproduce_exactly_and_differ(table):
    a = resolve(edge.system_params(_cfg("wave.seed=7")), table)
    b = resolve(edge.system_params(_cfg("wave.seed=7")), table)
    c = resolve(edge.system_params(_cfg("wave.seed=8")), table)
    assert np.array_equal(a.sea_wave_phase, b.sea_wave_phase)
    assert not np.any(np.asarray(a.sea_wave_phase) == np.asarray(c.sea_wave_phase))
    assert np.array_equal(a.sea_wave_amplitude, c.sea_wave_amplitude)
    # the phases are the records module's of (seed, cell 0, k)
    grid = records.FrequencyGrid(*edge.system_params(_cfg()).sea_grid)
    assert np.array_equal(a.sea_wave_phase, records.phases(7, 0, grid.k))


@pytest.fixture(scope="module")
def batch(table):
    cfg = _cfg()
    prepared = edge.prepare(cfg, table)
    cells = broadcast_params(prepared.params, {
        "significant_height": np.array([0.02, 0.04] * 4 + [0.03] * 8),
        "seed": np.repeat(np.arange(4.0), 4)}, n=16)
    return cells, prepared.settings


def test_chunking_does_not_change_a_cell(table, batch):
    cells, settings = batch
    whole = solve_batch(cells, table, settings)
    parts = solve_batch(cells, table, settings, lanes_per_call=8)
    for k in ("mean_power", "hm0_record", "deepest_trough", "status"):
        assert np.array_equal(whole[k], parts[k]), k
    assert np.all(whole["status"] == 0)
    assert np.all(np.isfinite(np.stack([whole[k] for k in SEA_METRICS])))
    # the record's Hm0 beside the target, and the flux's Hs^2 law
    assert np.all(np.abs(whole["hm0_record"] / whole["hm0_target"] - 1) < 0.02)
    ratio = whole["energy_flux"][1] / whole["energy_flux"][0]
    assert ratio == pytest.approx(4.0, rel=1e-12)


def test_regular_wave_has_nan_sea_metrics(table):
    cfg = load_config(None, ["simulation.duration=20", "simulation.average_from=10",
                              "simulation.ramp=5"])
    prepared = edge.prepare(cfg, table)
    out = solve_batch(broadcast_params(prepared.params, {}, n=1), table, prepared.settings)
    assert out["status"][0] == 0
    assert all(np.isnan(out[k][0]) for k in SEA_METRICS)


def test_linear_superposition_over_the_repeat_period(table):
    """Small waves, linear restoring: the mean power over whole repeat periods equals the sum
    over components of the linear steady power at each component's amplitude (cross terms
    vanish over T_r); the constant-coefficient model here (A55, B55 at wave.omega)."""
    cfg = _cfg("pto.restoring_law=linear", "wave.significant_height=0.01",
               "simulation.duration=200", "simulation.average_from=100",
               "simulation.ramp=20", "pto.damping=1.0")
    prepared = edge.prepare(cfg, table)
    out = solve_batch(broadcast_params(prepared.params, {}, n=1), table, prepared.settings)
    mp = resolve(prepared.params, table)
    w = jnp.asarray(sea_omega(mp))
    one = dataclasses.replace(mp, omega=w, excitation=mp.sea_amplitude, phase=0.0 * w,
                              sea=False)
    _, x = linear_steady_amplitudes(one)
    expected = float(jnp.sum(0.5 * mp.pto_damping * w**2 * jnp.abs(x) ** 2))
    assert out["status"][0] == 0
    assert out["mean_power"][0] == pytest.approx(expected, rel=2e-3)


def test_trough_marks_a_run_and_sweep_cells(table, batch):
    # one run is prepared (not refused): the solve marks it as it marks a sweep's cells
    # (the single run's file and line: tests/test_edge.py)
    edge.prepare(_cfg("wave.significant_height=0.3"), table)
    cells, settings = batch  # the same compiled 16 lanes, two of them too high a sea
    hs = np.asarray(cells.significant_height).copy()
    hs[[3, 9]] = 0.3
    out = solve_batch(dataclasses.replace(cells, significant_height=hs), table, settings)
    clearance = 0.3 - 0.243 / 2
    marked = out["deepest_trough"] >= clearance
    # lane 3 is that run's sea (seed 0); lane 9's record (seed 2) happens to clear
    assert marked[3] and not np.any(marked[hs < 0.3])
    assert np.all(out["status"][marked] == STATUS_OUTSIDE_MODEL)
    assert np.all(out["status"][~marked] == 0)
    # that lane as a run: its line and file say why (the trough and the clearance)
    from gyrowave.study.run import RunResult

    cfg = _cfg("wave.significant_height=0.3")
    r = RunResult(cfg, {}, {k: float(v[3]) for k, v in out.items() if np.ndim(v) == 1},
                  settings)
    reason = (f"deepest trough {out['deepest_trough'][3]:.4g} m below the mean surface >= "
              f"the hull top's depth hydro.submergence - auv.diameter/2 = {clearance:.4g} m")
    assert r.outside_reason().startswith(reason)
    assert f"OUTSIDE THE MODEL ({reason}" in r.summary_line()
    attrs = r.attributes()
    assert attrs["outside_reason"] == r.outside_reason()
    assert attrs["hull_clearance"] == pytest.approx(clearance, rel=1e-15)


@pytest.mark.parametrize("more, match", [
    (["wave.significant_height=0.1"], "read only for an irregular sea"),
    ([*SEA, "wave.omega=3"], "regular-wave key"),
    ([*SEA, "wave.energy_period=2"], "both given"),
    ([*SEA[:1], *RADIATION, "wave.significant_height=0.1", "wave.peak_period=2"],
     "needs wave.gamma"),
    pytest.param(SEA[:-1], "needs simulation.radiation = 'state-space'", marks=pytest.mark.skipif(
        not RADIATION, reason="simulation.radiation not in this tree")),
    ([*SEA, "wave.components=200"], "cannot hold the statistics window"),
    ([*SEA, "simulation.ramp=30"], "simulation.ramp"),
    ([*SEA, "wave.seed=1.5"], "integer"),
])
def test_config_refuses_contradictions(more, match):
    with pytest.raises(ConfigError, match=match):
        load_config(None, more)


def test_energy_period_replaces_peak_period_in_a_later_layer(table):
    cfg = load_config(None, [*SEA[:4], *SEA[4:]]).replace(**{"wave.energy_period": 2.2})
    assert cfg.wave.peak_period is None and cfg.wave.energy_period == 2.2
    sp = edge.system_params(cfg)
    assert sp.sea_period == "energy"
    assert sea.is_irregular(cfg.wave)


def test_sweep_axes_of_the_sea():
    from gyrowave.study.grid import sweep_spec

    cfg = _cfg()
    spec = sweep_spec({"axes": {"wave.significant_height": [0.02, 0.04],
                                "wave.peak_period": [2.0, 3.0], "wave.seed": [0, 1, 2]}}, cfg)
    assert spec.shape == (2, 2, 3)
    assert set(spec.cell_fields(np.arange(12))) == {"significant_height", "peak_period", "seed"}
    with pytest.raises(ConfigError, match="whole numbers"):
        sweep_spec({"axes": {"wave.seed": [0, 1.5, 2]}}, cfg)
    with pytest.raises(ConfigError, match="both given"):
        sweep_spec({"axes": {"wave.peak_period": [2.0], "wave.energy_period": [2.0]}}, cfg)
    with pytest.raises(ConfigError, match="read only for an irregular sea"):
        sweep_spec({"axes": {"wave.significant_height": [0.1]}}, load_config())
    # a Te axis makes the sea read Te (converted per cell inside the solve)
    assert edge.system_params(cfg, ("wave.energy_period",)).sea_period == "energy"


def test_file_spectrum_gives_the_named_spectrum_on_its_rows(table, tmp_path):
    sp = edge.system_params(_cfg())
    grid = records.FrequencyGrid(*sp.sea_grid)
    from gyrowave.waves import spectra

    s = np.asarray(spectra.jonswap(jnp.asarray(grid.omega), 0.05, 2.5, 3.3))
    path = tmp_path / "S.csv"
    path.write_text("omega [rad/s],S [m^2 s/rad]\n" + "".join(
        f"{float(w)!r},{float(v)!r}\n" for w, v in zip(grid.omega, s)))
    more = [k for k in SEA if not k.startswith(("wave.spectrum", "wave.significant",
                                                "wave.peak", "wave.gamma"))]
    cfg = load_config(None, ["wave.spectrum=file", f"wave.spectrum_file={str(path)!r}", *more])
    f = resolve(edge.system_params(cfg), table)
    named = resolve(sp, table)
    np.testing.assert_allclose(f.sea_wave_amplitude, named.sea_wave_amplitude, rtol=1e-12)
    assert np.array_equal(f.sea_wave_phase, named.sea_wave_phase)
    # its Hm0 target: 4 sqrt(m0) of the rows (trapezoidal)
    assert float(f.sea_target_height) == pytest.approx(4 * np.sqrt(np.trapezoid(s, grid.omega)))


@pytest.mark.slow
def test_exprk4_lookup_against_tsit5_direct_sum(table):
    """The same sea through exprk4 (M looked up on its stage grid) and Tsit5 at rtol 1e-8
    (M summed directly at every stage): mean power within exprk4's step error."""
    out = {}
    for solver in ("exprk4", "tsit5"):
        cfg = _cfg(f"simulation.solver={solver}")
        p = edge.prepare(cfg, table)
        out[solver] = solve_batch(broadcast_params(p.params, {}, n=1), table, p.settings)
    assert out["tsit5"]["status"][0] == 0 and out["exprk4"]["status"][0] == 0
    # measured 4.2e-5 (docs/theory.md section 11.1)
    assert out["exprk4"]["mean_power"][0] == pytest.approx(out["tsit5"]["mean_power"][0],
                                                          rel=2e-4)
