"""``gyrowave demo``: the paper's study end to end on the embedded defaults.

1. The paper's grid (Fig. 11: omega 0.88-5.7 rad/s x 50, B_g 0.1-10 N m s log x 20, spin
   5 000-40 000 rpm x 8; 8 000 cells of 200 s) swept into ``DIR/paper_grid.h5``, and every
   other omega and B_g of its 40 000 rpm plane again with the published and the literal
   couplings (``DIR/published_40000rpm.h5``, ``DIR/literal_40000rpm.h5``, 250 cells each);
   an interrupted demo resumes where it stopped.
2. The headline case (Fig. 9: omega 4.76 rad/s, B_g 0.3 N m s, 30 000 rpm) in the three
   readings, as run files.
3. Figures beside the cube: ``power_map.png`` (the grid), ``coupling.png`` (the three
   readings on the 40 000 rpm plane, with the energy the published coupling creates),
   ``response.png`` (the headline case, a zoom on a few periods and the spectra) and
   ``low_frequency.png`` (0.88 rad/s, B_g 0.1 N m s, 40 000 rpm in both readings: the
   paper's "high power at low frequencies").
4. The control schedule: B_g (0.1-10 N m s) and the spin (5 000-40 000 rpm) tuned at
   every frequency of the grid from its best cells (``gyrowave tune --from paper_grid.h5
   --per wave.omega``), into ``DIR/schedule.h5`` and ``schedule.png``.
5. The headline: the best mean power, where it is, and the absorption limit there; what
   the schedule gains over the grid.
6. Losses and the mission (issue 19): every phase runs with the illustrative losses of
   :data:`DEMO_LOSSES` (a generator efficiency, a spin motor's bearing torque and efficiency;
   no friction, so the gross power and the figures are the lossless ones), so every cube
   and run carries the electrical and the net power; the sweep's best cell is the best by
   net power, the schedule is tuned for the net power (``tune --objective net_power``), and
   the mission budget (``gyrowave mission``) of the grid's best cell, of the schedule and of
   the sea's schedule is printed and written to ``DIR/mission.json``.
7. One irregular sea (issue 18): JONSWAP at Tp 2.5 s over three Hs and two seeds, at two
   dampings (:data:`SEA`, :data:`SEA_GRID`; short records), into ``DIR/sea.h5``, and its
   schedule, B_g and the spin tuned per Hs for the mean over the seeds of the mean power
   (``tune --from sea.h5 --per wave.significant_height``; over seeds the tuner takes the
   gross power only), into ``DIR/sea_schedule.h5``.
"""

from __future__ import annotations

import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from .config import ConfigError, load_config
from .study.grid import sweep_spec

# cells per compiled call of every demo sweep: the grid and the published plane (250 cells)
# then share one compiled program
CHUNK = 256
READINGS = ("conservative", "literal", "published")
HEADLINE = ["wave.omega=4.76", "pto.damping=0.3", "flywheel.spin_rpm=30000"]
PAPER_GRID = {"axes": {
    "wave.omega": {"start": 0.88, "stop": 5.7, "num": 50},
    "pto.damping": {"start": 0.1, "stop": 10.0, "num": 20, "spacing": "log"},
    "flywheel.spin_rpm": {"start": 5000.0, "stop": 40000.0, "num": 8},
}}
COUPLING_RPM = 40000.0
LOW_FREQUENCY = {"wave.omega": 0.88, "flywheel.spin_rpm": 40000.0}
LOW_FREQUENCY_DAMPING = 0.1
SCHEDULE_TUNE = {"pto.damping": (0.1, 10.0), "flywheel.spin_rpm": (5000.0, 40000.0)}
# Illustrative losses, NOT measured for this device: no bearing, windage, friction or drive
# figures for ISWEC's gyroscope or a flywheel of this size were found (docs/theory.md section
# 14, "Typical values"); orders of magnitude only: a generator of efficiency 0.9 and a spin
# drive of efficiency 0.9 (brushless drives reach 0.8 to 0.95), a precision bearing pair's
# friction torque 2e-4 N m (1e-4 to 1e-3 N m). No gimbal friction: the motion, the gross
# power and the figures stay the lossless ones. gyrowave's defaults stay the ideal device.
DEMO_LOSSES = {"pto.efficiency": 0.9, "flywheel.bearing_torque": 2e-4,
               "flywheel.motor_efficiency": 0.9}
