"""`gyrowave demo` end to end on a small grid (the real one is the paper's 8 000 cells),
and the figures it draws."""

import h5py
import numpy as np
import pytest

from gyrowave import demo
from gyrowave.cli import main


@pytest.fixture
def small_grid(monkeypatch):
    monkeypatch.setattr(demo, "PAPER_GRID", {"axes": {
        "wave.omega": [4.2, 4.76],
        "pto.damping": {"start": 0.3, "stop": 3.0, "num": 2, "spacing": "log"},
        "flywheel.spin_rpm": [20000.0, 40000.0],
    }})


def test_demo_writes_cube_runs_figures_and_the_headline(small_grid, tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--quiet", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    for name in ("paper_grid.h5", "published_40000rpm.h5", "literal_40000rpm.h5",
                 "run_conservative.h5", "run_literal.h5", "run_published.h5", "power_map.png",
                 "coupling.png", "response.png", "low_frequency.png", "schedule.h5",
                 "schedule.png"):
        assert (out / name).stat().st_size > 0, name
    with h5py.File(out / "paper_grid.h5", "r") as f:
        power, bound = f["mean_power"][()], f["power_bound"][()]
        omega, damping, rpm = f["wave.omega"][()], f["pto.damping"][()], \
            f["flywheel.spin_rpm"][()]
    i = np.unravel_index(np.nanargmax(power), power.shape)
    line = next(ln for ln in text.splitlines() if ln.startswith("headline: best"))
    assert f"best mean power {power[i]:.3g} W" in line
    assert f"wave.omega = {omega[i[0]]:g}" in line and f"pto.damping = {damping[i[1]]:g}" in line
    assert f"flywheel.spin_rpm = {rpm[i[2]]:g}" in line
    assert f"absorption limit there is {bound[i]:.3g} W" in line
    # the low-frequency claim, against an independent single run of the published reading
    import gyrowave

    low = gyrowave.simulate(None, {"wave.omega": 0.88, "pto.damping": 0.1,
                                   "flywheel.spin_rpm": 40000.0,
                                   "simulation.coupling": "published"})
    line = next(ln for ln in text.splitlines() if ln.startswith("low frequency"))
    assert f"published {low.mean_power:.3g} W mean ({low.rms_power:.3g} W rms)" in line
    # the published plane is the 40 000 rpm plane of the grid, swept in the other reading
    with h5py.File(out / "published_40000rpm.h5", "r") as f:
        np.testing.assert_array_equal(f["wave.omega"][()], omega[::2])
        np.testing.assert_array_equal(f["pto.damping"][()], damping[::2])
        assert "published" in f.attrs["config"]
    with h5py.File(out / "literal_40000rpm.h5", "r") as f:  # the third reading, same plane
        np.testing.assert_array_equal(f["wave.omega"][()], omega[::2])
        assert "literal" in f.attrs["config"]
    # the schedule: tuned at every frequency of the grid, each at least its best cell there
    with h5py.File(out / "schedule.h5", "r") as f:
        np.testing.assert_array_equal(f["wave.omega"][()], omega)
        tuned, best = f["mean_power"][()], f["cube_best"][()]
        assert f.attrs["status"] == "complete"
    np.testing.assert_allclose(best, np.nanmax(power, axis=(1, 2)), rtol=1e-12)
    assert np.all(tuned >= best)
    line = next(ln for ln in text.splitlines() if ln.startswith("schedule: tuned"))
    assert f"{np.min(tuned / best):.4f} to {np.max(tuned / best):.4f} x" in line
    # a second demo resumes the finished cube instead of recomputing it
    assert main(["demo", "--quiet", "--out", str(out)]) == 0
    again = capsys.readouterr().out
    assert "8 cells, 0 failed" in again and again.count("1 cells, 0 failed") == 2
    assert "computed in" not in again  # none recomputed
    with h5py.File(out / "paper_grid.h5", "r") as f:
        assert f.attrs["cells_computed"] == 8 and f.attrs["runs"] == 2  # a no-op resume adds 0


def test_an_interrupted_demo_stops_its_helpers(small_grid, tmp_path, monkeypatch):
    """Ctrl-C in the main thread (here at the headline run, once the schedule's tuning has
    begun on its helper thread) stops the demo: the tuner stops at its next iteration
    instead of finishing and writing the schedule, and the interruption reaches the
    caller."""
    import threading

    from gyrowave import tuner
    from gyrowave.study import run

    tuning = threading.Event()
    real_tune, real_simulate = tuner.tune, run.simulate

    def tune(*args, progress=None, **kw):
        def iteration(*a):
            tuning.set()
            return progress(*a)
        return real_tune(*args, progress=iteration, **kw)

    def simulate(*args, **kw):
        if threading.current_thread() is threading.main_thread():
            assert tuning.wait(timeout=300)
            raise KeyboardInterrupt
        return real_simulate(*args, **kw)

    monkeypatch.setattr(tuner, "tune", tune)
    monkeypatch.setattr(run, "simulate", simulate)
    out = tmp_path / "demo"
    with pytest.raises(KeyboardInterrupt):
        demo.run_demo(out, progress=False)
    assert (out / "paper_grid.h5").exists()  # the grid was swept and kept (resumable)
    assert not (out / "schedule.h5").exists()  # the tuner stopped, nothing written
