"""The batch's precompile: what it compiles is what the next call runs, and its time is
true after ``jax.clear_caches()``.

It once kept its own record of the programs it had compiled and returned 0 for them; after
``jax.clear_caches()`` (the suite's memory guard runs it) the record said compiled while JAX
had dropped the program, and a dry run timed a compilation inside its calibration round
(2.47 s estimated against 0.105 s real, CI 2026-12-18).

Oracle: JAX's own compile log (``jax.log_compiles``) names every program it compiles: the
solve's appears under precompile and never under the call after it.
"""

import jax
from conftest import SHORT_SWEEP, compiled_during

from gyrowave.config import load_config
from gyrowave.edge import system_params
from gyrowave.solvers.batch import broadcast_params, precompile, solve_batch
from gyrowave.solvers.solve import SolverSettings


def test_precompile_leaves_the_program_the_call_runs_even_after_clear_caches(table):
    cfg = load_config(None, SHORT_SWEEP)
    settings = SolverSettings.from_config(cfg)
    sps = broadcast_params(system_params(cfg), {"omega": [3.0, 4.76]})
    precompile(sps, table, settings)
    jax.clear_caches()  # what the suite's memory guard does between tests
    assert compiled_during(lambda: precompile(sps, table, settings), "solve_batch"), \
        "precompile after clear_caches compiled nothing: it trusted a stale record"
    assert compiled_during(lambda: solve_batch(sps, table, settings), "solve_batch") == []
