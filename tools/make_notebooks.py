# ruff: noqa: E501  (notebook cell text, kept as the cells read)
"""Write the notebooks of notebooks/ (stored without outputs; tests/test_notebooks.py runs them).

    python tools/make_notebooks.py

Edit the cells here and regenerate, or edit the notebooks in Jupyter and strip their outputs
(``jupyter nbconvert --clear-output --inplace notebooks/*.ipynb``) before committing.
"""

import json
import os
import re
from pathlib import Path

import nbformat as nbf

HERE = Path(__file__).resolve().parent
OUT = Path(os.environ.get("GYROWAVE_NOTEBOOKS_OUT", HERE.parent / "notebooks"))
# The measured numbers of the notebooks' text, pinned: tests/test_documented_numbers.py
# measures each (GYROWAVE_REPIN=1 there rewrites this file from the measurements; then
# regenerate the notebooks with this script).
NUMBERS = json.loads((HERE / "notebook_numbers.json").read_text())
code = nbf.v4.new_code_cell


def md(text):
    """A markdown cell; ``{{name}}`` is the pinned number ``name`` of notebook_numbers.json."""
    return nbf.v4.new_markdown_cell(re.sub(r"\{\{(\w+)\}\}",
                                           lambda m: NUMBERS[m.group(1)]["text"], text))


QUICK = '''import os

# GYROWAVE_QUICK=1 (set by the test suite) shortens every run and grid; unset it for the
# full-length study (Table I: 200 s runs, statistics from 100 s).
QUICK = os.environ.get("GYROWAVE_QUICK") == "1"
SHORT = ({"simulation.duration": 30.0, "simulation.average_from": 15.0, "simulation.ramp": 5.0}
         if QUICK else {})'''


def write(name, cells):
    nb = nbf.v4.new_notebook()
    nb.cells = cells
    for i, cell in enumerate(nb.cells):
        cell.id = f"cell-{i:02d}"  # stable ids: regenerating changes only what changed
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nb.metadata["language_info"] = {"name": "python"}
    nbf.validate(nb)
    nbf.write(nb, OUT / name)


write("01-quickstart.ipynb", [
    md("# gyrowave quickstart\n\nOne run, one sweep, one figure, in the Python API. Every "
       "function used here has a command-line twin (`gyrowave simulate`, `gyrowave sweep`, "
       "`gyrowave plot`)."),
    code(QUICK),
    md("## One run\n\nThe paper's headline case: ω = 4.76 rad/s, B_g = 0.3 N m s, 30 000 rpm, "
       "a {{amplitude}} m regular wave. Overrides are a mapping of `section.key` to a value; every key "
       "not given takes its Table I default."),
    code('''import gyrowave

run = gyrowave.simulate(None, {"wave.omega": 4.76, "pto.damping": 0.3,
                               "flywheel.spin_rpm": 30000.0, **SHORT})
print(run.summary_line())
print(f"mean power {run.mean_power:.3g} W of an absorption limit {run.power_bound:.3g} W")
assert run.ok and 0 < run.mean_power < run.power_bound  # no passive absorber beats the limit'''),
    md("A run file reads back as an xarray Dataset with time `t` [s] as its dimension."),
    code('''import tempfile, pathlib

path = pathlib.Path(tempfile.mkdtemp()) / "run.h5"
run.to_hdf5(path)
ds = gyrowave.open_run(path)
assert (ds["power"].values == run.power).all()
ds'''),
    md("## One sweep\n\n`axes` is the same mapping as a config file's `[sweep.axes]`: a list "
       "of values, or `{start, stop, num, spacing}`. With `out=None` the cube stays in memory "
       "(an `xarray.Dataset` whose dimensions are the swept config keys)."),
    code('''axes = {"wave.omega": {"start": 3.0, "stop": 5.7, "num": 4 if QUICK else 12},
        "pto.damping": {"start": 0.1, "stop": 10.0, "num": 3 if QUICK else 10,
                        "spacing": "log"}}
cube = gyrowave.sweep(axes=axes, overrides={"flywheel.spin_rpm": 40000.0, **SHORT})
print(cube.attrs["summary_line"])
best = cube["mean_power"].where(cube["status"] == gyrowave.STATUS_OK).argmax(...)
print({k: float(cube[k][v]) for k, v in best.items()})
cube'''),
    md("## One figure\n\nEvery figure function returns a matplotlib Figure; "
       "`gyrowave.plots.save(fig, 'map.pdf')` writes it (PNG, SVG or PDF)."),
    code('''from gyrowave import plots

fig = plots.power_map(cube)
fig'''),
])

