"""The batch's precompile: what it compiles is what the next call runs, and its time is
true after ``jax.clear_caches()``.

It once kept its own record of the programs it had compiled and returned 0 for them; after
``jax.clear_caches()`` (the suite's memory guard runs it) the record said compiled while JAX
had dropped the program, and a dry run timed a compilation inside its calibration round
(2.47 s estimated against 0.105 s real, CI 2026-12-18).

Oracle: JAX's own compile log (``jax.log_compiles``) names every program it compiles: the
solve's appears under precompile and never under the call after it.
"""

import logging

import jax
from conftest import SHORT_SWEEP

from gyrowave.config import load_config
from gyrowave.edge import system_params
from gyrowave.solvers.batch import broadcast_params, precompile, solve_batch
from gyrowave.solvers.solve import SolverSettings


class _Compiles(logging.Handler):
    def __init__(self):
        super().__init__(logging.DEBUG)
        self.names = []

    def emit(self, record):
        message = record.getMessage()
        if message.startswith("Compiling "):
            self.names.append(message.split()[1])


def _compiled_during(fn):
    handler = _Compiles()
    root = logging.getLogger("jax")
    root.addHandler(handler)
    try:
        with jax.log_compiles(True):
            fn()
    finally:
        root.removeHandler(handler)
    return [n for n in handler.names if "solve_batch" in n]


def test_precompile_leaves_the_program_the_call_runs_even_after_clear_caches(table):
    cfg = load_config(None, SHORT_SWEEP)
    settings = SolverSettings.from_config(cfg)
    sps = broadcast_params(system_params(cfg), {"omega": [3.0, 4.76]})
    precompile(sps, table, settings)
    jax.clear_caches()  # what the suite's memory guard does between tests
    assert _compiled_during(lambda: precompile(sps, table, settings)), \
        "precompile after clear_caches compiled nothing: it trusted a stale record"
    assert _compiled_during(lambda: solve_batch(sps, table, settings)) == []
