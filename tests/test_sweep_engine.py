"""The sweep engine's guarantees (issue 10): resume integrity, interruption, bounded memory,
cell counts, timings, bad [sweep] sections, write order, bit-equality at any chunk size,
CPU affinity, and the cube's own attributes.

Every sweep here uses test_sweep's short settings and at most 8 cells a chunk, so they all
share one compiled solve (8-lane calls).
"""

import json
import os
import signal
import subprocess
import sys
import time
import tracemalloc

import h5py
import numpy as np
import pytest
import xarray as xr
from conftest import SHORT_SWEEP, SWEEP_CONFIG

import gyrowave
from gyrowave.cli import main
from gyrowave.config import ConfigError, config_from_toml, load_config
from gyrowave.edge import system_params
from gyrowave.hydro.table import default_table, write_csv
from gyrowave.solvers.solve import METRICS, STATUS_OK
from gyrowave.study import cube, executors
from gyrowave.study import plan as plan_module
from gyrowave.study import sweeper as sweep
from gyrowave.study.cube import CHUNK_DONE, NOT_COMPUTED
from gyrowave.study.grid import MAX_CELLS, load_sweep, sweep_spec
from gyrowave.study.plan import bytes_per_sample
from gyrowave.study.sweeper import plan_sweep, run_sweep, summarize, summary_line

SHORT = SHORT_SWEEP
CONFIG = SWEEP_CONFIG


# 120 one-cell chunks: long enough to interrupt after the first commit
LONG = ('[sweep]\nchunk_size = 1\n[sweep.axes]\n"wave.omega" = { start = 1.0, stop = 5.7, '
        'num = 60 }\n"pto.damping" = [0.3, 10.0]\n')


@pytest.fixture(scope="module")
def config_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("engine") / "sweep.toml"
    p.write_text(CONFIG)
    return p


@pytest.fixture(scope="module")
def small_cube(config_file, tmp_path_factory):
    cfg, spec = load_sweep(config_file, SHORT)
    out = tmp_path_factory.mktemp("engine_cube") / "cube.h5"
    summary = run_sweep(cfg, spec, out, progress=False)
    return out, cfg, spec, summary


def _same_cube(a_path, b_path):
    with h5py.File(a_path, "r") as a, h5py.File(b_path, "r") as b:
        for name in (*METRICS, "status", "num_steps"):
            np.testing.assert_array_equal(a[name][()], b[name][()], err_msg=name)


# --- 1. resume integrity ------------------------------------------------------------------

def test_resume_with_another_table_of_the_same_path_is_refused(tmp_path, config_file):
    """The cells depend on the table's content: rescaling it under the same file name must
    block the resume (the path alone matched before)."""
    t = default_table()
    src = tmp_path / "t.csv"
    write_csv(t, src)
    cfg, spec = load_sweep(config_file, [*SHORT, f"hydro.source='{src}'"])
    out = tmp_path / "c.h5"
    cube.create(out, cfg, spec, plan_sweep(cfg, spec).settings, 3, "t.csv", None,
                plan_sweep(cfg, spec).provenance())
    rescaled = type(t)(t.omega, 1.5 * t.added_mass, t.radiation_damping,
                       2.0 * t.excitation_amplitude, t.excitation_phase, source=t.source)
    write_csv(rescaled, src)
    with pytest.raises(ConfigError, match=r"hydrodynamic table content \(SHA-256\)"):
        run_sweep(cfg, spec, out, resume=True, progress=False)


def test_resume_with_another_version_or_chunking_is_refused(small_cube, monkeypatch):
    out, cfg, spec, _ = small_cube
    monkeypatch.setattr(cube, "__version__", "99.0")
    with pytest.raises(ConfigError, match=r"gyrowave_version: '.*' in the file, '99.0' now"):
        cube.check_resumable(out, cfg, spec, plan_sweep(cfg, spec).provenance())
    monkeypatch.undo()
    prov = dict(plan_sweep(cfg, spec).provenance(), order_sha256="0" * 64)
    with pytest.raises(ConfigError, match="order_sha256"):
        cube.check_resumable(out, cfg, spec, prov)
    prov = dict(plan_sweep(cfg, spec).provenance(), chunk_size=3)
    with pytest.raises(ConfigError, match="chunk_size: 2 in the file, 3 now"):
        cube.check_resumable(out, cfg, spec, prov)


