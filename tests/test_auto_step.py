"""Automatic exprk4 substeps (simulation.substeps = 0) adapt to the fastest cell of a sweep
or the corners of a tuned box, up to gyrowave.edge.MAX_AUTO_SUBSTEPS, and say what they
picked (issue 16 point 5); an explicit value too small for a cell is still refused.

Oracles: the guard's own refusal one substep below the pick (the pick is the fewest it
accepts), and the same cell at a finer step (4x, 2x for the roll model) for the accuracy at
the pick.
"""

from __future__ import annotations

import re

import pytest
from conftest import SHORT_RUN

from gyrowave.config import ConfigError, load_config
from gyrowave.edge import MAX_AUTO_SUBSTEPS, prepare
from gyrowave.study.run import simulate


def _picked(note: str) -> int:
    m = re.search(r"simulation\.substeps = 0 \(automatic\): (\d+) exprk4 substeps", note)
    assert m, note
    return int(m.group(1))


def test_tune_spin_bound_100000_rpm_automatic(table):
    """--tune flywheel.spin_rpm=5000:100000 used to be refused ("set simulation.substeps >=
    4"); automatic substeps pick what the box's fastest corner needs and say so."""
    from gyrowave.tuner import tune

    start = {**SHORT_RUN, "pto.damping": 1.0, "flywheel.spin_rpm": 30000.0}
    result = tune(None, start, tune={"flywheel.spin_rpm": (5000.0, 100000.0)},
                  settings={"iterations": 1, "starts": 1})
    n = _picked(result.step_note)
    assert 3 < n <= MAX_AUTO_SUBSTEPS  # more than the default
    assert "flywheel.spin_rpm = 100000" in result.step_note
    assert result.step_note in result.lines()
    # the corner, simulated alone, picks the same; one substep fewer is refused by the guard
    corner = load_config(None, start).replace(**{"flywheel.spin_rpm": 100000.0})
    assert _picked(prepare(corner, table).step_note) == n
    with pytest.raises(ConfigError, match=f"set simulation.substeps >= {n}"):
        prepare(corner.replace(**{"simulation.substeps": n - 1}), table)
    # the tuned point at the picked step: the tuner's lane is simulate's, explicit n
    cfg = result.config
    exact = simulate(cfg.replace(**{"simulation.substeps": n})).summary["mean_power"]
    assert exact == pytest.approx(result.mean_power, rel=1e-9)  # a point tune: scalars
    # accuracy at the pick, at the fastest corner: against a 4x finer step
    coarse = simulate(corner).summary["mean_power"]
    fine = simulate(corner.replace(**{"simulation.substeps": 4 * n})).summary["mean_power"]
    assert abs(coarse / fine - 1) < 1e-3, (coarse, fine)


def test_roll_sweep_to_40000_rpm_automatic(tmp_path):
    """A sweep with auv.roll = true over spins up to 40 000 rpm used to be refused ("set
    simulation.substeps >= 24 (0 chooses it from the base config)"): automatic substeps
    pick those of its fastest cell, recorded in the cube and said in the summary line; the
    40 000 rpm cell matches simulate at the pick and a 2x finer step."""
    import gyrowave

    roll = {**SHORT_RUN, "auv.roll": True}
    ds = gyrowave.sweep(axes={"flywheel.spin_rpm": [5000.0, 40000.0]}, overrides=roll,
                        out=tmp_path / "roll.h5", progress=False)
    n = _picked(ds.attrs["summary_line"])
    assert int(ds.attrs["solver_substeps"]) == n
    assert "flywheel.spin_rpm = 40000" in ds.attrs["summary_line"]
    cell = load_config(None, roll).replace(**{"flywheel.spin_rpm": 40000.0})
    with pytest.raises(ConfigError, match=f"set simulation.substeps >= {n}"):
        prepare(cell.replace(**{"simulation.substeps": n - 1}))
    at_pick = simulate(cell.replace(**{"simulation.substeps": n})).summary["mean_power"]
    swept = float(ds["mean_power"].sel({"flywheel.spin_rpm": 40000.0}))
    assert swept == pytest.approx(at_pick, rel=1e-9)
    fine = simulate(cell.replace(**{"simulation.substeps": 2 * n})).summary["mean_power"]
    assert abs(at_pick / fine - 1) < 1e-3, (at_pick, fine)


def test_explicit_substeps_too_small_and_the_cap_refused(tmp_path):
    """An explicit value too small for a cell keeps its clear refusal; a cell beyond the
    automatic cap is refused naming the cap and what to set."""
    import gyrowave

    roll = {**SHORT_RUN, "auv.roll": True}
    axes = {"flywheel.spin_rpm": [5000.0, 40000.0]}
    with pytest.raises(ConfigError, match=r"simulation.substeps = 3: with auv.roll = true .*"
                                          r"set simulation.substeps >= \d+ \(0 chooses it\)"):
        gyrowave.sweep(axes=axes, overrides={**roll, "simulation.substeps": 3},
                       out=tmp_path / "a.h5", progress=False)
    # dt = 0.25 s: the roll-precession oscillation at 40 000 rpm needs > 64 substeps
    coarse = {**roll, "simulation.dt": 0.25}
    with pytest.raises(ConfigError, match=f"more than the automatic cap {MAX_AUTO_SUBSTEPS}; "
                                          r"set simulation.substeps >= \d+ explicitly"):
        gyrowave.sweep(axes=axes, overrides=coarse, out=tmp_path / "b.h5", progress=False)
