"""``gyrowave sweep --dry-run`` (issue 16, point 10): cells, chunks, memory, cube size and an
estimated wall time from one timed chunk, and nothing written."""

import math

import numpy as np
import pytest
from conftest import SHORT_SWEEP

import gyrowave
from gyrowave.cli import main
from gyrowave.config import load_config
from gyrowave.edge import system_params
from gyrowave.physics.model import initial_state
from gyrowave.solvers.solve import METRICS
from gyrowave.study import cube
from gyrowave.study.grid import load_sweep, sweep_spec
from gyrowave.study.sweeper import estimate_sweep, run_sweep

SHORT = SHORT_SWEEP
CONFIG = """
[sweep]
chunk_size = 32
[sweep.axes]
"wave.omega" = { start = 3.0, stop = 5.7, num = 16 }
"pto.damping" = { start = 0.3, stop = 10.0, num = 6, spacing = "log" }
"""


@pytest.fixture()
def config_file(tmp_path):
    p = tmp_path / "sweep.toml"
    p.write_text(CONFIG)
    return p


def _sets(items):
    return sum((["--set", s] for s in items), [])


def test_dry_run_prints_the_cost_and_writes_nothing(config_file, tmp_path, capsys):
    before = sorted(tmp_path.iterdir())
    assert main(["sweep", str(config_file), *_sets(SHORT), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert sorted(tmp_path.iterdir()) == before  # nothing written
    assert "cells: 96 = 16 (wave.omega) x 6 (pto.damping)" in out
    assert "chunks: 3 (32 cells each; calls of 64 lanes)" in out  # the 9-64 bucket
    assert "memory: about" in out and "9 states" in out
    assert "cube on disk:" in out and "nothing written (dry run)" in out
    assert "wall time: about" in out and "an estimate" in out and "timed" in out
    # the cube path may be named: still not written
    target = tmp_path / "c.h5"
    assert main(["sweep", str(config_file), *_sets(SHORT), "--out", str(target),
                 "--dry-run"]) == 0
    assert not target.exists() and f"({target})" in capsys.readouterr().out
    # without --dry-run, --out is needed
    assert main(["sweep", str(config_file), *_sets(SHORT)]) == 2
    assert "--out CUBE.h5: required" in capsys.readouterr().err


def test_the_estimate_matches_a_real_run(config_file, tmp_path):
    cfg, spec = load_sweep(config_file, SHORT)
    est = estimate_sweep(cfg, spec, workers=2)
    assert (est["cells"], est["chunks"], est["chunk_size"]) == (96, 3, 32)
    assert est["chunks"] == math.ceil(96 / 32) and est["threads"] == 2
    out = tmp_path / "real.h5"
    summary = run_sweep(cfg, spec, out, workers=2, progress=False)
    # the cube's size on disk: the datasets' allocated storage equals the estimate
    with cube.open_h5(out) as f:
        stored = sum(f[n].id.get_storage_size() for n in (*METRICS, *cube.INT_OUTPUTS))
    assert stored == est["cube_bytes"]
    # the wall time (compiled already in this process, and the sweep's wall time starts
    # after its planning: compare the rest, the rounds of chunks and the commits)
    real = summary["wall_s"]
    predicted = est["wall_s"] - est["compile_s"] - est["planning_s"]
    print(f"estimated {predicted:.3f} s, real {real:.3f} s, ratio {real / predicted:.2f}")
    assert predicted / 3 < real < 3 * predicted
    # a resume of the finished cube has nothing to do: no calibration
    done = estimate_sweep(cfg, spec, out, resume=True)
    assert done["todo_chunks"] == 0 and done["todo_cells"] == 0 and "wall_s" not in done


def test_memory_counts_the_models_states():
    """Nine states, eleven with free roll: the estimate and the plan take the count from
    the model (as its initial state has it)."""
    for roll, states in ((False, 9), (True, 11)):
        cfg = load_config(None, [*SHORT, f"auv.roll={str(roll).lower()}"])
        assert initial_state(system_params(cfg)).shape[-1] == states
        spec = sweep_spec({"axes": {"wave.omega": [4.0, 4.76]}}, cfg)
        est = estimate_sweep(cfg, spec, calibrate=False)
        assert est["states"] == states
        assert est["call_bytes"] == est["lanes_per_call"] * est["samples"] * states * 8 * 4


def test_the_python_api_dry_run(tmp_path):
    target = tmp_path / "c.h5"
    est = gyrowave.sweep(axes={"wave.omega": [4.0, 4.76]}, out=target, dry_run=True,
                         overrides=SHORT)
    assert not target.exists()
    assert est["cells"] == 2 and est["wall_s"] > 0 and np.isfinite(est["round_s"])
    assert est["lines"][0].startswith("cells: 2 = 2 (wave.omega)")


def test_dry_run_refuses_what_the_sweep_refuses(tmp_path, capsys):
    """Issue 16 review of point 10: a dry run on an existing cube printed an estimate and
    exited 0 though the real command is refused; --dry-run --resume without --out was
    silently ignored; "chunks: 40 of 1 cells to run" read as 40 out of 1. The dry run now
    runs the real command's refusals first, estimates only the chunks a --resume has left,
    and words the chunks as "N (M cells each)"."""
    conf = tmp_path / "small.toml"
    conf.write_text('[sweep]\nchunk_size = 1\n[sweep.axes]\n"wave.omega" = [4.0, 4.76]\n')
    out = tmp_path / "c.h5"
    cfg, spec = load_sweep(conf, SHORT)
    run_sweep(cfg, spec, out, progress=False)
    args = ["sweep", str(conf), *_sets(SHORT), "--dry-run"]
    assert main([*args, "--out", str(out)]) == 2  # as the real command
    assert f"{out} exists; pass --resume to complete it or --overwrite" in capsys.readouterr().err
    assert main(args[:-1] + ["--out", str(out)]) == 2
    capsys.readouterr()
    assert main([*args, "--resume"]) == 2
    assert "--dry-run --resume: needs --out CUBE.h5" in capsys.readouterr().err
    assert main([*args, "--out", str(tmp_path / "none.h5"), "--resume"]) == 2
    assert "does not exist; run without --resume first" in capsys.readouterr().err
    assert main([*args, "--out", str(out), "--overwrite"]) == 0
    assert "chunks: 2 (1 cell each; calls of" in capsys.readouterr().out
    # one chunk left to compute: a resume estimates that one only
    import h5py

    with h5py.File(out, "r+") as f:
        f[cube.CHUNK_DONE][1] = 0
    assert [int(i) for i in cube.pending_chunks(out)] == [1]
    assert main([*args, "--out", str(out), "--resume"]) == 0
    text = capsys.readouterr().out
    assert "cells: 2 = 2 (wave.omega); 1 still to compute" in text
    assert "chunks: 1 of 2 still to run (1 cell each; calls of" in text
    assert "+ 1 round(s) x" in text and "+ 1 commit(s) x" in text
    # a resume of another grid is refused, as the real resume refuses it
    other = ["sweep", str(conf), *_sets([*SHORT[:1], "simulation.average_from=20.0",
                                         SHORT[2]]), "--dry-run", "--out", str(out), "--resume"]
    assert main(other) == 2
    capsys.readouterr()