def test_informational_keys_and_swept_keys_are_outside_the_resume_check(small_cube,
                                                                        monkeypatch):
    out, cfg, spec, _ = small_cube
    # the base value of a swept key does not apply: changing it does not block a resume
    cube.check_resumable(out, cfg.replace(**{"wave.omega": 1.5}), spec)
    other = cfg.replace(**{"wave.amplitude": 0.15})
    with pytest.raises(ConfigError, match=r"wave.amplitude: 0.1 in the file, 0.15 now"):
        cube.check_resumable(out, other, spec)
    real = cube.key_info

    def info(key):  # the config metadata flag the edge of the config sets
        d = dict(real(key))
        if key == "wave.amplitude":
            d["informational"] = True
        return d

    monkeypatch.setattr(cube, "key_info", info)
    assert "wave.amplitude" in cube.not_compared_keys(spec)
    cube.check_resumable(out, other, spec)  # flagged informational: not compared


def test_cells_not_computed_are_counted_and_fail_the_exit_status(small_cube, config_file,
                                                                 tmp_path, capsys):
    out, cfg, spec, _ = small_cube
    copy = tmp_path / "holes.h5"
    copy.write_bytes(out.read_bytes())
    with h5py.File(copy, "r+") as f:  # a cube whose flags claim more than its cells hold
        f["status"][0, 1] = NOT_COMPUTED
    s = summarize(copy)
    assert s["not_computed"] == 1 and s["ok"] == 5
    assert "1 NOT COMPUTED" in summary_line(s, copy)
    args = ["sweep", str(config_file), "--quiet", "--out", str(copy), "--resume"]
    for o in SHORT:
        args += ["--set", o]
    assert main(args) == 1
    assert "NOT COMPUTED" in capsys.readouterr().out


# --- 2. interruption --------------------------------------------------------------------

def _wait_for_a_committed_chunk(proc, out, timeout=300.0):
    """Poll the cube a running sweep subprocess writes until one chunk is flagged done (or
    the process ends, or ``timeout`` [s] passes); returns the number flagged then."""
    done, deadline = 0, time.time() + timeout
    while time.time() < deadline and proc.poll() is None and done < 1:
        try:
            with cube.open_h5(out) as f:  # SWMR read while the sweep writes
                done = int(f[CHUNK_DONE][()].sum())
        except (OSError, KeyError, ConfigError):
            pass
        time.sleep(0.01)
    return done


def test_sigint_stops_promptly_says_how_to_resume_and_resume_completes(tmp_path):
    """SIGINT after the first committed chunk: exit 130 well before the rest would have
    run, one line naming --resume, no traceback; --resume completes every cell."""
    p = tmp_path / "long.toml"
    p.write_text(LONG)
    out = tmp_path / "long.h5"
    env = dict(os.environ, GYROWAVE_CACHE_DIR="off", HDF5_USE_FILE_LOCKING="FALSE")
    cmd = [sys.executable, "-m", "gyrowave.cli", "sweep", str(p), "--quiet", "--out", str(out)]
    for s in SHORT:
        cmd += ["--set", s]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    _wait_for_a_committed_chunk(proc, out)
    # while it runs: the committed cells read; a second writer is refused (issue 16.11)
    live = gyrowave.open_cube(out)
    ok = live.status.values == STATUS_OK
    assert ok.any() and np.isfinite(live.mean_power.values[ok]).all()
    assert np.isnan(live.mean_power.values[live.status.values == NOT_COMPUTED]).all()
    with pytest.raises(ConfigError, match="is in use by another process"):
        run_sweep(*load_sweep(p, SHORT), out, resume=True, progress=False)
    t_int = time.time()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    stop_s = time.time() - t_int
    err = err.decode()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "--resume" in err and "interrupted" in err
    with h5py.File(out, "r") as f:
        flags = f[CHUNK_DONE][()]
        a = dict(f.attrs)
    assert 1 <= flags.sum() < 120, flags.sum()
    # recorded on the interrupt; a fresh process compiled once, within its wall time
    # (nested jax.monitoring compile events once summed to more than the wall time)
    assert 0 < a["time_compile_s"] <= a["time_wall_s"]
    assert a["cells_computed"] == flags.sum() and a["runs"] == 1
    # in flight: at most 2 x 2 threads chunks of 8 lanes; far less than the rest of the run
    assert stop_s < 30, stop_s
    cfg, spec = load_sweep(p, SHORT)
    summary = run_sweep(cfg, spec, out, resume=True, progress=False)
    assert summary["ok"] == 120 and summary["not_computed"] == 0
    assert summary["computed"] == 120 - int(flags.sum())
    with h5py.File(out, "r") as f:
        assert f[CHUNK_DONE][()].all()
        assert f.attrs["runs"] == 2
        i, j = 7, 1
        point = {"wave.omega": f["wave.omega"][i], "pto.damping": f["pto.damping"][j]}
        got = f["mean_power"][i, j]
    assert got == gyrowave.simulate(cfg, point).summary["mean_power"]