write("02-paper-reproduction.ipynb", [
    md("# The source paper, figure by figure\n\n"
       "N. C. Townsend and R. A. Shenoi, *Recharging autonomous underwater vehicles from "
       "ambient wave induced motions* (OCEANS 2013 MTS/IEEE). Each section draws gyrowave's "
       "counterpart of one figure and says where and why it differs. Two differences run "
       "through all of them:\n\n"
       "* **Hydrodynamics.** The paper used the panel code THARBM for a hull \"just below the "
       "surface\"; gyrowave uses Capytaine for a capsule hull with its axis {{submergence}} m deep "
       "(`hydro.submergence`, an assumption: the paper gives no depth).\n"
       "* **The coupling.** The paper's precession equation (eq. 9) carries the gyroscopic "
       "coupling with the sign that creates energy; gyrowave's default is the energy-"
       "consistent reading (`simulation.coupling = \"conservative\"`), and `\"published\"` "
       "reproduces the paper's. Where the paper reports nonlinear, high-power responses they "
       "come from the published reading (see the last sections and docs/theory.md)."),
    code(QUICK + '''

import numpy as np
import gyrowave
from gyrowave import plots'''),
    md("## Figs. 5-6: excitation moment and hydrodynamic coefficients\n\n"
       "Same shape as the paper's: an excitation moment that rises with ω and a radiation "
       "damping B55 that is tiny at low frequency (the hull is deep relative to long waves). "
       "Magnitudes differ with the depth and the solver (THARBM vs Capytaine); gyrowave's "
       "table is checked against analytic added masses in tests/test_hydro_bem.py."),
    code("plots.hydro()"),
    md("## Fig. 7: the numerical model against the exact solution (no gyroscope)\n\n"
       "As in the paper, R² ≥ 0.9999 at every frequency. gyrowave compares with the exact "
       "solution from rest *including* the ramp's transient, not only the steady state of "
       "eq. 13; near the pitch natural frequency, where B55 is tiny, that transient never "
       "decays, so the steady-state amplitude alone is not the right oracle there."),
    code('''fig = plots.verification(overrides=SHORT, omegas=np.linspace(0.5, 8.0, 8 if QUICK else 24))
assert fig.gyrowave_data["r2"].min() > 0.9999
fig'''),
    md("## Fig. 8: convergence\n\n"
       "The paper used MATLAB's ODE45 at tolerance 1e-10. gyrowave's default is a fixed-step "
       "exponential integrator (exprk4), compared here with diffrax's adaptive Tsit5 and "
       "Dopri8 over steps and tolerances. Panel (d) tests the paper's point about nonlinear "
       "responses (two settings drifting apart): at this case (B_g = 0.3 N m s, 30 000 rpm) "
       "exprk4 and the tightest Tsit5 stay within about {{fig8_divergence}}° of each other over 200 s in "
       "both readings (we measured the same, < {{fig8_published_low_damping}}°, at B_g = 0.05 and 0.1 N m s in the "
       "published reading), so the divergence of the paper's Fig. 8(d) is not reproduced at "
       "these cases; what made the paper's trajectories drift apart is not known here."),
    code('''plots.convergence(overrides=SHORT, substeps=(2, 3, 12) if QUICK else (2, 3, 6, 12, 24),
                  rtols=(1e-6, 1e-10) if QUICK else (1e-4, 1e-6, 1e-8, 1e-10))'''),
    md("## Fig. 9: precession over spin rates\n\n"
       "The paper's caption gives ω = 0.7 Hz, its text 4.76 rad/s; gyrowave uses 4.76 rad/s "
       "and B_g = 0.3 N m s. In the energy-consistent reading the precession stays linear "
       "over the whole spin range at this damping (one dominant frequency, a third harmonic "
       "under {{fig9_third_harmonic}} % of it, within {{fig9_min}}-{{fig9_max}}° at 40 000 rpm). With the published coupling (second "
       "figure) the precession grows to {{fig9_published_min}}-{{fig9_published_max}}° at 40 000 rpm, with a third harmonic of {{fig9_published_third_harmonic}} % "
       "and further components up to {{fig9_published_further}} % of the main one: the growing multi-frequency "
       "content of the paper's Fig. 9(b). Excursions beyond 0-180°, which the paper reports "
       "at its highest spins, do not appear at this case in either reading (200 s runs)."),
    code('''spins = np.arange(10000.0, 40001.0, 10000.0 if QUICK else 2500.0)
plots.precession(overrides=SHORT, spins=spins)'''),
    code('''plots.precession(overrides={**SHORT, "simulation.coupling": "published"}, spins=spins)'''),
    md("## Fig. 10: linear and nonlinear responses\n\n"
       "Fig. 10's pair (ω = 0.7 Hz, B_g = 0.2 N m s, 15 000 and 30 000 rpm), zoomed on the "
       "last periods so the waveform is visible. As the paper notes, the power oscillates at "
       "twice the precession frequency."),
    code('''plots.response(overrides=SHORT)'''),
    code('''plots.response(overrides={**SHORT, "simulation.coupling": "published"})'''),
    md("## Fig. 11: power over frequency, damping and spin\n\n"
       "The paper plots the rms power; `metric=\"rms_power\"` does the same (mean power is what "
       "a battery receives). The paper's grid is 50 × 20 × 8 cells of 200 s (`gyrowave demo` "
       "sweeps it in well under a minute); here a coarser one. Energy-consistent powers stay "
       "below a quarter of the absorption limit ({{grid_max_share}} % at most, at {{grid_max_share_omega}} rad/s; the best cell, "
       "{{best_cell_mean_power}} W at {{best_cell_omega}} rad/s, reaches {{best_cell_share}} %); the paper's \"high power at low frequencies and "
       "small damping\" is absent."),
    code('''axes = {"wave.omega": {"start": 0.88, "stop": 5.7, "num": 6 if QUICK else 50},
        "pto.damping": {"start": 0.1, "stop": 10.0, "num": 4 if QUICK else 20, "spacing": "log"},
        "flywheel.spin_rpm": [20000.0, 40000.0] if QUICK else list(np.linspace(5000, 40000, 8))}
cube = gyrowave.sweep(axes=axes, overrides=SHORT)
plots.power_map(cube, "rms_power")'''),
    md("## Fig. 12: low frequency\n\n"
       "ω = 0.16 Hz, 35 000 rpm, B_g = 1 and 0.2 N m s, in both readings. In the energy-"
       "consistent reading the precession barely moves (the hull hardly pitches in long "
       "waves: little to harvest). The published reading produces the paper's large, "
       "irregular precession: its power is energy the coupling term creates."),
    code('''plots.low_frequency(overrides=SHORT,
                    spectrum_dampings=np.geomspace(0.1, 10, 3 if QUICK else 9))'''),
    md("## The finding: both readings on one grid\n\n"
       "The published reading's power, beside the energy-consistent one and the share of the "
       "dissipated energy that its coupling creates; at high frequency it even exceeds the "
       "absorption limit, which no passive absorber can."),
    code('''grid = {"sweep.axes.wave.omega": {"start": 0.88, "stop": 5.7, "num": 4 if QUICK else 25},
        "sweep.axes.pto.damping": {"start": 0.1, "stop": 10.0, "num": 3 if QUICK else 10,
                                   "spacing": "log"}}
plots.coupling(overrides={**SHORT, **grid})'''),
])

