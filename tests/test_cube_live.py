"""A cube being written (issue 16, point 11): another process reads the committed cells,
a second writer is refused as "in use by another process", and a writer killed mid-sweep
leaves a cube that reads and resumes.

The writer here is a real second process (a subprocess) holding a :class:`CubeWriter`
open and committing chunks of known values on command (no solve: fast and exact); the
real sweep subprocess of tests/test_sweep_engine.py::test_sigint... is read the same way.
"""

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import SHORT_SWEEP, SWEEP_CONFIG

import gyrowave
from gyrowave.cli import main
from gyrowave.config import ConfigError
from gyrowave.study import cube, files
from gyrowave.study.cube import CHUNK_DONE, IN_USE, NOT_COMPUTED
from gyrowave.study.grid import load_sweep
from gyrowave.study.sweeper import run_sweep, summarize

ROOT = Path(__file__).resolve().parents[1]
SHORT = SHORT_SWEEP
CONFIG = SWEEP_CONFIG

def _writer_script(tmp_path: Path) -> Path:
    """The writer process: creates the cube, holds a CubeWriter open, commits chunk i with
    every metric = 100 + cell index on each stdin line "i" (answers "ok i"); "exit" closes."""
    p = tmp_path / "writer.py"
    p.write_text(textwrap.dedent("""
        import sys
        import numpy as np
        from gyrowave.study import cube
        from gyrowave.study.grid import load_sweep
        from gyrowave.solve import METRICS
        from gyrowave.study.sweeper import plan_sweep

        config, out, *sets = sys.argv[1:]
        cfg, spec = load_sweep(config, sets)
        plan = plan_sweep(cfg, spec)
        cube.create(out, cfg, spec, plan.settings, plan.n_chunks, plan.table.source, None,
                    plan.provenance())
        w = cube.CubeWriter(out, spec)
        print("ready", w.swmr, flush=True)
        for line in sys.stdin:
            if line.strip() == "exit":
                break
            i = int(line)
            cells = plan.cells(i)
            res = {m: 100.0 + cells for m in METRICS}
            res["num_steps"] = np.full(len(cells), 7)
            res["status"] = np.zeros(len(cells), dtype=np.int8)
            w.commit(i, cells, res)
            print("ok", i, flush=True)
        w.close()
        print("closed", flush=True)
    """))
    return p


@pytest.fixture()
def config_file(tmp_path):
    p = tmp_path / "sweep.toml"
    p.write_text(CONFIG)
    return p


