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
    monkeypatch.setattr(demo, "SEA_GRID", {"axes": {  # the demo's sea, two Hs, one B_g
        "wave.significant_height": [0.05, 0.1], "pto.damping": [0.3], "wave.seed": [0, 1]}})


def test_demo_writes_cube_runs_figures_and_the_headline(small_grid, tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--quiet", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    for name in ("paper_grid.h5", "published_40000rpm.h5", "literal_40000rpm.h5",
                 "run_conservative.h5", "run_literal.h5", "run_published.h5", "power_map.png",
                 "coupling.png", "response.png", "low_frequency.png", "schedule.h5",
                 "schedule.png", "sea.h5", "sea_schedule.h5", "mission.json"):
        assert (out / name).stat().st_size > 0, name
    with h5py.File(out / "paper_grid.h5", "r") as f:
        power, bound = f["mean_power"][()], f["power_bound"][()]
        net, electrical, motor = (f[k][()] for k in ("net_power", "electrical_power",
                                                     "spin_motor_power"))
        status = f["status"][()]
        # the chaos indicator's regime (theory section 15): every cell judged, none chaotic
        # in the 1-DOF model, and the exponent beside it
        regime, exponent = f["regime"][()], f["lyapunov"][()]
        assert set(np.unique(regime)) <= {0, 1} and np.all(np.isfinite(exponent))
        omega, damping, rpm = f["wave.omega"][()], f["pto.damping"][()], \
            f["flywheel.spin_rpm"][()]
        assert "motor_efficiency = 0.9" in f.attrs["config"]
    # the demo's losses (a generator efficiency, the spin motor's bearing and efficiency):
    # electrical = eta P exactly, the motor draws at least the bearing's holding power
    assert any(ln.startswith("losses (illustrative") for ln in text.splitlines())
    np.testing.assert_array_equal(electrical, 0.9 * power)
    w = rpm * np.pi / 30
    assert np.all(status == 0) and np.all(motor >= 2e-4 * w / 0.9)
    np.testing.assert_array_equal(net, electrical - motor)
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
    # the best cell by net power (the losses move it), its gross beside it
    ok_net = np.where(status == 0, net, np.nan)
    j = np.unravel_index(np.nanargmax(ok_net), net.shape)
    line = next(ln for ln in text.splitlines() if ln.startswith("with the losses: best net"))
    assert f"best net power {net[j]:.3g} W" in line and f"gross {power[j]:.3g} W" in line
    # the schedule: tuned for the net power at every frequency of the grid, each at least
    # its best cell there
    with h5py.File(out / "schedule.h5", "r") as f:
        np.testing.assert_array_equal(f["wave.omega"][()], omega)
        tuned, best = f["objective"][()], f["cube_best"][()]
        assert f.attrs["status"] == "complete" and f.attrs["objective"] == "net_power"
    np.testing.assert_allclose(best, np.nanmax(ok_net, axis=(1, 2)), rtol=1e-12)
    assert np.all(tuned >= best)
    line = next(ln for ln in text.splitlines() if ln.startswith("schedule: tuned"))
    gain = tuned - best
    assert f"{np.min(gain):+.3g} to {np.max(gain):+.3g} W over" in line
    # the irregular sea and its schedule over Hs (the mean over the seeds)
    with h5py.File(out / "sea.h5", "r") as f:
        sea_power, sea_status = f["mean_power"][()], f["status"][()]
        assert f["hm0_record"].shape == sea_power.shape
    with h5py.File(out / "sea_schedule.h5", "r") as f:
        np.testing.assert_array_equal(f["wave.significant_height"][()], [0.05, 0.1])
        sea_tuned, sea_best = f["objective"][()], f["cube_best"][()]
    assert np.all(sea_status == 0)
    np.testing.assert_allclose(sea_best, sea_power.mean(axis=-1).max(axis=-1), rtol=1e-12)
    assert np.all(sea_tuned >= sea_best)
    # the mission budgets: the grid's best cell and the schedule on net power, the sea's
    # schedule on the gross (the tuner's objective over seeds)
    import json

    from gyrowave.budget import GROSS_KIND, NET_KIND

    books = json.loads((out / "mission.json").read_text())
    cell, sched, sea = books.values()
    assert cell["harvested_power"] == net[j] and cell["power_kind"] == NET_KIND
    assert cell["source"]["cell_index"] == [int(i) for i in j]
    assert sched["harvested_power"] == np.max(tuned) and sched["power_kind"] == NET_KIND
    assert sea["harvested_power"] == np.max(sea_tuned) and sea["power_kind"] == GROSS_KIND
    assert cell["recharge_time"] == pytest.approx(648.0 / net[j], rel=1e-12)  # Delphin2
    assert "mission budget, the grid's best cell (by net power):" in text
    # a second demo resumes the finished cube instead of recomputing it
    assert main(["demo", "--quiet", "--out", str(out)]) == 0
    again = capsys.readouterr().out
    assert again.count("8 cells, 0 failed") == 1 and again.count("1 cells, 0 failed") == 2
    assert again.count("4 cells, 0 failed") == 1  # the sea
    assert "computed in" not in again  # none recomputed
    with h5py.File(out / "paper_grid.h5", "r") as f:
        assert f.attrs["cells_computed"] == 8 and f.attrs["runs"] == 2  # a no-op resume adds 0


def test_an_interrupted_demo_stops_its_helpers(small_grid, tmp_path, monkeypatch):
    """Ctrl-C in the main thread (here at the headline run, once the schedule's tuning has
    begun on its helper thread) stops the demo: the tuner stops at its next iteration
    instead of finishing and writing the schedule, and the interruption reaches the
    caller."""
    import threading

    from gyrowave import tuning as tuner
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