write("03-design-study.ipynb", [
    md("# Design study: what the harvester gives an AUV\n\n"
       "A sweep of wave frequency × PTO damping at the highest spin, the damping tuned "
       "between the grid points for every sea (a control schedule, `gyrowave.tune`), and "
       "what that power means for a battery."),
    code(QUICK + '''

import numpy as np
import gyrowave
from gyrowave import plots'''),
    md("## The sweep"),
    code('''axes = {"wave.omega": {"start": 2.0, "stop": 5.7, "num": 4 if QUICK else 30},
        "pto.damping": {"start": 0.1, "stop": 10.0, "num": 4 if QUICK else 24, "spacing": "log"}}
import tempfile
from pathlib import Path

cube_path = Path(tempfile.mkdtemp()) / "design.h5"  # a file, so that the tuner can start from it
cube = gyrowave.sweep(axes=axes, overrides={"flywheel.spin_rpm": 40000.0, **SHORT}, out=cube_path)
assert (cube["status"] == gyrowave.STATUS_OK).all()
plots.power_map(cube)'''),
    md("## The best damping in each sea\n\n"
       "For each wave frequency the damping with the highest mean power, the power, and the "
       "share of the absorption limit it reaches: `gyrowave.summary`, the table that "
       "`gyrowave summary design.h5 --per wave.omega` prints (with units; `.to_csv(path)` "
       "writes it, `.to_dataframe()` gives it to pandas)."),
    code('''table = gyrowave.summary(cube_path, per="wave.omega")
assert all(s < 1 for s in table.column("share_of_limit"))  # energy-consistent: never beyond the limit
table'''),
    md("## Tuning between the grid points: the schedule\n\n"
       "The grid's best cell in each sea is only as good as the grid is fine. `gyrowave.tune` "
       "starts from the cube's best cells and climbs the power by its gradient (forward-mode "
       "autodiff through the same solve), separately for every frequency and all at once: "
       "the control schedule a harvester needs as the sea changes. Every tuned frequency is "
       "at least as good as its best cell."),
    code('''sched = gyrowave.tune(source=cube_path, tune={"pto.damping": (0.1, 10.0)}, per="wave.omega")
print(sched.summary_line())
assert (sched.mean_power >= sched.cube_best).all()
assert (sched.mean_power <= sched.power_bound).all()
plots.schedule(sched)'''),
    md("## What it means for the battery\n\n"
       "Assumptions (change them to your vehicle): the paper notes batteries are typically "
       "about 20 % of an AUV's mass; for this {{vehicle_mass}} kg vehicle that is about {{battery_mass}} kg of lithium-ion "
       "cells at about 150 Wh/kg, i.e. roughly {{battery_energy}} kWh. The harvester runs only while the AUV "
       "sits in the waves ({{amplitude}} m amplitude, the paper's case). The time to recharge is the "
       "battery energy over the mean power; the energy per day is the mean power over 24 h. "
       "Spinning the flywheel costs bearing and motor losses that this model does not "
       "include, so these are upper bounds."),
    code('''BATTERY_WH = 0.20 * 84.0 * 150.0  # [Wh]: 20 % of the mass, 150 Wh/kg (assumed)
best = table.to_dataframe().set_index("wave.omega [rad/s]")
battery = best[["pto.damping [N m s]", "mean_power [W]"]].copy()
battery["tuned B_g [N m s]"] = sched.values["pto.damping"]
battery["tuned mean power [W]"] = sched.mean_power
p = battery["tuned mean power [W]"]
battery["energy per day [Wh]"] = 24.0 * p
battery["days to recharge from empty"] = BATTERY_WH / (24.0 * p)
print(f"battery {BATTERY_WH:.0f} Wh; best case {p.max():.2f} W = {24 * p.max():.0f} Wh/day, "
      f"{BATTERY_WH / (24 * p.max()):.0f} days for a full charge")
battery.round(3)'''),
    md("A few watts in {{amplitude}} m waves: a trickle charge that extends a mission by a fraction "
       "of the battery per day at the best frequencies and damping, not a fast recharge. "
       "Power grows with the square of the wave amplitude (sweep `wave.amplitude` to see it), "
       "so larger seas matter more than any setting of the device."),
])
print(f"-> {OUT}")