@pytest.fixture()
def writer(tmp_path, config_file):
    """A second process writing tmp_path/live.h5 (kept open); yields (proc, out, send)."""
    out = tmp_path / "live.h5"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT),
                                                       os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.Popen([sys.executable, str(_writer_script(tmp_path)), str(config_file),
                             str(out), *SHORT], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    first = proc.stdout.readline()
    assert first.startswith("ready"), first + proc.stderr.read()

    def send(line: str) -> str:
        proc.stdin.write(line + "\n")
        proc.stdin.flush()
        return proc.stdout.readline().strip()

    yield proc, out, send, first.split()[1] == "True"
    if proc.poll() is None:
        proc.kill()
    proc.wait(timeout=30)


def test_another_process_reads_the_committed_cells_while_the_cube_is_written(writer):
    proc, out, send, swmr = writer
    assert swmr  # the writer runs in HDF5's SWMR mode
    # before the fix: h5py refuses the plain open ("already open for write")
    with pytest.raises(OSError, match="already open for write"):
        h5py.File(out, "r")
    ds = gyrowave.open_cube(out)  # nothing committed yet: every cell not computed
    assert (ds.status.values == NOT_COMPUTED).all() and np.isnan(ds.mean_power).all()
    assert send("0") == "ok 0" and send("2") == "ok 2"
    ds = gyrowave.open_cube(out)
    status = ds.status.values.ravel()
    # chunks 0 and 2 of 2 cells each (grid order): cells 0, 1, 4, 5 committed, 2, 3 not
    np.testing.assert_array_equal(status, [0, 0, -1, -1, 0, 0])
    np.testing.assert_array_equal(ds.mean_power.values.ravel(),
                                  [100, 101, np.nan, np.nan, 104, 105])
    assert ds.attrs["swept_keys"] == json.dumps(["wave.omega", "pto.damping"])
    with cube.open_h5(out) as f:
        np.testing.assert_array_equal(f[CHUNK_DONE][()], [1, 0, 1])
    np.testing.assert_array_equal(cube.pending_chunks(out), [1])
    s = summarize(out)
    assert s["ok"] == 4 and s["not_computed"] == 2
    assert s["best"]["mean_power"] == 105.0
    # tune --from reads the cube by cube.read, plot by open_cube: the committed cells
    c = cube.read(out)
    np.testing.assert_array_equal(c["data"]["status"].ravel(), [0, 0, -1, -1, 0, 0])
    png = out.with_suffix(".png")
    assert main(["plot", "power-map", str(out), "--out", str(png)]) == 0 and png.stat().st_size
    # the same from a third process: the documented reader, in a fresh interpreter
    code = (f"import gyrowave; ds = gyrowave.open_cube({str(out)!r}); "
            "print(int((ds.status.values == 0).sum()), float(ds.mean_power.max()))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       env=dict(os.environ, PYTHONPATH=str(ROOT)), timeout=120)
    assert r.stdout.split() == ["4", "105.0"], r.stderr
    assert send("exit") == "closed"
    assert proc.wait(timeout=30) == 0
    with h5py.File(out, "r") as f:  # closed: plain h5py (and xarray) read it again
        assert f["status"][()].ravel().tolist() == [0, 0, -1, -1, 0, 0]


def test_a_second_writer_is_refused_as_in_use(writer, config_file, capsys):
    proc, out, send, _ = writer
    cfg, spec = load_sweep(config_file, SHORT)
    with pytest.raises(ConfigError, match=f"{out} {IN_USE}"):
        run_sweep(cfg, spec, out, resume=True, progress=False)
    with pytest.raises(ConfigError, match=IN_USE):
        run_sweep(cfg, spec, out, overwrite=True, progress=False)
    with pytest.raises(ConfigError, match=IN_USE):
        cube.CubeWriter(out, spec)
    rc = main(["sweep", str(config_file), *sum((["--set", s] for s in SHORT), []),
               "--out", str(out), "--resume"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and IN_USE in err and "not an HDF5" not in err
    # the writer was not disturbed: it still commits, and readers see it
    assert send("1") == "ok 1"
    assert (gyrowave.open_cube(out).status.values == -1).sum() == 4


def test_a_killed_writer_leaves_a_cube_that_reads_and_resumes(writer, config_file):
    proc, out, send, _ = writer
    assert send("1") == "ok 1"
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    # HDF5's "open for write" flag is left in the superblock; gyrowave's readers read on
    assert files._superblock(out.read_bytes()[:64])[2] != 0
    ds = gyrowave.open_cube(out)
    np.testing.assert_array_equal(ds.status.values.ravel(), [-1, -1, 0, 0, -1, -1])
    # a new writer (the lock died with the process) clears the flag and completes it
    cfg, spec = load_sweep(config_file, SHORT)
    summary = run_sweep(cfg, spec, out, resume=True, progress=False)
    assert summary["computed"] == 4 and summary["ok"] == 6
    assert files._superblock(out.read_bytes()[:64])[2] == 0
    with h5py.File(out, "r") as f:  # the helper's values of chunk 1 are kept (not redone)
        np.testing.assert_array_equal(f["mean_power"][()].ravel()[2:4], [102, 103])


def test_clearing_a_stale_flag_changes_nothing_else_and_never_a_file_in_use(tmp_path):
    p = tmp_path / "k.h5"
    code = (f"import h5py, numpy as np, os; f = h5py.File({str(p)!r}, 'w', libver='latest'); "
            "d = f.create_dataset('x', shape=(10,), chunks=(5,), dtype='f8', "
            "fillvalue=np.nan); f.swmr_mode = True; d[:5] = 2; f.flush(); os._exit(9)")
    subprocess.run([sys.executable, "-c", code], check=False, timeout=120)
    before = p.read_bytes()
    flags_at, sum_at, flags = files._superblock(before[:64])
    assert flags != 0
    # the checksum HDF5 wrote verifies with our lookup3 (and Jenkins' published vector)
    assert int.from_bytes(before[sum_at:sum_at + 4], "little") == files._lookup3(before[:sum_at])
    assert files._lookup3(b"Four score and seven years ago") == 0x17770551
    with h5py.File(p, "r", swmr=True):  # a reader has it open: not cleared
        assert not cube.clear_stale_flags(p)
    assert cube.clear_stale_flags(p)
    after = p.read_bytes()
    diff = [i for i in range(len(before)) if before[i] != after[i]]
    assert diff and set(diff) <= {flags_at, *range(sum_at, sum_at + 4)}
    with h5py.File(p, "r+") as f:  # HDF5 accepts it as a closed file
        x = f["x"][()]
    np.testing.assert_array_equal(x, [2] * 5 + [np.nan] * 5)
    assert not cube.clear_stale_flags(p)  # nothing left to clear


@pytest.mark.parametrize("swmr_attrs", [True, False])
def test_the_final_attributes_are_written_while_a_reader_holds_the_cube(
        config_file, tmp_path, monkeypatch, swmr_attrs):
    """The run's timings are written at its end while a reader (say a lazy Dataset in a
    notebook) holds the file open: in SWMR mode (HDF5 >= 2.0), or by reopening without
    HDF5's file lock (earlier HDF5): either way the writer does not fail."""
    from gyrowave.study.sweeper import plan_sweep

    cfg, spec = load_sweep(config_file, SHORT)
    plan = plan_sweep(cfg, spec)
    out = tmp_path / "attrs.h5"
    cube.create(out, cfg, spec, plan.settings, plan.n_chunks, "default", None,
                plan.provenance())
    monkeypatch.setattr(cube, "SWMR_ATTRS", swmr_attrs)
    code = (f"from gyrowave.study import cube\nf = cube.open_h5({str(out)!r})\n"
            "print(f.swmr_mode, flush=True)\ninput()\nprint(f['status'].shape, flush=True)")
    with cube.CubeWriter(out, spec) as w:
        assert w.swmr
        # another process holds the cube open (SWMR read) while the attributes are written
        reader = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE,
                                  stdout=subprocess.PIPE, text=True,
                                  env=dict(os.environ, PYTHONPATH=str(ROOT)))
        try:
            assert reader.stdout.readline().strip() == "True"
            w.set_attrs({"time_wall_s": 1.5, "runs": 1, "time_first_chunk_s": 0.25})
            reader.stdin.write("\n")
            reader.stdin.flush()
            assert reader.stdout.readline().strip() == "(3, 2)"
        finally:
            reader.kill()
            reader.wait(timeout=30)
    with cube.open_h5(out) as f:
        assert (f.attrs["time_wall_s"], f.attrs["runs"], f.attrs["time_first_chunk_s"]) == (
            1.5, 1, 0.25)
    assert files._superblock(out.read_bytes()[:64])[2] == 0  # closed cleanly
