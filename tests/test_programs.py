"""Stored programs (gyrowave.solvers.programs) and lane buckets (gyrowave.solvers.batch).
A second process's use of a stored program: tests/test_compile_cache.py.

Oracles: the module's own counters of what it built, loaded and refused (STATS), JAX's
compile log (``jax.log_compiles``: the names of the programs it traced and compiled), and
the plain jitted call (no stored program) for the results, compared bit for bit.
"""

import json
import logging
import os

import jax
import numpy as np
import pytest
from conftest import SHORT_SWEEP

from gyrowave.config import load_config
from gyrowave.edge import system_params
from gyrowave.solvers import programs
from gyrowave.solvers.batch import (
    LANE_BUCKETS,
    broadcast_params,
    lane_calls,
    padded_lanes,
    solve_batch,
)
from gyrowave.solvers.solve import SolverSettings


@pytest.fixture(scope="module")
def short_cells():
    cfg = load_config(None, SHORT_SWEEP)
    return (broadcast_params(system_params(cfg), {"omega": [3.0, 4.76]}),
            SolverSettings.from_config(cfg))


def _solve(cells, table, settings):
    return solve_batch(cells, table, settings)


def _same(a, b):
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


@pytest.mark.slow  # a plain compile (the oracle), a stored one and three rebuilds
def test_a_damaged_or_stale_program_is_refused_and_built_again(tmp_path, monkeypatch,
                                                               short_cells, table):
    """A stored file that is truncated, altered in its module, or stored under another key
    (another JAX version written into it) is refused and built again; every result equals
    the plain jitted call's bit for bit."""
    cells, settings = short_cells
    monkeypatch.setattr(programs, "directory", lambda: None)
    plain = _solve(cells, table, settings)
    monkeypatch.setattr(programs, "directory", lambda: tmp_path)
    programs.forget()
    before = programs.STATS.copy()

    def counts():
        return {k: programs.STATS[k] - before[k] for k in ("built", "loaded", "refused")}

    _same(_solve(cells, table, settings), plain)
    assert counts() == {"built": 1, "loaded": 0, "refused": 0}
    (path,) = tmp_path.iterdir()
    good = path.read_bytes()
    programs.forget()
    _same(_solve(cells, table, settings), plain)
    assert counts() == {"built": 1, "loaded": 1, "refused": 0}

    n = int.from_bytes(good[len(programs.MAGIC):len(programs.MAGIC) + 8], "little")
    start = len(programs.MAGIC) + 8
    header = json.loads(good[start:start + n])
    header["key"] = header["key"].replace(jax.__version__, "0.0.1", 1)
    stale_header = json.dumps(header).encode()
    flipped = bytearray(good)
    flipped[-100] ^= 0xFF
    damaged = {"truncated": good[:len(good) // 2], "altered": bytes(flipped),
               "stale": (programs.MAGIC + len(stale_header).to_bytes(8, "little")
                         + stale_header + good[start + n:])}
    for i, (what, blob) in enumerate(damaged.items(), start=1):
        path.write_bytes(blob)
        programs.forget()
        _same(_solve(cells, table, settings), plain)
        assert counts() == {"built": 1 + i, "loaded": 1, "refused": i}, what
        assert path.read_bytes().startswith(programs.MAGIC)  # written again
    programs.forget()
    _solve(cells, table, settings)
    assert counts()["loaded"] == 2  # the rebuilt file is good


def test_lane_buckets():
    assert [padded_lanes(n) for n in (1, 8, 9, 64, 65, 255, 256, 1023, 1024, 5000)] == \
        [8, 8, 64, 64, 64, 64, 256, 256, 1024, 1024]
    assert [lane_calls(n) for n in (1, 9, 65, 1000, 5000)] == [1, 1, 2, 4, 5]
    assert set(padded_lanes(n) for n in range(1, 3000)) == set(LANE_BUCKETS)


@pytest.mark.slow  # the 64-lane program (shared with test_sweep's 11-cell chunks)
def test_batches_of_any_size_up_to_64_share_one_program(short_cells, table):
    """9, 20 and 64 cells: one call of 64 lanes each, one program (at most one compile of
    the solve: none where another test of the run stored it); the lanes a batch shares
    with another are equal to the bit (the padding lanes are dropped)."""
    cells, settings = short_cells
    omegas = np.linspace(2.0, 5.5, 64)
    base = load_config(None, SHORT_SWEEP)
    names = []
    before = programs.STATS.copy()
    handler = logging.Handler(logging.DEBUG)
    handler.emit = lambda r: names.append(r.getMessage())
    logging.getLogger("jax").addHandler(handler)
    try:
        with jax.log_compiles(True):
            outs = {n: solve_batch(broadcast_params(system_params(base), {"omega": omegas[:n]}),
                                   table, settings) for n in (9, 20, 64)}
    finally:
        logging.getLogger("jax").removeHandler(handler)
    # (the export's lowering logs "Compiling jit(_solve_batch)" too: XLA's are counted)
    compiled = [m for m in names if m.startswith("Finished XLA compilation")
                and "solve_batch" in m]
    assert len(compiled) <= 1, compiled
    assert sum(programs.STATS[k] - before[k] for k in ("built", "loaded")) <= 1
    for n, out in outs.items():
        assert len(out["mean_power"]) == n
        for k in out:
            np.testing.assert_array_equal(out[k], outs[64][k][:n], err_msg=f"{n}: {k}")


def test_the_directory_keeps_the_most_recently_used(tmp_path, monkeypatch):
    monkeypatch.setattr(programs, "MAX_FILES", 2)
    for age, name in enumerate(["new", "mid", "old"]):
        path = tmp_path / f"{name}.bin"
        path.write_bytes(b"x")
        os.utime(path, (1e9 - age * 100, 1e9 - age * 100))
    (tmp_path / "other.txt").write_bytes(b"not a program")
    programs._prune(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mid.bin", "new.bin", "other.txt"]
