"""The batch's "already compiled" record (gyrowave.solvers.batch.jit_key): keyed on what
eqx.filter_jit keys its programs on, so it never says compiled for a program that would
trace again.

Oracle: the jit's own rule (arrays by shape and dtype, everything else by value, the
pytree structure with every static field of a module) applied by hand to pairs of
arguments that differ in one thing each. Nothing is compiled.
"""

import numpy as np

from gyrowave.config import load_config
from gyrowave.edge import system_params
from gyrowave.hydro.table import HydroTable
from gyrowave.solvers.batch import broadcast_params, jit_key
from gyrowave.solvers.solve import SolverSettings


def _key(sps, table, settings=SolverSettings(), series=False):
    return jit_key(sps, table, settings, np.asarray(3, np.int32), series)


def test_jit_key_follows_what_the_jit_keys_on(table):
    base = broadcast_params(system_params(load_config()), {}, n=8)
    # new values of traced leaves: the same program
    other_values = broadcast_params(system_params(load_config(None, {"wave.omega": 3.0})), {},
                                    n=8)
    assert _key(base, table) == _key(other_values, table)
    # a static field of the table (its source) traces again: the old key left it out
    renamed = HydroTable(**{c: getattr(table, c) for c in table.columns}, source="other")
    assert _key(base, table) != _key(base, renamed)
    # a table without its roll columns: another pytree structure
    no_roll = HydroTable(**{c: getattr(table, c) for c in table.columns
                            if not c.startswith("roll_")}, source=table.source)
    assert _key(base, table) != _key(base, no_roll)
    # another lane count, another static structure of the params, settings, series
    assert _key(base, table) != _key(broadcast_params(system_params(load_config()), {}, n=16),
                                     table)
    none = broadcast_params(system_params(load_config(None, {"pto.restoring_law": "none"})),
                            {}, n=8)
    assert _key(base, table) != _key(none, table)
    assert _key(base, table) != _key(base, table, SolverSettings(duration=100.0))
    assert _key(base, table) != _key(base, table, series=True)
    # another table length: other array shapes
    short = HydroTable(**{c: np.asarray(getattr(table, c))[:-1] for c in table.columns},
                       source=table.source)
    assert _key(base, table) != _key(base, short)