OBJECTIVE = "net_power"  # the schedules' objective, with the losses
# one start per value (the cube's best cell there): with the net power the spin's optimum
# leaves the bound and the starts iterate; on the paper grid one start gives the schedule
# that four do (the same schedule line: net power range, bounds, convergence, gains,
# 2026-12-18) at a sixth of the tuning time (25 s against 145 s in the demo, loaded 2 cores)
SCHEDULE_SETTINGS = {"starts": 1}
# The irregular sea: JONSWAP (gamma 3.3) at Tp 2.5 s; short records (40 components on
# 0.2-8 rad/s, T_r = 32.2 s; two repeat periods averaged after 15 s), the radiation with
# memory; Hs below the trough limit of the default hull (docs/theory.md section 11)
SEA = {"wave.spectrum": "jonswap", "wave.peak_period": 2.5, "wave.gamma": 3.3,
       "wave.significant_height": 0.1, "wave.components": 40, "simulation.duration": 80.0,
       "simulation.average_from": 15.0, "simulation.ramp": 10.0,
       "simulation.radiation": "state-space"}
SEA_GRID = {"axes": {"wave.significant_height": [0.05, 0.1, 0.15],
                     "pto.damping": [0.3, 3.0], "wave.seed": [0, 1]}}
SEA_PER = "wave.significant_height"
# over a cube's seeds the tuner takes the mean of mean_power only (gyrowave.tuning.tuner): the
# sea's schedule is tuned for the gross power, its net power left to its cube
SEA_OBJECTIVE = "mean_power"


PHASES = ("the paper's grid", "the headline case in three readings",
          "the 40 000 rpm plane in the published and literal readings",
          "the control schedules (tuned beside the sweeps) and the irregular sea",
          "the figures and the mission budget")


def _phase(progress, i: int) -> None:
    """One line on stderr as phase ``i`` (0-based) of :data:`PHASES` starts, wherever a
    progress bar would be drawn (:func:`gyrowave.progress.bar_kind`; not with --quiet)."""
    from .progress import bar_kind

    if bar_kind(progress) is not None:
        print(f"gyrowave demo: phase {i + 1} of {len(PHASES)}: {PHASES[i]}", file=sys.stderr,
              flush=True)


def _sweep(cfg, spec, path: Path, progress):
    from .study.sweeper import run_sweep

    try:
        return run_sweep(cfg, spec, path, resume=path.exists(), progress=progress)
    except ConfigError:  # a cube from another version of the demo: start again
        return run_sweep(cfg, spec, path, overwrite=True, progress=progress)


class _Stopped(Exception):
    """The demo's main thread stopped (Ctrl-C or an error): the helpers stop too."""


def _warm_up(readings: dict, per_values: int) -> None:
    """While the main thread compiles and sweeps the grid, compile what follows it: the
    literal reading's sweep program (its first-order form is a program of its own) and the
    schedule's forward-mode evaluation (``per_values`` lanes, one start each)."""
    from .edge import prepare
    from .solvers.batch import broadcast_params, precompile
    from .tuning import warm_up

    plan = prepare(readings["literal"])
    precompile(broadcast_params(plan.params, {}, n=CHUNK), plan.table, plan.settings)
    warm_up(readings["conservative"], SCHEDULE_TUNE, lanes=per_values, objective=OBJECTIVE)