def test_an_error_in_a_chunk_stops_the_sweep_and_keeps_what_was_committed(small_cube,
                                                                         tmp_path,
                                                                         monkeypatch):
    out, cfg, spec, _ = small_cube
    calls = []
    real = executors.compute_chunk

    def failing(*a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise RuntimeError("boom")
        return real(*a, **k)

    monkeypatch.setattr(executors, "compute_chunk", failing)
    bad = tmp_path / "err.h5"
    with pytest.raises(RuntimeError, match="boom") as err:
        run_sweep(cfg, spec, bad, workers=1, progress=False)
    assert any("--resume" in n for n in err.value.__notes__)
    assert len(calls) == 2  # stopped at the error: the third chunk never started
    monkeypatch.undo()
    s = run_sweep(cfg, spec, bad, resume=True, progress=False)
    assert s["computed"] == 4  # the chunk that failed and the one never started
    _same_cube(bad, out)


# --- 3/5/6/13. memory and size ---------------------------------------------------------

def _big_spec(cfg, n_rpm):
    return sweep_spec({"axes": {
        "wave.omega": {"start": 1.0, "stop": 5.0, "num": 100},
        "pto.damping": {"start": 0.1, "stop": 10.0, "num": 100},
        "flywheel.spin_rpm": {"start": 5000.0, "stop": 40000.0, "num": n_rpm}}}, cfg)


def test_planning_and_creating_a_1e7_cell_grid_takes_bounded_memory(tmp_path):
    """The old plan held a dozen float64 arrays over the cells (10^7 cells: 948 MiB) and
    create filled every dataset in memory; now both work one block at a time."""
    cfg = load_config(None, SHORT)
    spec = _big_spec(cfg, 1000)
    assert spec.n_cells == 10**7
    tracemalloc.start()
    plan = plan_sweep(cfg, spec)
    cube.create(tmp_path / "big.h5", cfg, spec, plan.settings, plan.n_chunks, "default",
                None, plan.provenance())
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    # one block of 2^18 cells: ~20 arrays of 2 MiB; an array over every cell is 76 MiB
    assert peak < 64 * 2**20, peak / 2**20
    assert plan.chunk_size == 1024 and plan.n_chunks == 9766
    # chunked with a fill value: nothing written, nothing allocated yet
    assert (tmp_path / "big.h5").stat().st_size < 2**20
    with h5py.File(tmp_path / "big.h5", "r") as f:
        assert f["status"][5, 7, 999] == NOT_COMPUTED and np.isnan(f["mean_power"][99, 0, 3])
        assert f["mean_power"].chunks is not None


@pytest.mark.slow
def test_a_1e8_cell_sweep_starts_in_bounded_memory(tmp_path):
    """Plan, create and compute the first chunk of a 10^8-cell grid, then stop: the
    client's memory stays far below one array over the grid (763 MiB)."""
    cfg = load_config(None, SHORT)
    spec = _big_spec(cfg, 10000)
    # the chunk's program compiled first, untraced, from a 10^5-cell grid over the same ranges
    # (the same step and lanes: one program). Compiling it under tracemalloc, which traces
    # every allocation of JAX's tracing and lowering, took 968 s of CI (load average ~12);
    # what is measured here is the client's data path, not the compiler's.
    small = plan_sweep(cfg, _big_spec(cfg, 10))
    plan_module.compute_chunk(small.base, small.table, small.settings, small.lanes(0))
    tracemalloc.start()
    plan = plan_sweep(cfg, spec)
    assert (plan.settings, plan.chunk_size) == (small.settings, small.chunk_size)
    out = tmp_path / "huge.h5"
    cube.create(out, cfg, spec, plan.settings, plan.n_chunks, "default", None,
                plan.provenance())
    result = plan_module.compute_chunk(plan.base, plan.table, plan.settings, plan.lanes(0))
    with cube.CubeWriter(out, spec) as w:
        cells = plan.cells(0)
        w.commit(0, cells, {k: result[k][:len(cells)] for k in (*METRICS, *cube.INT_OUTPUTS)})
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 128 * 2**20, peak / 2**20
    s = summarize(out)
    assert s["ok"] == plan.chunk_size and s["not_computed"] == 10**8 - plan.chunk_size


def test_cell_counts_do_not_overflow_and_oversized_grids_are_refused(tmp_path):
    keys = ["wave.omega", "pto.damping", "flywheel.spin_rpm", "wave.amplitude",
            "pto.restoring_coefficient", "pto.inertia"]
    cfg = load_config(None, SHORT)
    section = {"axes": {k: {"start": 1.0, "stop": 2.0, "num": 1000} for k in keys[:5]}}
    section["axes"]["wave.omega"] = {"start": 1.0, "stop": 5.0, "num": 1000}
    # amplitudes inside the hull clearance (the edge refuses a trough that uncovers the hull)
    section["axes"]["wave.amplitude"] = {"start": 0.01, "stop": 0.1, "num": 1000}
    with pytest.raises(ConfigError, match=r"1\.000e\+15 cells \(1000 \(wave.omega\) x"):
        sweep_spec(section, cfg)
    # 10^10 cells: within the index range, beyond any disk: one line before any planning
    section = {"axes": {k: {"start": 1.0, "stop": 2.0, "num": 100} for k in keys[1:5]}}
    section["axes"]["wave.omega"] = {"start": 1.0, "stop": 5.0, "num": 100}
    section["axes"]["wave.amplitude"] = {"start": 0.01, "stop": 0.1, "num": 100}
    spec = sweep_spec(section, cfg)
    assert spec.n_cells == 10**10 and isinstance(spec.n_cells, int) and spec.n_cells < MAX_CELLS
    t0 = time.perf_counter()
    with pytest.raises(OSError, match=r"cannot create the cube .*: the finished cube takes "
                                      r"[0-9.e+]+ GiB \(10000000000 cells"):
        run_sweep(cfg, spec, tmp_path / "x.h5", progress=False)
    assert time.perf_counter() - t0 < 5  # refused before planning 10^10 cells


def test_a_cube_that_cannot_be_created_is_one_line(small_cube, config_file, tmp_path,
                                                   capsys):
    out, cfg, spec, _ = small_cube
    with pytest.raises(OSError, match=r"cannot create the cube .*nowhere.*: the directory "
                                      r".* does not exist$"):
        run_sweep(cfg, spec, tmp_path / "nowhere" / "c.h5", progress=False)
    rc = main(["sweep", str(config_file), "--out", str(tmp_path / "nowhere" / "c.h5")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "does not exist" in err and "HDF5" not in err


def test_a_set_of_a_swept_key_is_refused(config_file):
    with pytest.raises(ConfigError, match=r"--set wave.omega=\.\.\.: 'wave.omega' is also a "
                                          "sweep axis"):
        load_sweep(config_file, [*SHORT, "wave.omega=2.0"])


# --- 7. timings ---------------------------------------------------------------------------

def test_timings_accumulate_and_compile_time_is_within_the_wall_time(small_cube):
    out, cfg, spec, _ = small_cube
    with h5py.File(out, "r") as f:
        before = dict(f.attrs)
    assert 0 <= before["time_compile_s"] <= before["time_wall_s"]
    assert before["cells_computed"] == 6 and before["runs"] == 1
    summary = run_sweep(cfg, spec, out, resume=True, progress=False)  # nothing to do
    assert summary["computed"] == 0
    with h5py.File(out, "r") as f:
        after = dict(f.attrs)
    assert after["cells_computed"] == 6 and after["runs"] == 2
    assert after["time_wall_s"] >= before["time_wall_s"]
    assert after["time_compile_s"] == before["time_compile_s"]
    assert after["time_first_chunk_s"] == before["time_first_chunk_s"] > 0


# --- 9. bad [sweep] sections ---------------------------------------------------------------

@pytest.mark.parametrize("text, fragment", [
    ("sweep = 5\n", "sweep = 5: expected a [sweep] table"),
    ("[sweep]\naxes = 5\n", "sweep.axes = 5: expected a table of axes"),
    ('[sweep]\naxes = ["wave.omega"]\n', "sweep.axes = ['wave.omega']: expected a table"),
    ('[sweep]\nchunk_size = "big"\n[sweep.axes]\n"wave.omega" = [1.0]\n',
     "sweep.chunk_size = 'big': expected an integer >= 0"),
    ('[sweep]\nmemory_mb = 1e999\n[sweep.axes]\n"wave.omega" = [1.0]\n',
     "sweep.memory_mb = inf: expected a number > 0"),
    ('[sweep.axes]\n"wave.omega" = [1.0, 1' + "0" * 400 + "]\n",  # beyond float64
     "is not a finite number"),
    ('[sweep.axes]\n"wave.omega" = { start = 1.0, stop = 2.0, num = 3, spacing = 4 }\n',
     "spacing = 4: accepted: 'linear', 'log'"),
    ('[sweep.axes]\n"pto.damping" = { start = -1e308, stop = 1e308, num = 3 }\n',
     "overflows float64"),
])
def test_bad_sweep_sections_are_one_config_error(tmp_path, text, fragment):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ConfigError) as err:
        load_sweep(p)
    assert fragment in str(err.value)


def _toml_values():
    from hypothesis import strategies as st

    scalar = (st.integers(-10**30, 10**30) | st.floats(allow_nan=True) | st.booleans()
              | st.text(max_size=5))
    return st.recursive(scalar, lambda inner: st.lists(inner, max_size=4)
                        | st.dictionaries(st.sampled_from(["start", "stop", "num", "spacing",
                                                           "step"]), inner, max_size=5),
                        max_leaves=8)


def test_fuzz_the_sweep_loader_only_ever_raises_config_error():
    """Random values and types for every [sweep] key and every axis field: the loader
    returns a spec or raises ConfigError, nothing else."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    cfg = load_config(None, SHORT)
    value = _toml_values()
    axis = value | st.fixed_dictionaries(
        {"start": value, "stop": value, "num": st.integers(-3, 5) | value},
        optional={"spacing": st.sampled_from(["linear", "log"]) | value})
    axes = st.dictionaries(st.sampled_from(["wave.omega", "pto.damping", "wave.omegaa",
                                            "hydro.submergence", "simulation.coupling"]),
                           axis, max_size=3) | value
    section = st.fixed_dictionaries(
        {}, optional={"axes": axes, "chunk_size": value, "memory_mb": value,
                      "series_every": value, "chunk_sise": value}) | value

    @settings(max_examples=300, deadline=None, suppress_health_check=list(HealthCheck))
    @given(section)
    def check(sec):
        try:
            sweep_spec(sec, cfg)
        except ConfigError:
            pass

    check()


# --- 10. status last --------------------------------------------------------------------

def test_a_kill_inside_the_series_write_leaves_no_status(config_file, tmp_path, monkeypatch):
    """Series are written before the metrics and the status: an interruption inside the
    series write leaves those cells 'not computed', never ok with NaN series."""
    cfg, spec = load_sweep(config_file, [*SHORT, "sweep.series_every=100"])
    out = tmp_path / "series.h5"
    plan = plan_sweep(cfg, spec)
    cube.create(out, cfg, spec, plan.settings, plan.n_chunks, "default", plan.series_times,
                plan.provenance())
    real = cube._write_points

    def killed(dset, coords, data):
        if dset.name.startswith("/series_"):
            raise KeyboardInterrupt  # a kill inside the series write
        return real(dset, coords, data)

    monkeypatch.setattr(cube, "_write_points", killed)
    result = plan_module.compute_chunk(plan.base, plan.table, plan.settings, plan.lanes(0),
                                 spec.series_every)
    cells = plan.cells(0)
    with cube.CubeWriter(out, spec) as w, pytest.raises(KeyboardInterrupt):
        w.commit(0, cells, {k: result[k][:len(cells)] for k in (*METRICS, *cube.INT_OUTPUTS)},
                 {k: v[:len(cells)] for k, v in result["series"].items()})
    with h5py.File(out, "r") as f:
        assert np.all(f["status"][()].flat[cells] == NOT_COMPUTED)
        assert f[CHUNK_DONE][0] == 0


# --- 11. bit for bit at any chunk size ------------------------------------------------------

def test_a_cell_equals_simulate_at_chunk_size_5_and_under_the_memory_cap(config_file,
                                                                       tmp_path):
    """chunk_size = 5 (a lane count that differed by 1e-16 before calls were padded to 8
    lanes) and a memory budget that caps the chunk at 13 cells (rounded to 8 so that the
    call's 8 lanes fit): every cell equals gyrowave simulate to the bit."""
    rpm = "sweep.axes.flywheel.spin_rpm=[5000.0, 40000.0]"  # 12 cells
    cfg, spec = load_sweep(config_file, [*SHORT, "sweep.chunk_size=5", rpm])
    out = tmp_path / "five.h5"
    run_sweep(cfg, spec, out, progress=False)
    # exprk4 without series: 4 samples a lane of 9 states
    per_lane = 4 * bytes_per_sample(system_params(cfg))
    cfg2, spec2 = load_sweep(config_file, [*SHORT, "sweep.chunk_size=0", rpm,
                                           f"sweep.memory_mb={13.5 * per_lane / 2**20!r}"])
    plan = plan_sweep(cfg2, spec2)
    assert plan.chunk_size == 8 and plan.lanes_per_call == 8
    out2 = tmp_path / "capped.h5"
    run_sweep(cfg2, spec2, out2, progress=False)
    _same_cube(out, out2)
    with h5py.File(out, "r") as f:
        # lane 4 of the first chunk, and lanes of the second and third
        for i, j, k in [(1, 0, 0), (2, 0, 1), (2, 1, 1)]:
            point = {"wave.omega": f["wave.omega"][i], "pto.damping": f["pto.damping"][j],
                     "flywheel.spin_rpm": f["flywheel.spin_rpm"][k]}
            run = gyrowave.simulate(cfg, point)
            for name in METRICS:
                np.testing.assert_array_equal(f[name][i, j, k], run.summary[name],
                                              err_msg=name)


# --- 12. CPU affinity ---------------------------------------------------------------------

def test_threads_follow_the_affinity_mask(small_cube, tmp_path, monkeypatch):
    out, cfg, spec, _ = small_cube
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {3})
    assert sweep.available_cpus() == 1

    class NoPool:
        def __init__(self, *a, **k):
            raise AssertionError("one CPU allowed: no thread pool")

    monkeypatch.setattr(executors, "ThreadPoolExecutor", NoPool)
    run_sweep(cfg, spec, tmp_path / "one.h5", progress=False)
    _same_cube(tmp_path / "one.h5", out)


# --- 14. what the cube says about itself ----------------------------------------------------

def test_resume_onto_a_run_file_says_what_it_is(small_cube, tmp_path):
    out, cfg, spec, _ = small_cube
    run_file = tmp_path / "run.h5"
    gyrowave.simulate(cfg).to_hdf5(run_file)
    with pytest.raises(ConfigError, match=r"is a gyrowave run file \(written by gyrowave "
                                          r"simulate\); expected a sweep cube"):
        run_sweep(cfg, spec, run_file, resume=True, progress=False)
    old = tmp_path / "old.h5"
    old.write_bytes(out.read_bytes())
    with h5py.File(old, "r+") as f:  # the layout before the bookkeeping group
        del f["bookkeeping"]
    with pytest.raises(ConfigError, match="written by an earlier gyrowave"):
        run_sweep(cfg, spec, old, resume=True, progress=False)
    other = tmp_path / "x.h5"
    other.write_text("not hdf5")
    with pytest.raises(ConfigError, match="is not an HDF5 file"):
        run_sweep(cfg, spec, other, resume=True, progress=False)


def test_every_documented_cube_attribute_reads_back(small_cube):
    out, cfg, spec, _ = small_cube
    plan = plan_sweep(cfg, spec)
    with h5py.File(out, "r") as f:
        a = dict(f.attrs)
        text = a["config"]
        # the base value of a swept key is not shown as if it applied
        assert "# omega: swept" in text and "\nomega =" not in text
        assert "# damping: swept" in text
        assert json.loads(a["swept_keys"]) == ["wave.omega", "pto.damping"]
        assert json.loads(a["sweep"])["axes"][0][0] == "wave.omega"
        assert a["gyrowave_version"] == gyrowave.__version__
        assert a["hydro_source"] == "default"
        assert a["hydro_sha256"] == sweep.table_digest(default_table())
        assert a["chunk_size"] == 2 and a["chunk_lanes"] == 8
        assert a["chunk_rule"] == plan.chunk_rule and a["order_rule"].startswith("grid order")
        assert a["order_sha256"] == plan.order_sha256
        assert a["executor"] == "local" and a["cells_computed"] == 6 and a["runs"] >= 1
        assert a["time_wall_s"] >= a["time_first_chunk_s"] > 0
        # 0 if an earlier test in this process compiled the same shape already
        assert 0 <= a["time_compile_s"] <= a["time_wall_s"]
        assert json.loads(a["status_codes"])["-1"] == "not computed"
        assert a["solver_solver"] == "exprk4" and a["solver_duration"] == 60.0
        assert "internal bookkeeping" in f[CHUNK_DONE].attrs["description"]
        assert f[CHUNK_DONE].shape == (3,)
    stored = config_from_toml(text)
    assert stored.pto.restoring_coefficient == cfg.pto.restoring_coefficient
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert "chunk_done" not in ds.variables and "chunk" not in ds.dims
        assert set(ds.coords) == {"wave.omega", "pto.damping"}
        assert int((ds["status"] == STATUS_OK).sum()) == 6


# --- 15. Dask faults ----------------------------------------------------------------------

@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as c:
        yield c


@pytest.mark.slow
def test_dask_a_killed_worker_loses_no_cell(small_cube, cluster, tmp_path, monkeypatch):
    """The --scheduler path on a LocalCluster; one worker process is SIGKILLed after the
    first commit: Dask reruns its tasks elsewhere, every cell is computed, and the cube
    equals the in-process one to the bit. The compile time is measured on the workers."""
    ref, cfg, spec, _ = small_cube
    cfg1, spec1 = cfg, sweep_spec({"axes": {k: list(v) for k, v in spec.axes},
                                   "chunk_size": 1}, cfg)
    real = cube.CubeWriter.commit
    killed = []

    def commit(self, *a, **k):
        real(self, *a, **k)
        if not killed:
            nanny = next(iter(cluster.workers.values()))
            pid = nanny.process.process.pid
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    monkeypatch.setattr(cube.CubeWriter, "commit", commit)
    out = tmp_path / "dask_killed.h5"
    summary = run_sweep(cfg1, spec1, out, executor="dask", scheduler=cluster.scheduler_address,
                        progress=False)
    assert killed and summary["ok"] == 6 and summary["not_computed"] == 0
    _same_cube(out, ref)
    with h5py.File(out, "r") as f:
        assert f.attrs["executor"] == "dask" and f.attrs["time_compile_s"] > 0


@pytest.mark.slow
def test_dask_resume_after_a_killed_client(small_cube, cluster, tmp_path):
    """A client (gyrowave sweep --executor dask --scheduler ADDRESS) SIGKILLed after its
    first commit; --resume on the same cluster completes the cube, equal to in-process."""
    p = tmp_path / "s.toml"
    p.write_text(LONG)
    out = tmp_path / "client_killed.h5"
    env = dict(os.environ, GYROWAVE_CACHE_DIR="off", HDF5_USE_FILE_LOCKING="FALSE")
    cmd = [sys.executable, "-m", "gyrowave.cli", "sweep", str(p), "--quiet", "--out", str(out),
           "--executor", "dask", "--scheduler", cluster.scheduler_address]
    for s in SHORT:
        cmd += ["--set", s]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    done = _wait_for_a_committed_chunk(proc, out)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    cfg1, spec1 = load_sweep(p, SHORT)
    summary = run_sweep(cfg1, spec1, out, resume=True, executor="dask",
                        scheduler=cluster.scheduler_address, progress=False)
    assert 1 <= done and summary["computed"] > 0  # the kill landed mid-sweep
    assert summary["ok"] == 120
    run_sweep(cfg1, spec1, tmp_path / "in_process.h5", progress=False)
    _same_cube(out, tmp_path / "in_process.h5")


# --- the automatic chunk size and the adaptive solvers' block-wise cost order --------------

def test_automatic_chunk_size_and_cost_order_within_blocks(monkeypatch):
    """sweep.chunk_size = 0: 1024 cells (exprk4), 128 (adaptive). Under an adaptive solver
    the cells are sorted by cost within blocks (bounded memory): each block's cells are a
    permutation of that block, most expensive first, and chunks never straddle blocks."""
    cfg = load_config(None, SHORT)
    grid = {"axes": {"wave.omega": {"start": 1.0, "stop": 5.7, "num": 20},
                     "pto.damping": {"start": 0.1, "stop": 10.0, "num": 30, "spacing": "log"}}}
    assert plan_sweep(cfg, sweep_spec(grid, cfg)).chunk_size == 600  # all 600 cells < 1024
    tsit = cfg.replace(**{"simulation.solver": "tsit5"})
    spec = sweep_spec(grid, tsit)
    plan = plan_sweep(tsit, spec)
    assert plan.chunk_size == 128 and plan.block >= spec.n_cells
    monkeypatch.setattr(plan_module, "ORDER_BLOCK_CELLS", 100)
    small = plan_sweep(tsit, sweep_spec(dict(grid, chunk_size=30), tsit))
    assert small.block == 90 and small.chunk_size == 30
    seen = []
    for b in range(-(-600 // 90)):
        cells = np.concatenate([small.cells(c) for c in range(3 * b, min(3 * b + 3, 20))])
        lo, hi = 90 * b, min(90 * b + 90, 600)
        np.testing.assert_array_equal(np.sort(cells), np.arange(lo, hi))
        sps = small.block_params(lo, hi)
        cost = np.asarray(sps.pto_damping) / (np.asarray(sps.transverse_inertia)
                                              + np.asarray(sps.pto_inertia))
        assert cost[cells[0] - lo] == cost.max()  # the stiffest cell of the block leads
        seen.append(cells)
    assert len(np.unique(np.concatenate(seen))) == 600
    # another block size is another order: a resume is refused, naming it
    assert small.order_sha256 != plan.order_sha256 and small.order_rule != plan.order_rule


def test_at_most_two_chunks_per_thread_are_in_flight(small_cube, tmp_path, monkeypatch):
    """Six one-cell chunks on two threads: never more than four submitted and not yet
    committed (all six were submitted at once before, each result kept to the end)."""
    ref, cfg, spec, _ = small_cube
    state = {"submitted": 0, "committed": 0, "peak": 0}

    class Counting(executors.ThreadPoolExecutor):
        def submit(self, *a, **k):
            state["submitted"] += 1
            state["peak"] = max(state["peak"], state["submitted"] - state["committed"])
            return super().submit(*a, **k)

    real = cube.CubeWriter.commit

    def commit(self, *a, **k):
        real(self, *a, **k)
        state["committed"] += 1

    monkeypatch.setattr(executors, "ThreadPoolExecutor", Counting)
    monkeypatch.setattr(cube.CubeWriter, "commit", commit)
    one = sweep_spec({"axes": {k: list(v) for k, v in spec.axes}, "chunk_size": 1}, cfg)
    run_sweep(cfg, one, tmp_path / "bounded.h5", workers=2, progress=False)
    assert state["submitted"] == state["committed"] == 6
    assert state["peak"] == 2 * 2
    _same_cube(tmp_path / "bounded.h5", ref)


def test_each_sweep_has_its_own_stop_event():
    """Ctrl-C stops the sweep it reaches: a stop event per sweep, not one for the process
    (a set event of one sweep, even one left set, stops no other)."""
    with executors.interrupt_guard() as first:
        first.set()
        with pytest.raises(KeyboardInterrupt):
            executors.check_stop(first)
    with executors.interrupt_guard() as second:
        assert second is not first and not second.is_set()
        executors.check_stop(second)  # does not raise