def _schedule(cube_path: Path, out: Path, stop: threading.Event, per: str = "wave.omega",
              name: str = "schedule.h5", objective: str = OBJECTIVE):
    """The schedule tuned from ``cube_path`` per value of ``per`` for ``objective`` (its
    cube's config: the losses), into ``out / name``."""
    from .tuning import tune

    def check(*_):  # called every iteration
        if stop.is_set():
            raise _Stopped

    sched = tune(None, tune=SCHEDULE_TUNE, source=cube_path, per=per, objective=objective,
                 settings=SCHEDULE_SETTINGS, progress=check)
    sched.to_hdf5(out / name)
    return sched


def losses_line() -> str:
    """What the demo's losses are and where their numbers come from (one line)."""
    return ("losses (illustrative orders of magnitude, not measured for this device; "
            "docs/theory.md section 14): " + ", ".join(f"{k} = {v:g}" for k, v in
                                                       DEMO_LOSSES.items())
            + "; no gimbal friction (the gross power is the lossless model's)")


def _sea(cfg, out: Path, progress):
    """The irregular sea's cube (:data:`SEA` over :data:`SEA_GRID`, with ``cfg``'s losses)."""
    from .study.sweeper import summary_line

    sea_cfg = cfg.replace(**SEA)
    spec = sweep_spec(SEA_GRID, sea_cfg)
    summary = _sweep(sea_cfg, spec, out / "sea.h5", progress)
    print(summary_line(summary, out / "sea.h5"))
    return summary


def _missions(out: Path, sources: dict) -> None:
    """The mission budget (gyrowave mission, the [mission] defaults: the paper's Delphin2
    example) of each of ``sources`` (label -> file), printed and written to
    ``out / mission.json``."""
    import json

    from .budget import mission

    books = {}
    for label, path in sources.items():
        m = mission(source=path)
        books[label] = m.to_dict()
        print(f"mission budget, {label}:\n{m.table()}")
    (out / "mission.json").write_text(json.dumps(books, indent=2, allow_nan=False) + "\n")
    print(f"-> {out / 'mission.json'}")


def _schedule_line(sched, label: str) -> str:
    """One line: the schedule's objective against the cube's best cell at each value (a
    difference [W]: a net power may be negative), and where the tuned spin sits."""
    key, values = sched.per
    gain = sched.objective - sched.cube_best
    spin = np.asarray(sched.values["flywheel.spin_rpm"], float)
    k = int(np.nanargmax(sched.objective))
    on_bound = int(np.sum(spin >= SCHEDULE_TUNE["flywheel.spin_rpm"][1] * (1 - 1e-9)))
    what = sched.objective_name.replace("_", " ")
    return (f"{label}: tuned at each of {len(values)} values of {key} for the {what}, "
            f"{np.nanmin(gain):+.3g} to {np.nanmax(gain):+.3g} W over the cube's best cell "
            f"there (best at {key} = {values[k]:g}: {what} {sched.objective[k]:.3g} W"
            + (f", gross {sched.mean_power[k]:.3g} W" if what != "mean power" else "")
            + f"); tuned spin {np.nanmin(spin):.0f} to "
            f"{np.nanmax(spin):.0f} rpm, on the 40 000 rpm bound at {on_bound} of them")


def _draw(make, path: Path, *args, **kw):
    from . import plots

    fig = make(*args, **kw)
    data = getattr(fig, "gyrowave_data", None)
    return plots.save(fig, path), data


def run_demo(out: Path, progress: bool | None = None) -> int:
    """The whole study (module docstring) into ``out``; returns the exit status (1 if a
    cell or run failed, or the schedule fell below a grid cell).

    Two helper threads work beside this one, so that a CPU compiles, tunes or draws while
    the other computes: ``tuner`` compiles the later phases' programs while the grid is
    swept, then tunes the schedule from the cube; ``draw`` renders the figures (the only
    thread that uses matplotlib). Ctrl-C or an error stops them at their next step.
    """
    out.mkdir(parents=True, exist_ok=True)
    stop = threading.Event()
    with ThreadPoolExecutor(1, "gyrowave-demo-tuner") as tuner, \
            ThreadPoolExecutor(1, "gyrowave-demo-draw") as draw:
        try:
            return _study(out, progress, tuner, draw, stop)
        except BaseException:
            stop.set()
            for pool in (tuner, draw):
                pool.shutdown(wait=False, cancel_futures=True)
            raise


def _study(out: Path, progress, tuner, draw, stop: threading.Event) -> int:  # long: the phases
    from . import plots
    from .api import open_cube
    from .study.run import simulate
    from .study.sweeper import summary_line

    cfg = load_config(None, DEMO_LOSSES)
    print(losses_line())
    readings = {c: cfg.replace(**{"simulation.coupling": c}) for c in READINGS}
    # the grid with the chaos indicator (the exponent and the regime of every cell, theory
    # section 15; exprk4 and regular waves only, so the readings' planes and the sea do without)
    grid_cfg = cfg.replace(**{"simulation.lyapunov": True})
    spec = sweep_spec({**PAPER_GRID, "chunk_size": CHUNK}, grid_cfg)
    warmed = tuner.submit(_warm_up, readings, len(dict(spec.axes)["wave.omega"]))
    cube_path = out / "paper_grid.h5"
    _phase(progress, 0)
    summary = _sweep(grid_cfg, spec, cube_path, progress)
    print(summary_line(summary, cube_path))
    figures = [draw.submit(_draw, plots.power_map, out / "power_map.png", cube_path)]
    scheduled = tuner.submit(_schedule, cube_path, out, stop)

    results = {}
    _phase(progress, 1)
    for coupling in READINGS:
        r = simulate(load_config(None, [*HEADLINE, f"simulation.coupling={coupling}",
                                        *(f"{k}={v!r}" for k, v in DEMO_LOSSES.items())]))
        path = out / f"run_{coupling}.h5"
        r.to_hdf5(path)
        results[coupling] = r
        print(f"{r.summary_line()} -> {path}")
    labels = {f"{plots.style.COUPLING_NAMES[c]}": r for c, r in results.items()}
    low = draw.submit(_draw, plots.low_frequency, out / "low_frequency.png",
                      overrides=LOW_FREQUENCY, dampings=(LOW_FREQUENCY_DAMPING, 1.0))
    figures += [draw.submit(_draw, plots.response, out / "response.png", labels), low]

    # every other omega and B_g of the 40 000 rpm plane, again in the published and the
    # literal readings (the published automatic step is 4x finer, so the full plane would
    # double the demo's time)
    cons = open_cube(cube_path)
    plane = {"wave.omega": [float(v) for v in cons["wave.omega"].values[::2]],
             "pto.damping": [float(v) for v in cons["pto.damping"].values[::2]],
             "flywheel.spin_rpm": [COUPLING_RPM]}
    planes, summaries = {}, [summary]
    _phase(progress, 2)
    for reading in ("published", "literal"):
        r_cfg = readings[reading]
        r_path = out / f"{reading}_{COUPLING_RPM:.0f}rpm.h5"
        r_spec = sweep_spec({"axes": plane, "chunk_size": CHUNK}, r_cfg)
        r_summary = _sweep(r_cfg, r_spec, r_path, progress)
        print(summary_line(r_summary, r_path))
        planes[reading], summaries = r_path, [*summaries, r_summary]
    if COUPLING_RPM in cons["flywheel.spin_rpm"].values:
        cons_plane = cons.sel({"wave.omega": plane["wave.omega"],
                               "pto.damping": plane["pto.damping"],
                               "flywheel.spin_rpm": [COUPLING_RPM]})
        cubes = {"conservative": cons_plane, **{k: open_cube(v) for k, v in planes.items()}}
        full = float(cons["mean_power"].sel({"flywheel.spin_rpm": COUPLING_RPM}).max())
        note = (f"every other ω and B_g of {cube_path.name} at {COUPLING_RPM:g} rpm (its best "
                f"cell there, {full:.3g} W, lies between these)")
        figures.append(draw.submit(_draw, plots.coupling, out / "coupling.png", cubes,
                                   note=note))

    _phase(progress, 3)
    summaries.append(_sea(cfg, out, progress))  # while the tuner tunes the grid's schedule
    sea_scheduled = tuner.submit(_schedule, out / "sea.h5", out, stop, SEA_PER,
                                 "sea_schedule.h5", SEA_OBJECTIVE)
    sched = scheduled.result()
    warmed.result()  # done before the schedule began; raises what it raised, if anything
    print(f"{sched.summary_line()} -> {out / 'schedule.h5'}")
    figures.append(draw.submit(_draw, plots.schedule, out / "schedule.png",
                               out / "schedule.h5"))
    sea_sched = sea_scheduled.result()
    print(f"{sea_sched.summary_line()} -> {out / 'sea_schedule.h5'}")
    _phase(progress, 4)
    low_data = low.result()[1]
    paths = [f.result()[0] for f in figures]
    _headlines(cons, summary, results, low_data)
    print(_schedule_line(sched, "schedule"))
    print(_schedule_line(sea_sched, "sea schedule (mean over the seeds)"))
    print("figures: " + ", ".join(str(f) for f in paths))
    _missions(out, {"the grid's best cell (by net power)": cube_path,
                    "the schedule (its best frequency)": out / "schedule.h5",
                    "the sea's schedule (its best Hs)": out / "sea_schedule.h5"})
    failed = sum(sum(s["failed"].values()) for s in summaries)
    ok = all(r.ok for r in results.values()) and all(
        bool(np.all(s.objective >= s.cube_best)) for s in (sched, sea_sched))
    return 0 if failed == 0 and ok else 1


def _headlines(cons, summary: dict, results: dict, low_data: dict) -> None:
    """The headline lines: the grid's best gross and net cells, the headline case in two
    readings (gross and net), the low-frequency claim."""
    ok = cons["status"] == 0
    gross = cons["mean_power"].where(ok)
    at = gross.where(gross == gross.max(), drop=True)
    where = ", ".join(f"{k} = {float(at[k].values[0]):g}" for k in gross.dims)
    best, bound = float(gross.max()), float(cons["power_bound"].where(gross == gross.max(),
                                                                      drop=True).values.flat[0])
    print(f"headline: best mean power {best:.3g} W at {where}; the absorption limit there is "
          f"{bound:.3g} W ({best / bound:.0%} of it)")
    b = summary.get("best")
    if b and "net_power" in b:
        where = ", ".join(f"{k} = {v:g}" for k, v in b["at"].items())
        print(f"with the losses: best net power {b['net_power']:.3g} W at {where} (gross "
              f"{b['mean_power']:.3g} W there; net = electrical less the spin motor's)")
    c, p = results["conservative"].summary, results["published"].summary
    print(f"headline case (Fig. 9): {c['mean_power']:.3g} W energy-consistent vs "
          f"{p['mean_power']:.3g} W with the published equations, whose coupling created "
          f"{p['energy_residual']:.0%} of the dissipated energy; with the losses the "
          f"energy-consistent case nets {c['net_power']:.3g} W (electrical "
          f"{c['electrical_power']:.3g} W, spin motor {c['spin_motor_power']:.3g} W)")
    i = list(low_data["dampings"]).index(LOW_FREQUENCY_DAMPING)
    lc, lp = (low_data["results"][k] for k in ("conservative", "published"))
    print(f"low frequency ({LOW_FREQUENCY['wave.omega']:g} rad/s, B_g "
          f"{LOW_FREQUENCY_DAMPING:g} N m s, {LOW_FREQUENCY['flywheel.spin_rpm']:g} rpm): "
          f"published {lp['mean_power'][i]:.3g} W mean ({lp['rms_power'][i]:.3g} W rms) vs "
          f"energy-consistent {lc['mean_power'][i]:.2g} W")
