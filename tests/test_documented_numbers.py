"""The numbers the README and docs/theory.md state, pinned: a change that moves one is seen.

Each expected value is written ONCE, below, as printed in the document it comes from (a
string, so its precision travels with it: "1.29" is checked to +-0.005, "6e-6" to +-5e-7,
"1470" to +-5). When the hydrodynamic table or the model changes on purpose, update the
value here and in the document together.

Runs use the defaults a user gets (``gyrowave.simulate``: exprk4 at its automatic step,
200 s), one lane each, so they share compiled code with the other test modules; the
numbers the documents quote for Tsit5, for the 8 000-cell paper grid (1-DOF, roll free at 26
and 52 substeps, Tsit5), for long windows and for free roll are marked slow (about 20 min
in all on 2 shared cores).
"""

import json
import math
import os
import re
from pathlib import Path

import numpy as np
import pytest

import gyrowave
from gyrowave.config import load_config
from gyrowave.edge import derived, system_params
from gyrowave.physics.analytic import _homogeneous, r_squared, ramped_response, steady_state
from gyrowave.solvers.batch import broadcast_params
from gyrowave.solvers.solve import STATUS_OK, STATUS_OUTSIDE_MODEL, STORED_STATUSES, SolverSettings

# ---- README.md ---------------------------------------------------------------------------
# "the energy-consistent model's best mean power is 5.24 W at ω = 4.72 rad/s, B_g = 2.34 N m s,
#  40 000 rpm, 15 % of the absorption limit there (35.6 W)"
BEST_CELL = {"wave.omega": "4.72", "pto.damping": "2.34", "flywheel.spin_rpm": "40000"}
BEST_MEAN_POWER_W = "5.24"  # 5.236 over whole periods (5.232 over [100, 200] s)
BEST_FRACTION_OF_LIMIT = "0.15"
BEST_POWER_BOUND_W = "35.6"
# "at ω = 0.88 rad/s, B_g = 0.1 N m s, 40 000 rpm the published equations give 0.77 W mean
#  (4.8 W rms) where the energy-consistent ones give 6e-6 W, and their energy audit shows
#  the coupling created twice the energy dissipated"
LOW_CELL = {"wave.omega": 0.88, "pto.damping": 0.1, "flywheel.spin_rpm": 40000.0}
LOW_PUBLISHED_MEAN_W = "0.77"
LOW_PUBLISHED_RMS_W = "4.8"
LOW_CONSERVATIVE_MEAN_W = "6e-6"
LOW_PUBLISHED_RESIDUAL = "2"
LOW_PUBLISHED_PITCH_DEG = "315"  # "the hull pitches 315°: far outside the model"
# "At the paper's headline case the energy-consistent equations harvest 1.30 W (absorption
#  limit 34.2 W, energy balance closed to 2.5e-9 with Tsit5 at rtol 1e-8, 1.6e-5 with the
#  default fixed-step integrator); the published ones give 6.45 W, 88 % of the dissipated
#  energy being created by the sign error."
HEADLINE = {"wave.omega": 4.76, "pto.damping": 0.3, "flywheel.spin_rpm": 30000.0}
HEADLINE_MEAN_W = "1.30"
HEADLINE_BOUND_W = "34.2"
HEADLINE_TSIT5_RESIDUAL = "2.5e-9"  # magnitude (was "2e-9": measured 2.54e-9, README updated)
HEADLINE_EXPRK4_RESIDUAL = "1.6e-5"  # magnitude (1.5e-5 with the table before the converged one)
HEADLINE_PUBLISHED_MEAN_W = "6.43"  # 6.45 over the former window [100, 200] s
HEADLINE_PUBLISHED_RESIDUAL = 0.87  # "87 %" (README) and "+0.87" (theory.md section 4)
# "At ω = 5.7 rad/s, B_g = 1 N m s, 40 000 rpm the published equations even beat the
#  absorption limit (16.5 W vs 12.0 W)"; tests/test_verification.py: conservative 2.15 W
LIMIT_CELL = {"wave.omega": 5.7, "pto.damping": 1.0, "flywheel.spin_rpm": 40000.0}
LIMIT_PUBLISHED_MEAN_W = "16.5"  # 16.48 over whole periods (16.45 over [100, 200] s)
LIMIT_BOUND_W = "12.0"
LIMIT_CONSERVATIVE_MEAN_W = "2.15"  # 2.1500: "2.1" (old table: 2.149) no longer holds

# ---- docs/theory.md section 3 --------------------------------------------------------------
MOMENTUM_N_M_S = {5000.0: "2.094", 30000.0: "12.566", 40000.0: "16.755"}
TOTAL_PITCH_INERTIA_476 = "41.96"  # M at 4.76 rad/s [kg m^2] (section 1)
GIMBAL_INERTIA = "0.0068"  # J [kg m^2]
# h^2 B_g / |Z_g|^2 at 4.76 rad/s, B_g = 0.3, K = 5, against B55 there
GYRO_PITCH_DAMPING = {30000.0: "42.1", 40000.0: "74.8"}
B55_476 = "29.4"  # 29.41 (29.5 linearly interpolated)
# +2.45 +- 2.44i 1/s, s = +1, 40 000 rpm
PUBLISHED_UNSTABLE_PAIR = ("2.45", "2.44")
H2_OVER_M_40000 = "6.69"  # N m

# ---- docs/theory.md section 4 --------------------------------------------------------------
# | conservative | -2.5e-9 | 1.30 W |  | published | +0.88 | 6.45 W |  (default cell, Tsit5)
SEC4_CONSERVATIVE_RESIDUAL = "-2.5e-9"  # was -2.3e-9: measured -2.54e-9, doc updated
# "At 40 000 rpm the conservative run gives -1.9e-9 and 1.35 W, and the published run gives
#  +1.05 and 13.0 W. At B_g = 10 and 40 000 rpm the conservative residual is 1e-14."
SEC4_40000_RESIDUAL = "-1.8e-9"  # was -1.8e-9: measured -1.88e-9, doc updated
SEC4_40000_MEAN_W = "1.35"
SEC4_40000_PUBLISHED_RESIDUAL = "1.05"
SEC4_40000_PUBLISHED_MEAN_W = "13.0"
SEC4_40000_PUBLISHED_PITCH_DEG = "10.9"  # "(outside the model, section 3.6: pitch 10.9°)"
# "1e-14" (was 8e-15; measured 1.1e-14): round-off, pinned as its order
SEC4_STIFF_RESIDUAL_BELOW = 1e-13
# "The default cell with no restoring drifts to β = π ... (computed: β = π from about 60 s,
#  mean power 0)"
NONE_LOCK_TIME_S = "60"  # "about": checked to +-10 s

# ---- docs/theory.md section 5 --------------------------------------------------------------
# "published P = 15.74 W, above the limit of 11.97 W, against 0.82 W conservative"
SEC5_CELL = {"wave.omega": 5.7, "pto.damping": 0.3, "flywheel.spin_rpm": 40000.0}
SEC5_PUBLISHED_MEAN_W = "15.70"  # 15.74 over the former window [100, 200] s
SEC5_CONSERVATIVE_MEAN_W = "0.82"
# at a = 0.1 m (34.20, 11.97, 6.80e3 with linear interpolation)
POWER_BOUND_W = {4.76: "34.23", 5.7: "11.98", 0.88: "7.09e3"}
B55_088 = "1.2e-6"  # 1.245e-6 (1.3e-6 linearly interpolated)
HASKIND_RATIO_RANGE = ("1.78", "2.00")  # on 0.88-4 rad/s, table frequencies

# ---- docs/theory.md section 6 --------------------------------------------------------------
PITCH_NATURAL_FREQUENCY = "0.490"  # rad/s, self-consistent
A55_AT_NATURAL = "23.37"
B55_AT_NATURAL = "7.9e-10"  # 8.9e-10 linearly interpolated
# omega: (2M/B55 [s], transient/steady amplitude at T_r, R^2 of the steady state on [100, 200])
SEC6_TABLE = {
    "0.490": ("9.9e10", "1.0", "-2000"),  # the natural frequency; R^2 there is ill-conditioned
    "0.6": ("6.4e9", "0.41", "0.853"),
    "0.88": ("6.3e7", "0.17", "0.971"),
    "2.0": ("7.1e3", "0.077", "0.994"),
    "3.77": ("15", "0.013", "1.000000"),
    "4.76": ("2.85", "0.075", "1.000000"),
}

# ---- docs/theory.md section 7 --------------------------------------------------------------
STIFF_EIGENVALUE = "-1470"  # 1/s at B_g = 10 N m s (40 000 rpm, 4.76 rad/s)
TSIT5_STIFF_STEPS = "109836"  # B_g = 10, 40 000 rpm (109 599 with the older table)
TSIT5_DEFAULT_STEPS = "22498"  # 22 309 with the table before the converged one
H_OVER_SQRT_MJ = "31.4"  # rad/s at 40 000 rpm
SPRING_ALONE = "27.1"  # sqrt(c/J) rad/s
FAST_MODE = "41.5"  # sqrt((K + h^2/M)/J) rad/s
CONSERVATIVE_FAST_PAIR = ("-22.3", "35.2")  # eigenvalues at B_g = 0.3, 40 000 rpm
CONSERVATIVE_FAST_MODULUS = "41.7"
LAMBDA_H_STIFF = "24.5"  # lambda h at B_g = 10, h = 1/60 s
PAPER_GRID_MAX_COUPLED = "43.2"  # rad/s
PAPER_GRID_MAX_PHASE = "0.72"  # omega h
# section 3.4: the literal reading's explicit rate (c + h^2/M)/B_g, its paper-grid maximum
# (B_g 0.1, 40 000 rpm, 5.7 rad/s) and h lambda at the default step 1/60 s
LITERAL_MAX_RATE = "126.7"  # 1/s (124.5 with the table before the converged one)
LITERAL_MAX_RATE_STEP = "2.11"
# "within 7.0e-5 of the reference in mean power (4e-5 at the fastest)" (exprk4, the cells of
# tests/test_readings.py); section 4: "1.0e-3 for the literal reading's roll moment at its
# fastest first-order rate" (was 6.8e-5 and 9.6e-4 with the table before the converged one)
LITERAL_WORST_MEAN_POWER_ERROR = "7.0e-5"
LITERAL_FASTEST_MEAN_POWER_ERROR = "4e-5"
LITERAL_FASTEST_ROLL_MOMENT_ERROR = "1.0e-3"

# ---- the three readings: README and docs/theory.md section 3.4 (same table) ----------------
# case: (conservative, literal, published, published energy_residual, limit), theory.md
# precision; README prints 5.8e-6 for the low-frequency passive readings and no residuals
BEST_READINGS_CELL = {"wave.omega": 4.72, "pto.damping": 2.34, "flywheel.spin_rpm": 40000.0}
READINGS = {
    "headline": (HEADLINE, ("1.299", "1.254", "6.43", "0.87", "34.2")),
    "best": (BEST_READINGS_CELL, ("5.237", "5.171", "12.5", "1.51", "35.5")),
    "low": (LOW_CELL, ("5.73e-6", "5.73e-6", "0.772", "1.93", "7090")),
    "limit": (LIMIT_CELL, ("2.146", "2.089", "16.5", "1.43", "12.0")),
}
README_LOW_PASSIVE_W = "5.7e-6"
# README: "moved ... by +0.6 % (conservative), +4.1 % (published) and +3.5 % (limit) at the
# headline case, and the paper grid's best cell from 5.157 W to 5.232 W (+1.5 %)"; the old
# values are those the documents printed with the 1080-panel table (history, not re-measured)
OLD_TABLE_HEADLINE = {"conservative": 1.293, "published": 6.191, "limit": 33.08}
# ... and the converged table's values the move was measured on, over the window [100, 200] s
# then used (measured with gyrowave at db7851d, before whole-period windows: history too)
OLD_WINDOW_HEADLINE = {"conservative": 1.30154, "published": 6.45083, "limit": 34.20}
TABLE_MOVE_PERCENT = {"conservative": "0.7", "published": "4.2", "limit": "3.4"}
OLD_TABLE_GRID_BEST_W = 5.157
GRID_BEST_4DIGITS_W = "5.236"  # over whole periods (5.237 over the former window)
# measured at db7851d, over the former window; the table move's "+1.5 %" was measured on it
OLD_WINDOW_GRID_BEST_W = 5.23662
TABLE_MOVE_GRID_BEST_PERCENT = "1.5"

# ---- assumption metrics: README and docs/theory.md section 4 --------------------------------
ROLL_MOMENT_RMS = "7.6"  # N m, headline (7.60 before the spline: now 7.5952 in the
# summary, 7.5938 from the series, either side of 7.595)
ROLL_MOMENT_PEAK = "10.8"  # N m, headline
PITCH_COUPLING_RMS = "25.0"  # N m, h beta_dot sin beta, headline
ROLL_OVER_PITCH_MOMENT = "0.30"  # "30 %"
ROLL_MOMENT_RMS_BEST = "5.45"  # 5.45 over the former window (the 2 omega ripple)
DRIVE_POWER_RMS = "6.77"  # W, headline
DRIVE_POWER_RMS_BEST = "8.25"
SPIN_CHANGE = "5.0e-5"  # max |phi_dot cos beta| / psi_dot over the window, headline
SPIN_CHANGE_BEST = "2.5e-5"
# theory.md section 4's settling table: cells ω 1.5/0.1/40 000, ω 2.5/0.3/20 000, headline,
# best; whole periods in the window from 100 s, and transient_share [%] by (T, start)
TRANSIENT_CELLS = ({"wave.omega": 1.5, "pto.damping": 0.1, "flywheel.spin_rpm": 40000.0},
                   {"wave.omega": 2.5, "pto.damping": 0.3, "flywheel.spin_rpm": 20000.0},
                   HEADLINE, "grid-best")
WINDOW_PERIODS = (22, 38, 74, 74)
TRANSIENT_SHARE_PERCENT = {
    (200, "rest"): ("0.46", "-0.12", "0.000", "0.000"),  # README: +0.46 %, 0.000 %
    (200, "steady"): ("-0.003", "-0.039", "0.000", "0.000"),
    (1600, "rest"): ("-0.028", "-0.001", "0.000", "0.000"),
}
POWER_DRIFT_PERCENT = ("-0.010", "0.002", "0.000", "0.000")  # rest, 200 s; README −0.010 %
# "The mean powers agree between the rest and the steady start to 1e-5 at these cells
#  (ω 1.5: 3.8785e-4 W; headline 1.3006 W; best cell 5.2405 W)"
STEADY_REST_AGREE = 1e-5
SETTLING_MEANS_W = {0: "3.8424e-4", 2: "1.2992", 3: "5.2362"}
# theory.md section 4: |integration_error| of exprk4 on the paper grid "at most 4.0e-5"
GRID_MAX_INTEGRATION_ERROR = "4.0e-5"
# section 7: "conservative energy residual at most 4.0e-5" (exprk4, the paper grid)
GRID_MAX_ENERGY_RESIDUAL = "4.0e-5"
# exprk4 against a Tsit5 (rtol 1e-8) cube of the paper grid, worst cell: README "within
# 4.4e-4 ... in mean power", theory.md section 7 also "5.3e-4 in peak power" (4.3e-4 and
# 5.2e-4 with the table before the converged one)
GRID_WORST_MEAN_POWER_ERROR = "4.4e-4"
GRID_WORST_PEAK_POWER_ERROR = "5.3e-4"
# of 8 000 paper-grid cells (exact count; 4 598 over the former window [100, 200] s, which
# was not whole periods, and 4 645 with the old table before that)
GRID_NOT_SETTLED = 511
GRID_NOT_SETTLED_ABOVE_1MW = (93, 7059)  # (94, 7063) before the spline table
GRID_NOT_SETTLED_HIGHEST_OMEGA = "2.75"  # rad/s
GRID_DRIFT_MAX_PERCENT = ("0.58", "0.54")  # every cell, the not-settled ones (README 0.54 %)
# theory.md: "their mean powers are within 0.70 % of the steady start's (median 0.011 %)"
GRID_STEADY_MOVE_PERCENT = ("0.70", "0.011")

# ---- docs/theory.md section 3.5 and README: free roll --------------------------------------
ROLL_HEADLINE_MEAN_W = "1.779"  # simulate, auto substeps (README: 1.30 W -> 1.78 W)
ROLL_HEADLINE_DRIVE_POWER_RMS = "135"  # W
ROLL_GRID_SUBSTEPS = 26
ROLL_BEST_CELL_W = "3.532"  # roll free at the 1-DOF best cell (README 3.53)
ROLL_GRID_MAX_W = "3.681"  # inside the model (README 3.68)
ROLL_GRID_MAX_AT = {"wave.omega": "4.72", "pto.damping": "2.98", "flywheel.spin_rpm": "40000"}
ROLL_GRID_MAX_ALL_W = "3.764"  # over every cell: "[... 3.764 W at (4.72, 3.79, 40 000), roll 22°]"
ROLL_GRID_MAX_ALL_ROLL_DEG = "22"
ROLL_GRID_SUM_W = ("3454", "3149")  # 1-DOF, roll free: over the cells inside the model
ROLL_CHANGE_PERCENT = {"best": "-33", "max": "-30", "headline": "37", "sum": "-8.8",
                       "sum40000": "-14"}
ROLL_CHANGE_ALL_PERCENT = {"max": "-28", "sum": "-13"}  # over every cell (brackets)
ROLL_CELLS_ABOVE_1MW = (7059, 5396)  # 1-DOF cells > 1 mW: all, inside the model with roll
ROLL_MEDIAN_CHANGE_PERCENT = "-0.7"
ROLL_MEDIAN_SIZE_PERCENT = "5.7"  # README "6 % either way"
ROLL_DECILES_PERCENT = ("-19", "27")  # 10 % lose more than, 10 % gain more than
ROLL_EXTREMES_PERCENT = ("-34", "437")
ROLL_ALL_STATS_PERCENT = ("9.8", "-29", "64", "-93", "5700")  # over every cell > 1 mW
# docs/theory.md section 3.6: cells outside the model on the paper grid (10 deg)
OUTSIDE_1DOF = 0
MAX_PITCH_1DOF_DEG = "6.0"
OUTSIDE_ROLL = 1663  # every one by its roll amplitude
OUTSIDE_ROLL_BY_PITCH = 1033
OUTSIDE_ROLL_BY_PRECESSION = 241
OUTSIDE_ROLL_MAX_DEG = ("135", "91")  # roll, pitch
OUTSIDE_ROLL_BY_RPM = {5000: 0, 10000: 20, 40000: 460}
OUTSIDE_ROLL_FROM_OMEGA = "1.77"
ROLL_CHAOTIC = 756  # roll-free cells > 1 mW differing > 1 % between 26 and 52 substeps
ROLL_INSIDE_STEPS_AGREE = 1e-4  # "inside it the two steps agree within 1e-4"
ROLL_CHAOTIC_OF = 7068
ROLL_SUM_MOVE_PERCENT = "0.0001"  # the grid sum (inside the model) between 26 and 52 substeps
ROLL_FIGURES_MOVE_BELOW = 0.001  # "the figures above move by < 0.1 % between the two steps"


def printed(text: str, slack: float = 0.0):
    """pytest.approx of a number as printed: within half a unit of its last digit (trailing
    zeros of an integer are not significant), widened by ``slack`` relative."""
    mant, _, exp = text.strip().lower().lstrip("+").partition("e")
    mant = mant.lstrip("-")
    if "." in mant:
        unit = 10.0 ** -len(mant.split(".")[1])
    else:
        unit = 10.0 ** (len(mant) - len(mant.rstrip("0"))) if mant.rstrip("0") else 1.0
    unit *= 10.0 ** int(exp or 0)
    value = float(text)
    return pytest.approx(value, abs=unit / 2 * (1 + 1e-9) + slack * abs(value))


def test_printed_helper():
    assert 1.294 == printed("1.29") and 1.296 != printed("1.29")
    assert 1465 == printed("1470") and 1476 != printed("1470")
    assert 5.6e-6 == printed("6e-6") and 6.6e-6 != printed("6e-6")


CFG = load_config()


@pytest.fixture(scope="module")
def cols(table):
    c = {k: np.asarray(getattr(table, k)) for k in
         ("omega", "added_mass", "radiation_damping", "excitation_amplitude",
          "excitation_phase")}
    c["table"] = table
    return c


_AT = {"added_mass": 0, "radiation_damping": 1, "excitation_amplitude": 2,
       "excitation_phase": 3}


def _at(cols, name, omega):
    """The table at ``omega`` through its own interpolant (what the solver sees)."""
    return float(cols["table"].at(np.asarray(float(omega)), np)[_AT[name]])


def _momentum(rpm):
    return CFG.flywheel.spin_inertia * rpm * 2 * math.pi / 60


_RUNS: dict = {}


def run(cell: dict, coupling: str = "conservative", **extra):
    """gyrowave.simulate of a documented cell (cached: each runs once per session)."""
    key = (tuple(sorted(cell.items())), coupling, tuple(sorted(extra.items())))
    if key not in _RUNS:
        overrides = {k: float(v) for k, v in cell.items()}
        _RUNS[key] = gyrowave.simulate(None, {**overrides, "simulation.coupling": coupling,
                                               **extra})
        # a documented cell may lie outside the model (its metrics kept): its test says so
        assert _RUNS[key].summary["status"] in STORED_STATUSES, key
    return _RUNS[key]


# ---- README ----------------------------------------------------------------------------------

def test_readme_headline_case():
    cons, pub = run(HEADLINE), run(HEADLINE, "published")
    assert cons.mean_power == printed(HEADLINE_MEAN_W)
    assert cons.power_bound == printed(HEADLINE_BOUND_W)
    assert abs(cons.energy_residual) == printed(HEADLINE_EXPRK4_RESIDUAL)
    assert pub.mean_power == printed(HEADLINE_PUBLISHED_MEAN_W)
    assert pub.energy_residual == pytest.approx(HEADLINE_PUBLISHED_RESIDUAL, abs=0.005)


def test_readme_low_frequency_cell():
    cons, pub = run(LOW_CELL), run(LOW_CELL, "published")
    assert pub.mean_power == printed(LOW_PUBLISHED_MEAN_W)
    assert pub.rms_power == printed(LOW_PUBLISHED_RMS_W)
    assert cons.mean_power == printed(LOW_CONSERVATIVE_MEAN_W)
    assert pub.energy_residual == printed(LOW_PUBLISHED_RESIDUAL)
    assert cons.summary["status"] == STATUS_OK
    assert pub.summary["status"] == STATUS_OUTSIDE_MODEL
    assert math.degrees(pub.pitch_amplitude) == printed(LOW_PUBLISHED_PITCH_DEG)


def test_readme_published_beats_the_absorption_limit():
    cons, pub = run(LIMIT_CELL), run(LIMIT_CELL, "published")
    assert pub.mean_power == printed(LIMIT_PUBLISHED_MEAN_W)
    assert pub.power_bound == printed(LIMIT_BOUND_W) == cons.power_bound
    assert cons.mean_power == printed(LIMIT_CONSERVATIVE_MEAN_W)
    assert pub.mean_power > pub.power_bound > cons.mean_power


def _paper_axes():
    w = np.linspace(0.88, 5.7, 50)
    b = np.geomspace(0.1, 10.0, 20)
    r = np.linspace(5000.0, 40000.0, 8)
    return w, b, r


def test_readme_best_cell_values():
    """The cell the README names (the paper-grid point printed as 4.72, 2.34, 40 000)."""
    w, b, r = _paper_axes()
    cell = {"wave.omega": float(w[np.argmin(abs(w - float(BEST_CELL["wave.omega"])))]),
            "pto.damping": float(b[np.argmin(abs(b - float(BEST_CELL["pto.damping"])))]),
            "flywheel.spin_rpm": float(BEST_CELL["flywheel.spin_rpm"])}
    for k, v in cell.items():
        assert v == printed(BEST_CELL[k]), k
    best = run(cell)
    assert best.mean_power == printed(BEST_MEAN_POWER_W)
    assert best.power_bound == printed(BEST_POWER_BOUND_W)
    assert best.mean_power / best.power_bound == printed(BEST_FRACTION_OF_LIMIT)


def _paper_grid(tmp_path_factory, name, **overrides):
    """The 8 000-cell paper grid (gyrowave demo's sweep) under ``overrides``: the run
    summary and the cube's arrays (cached per session: each grid runs once)."""
    import h5py

    from gyrowave.demo import PAPER_GRID
    from gyrowave.study.grid import sweep_spec
    from gyrowave.study.sweeper import run_sweep

    if name not in _RUNS:
        cfg = CFG.replace(**overrides) if overrides else CFG
        path = tmp_path_factory.mktemp("grid") / f"{name}.h5"
        summary = run_sweep(cfg, sweep_spec(PAPER_GRID, cfg), path, progress=False)
        with h5py.File(path) as f:
            cube = {k: f[k][()] for k in f if k != "bookkeeping"}
        _RUNS[name] = summary, cube
    return _RUNS[name]


@pytest.mark.slow
def test_readme_best_cell_is_the_best_of_the_paper_grid(tmp_path_factory):
    """The 8 000-cell paper grid (~16 s on 2 idle cores); its not-settled count."""
    summary, cube = _paper_grid(tmp_path_factory, "1dof")
    assert summary["ok"] == 8000
    assert np.max(abs(cube["integration_error"])) == printed(GRID_MAX_INTEGRATION_ERROR)
    assert np.max(abs(cube["energy_residual"])) == printed(GRID_MAX_ENERGY_RESIDUAL)
    best = summary["best"]
    assert best["mean_power"] == printed(BEST_MEAN_POWER_W)
    assert best["mean_power"] == printed(GRID_BEST_4DIGITS_W)
    assert (OLD_WINDOW_GRID_BEST_W / OLD_TABLE_GRID_BEST_W - 1) * 100 == \
        printed(TABLE_MOVE_GRID_BEST_PERCENT)
    assert best["power_bound"] == printed(BEST_POWER_BOUND_W)
    for k, v in BEST_CELL.items():
        assert best["at"][k] == printed(v), k
    assert summary["not_settled"] == GRID_NOT_SETTLED
    from gyrowave.solvers.solve import not_settled

    flag = (cube["status"] == 0) & not_settled(cube["transient_share"], cube["power_drift_share"])
    above = cube["mean_power"] > 1e-3
    assert (int(np.sum(flag & above)), int(np.sum(above))) == GRID_NOT_SETTLED_ABOVE_1MW
    omega = np.broadcast_to(cube["wave.omega"][:, None, None], flag.shape)
    assert omega[flag].max() == printed(GRID_NOT_SETTLED_HIGHEST_OMEGA)
    drift = 100 * np.abs(cube["power_drift_share"])
    assert np.nanmax(drift) == printed(GRID_DRIFT_MAX_PERCENT[0])
    assert np.nanmax(drift[flag]) == printed(GRID_DRIFT_MAX_PERCENT[1])
    assert summary["not_settled_drift"] * 100 == printed(GRID_DRIFT_MAX_PERCENT[1])


@pytest.mark.slow
def test_paper_grid_steady_start_settles_every_cell(tmp_path_factory):
    """theory.md section 4: with simulation.start = 'steady' no paper-grid cell is left
    not settled, and the rest start's not-settled cells are within 0.70 % of it."""
    from gyrowave.solvers.solve import not_settled

    rest = _paper_grid(tmp_path_factory, "1dof")[1]
    summary, steady = _paper_grid(tmp_path_factory, "steady", **{"simulation.start": "steady"})
    assert summary["ok"] == 8000 and summary["not_settled"] == 0
    flag = not_settled(rest["transient_share"], rest["power_drift_share"])
    move = 100 * np.abs(rest["mean_power"][flag] / steady["mean_power"][flag] - 1)
    assert move.max() == printed(GRID_STEADY_MOVE_PERCENT[0])
    assert np.median(move) == printed(GRID_STEADY_MOVE_PERCENT[1])


def _roll_grid_comparison(one, free, inside=None):
    """The figures of theory.md section 3.5's table from two cubes of the paper grid, over
    the cells ``inside`` (a mask; default every cell)."""
    inside = np.ones(one["mean_power"].shape, bool) if inside is None else inside
    pa = np.where(inside, one["mean_power"], np.nan)
    pb = np.where(inside, free["mean_power"], np.nan)
    i = np.unravel_index(np.nanargmax(pa), pa.shape)
    j = np.unravel_index(np.nanargmax(pb), pb.shape)
    return {"best": pb[i], "max": pb[j], "max_at": j, "sum": np.nansum(pb),
            "sum40000": np.nansum(pb[..., -1]), "best_change": pb[i] / pa[i] - 1,
            "max_change": pb[j] / pa[i] - 1, "sum_change": np.nansum(pb) / np.nansum(pa) - 1,
            "sum40000_change": np.nansum(pb[..., -1]) / np.nansum(pa[..., -1]) - 1,
            "sum_1dof": np.nansum(pa)}


@pytest.mark.slow
@pytest.mark.grid
def test_paper_grid_against_tsit5(tmp_path_factory):
    """Every cell of the exprk4 paper grid against the Tsit5 cube (rtol 1e-8): the worst
    relative errors the README and theory.md section 7 quote (~8 min on 2 shared cores)."""
    _, one = _paper_grid(tmp_path_factory, "1dof")
    summary, ref = _paper_grid(tmp_path_factory, "tsit5", **{"simulation.solver": "tsit5"})
    assert summary["ok"] == 8000
    for k, text in (("mean_power", GRID_WORST_MEAN_POWER_ERROR),
                    ("peak_power", GRID_WORST_PEAK_POWER_ERROR)):
        assert np.max(abs(one[k] / ref[k] - 1)) == printed(text), k


@pytest.mark.slow
@pytest.mark.grid
def test_theory_roll_free_paper_grid(tmp_path_factory):
    """theory.md sections 3.5 and 3.6 and the README's roll bullet: the paper grid with roll
    free at 26 substeps (~2 min on 2 cores) against the 1-DOF grid, over the cells inside
    the model (and, in brackets, over every cell)."""
    s1, one = _paper_grid(tmp_path_factory, "1dof")
    summary, free = _paper_grid(tmp_path_factory, "roll26", **{
        "auv.roll": True, "simulation.substeps": ROLL_GRID_SUBSTEPS})
    # section 3.6: outside the model, counted apart from failures
    assert s1["outside_model"] == OUTSIDE_1DOF and s1["ok"] == 8000
    assert math.degrees(np.max(one["pitch_amplitude"])) == printed(MAX_PITCH_1DOF_DEG)
    assert summary["failed"] == {} and summary["outside_model"] == OUTSIDE_ROLL
    out = free["status"] == STATUS_OUTSIDE_MODEL
    bound = math.radians(CFG.simulation.max_hull_angle)
    assert np.array_equal(out, free["roll_amplitude"] > bound)  # every one by its roll
    assert np.sum(free["pitch_amplitude"] > bound) == OUTSIDE_ROLL_BY_PITCH
    assert np.sum((free["precession_min"] <= 0) | (free["precession_max"] >= np.pi)) == \
        OUTSIDE_ROLL_BY_PRECESSION
    assert math.degrees(np.max(free["roll_amplitude"])) == printed(OUTSIDE_ROLL_MAX_DEG[0])
    assert math.degrees(np.max(free["pitch_amplitude"])) == printed(OUTSIDE_ROLL_MAX_DEG[1])
    rpm = list(one["flywheel.spin_rpm"])
    for r, n in OUTSIDE_ROLL_BY_RPM.items():
        assert out[..., rpm.index(r)].sum() == n, r
    assert one["wave.omega"][np.any(out, axis=(1, 2))].min() == printed(OUTSIDE_ROLL_FROM_OMEGA)
    # section 3.5's table, inside the model
    inside = ~out
    c = _roll_grid_comparison(one, free, inside)
    assert c["best"] == printed(ROLL_BEST_CELL_W)
    assert c["max"] == printed(ROLL_GRID_MAX_W)
    at = dict(zip(("wave.omega", "pto.damping", "flywheel.spin_rpm"), c["max_at"]))
    for k, v in ROLL_GRID_MAX_AT.items():
        assert one[k][at[k]] == printed(v), k
    assert c["sum_1dof"] == printed(ROLL_GRID_SUM_W[0])
    assert c["sum"] == printed(ROLL_GRID_SUM_W[1])
    for k in ("best", "max", "sum", "sum40000"):
        assert c[f"{k}_change"] * 100 == printed(ROLL_CHANGE_PERCENT[k]), k
    every = _roll_grid_comparison(one, free)  # the bracketed figures, every cell
    assert every["max"] == printed(ROLL_GRID_MAX_ALL_W)
    assert math.degrees(free["roll_amplitude"][every["max_at"]]) == \
        printed(ROLL_GRID_MAX_ALL_ROLL_DEG)
    assert out[every["max_at"]]
    for k in ("max", "sum"):
        assert every[f"{k}_change"] * 100 == printed(ROLL_CHANGE_ALL_PERCENT[k]), k
    live = one["mean_power"] > 1e-3
    assert (live.sum(), (live & inside).sum()) == ROLL_CELLS_ABOVE_1MW
    rel_all = (free["mean_power"][live] / one["mean_power"][live] - 1) * 100
    sel = live & inside
    rel = (free["mean_power"][sel] / one["mean_power"][sel] - 1) * 100
    assert np.median(rel) == printed(ROLL_MEDIAN_CHANGE_PERCENT)
    assert np.median(abs(rel)) == printed(ROLL_MEDIAN_SIZE_PERCENT)
    assert np.quantile(rel, 0.1) == printed(ROLL_DECILES_PERCENT[0])
    assert np.quantile(rel, 0.9) == printed(ROLL_DECILES_PERCENT[1])
    assert rel.min() == printed(ROLL_EXTREMES_PERCENT[0])
    assert rel.max() == printed(ROLL_EXTREMES_PERCENT[1])
    size, lo, hi, lo_x, hi_x = ROLL_ALL_STATS_PERCENT
    assert np.median(abs(rel_all)) == printed(size)
    assert np.quantile(rel_all, 0.1) == printed(lo) and np.quantile(rel_all, 0.9) == printed(hi)
    assert rel_all.min() == printed(lo_x) and rel_all.max() == printed(hi_x)
    assert not np.any(free["mean_power"] > free["power_bound"])  # "No cell exceeds"


@pytest.mark.slow
@pytest.mark.grid
def test_theory_roll_free_paper_grid_chaotic_cells(tmp_path_factory):
    """The cells whose roll-free value is one realization: > 1 % between 26 and 52
    substeps (another ~3 min), while the section 3.5 figures move by < 0.1 %."""
    _, one = _paper_grid(tmp_path_factory, "1dof")
    _, r26 = _paper_grid(tmp_path_factory, "roll26", **{
        "auv.roll": True, "simulation.substeps": ROLL_GRID_SUBSTEPS})
    s52, r52 = _paper_grid(tmp_path_factory, "roll52", **{
        "auv.roll": True, "simulation.substeps": 2 * ROLL_GRID_SUBSTEPS})
    assert s52["failed"] == {} and s52["outside_model"] == OUTSIDE_ROLL
    live = r26["mean_power"] > 1e-3
    assert live.sum() == ROLL_CHAOTIC_OF
    differ = abs(r52["mean_power"][live] / r26["mean_power"][live] - 1) > 0.01
    assert differ.sum() == ROLL_CHAOTIC
    # "every one of them is outside the model (the same 1 663 cells at both steps), and
    #  inside it the two steps agree within 1e-4 in every cell above 1 mW"
    out26, out52 = (r["status"] == STATUS_OUTSIDE_MODEL for r in (r26, r52))
    assert np.array_equal(out26, out52)
    assert np.all(out26[live][differ])
    inside = live & ~out26
    assert np.max(abs(r52["mean_power"][inside] / r26["mean_power"][inside] - 1)) < \
        ROLL_INSIDE_STEPS_AGREE
    rpm = np.broadcast_to(one["flywheel.spin_rpm"], live.shape)[live][differ]
    assert rpm.min() >= 15000.0 and np.mean(rpm >= 35000.0) > 0.5  # "most at 35-40 000"
    a, b = (_roll_grid_comparison(one, r, ~out26) for r in (r26, r52))  # inside the model
    for k in ("best", "max", "sum"):
        assert abs(b[k] / a[k] - 1) < ROLL_FIGURES_MOVE_BELOW, k
    # the sum over the cells inside the model: 1e-4 % (the chaotic cells, whose
    # realizations moved the sum over every cell by 0.11 %, all lie outside it)
    assert abs(b["sum"] / a["sum"] - 1) * 100 == printed(ROLL_SUM_MOVE_PERCENT)


@pytest.mark.slow
def test_readme_tsit5_residual():
    r = run(HEADLINE, **{"simulation.solver": "tsit5"})
    assert abs(r.energy_residual) == printed(HEADLINE_TSIT5_RESIDUAL)


# ---- docs/theory.md section 3 ----------------------------------------------------------------

def _linear_eigenvalues(cols, rpm, bg, s, omega=4.76):
    """The free linearised pitch-precession system (4x4: C55, B55, K = c, sin beta = 1)."""
    m = CFG.auv.pitch_inertia + _at(cols, "added_mass", omega)
    b55 = _at(cols, "radiation_damping", omega)
    j = CFG.flywheel.transverse_inertia + CFG.pto.inertia
    h, k, c55 = _momentum(rpm), CFG.pto.restoring_coefficient, CFG.auv.pitch_restoring
    a = np.array([[0, 1, 0, 0], [-c55 / m, -b55 / m, 0, h / m],
                  [0, 0, 0, 1], [0, s * h / j, -k / j, -bg / j]])
    return np.linalg.eigvals(a)


def test_theory_section_3(cols, table):
    for rpm, text in MOMENTUM_N_M_S.items():
        assert _momentum(rpm) == printed(text)
    cells = broadcast_params(system_params(CFG), {"spin_rpm": np.array(list(MOMENTUM_N_M_S))})
    np.testing.assert_allclose(derived(cells, table)["momentum"],
                               [float(v) for v in MOMENTUM_N_M_S.values()], atol=5e-4)
    d = derived(system_params(CFG), table)  # the default cell: 4.76 rad/s
    assert float(d["inertia"]) == printed(TOTAL_PITCH_INERTIA_476)
    assert float(d["gimbal_inertia"]) == printed(GIMBAL_INERTIA)
    w, j, k = 4.76, float(d["gimbal_inertia"]), CFG.pto.restoring_coefficient
    zg = 0.3 + 1j * (w * j - k / w)
    for rpm, text in GYRO_PITCH_DAMPING.items():
        assert _momentum(rpm) ** 2 * 0.3 / abs(zg) ** 2 == printed(text)
    assert _at(cols, "radiation_damping", 4.76) == printed(B55_476)
    assert np.all(_linear_eigenvalues(cols, 40000.0, 0.3, -1).real < 0)  # stable
    pub = _linear_eigenvalues(cols, 40000.0, 0.3, +1)
    unstable = pub[pub.real > 0]
    assert len(unstable) == 2
    assert unstable[0].real == printed(PUBLISHED_UNSTABLE_PAIR[0])
    assert abs(unstable[0].imag) == printed(PUBLISHED_UNSTABLE_PAIR[1])
    assert _momentum(40000.0) ** 2 / float(d["inertia"]) == printed(H2_OVER_M_40000)


# ---- docs/theory.md section 4 ----------------------------------------------------------------

def test_theory_section_4_default_solver():
    cons, pub = run(HEADLINE), run(HEADLINE, "published")
    assert cons.mean_power == printed(HEADLINE_MEAN_W)
    assert pub.mean_power == printed(HEADLINE_PUBLISHED_MEAN_W)
    cell = {**HEADLINE, "flywheel.spin_rpm": 40000.0}
    assert run(cell).mean_power == printed(SEC4_40000_MEAN_W)
    pub40 = run(cell, "published")
    assert pub40.mean_power == printed(SEC4_40000_PUBLISHED_MEAN_W)
    assert pub40.energy_residual == printed(SEC4_40000_PUBLISHED_RESIDUAL)
    assert pub40.summary["status"] == STATUS_OUTSIDE_MODEL
    assert math.degrees(pub40.pitch_amplitude) == printed(SEC4_40000_PUBLISHED_PITCH_DEG)
    for r in (cons, pub, run(cell)):
        assert r.summary["status"] == STATUS_OK


@pytest.mark.slow
def test_theory_section_4_tsit5_residuals():
    tsit5 = {"simulation.solver": "tsit5"}
    assert run(HEADLINE, **tsit5).energy_residual == printed(SEC4_CONSERVATIVE_RESIDUAL)
    cell = {**HEADLINE, "flywheel.spin_rpm": 40000.0}
    assert run(cell, **tsit5).energy_residual == printed(SEC4_40000_RESIDUAL)
    stiff = {**cell, "pto.damping": 10.0}
    assert abs(run(stiff, **tsit5).energy_residual) < SEC4_STIFF_RESIDUAL_BELOW


def test_theory_section_4_no_restoring_locks_at_pi():
    r = gyrowave.simulate(None, {"pto.restoring_law": "none"})
    locked = np.abs(r.precession - np.pi) < 1e-3
    first = r.t[np.argmax(locked & np.flip(np.logical_and.accumulate(np.flip(locked))))]
    assert first == pytest.approx(float(NONE_LOCK_TIME_S), abs=10.0)
    assert r.mean_power < 1e-12  # "mean power 0"


# ---- docs/theory.md section 5 ----------------------------------------------------------------

def test_theory_section_5(cols):
    assert run(SEC5_CELL, "published").mean_power == printed(SEC5_PUBLISHED_MEAN_W)
    assert run(SEC5_CELL).mean_power == printed(SEC5_CONSERVATIVE_MEAN_W)
    a = CFG.wave.amplitude
    for w, text in POWER_BOUND_W.items():
        bound = (a * _at(cols, "excitation_amplitude", w)) ** 2 / (
            8 * _at(cols, "radiation_damping", w))
        assert bound == printed(text), w
    assert run(SEC5_CELL).power_bound == printed(POWER_BOUND_W[5.7])
    assert _at(cols, "radiation_damping", 0.88) == printed(B55_088)
    sel = (cols["omega"] >= 0.88) & (cols["omega"] <= 4.0)
    w = cols["omega"][sel]
    rho, g = 1025.0, 9.81
    flux_width = rho * g**3 * a**2 / (4 * w**3)  # J_w lambda / (2 pi)
    ratio = (a * cols["excitation_amplitude"][sel]) ** 2 / (
        8 * cols["radiation_damping"][sel]) / flux_width
    assert ratio.min() == printed(HASKIND_RATIO_RANGE[0])
    assert ratio.max() == printed(HASKIND_RATIO_RANGE[1])


# ---- docs/theory.md section 6 ----------------------------------------------------------------

def _transient_ratio(m, b, c, f, w, phase, ramp):
    """Amplitude of the free (homogeneous) pitch motion left at the end of the ramp, over the
    steady amplitude: the state at T_r minus the steady state there, as a damped cosine."""
    s = 1j * w
    p, dp = m * s * s + b * s + c, 2 * m * s + b
    fhat = f * np.exp(1j * phase)
    a_ = fhat / (ramp * p)
    b_ = -dp * a_ / p

    def ramp_part(t):
        e = np.exp(s * t)
        return np.real((a_ * t + b_) * e), np.real((a_ + s * (a_ * t + b_)) * e)

    x0, v0 = ramp_part(0.0)
    xp, vp = ramp_part(ramp)
    xh, vh = _homogeneous(ramp, -x0, -v0, m, b, c)
    steady = fhat / p
    x = xp + xh - np.real(steady * np.exp(s * ramp))
    v = vp + vh - np.real(s * steady * np.exp(s * ramp))
    sigma = b / (2 * m)
    wd = math.sqrt(c / m - sigma**2)
    return math.hypot(x, (v + sigma * x) / wd) / abs(steady)


def test_theory_section_6(cols):
    c55, i55 = CFG.auv.pitch_restoring, CFG.auv.pitch_inertia
    w = 0.5
    for _ in range(200):  # the self-consistent natural frequency
        w = math.sqrt(c55 / (i55 + _at(cols, "added_mass", w)))
    assert w == printed(PITCH_NATURAL_FREQUENCY)
    assert _at(cols, "added_mass", w) == printed(A55_AT_NATURAL)
    assert _at(cols, "radiation_damping", w) == printed(B55_AT_NATURAL)
    ts = CFG.simulation.dt * np.arange(4001)
    window = ts >= CFG.simulation.average_from
    for omega_text, (decay, ratio, r2) in SEC6_TABLE.items():
        omega = float(omega_text)
        m = i55 + _at(cols, "added_mass", omega)
        b = _at(cols, "radiation_damping", omega)
        f = CFG.wave.amplitude * _at(cols, "excitation_amplitude", omega)
        phase = _at(cols, "excitation_phase", omega)
        assert 2 * m / b == printed(decay), omega
        assert _transient_ratio(m, b, c55, f, omega, phase, CFG.simulation.ramp) == \
            printed(ratio), omega
        exact = ramped_response(ts, m, b, c55, f, omega, phase, CFG.simulation.ramp)
        ss = steady_state(ts, m, b, c55, f, omega, phase)
        assert r_squared(exact[window], ss[window]) == printed(r2), omega


# ---- docs/theory.md section 7 ----------------------------------------------------------------

def test_theory_section_7(cols, table):
    stiff = _linear_eigenvalues(cols, 40000.0, 10.0, -1)
    assert stiff.real.min() == printed(STIFF_EIGENVALUE)
    d = derived(system_params(CFG.replace(**{"flywheel.spin_rpm": 40000.0})), table)
    m, j = float(d["inertia"]), float(d["gimbal_inertia"])
    h, k = _momentum(40000.0), CFG.pto.restoring_coefficient
    assert h / math.sqrt(m * j) == printed(H_OVER_SQRT_MJ)
    assert math.sqrt(k / j) == printed(SPRING_ALONE)
    assert float(d["coupled"]) == printed(FAST_MODE)
    fast = _linear_eigenvalues(cols, 40000.0, 0.3, -1)
    pair = fast[np.argmax(abs(fast))]
    assert pair.real == printed(CONSERVATIVE_FAST_PAIR[0])
    assert abs(pair.imag) == printed(CONSERVATIVE_FAST_PAIR[1])
    assert abs(pair) == printed(CONSERVATIVE_FAST_MODULUS)
    step = CFG.simulation.dt / SolverSettings.from_config(CFG).substeps
    stiff_cell = derived(system_params(CFG.replace(**{"pto.damping": 10.0})), table)
    assert float(stiff_cell["damping_rate"]) * step == printed(LAMBDA_H_STIFF)
    w, b, r = (a.ravel() for a in np.meshgrid(*_paper_axes(), indexing="ij"))
    grid = derived(broadcast_params(system_params(CFG), {"omega": w, "pto_damping": b,
                                                         "spin_rpm": r}), table)
    assert grid["coupled"].max() == printed(PAPER_GRID_MAX_COUPLED)
    assert grid["coupled"].max() * step == printed(PAPER_GRID_MAX_PHASE)


@pytest.mark.slow
def test_theory_section_7_tsit5_steps():
    tsit5 = {"simulation.solver": "tsit5"}
    stiff = {**HEADLINE, "flywheel.spin_rpm": 40000.0, "pto.damping": 10.0}
    # step counts are exact on one machine; 0.5 % covers another CPU's rounding
    assert run(stiff, **tsit5).num_steps == printed(TSIT5_STIFF_STEPS, slack=5e-3)
    assert run(HEADLINE, **tsit5).num_steps == printed(TSIT5_DEFAULT_STEPS, slack=5e-3)


# ---- the three readings (README, theory.md section 3.4) --------------------------------------


def test_theory_literal_first_order_rate_on_the_paper_grid(table):
    from gyrowave.edge import resolved
    from gyrowave.physics.derived import first_order_rate

    cfg = CFG.replace(**{"simulation.coupling": "literal"})
    w, b, r = (a.ravel() for a in np.meshgrid(*_paper_axes(), indexing="ij"))
    rate = np.asarray(first_order_rate(resolved(broadcast_params(
        system_params(cfg), {"omega": w, "pto_damping": b, "spin_rpm": r}), table)))
    i = int(np.argmax(rate))
    assert (w[i], b[i], r[i]) == (5.7, 0.1, 40000.0)
    assert rate[i] == printed(LITERAL_MAX_RATE)
    step = cfg.simulation.dt / SolverSettings.from_config(cfg).substeps
    assert rate[i] * step == printed(LITERAL_MAX_RATE_STEP)

def test_readings_table():
    for name, (cell, (cons, lit, pub, created, limit)) in READINGS.items():
        c, li, pu = run(cell), run(cell, "literal"), run(cell, "published")
        assert c.mean_power == printed(cons), name
        assert li.mean_power == printed(lit), name
        assert pu.mean_power == printed(pub), name
        assert pu.energy_residual == printed(created), name
        assert c.power_bound == printed(limit) == li.power_bound == pu.power_bound, name
        assert abs(li.energy_residual) < 1e-3 > abs(c.energy_residual), name  # passive
        # theory.md section 3.4: "the published low-frequency cell is also outside the
        # model ...; the other cells of the table are inside it in every reading"
        outside = [r for r in (c, li, pu) if r.summary["status"] == STATUS_OUTSIDE_MODEL]
        assert outside == ([pu] if name == "low" else []), name
    low = READINGS["low"][0]
    assert run(low).mean_power == printed(README_LOW_PASSIVE_W)
    assert run(low, "literal").mean_power == printed(README_LOW_PASSIVE_W)


def test_readme_how_the_converged_table_moved_the_headline():
    # the move is history (both ends measured before this stop's table and windows);
    # today's value is the readings table's
    assert run(HEADLINE).mean_power == printed(READINGS["headline"][1][0])
    for k, old in OLD_TABLE_HEADLINE.items():
        assert (OLD_WINDOW_HEADLINE[k] / old - 1) * 100 == printed(TABLE_MOVE_PERCENT[k]), k


# ---- assumption metrics (README, theory.md section 4) ----------------------------------------

def _best_grid_cell():
    w, b, _ = _paper_axes()
    return {"wave.omega": float(w[np.argmin(abs(w - float(BEST_CELL["wave.omega"])))]),
            "pto.damping": float(b[np.argmin(abs(b - float(BEST_CELL["pto.damping"])))]),
            "flywheel.spin_rpm": float(BEST_CELL["flywheel.spin_rpm"])}


def _window_moments(r, rpm):
    """The roll reaction h beta_dot cos beta and pitch coupling h beta_dot sin beta [N m] and
    the freewheel spin change phi_dot cos beta / psi_dot [-] on the output samples of the
    window: independent of the in-solve sums (model.WINDOW_SUMS)."""
    s = r.series
    win = np.asarray(s["t"]) >= r.config.simulation.average_from
    psi = rpm * 2 * math.pi / 60
    h = CFG.flywheel.spin_inertia * psi
    bd, be = np.asarray(s["precession_rate"])[win], np.asarray(s["precession"])[win]
    spin = np.asarray(s["pitch_rate"])[win] * np.cos(be) / psi
    return h * bd * np.cos(be), h * bd * np.sin(be), spin


def test_assumption_metrics_headline_and_best_cell():
    r, best = run(HEADLINE), run(_best_grid_cell())
    roll, pitch, spin = _window_moments(r, HEADLINE["flywheel.spin_rpm"])
    rms = lambda x: float(np.sqrt(np.mean(x**2)))  # noqa: E731
    assert r.summary["roll_moment_rms"] == printed(ROLL_MOMENT_RMS)
    assert rms(roll) == printed(ROLL_MOMENT_RMS)
    assert abs(roll).max() == printed(ROLL_MOMENT_PEAK)
    assert rms(pitch) == printed(PITCH_COUPLING_RMS)
    assert rms(roll) / rms(pitch) == printed(ROLL_OVER_PITCH_MOMENT)
    assert abs(spin).max() == printed(SPIN_CHANGE)
    assert r.summary["drive_power_rms"] == printed(DRIVE_POWER_RMS)
    assert best.summary["roll_moment_rms"] == printed(ROLL_MOMENT_RMS_BEST)
    assert best.summary["drive_power_rms"] == printed(DRIVE_POWER_RMS_BEST)
    assert abs(_window_moments(best, 40000.0)[2]).max() == printed(SPIN_CHANGE_BEST)


def _transient_cell(i):
    c = TRANSIENT_CELLS[i]
    return _best_grid_cell() if c == "grid-best" else c


def _settling(cell, duration=200, start="rest"):
    extra = {} if duration == 200 else {"simulation.duration": float(duration)}
    if start != "rest":
        extra["simulation.start"] = start
    return run(cell, **extra)


def test_settling_table_table_i_window():
    """theory.md section 4's settling table at Table I's 200 s, and README's figures."""
    for i in range(len(TRANSIENT_CELLS)):
        rest = _settling(_transient_cell(i))
        steady = _settling(_transient_cell(i), start="steady")
        assert rest.summary["window_periods"] == WINDOW_PERIODS[i]
        for r, start in ((rest, "rest"), (steady, "steady")):
            assert 100 * r.summary["transient_share"] == printed(
                TRANSIENT_SHARE_PERCENT[(200, start)][i]), (i, start)
        assert 100 * rest.summary["power_drift_share"] == printed(POWER_DRIFT_PERCENT[i]), i
        assert abs(steady.mean_power / rest.mean_power - 1) < STEADY_REST_AGREE, i
        if i in SETTLING_MEANS_W:
            assert rest.mean_power == printed(SETTLING_MEANS_W[i]), i


@pytest.mark.slow
def test_settling_table_longer_run():
    """theory.md's settling row for 1 600 s runs (window from 100 s)."""
    for i in range(len(TRANSIENT_CELLS)):
        r = _settling(_transient_cell(i), 1600)
        assert 100 * r.summary["transient_share"] == printed(
            TRANSIENT_SHARE_PERCENT[(1600, "rest")][i]), i


@pytest.mark.slow
def test_roll_free_headline_case():
    """README and theory.md section 3.5/4: free roll at the headline case (simulate,
    automatic substeps) harvests 1.784 W against 1.300 W, the drive exchanging 135 W rms."""
    free, one = run(HEADLINE, **{"auv.roll": True}), run(HEADLINE)
    assert free.mean_power == printed(ROLL_HEADLINE_MEAN_W)
    assert (free.mean_power / one.mean_power - 1) * 100 == printed(ROLL_CHANGE_PERCENT["headline"])
    assert free.summary["drive_power_rms"] == printed(ROLL_HEADLINE_DRIVE_POWER_RMS)


@pytest.mark.slow
def test_theory_literal_exprk4_against_the_reference(table):
    """exprk4 (default step) against SciPy at rtol 1e-10 on tests/test_readings.py's cells,
    the literal reading (~1 min: five reference solves)."""
    import test_readings as tr

    out = tr._batch(table, tr.EXPRK4)
    err = {}
    for i, (w, bg, rpm) in enumerate(tr.CELLS):
        mp = tr.resolve(tr.system_params(tr._cfg(**{
            "wave.omega": w, "pto.damping": bg, "flywheel.spin_rpm": rpm})), table)
        ref = tr.reference_solve(mp, 200.0, 0.05, 100.0, rtol=1e-10, atol=1e-11)
        err[(w, bg, rpm)] = {k: abs(out[k][i] / ref[k] - 1)
                             for k in ("mean_power", "roll_moment_rms")}
    assert max(e["mean_power"] for e in err.values()) == printed(LITERAL_WORST_MEAN_POWER_ERROR)
    fastest = err[(5.7, 0.1, 40000.0)]
    assert fastest["mean_power"] == printed(LITERAL_FASTEST_MEAN_POWER_ERROR)
    assert fastest["roll_moment_rms"] == printed(LITERAL_FASTEST_ROLL_MOMENT_ERROR)


# ---- docs/theory.md section 3.5: the roll inertia and the viscous roll damping ----------------
# "| I44 | 0.45 | 0.62 | 0.79 | 1.24 |": the headline by simulate (W; None where outside)
ROLL_INERTIAS = (0.45, 0.62, 0.79, 1.24)  # kg m^2
ROLL_INERTIA_HEADLINE_W = ("1.033", "1.779", "1.650", "1.446")
ROLL_INERTIA_HEADLINE_CHANGE_PERCENT = (None, "37", "27", "11")
ROLL_INERTIA_HEADLINE_OUTSIDE_DEG = ("19", "42")  # pitch, roll at 0.45 kg m^2
# the 40 000 rpm plane: cells outside, maximum inside [W], at the 1-DOF best cell [W]
ROLL_INERTIA_PLANE = {0.45: (659, "3.125", "2.902", "39"), 0.62: (460, "3.681", "3.532", None),
                      0.79: (318, "3.891", "3.688", None), 1.24: (220, "4.205", "3.981", None)}
ROLL_INERTIA_SUBSTEPS = {0.45: 28}  # where the edge asks for more than ROLL_GRID_SUBSTEPS
ROLL_INERTIA_MAX_CHANGE_PERCENT = ("-40", "-30", "-26", "-20")
# "at the headline case 1.786 W -> 1.777 / 1.767 / 1.750 W at zeta = 2 / 5 / 10 %" ...
ROLL_DAMPING_RATIOS = (0.02, 0.05, 0.1)
ROLL_DAMPING_CELLS = {
    "headline": (HEADLINE, "1.779", ("1.769", "1.759", "1.742"), ("-0.6", "-1.1", "-2.0")),
    "best": ({"wave.omega": 4.716326530612245, "pto.damping": 2.3357214690901213,
              "flywheel.spin_rpm": 40000.0}, "3.532", ("3.521", "3.507", "3.486"),
             ("-0.3", "-0.7", "-1.3")),
    "roll max": ({"wave.omega": 4.716326530612245, "pto.damping": 2.9763514416313175,
                  "flywheel.spin_rpm": 40000.0}, "3.681", ("3.668", "3.652", "3.628"),
                 ("-0.3", "-0.8", "-1.4")),
}
# "(3.0, 1.0, 20 000) pitches 30° and rolls 38° undamped (0.471 W, outside the model), still
#  13.5° / 33° at zeta = 2 %, and settles inside at zeta = 5 % (0.323 W, pitch 4.1°, roll 3.1°)"
ROLL_DAMPING_CHAOTIC_CELL = {"wave.omega": 3.0, "pto.damping": 1.0, "flywheel.spin_rpm": 20000.0}
ROLL_DAMPING_CHAOTIC = {0.0: ("0.513", "31", "38", False), 0.02: (None, "13.5", "33", False),
                        0.05: ("0.320", "4.1", "3.1", True)}


@pytest.mark.slow
def test_theory_roll_inertia_headline():
    """The headline case with roll free at each inertia of section 3.5's sensitivity table."""
    one = run(HEADLINE)
    for i, inertia in enumerate(ROLL_INERTIAS):
        r = run(HEADLINE, **{"auv.roll": True, "auv.roll_inertia": inertia})
        assert r.mean_power == printed(ROLL_INERTIA_HEADLINE_W[i]), inertia
        change = ROLL_INERTIA_HEADLINE_CHANGE_PERCENT[i]
        if change is None:  # "1.118, outside (pitch 19°, roll 44°)"
            assert r.summary["status"] == STATUS_OUTSIDE_MODEL
            pitch, roll = ROLL_INERTIA_HEADLINE_OUTSIDE_DEG
            assert math.degrees(r.pitch_amplitude) == printed(pitch)
            assert math.degrees(r.roll_amplitude) == printed(roll)
        else:
            assert r.summary["status"] == STATUS_OK, inertia
            assert (r.mean_power / one.mean_power - 1) * 100 == printed(change), inertia


@pytest.mark.slow
@pytest.mark.grid
def test_theory_roll_inertia_plane(tmp_path_factory):
    """Section 3.5's sensitivity table: the paper grid's 40 000 rpm plane with roll free at
    each inertia (1 000 cells each, ~2 min each on 2 cores; 0.62 kg m^2 from the full grid)."""
    from gyrowave.study.grid import sweep_spec
    from gyrowave.study.sweeper import run_sweep

    _, one = _paper_grid(tmp_path_factory, "1dof")
    one40 = one["mean_power"][..., -1]
    i1 = np.unravel_index(np.argmax(one40), one40.shape)
    plane = {"wave.omega": {"start": 0.88, "stop": 5.7, "num": 50},
             "pto.damping": {"start": 0.1, "stop": 10.0, "num": 20, "spacing": "log"}}
    for k, inertia in enumerate(ROLL_INERTIAS):
        n_out, best_in, at_best, outside_deg = ROLL_INERTIA_PLANE[inertia]
        if inertia == CFG.auv.roll_inertia:
            _, free = _paper_grid(tmp_path_factory, "roll26", **{
                "auv.roll": True, "simulation.substeps": ROLL_GRID_SUBSTEPS})
            free = {key: v[..., -1] for key, v in free.items() if np.ndim(v) == 3}
        else:
            cfg = CFG.replace(**{"auv.roll": True, "auv.roll_inertia": inertia,
                                 "flywheel.spin_rpm": 40000.0, "simulation.substeps":
                                 ROLL_INERTIA_SUBSTEPS.get(inertia, ROLL_GRID_SUBSTEPS)})
            path = tmp_path_factory.mktemp("plane") / f"roll_{inertia}.h5"
            run_sweep(cfg, sweep_spec({"axes": plane}, cfg), path, progress=False)
            ds = gyrowave.open_cube(path)
            free = {key: ds[key].transpose("wave.omega", "pto.damping").values
                    for key in ("status", "mean_power", "roll_amplitude")}
        out = free["status"] == STATUS_OUTSIDE_MODEL
        assert out.sum() == n_out, inertia
        inside = np.where(~out, free["mean_power"], np.nan)
        assert np.nanmax(inside) == printed(best_in), inertia
        assert (np.nanmax(inside) / one40[i1] - 1) * 100 == \
            printed(ROLL_INERTIA_MAX_CHANGE_PERCENT[k]), inertia
        assert free["mean_power"][i1] == printed(at_best), inertia
        assert out[i1] == (outside_deg is not None), inertia
        if outside_deg is not None:
            assert math.degrees(free["roll_amplitude"][i1]) == printed(outside_deg)


@pytest.mark.slow
def test_theory_roll_damping_ratio_effect():
    """Section 3.5's measured effect of auv.roll_damping_ratio (26 substeps)."""
    roll = {"auv.roll": True, "simulation.substeps": ROLL_GRID_SUBSTEPS}
    for name, (cell, base, values, changes) in ROLL_DAMPING_CELLS.items():
        r0 = run(cell, **roll)
        assert r0.mean_power == printed(base), name
        for z, v, ch in zip(ROLL_DAMPING_RATIOS, values, changes):
            r = run(cell, **roll, **{"auv.roll_damping_ratio": z})
            assert r.summary["status"] == STATUS_OK, (name, z)
            assert r.mean_power == printed(v), (name, z)
            assert (r.mean_power / r0.mean_power - 1) * 100 == printed(ch), (name, z)
    for z, (power, pitch, rl, inside) in ROLL_DAMPING_CHAOTIC.items():
        r = run(ROLL_DAMPING_CHAOTIC_CELL, **roll, **{"auv.roll_damping_ratio": z})
        assert (r.summary["status"] == STATUS_OK) == inside, z
        if power is not None:
            assert r.mean_power == printed(power), z
        assert math.degrees(r.pitch_amplitude) == printed(pitch), z
        assert math.degrees(r.roll_amplitude) == printed(rl), z


# ---- docs/theory.md section 5: how small "small waves" are --------------------------------
# "matching the limit at a = 0.1 m needs a precession amplitude of 25 rad at 4.76 rad/s
#  (9.4 rad at 5.7 rad/s, the least on the paper grid's frequencies)"; "K < omega^2 J =
#  0.15 N m at 4.76 rad/s"
MATCH_PRECESSION_RAD = {4.76: "25", 5.7: "9.4"}
MATCH_K_BELOW = "0.15"
# the linear case of tests/test_tune.py (80 s runs): the analytic linear optimum's share
# of the limit at a = 0.1 mm, 1 mm, 1 cm and the tuner's at 1 cm
SMALL_WAVE_CASES = {(4.76, 0.5): {"linear": {0.0001: "100.0", 0.001: "99.9", 0.01: "44"},
                                  "tuned": (0.01, "99.6", "17100")},
                    (4.0, 0.6): {"linear": {0.001: "69", 0.01: "3.8"},
                                 "tuned": (0.01, "49.9", "11800")}}


def test_theory_small_waves_precession_at_the_match(cols):
    """|beta_dot| = F5 sqrt(Im Z_i / (omega J)) / (2 B55) at the linear match, K = 0, Table
    I's J, a = 0.1 m; as |beta_dot| / omega, the precession amplitude [rad]; computed here
    from the match itself: B_g* = h^2 B55 / |Z_i|^2 and P = B_g* |beta_dot|^2 / 2 = limit."""
    j = CFG.flywheel.transverse_inertia + CFG.pto.inertia
    assert 4.76**2 * j == printed(MATCH_K_BELOW)
    amp = {}
    for w in np.linspace(0.88, 5.7, 50):
        m = CFG.auv.pitch_inertia + _at(cols, "added_mass", w)
        b55 = _at(cols, "radiation_damping", w)
        zi = b55 + 1j * (w * m - CFG.auv.pitch_restoring / w)
        if zi.imag <= 0:
            continue
        h2 = abs(zi) ** 2 * (w * j) / zi.imag  # K = 0
        bg = h2 * b55 / abs(zi) ** 2
        f5 = CFG.wave.amplitude * _at(cols, "excitation_amplitude", w)
        amp[float(w)] = math.sqrt(2 * (f5**2 / (8 * b55)) / bg) / w
    assert amp[5.7] == min(amp.values()) == printed(MATCH_PRECESSION_RAD[5.7])
    m = CFG.auv.pitch_inertia + _at(cols, "added_mass", 4.76)
    b55 = _at(cols, "radiation_damping", 4.76)
    zi = b55 + 1j * (4.76 * m - CFG.auv.pitch_restoring / 4.76)
    f5 = CFG.wave.amplitude * _at(cols, "excitation_amplitude", 4.76)
    rate = f5 * math.sqrt(zi.imag / (4.76 * j)) / (2 * b55)
    assert rate / 4.76 == printed(MATCH_PRECESSION_RAD[4.76])


@pytest.mark.slow
def test_theory_small_waves_tuner(table):
    """Section 5: the linear optimum's and the tuner's share of the limit as the wave grows."""
    import test_tune as tt

    for (w, k), case in SMALL_WAVE_CASES.items():
        base = [*tt.LINEAR[1:], f"wave.omega={w}", f"pto.restoring_coefficient={k}"]
        rpm, bg, _ = tt.linear_optimum(load_config(overrides=[*tt.LINEAR, f"wave.omega={w}",
                                       f"pto.restoring_coefficient={k}"]), table)
        at_opt = [*base, f"pto.damping={bg}", f"flywheel.spin_rpm={rpm}"]
        for a, share in case["linear"].items():
            s = gyrowave.simulate(None, [*at_opt, f"wave.amplitude={a}"]).summary
            assert s["mean_power"] / s["power_bound"] * 100 == printed(share), (w, a)
        a, share, spin = case["tuned"]
        res = gyrowave.tune(None, [*at_opt, f"wave.amplitude={a}"], tune=tt.LINEAR_BOUNDS,
                            settings={"iterations": 60})
        assert res.mean_power / res.power_bound * 100 == printed(share), (w, a)
        if spin is not None:
            assert res["flywheel.spin_rpm"] == printed(spin)
            assert res.trustworthy and not res.outside_model
        else:  # "its result is rough (untrustworthy) and ... outside the model"
            assert not res.trustworthy and res.outside_model


# "On the 40 000 rpm plane ... the literal reading has none outside (pitch <= 5.8°), the
#  published one 773 of 1 000 (763 by pitch, 32 by the precession) ... best cell inside the
#  model is 20.8 W at (5.21, 0.886), and 29 of the cells inside still beat the absorption
#  limit (30 of all 1 000)"
PLANE_OUTSIDE = {"literal": (0, 0, 0), "published": (773, 763, 32)}
PLANE_LITERAL_MAX_PITCH_DEG = "5.8"
PLANE_PUBLISHED_BEST = ("20.8", {"wave.omega": "5.21", "pto.damping": "0.886"})
PLANE_PUBLISHED_ABOVE_LIMIT = (29, 30)  # inside the model, all


@pytest.mark.slow
@pytest.mark.grid
def test_theory_readings_outside_the_model_on_the_40000_rpm_plane(tmp_path_factory):
    """Section 3.6: the 40 000 rpm plane of the paper grid in the literal and published
    readings (1 000 cells each, ~1 and ~3 min on 2 cores)."""
    from gyrowave.study.grid import sweep_spec
    from gyrowave.study.sweeper import run_sweep

    plane = {"wave.omega": {"start": 0.88, "stop": 5.7, "num": 50},
             "pto.damping": {"start": 0.1, "stop": 10.0, "num": 20, "spacing": "log"}}
    bound = math.radians(CFG.simulation.max_hull_angle)
    for coupling, (n_out, by_pitch, by_precession) in PLANE_OUTSIDE.items():
        cfg = CFG.replace(**{"simulation.coupling": coupling, "flywheel.spin_rpm": 40000.0})
        path = tmp_path_factory.mktemp("plane") / f"{coupling}.h5"
        summary = run_sweep(cfg, sweep_spec({"axes": plane}, cfg), path, progress=False)
        ds = gyrowave.open_cube(path).transpose("wave.omega", "pto.damping")
        out = ds["status"].values == STATUS_OUTSIDE_MODEL
        assert summary["outside_model"] == out.sum() == n_out, coupling
        assert summary["failed"] == {}, coupling
        assert np.sum(ds["pitch_amplitude"].values > bound) == by_pitch, coupling
        assert np.sum((ds["precession_min"].values <= 0)
                      | (ds["precession_max"].values >= np.pi)) == by_precession, coupling
        if coupling == "literal":
            assert math.degrees(float(ds["pitch_amplitude"].max())) == \
                printed(PLANE_LITERAL_MAX_PITCH_DEG)
            continue
        best, at = PLANE_PUBLISHED_BEST
        assert summary["best"]["mean_power"] == printed(best)
        for k, v in at.items():
            assert summary["best"]["at"][k] == printed(v), k
        above = ds["mean_power"].values > ds["power_bound"].values
        assert (np.sum(above & ~out), np.sum(above)) == PLANE_PUBLISHED_ABOVE_LIMIT


# ---- the notebooks' text (tools/make_notebooks.py, tools/notebook_numbers.json) -------------
# Every number of a notebook's markdown is either measured, pinned in
# tools/notebook_numbers.json and measured below (the text there as printed, its "kind"
# "=" within half a unit of its last digit, "<" an upper bound), or given: an input of the
# code beside it, a value or label of the paper, an assumption, listed here per notebook.
# A number in the text that is neither fails test_notebook_text_numbers_are_all_pinned.
# Re-pinning after a physics change: GYROWAVE_REPIN=1 python -m pytest
# tests/test_documented_numbers.py -k notebook -m "slow or not slow" rewrites the "=" texts
# of notebook_numbers.json from the measurements (same precision), then
# `python tools/make_notebooks.py` regenerates the notebooks ("<" bounds are reworded by hand).
NOTEBOOK_NUMBERS_FILE = Path(__file__).resolve().parents[1] / "tools" / "notebook_numbers.json"
NOTEBOOK_NUMBERS = json.loads(NOTEBOOK_NUMBERS_FILE.read_text())
NOTEBOOK_GIVEN = {
    # the headline case the code cell runs (ω, B_g, spin)
    "01-quickstart.ipynb": {"4.76", "0.3", "30 000"},
    "02-paper-reproduction.ipynb": {
        "2013", "9", "5", "6", "7", "13", "8", "10", "11", "12",  # the paper's equations, figures
        "0.9999",  # Fig. 7's R² threshold, asserted by the cell below it
        "1e-10",  # ODE45's tolerance in the paper
        "0.3", "30 000", "0.05", "0.1", "200",  # Fig. 8's case and the compared dampings, 200 s
        "0.7", "4.76", "40 000",  # Fig. 9's case (caption, text) and the top spin
        "0", "180",  # the range the paper's excursions leave
        "0.2", "15 000",  # Fig. 10's pair
        "50", "20",  # the paper's grid, 50 x 20 x 8 cells
        "0.16", "35 000", "1",  # Fig. 12's cases
    },
    "03-design-study.ipynb": {"20", "150", "24"},  # assumed: 20 % of the mass, 150 Wh/kg; 24 h
}
_NUMBER_TOKEN = re.compile(r"(?<![A-Za-z0-9_.])[0-9]+(?: [0-9]{3})*(?:\.[0-9]+)?"
                           r"(?:e-?[0-9]+)?(?:-[0-9]+(?:\.[0-9]+)?)?(?![A-Za-z0-9_])")


def _notebook_markdown(name: str) -> str:
    import nbformat

    nb = nbformat.read(Path(__file__).resolve().parents[1] / "notebooks" / name, as_version=4)
    return "\n".join(c.source for c in nb.cells if c.cell_type == "markdown")


def _tokens(text: str) -> set[str]:
    """The numbers of a text as printed; a range "54-126" is its two ends."""
    out = set()
    for m in _NUMBER_TOKEN.finditer(text):
        t = m.group(0)
        if "-" in t and "e-" not in t:
            out.update(t.split("-"))
        else:
            out.add(t)
    return out


def test_notebook_text_numbers_are_all_pinned():
    pinned = {v["text"] for v in NOTEBOOK_NUMBERS.values()}
    for name, given in NOTEBOOK_GIVEN.items():
        found = _tokens(_notebook_markdown(name))
        assert found - given - pinned == set(), (name, "numbers neither pinned nor given")
        assert "1e-3" in _tokens("about 1e-3° of") and _tokens("54-126°") == {"54", "126"}
    for key, v in NOTEBOOK_NUMBERS.items():  # each pinned text is in a notebook's text
        assert any(v["text"] in _tokens(_notebook_markdown(n)) for n in NOTEBOOK_GIVEN), key


def test_notebooks_are_generated_from_the_pinned_numbers(tmp_path):
    """The stored notebooks are what tools/make_notebooks.py writes from
    notebook_numbers.json (a re-pinned number not regenerated is seen)."""
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[1]
    subprocess.run([sys.executable, str(root / "tools" / "make_notebooks.py")], check=True,
                   env={**os.environ, "GYROWAVE_NOTEBOOKS_OUT": str(tmp_path)},
                   capture_output=True)
    for name in NOTEBOOK_GIVEN:
        assert (tmp_path / name).read_text() == (root / "notebooks" / name).read_text(), name


def repinned(text: str, value: float) -> str:
    """``value`` printed as ``text`` is (its decimals, exponent or trailing zeros)."""
    mant, _, exp = text.partition("e")
    if exp:
        d = len(mant.split(".")[1]) if "." in mant else 0
        m, _, e = f"{value:.{d}e}".partition("e")
        return f"{m}e{int(e)}"
    if "." in text:
        return f"{value:.{len(text.split('.')[1])}f}"
    z = len(text) - len(text.rstrip("0")) if text.rstrip("0") else 0
    n = int(round(value / 10**z)) * 10**z
    return f"{n:,}".replace(",", " ") if " " in text else str(n)


def test_repinned_keeps_the_precision():
    assert repinned("5.16", 5.2371) == "5.24" and repinned("1e-3", 7.6e-4) == "8e-4"
    assert repinned("20", 18.3) == "20" and repinned("165", 165.69) == "166"
    assert repinned("30 000", 29990.0) == "30 000"


def _check_notebook_numbers(measured: dict) -> None:
    """Compare (or with GYROWAVE_REPIN=1 re-pin) the measured notebook numbers."""
    repin = os.environ.get("GYROWAVE_REPIN") == "1"
    wrong = []
    for key, value in measured.items():
        entry = NOTEBOOK_NUMBERS[key]
        text, kind = entry["text"], entry["kind"]
        ok = value < float(text) if kind == "<" else value == printed(text)
        if not ok:
            wrong.append(f"{key}: text {kind} {text}, measured {value:.6g}"
                         + (f" (prints {repinned(text, value)})" if kind == "=" else ""))
            if repin and kind == "=":
                entry["text"] = repinned(text, value)
    if repin and wrong:
        NOTEBOOK_NUMBERS_FILE.write_text(json.dumps(NOTEBOOK_NUMBERS, indent=2,
                                                    ensure_ascii=False) + "\n")
    assert not wrong, "; ".join(wrong)


def _precession_spectrum(r):
    """Lowest and highest precession [deg] over the window, and the third harmonic and the
    largest other component (beyond 3 bins of ω and 3ω) over the main one [%]."""
    t = np.asarray(r.t)
    w = t >= r.config.simulation.average_from
    b = np.degrees(np.asarray(r.precession)[w])
    amp = np.abs(np.fft.rfft(b - b.mean()))
    freq = np.fft.rfftfreq(b.size, t[1] - t[0]) * 2 * np.pi
    i1, i3 = (int(np.argmin(abs(freq - k * r.config.wave.omega))) for k in (1, 3))
    main, third = amp[i1 - 2:i1 + 3].max(), amp[i3 - 2:i3 + 3].max()
    other = np.ones(amp.size, bool)
    other[0] = False
    for i in (i1, i3):
        other[max(i - 3, 0):i + 4] = False
    return b.min(), b.max(), 100 * third / main, 100 * amp[other].max() / main


def test_notebook_numbers():
    """The notebooks' measured numbers that single runs give (the headline case at 40 000
    rpm in both readings, the paper grid's best cell) and the config's."""
    cell40 = {**HEADLINE, "flywheel.spin_rpm": 40000.0}
    lo, hi, third, _ = _precession_spectrum(run(cell40))
    plo, phi, pthird, pfurther = _precession_spectrum(run(cell40, "published"))
    assert 0 < min(lo, plo) and max(hi, phi) < 180  # "no excursions beyond 0-180°"
    best = run(_best_grid_cell())
    a = CFG.auv.mass
    _check_notebook_numbers({
        "fig9_third_harmonic": third, "fig9_min": lo, "fig9_max": hi,
        "fig9_published_min": plo, "fig9_published_max": phi,
        "fig9_published_third_harmonic": pthird, "fig9_published_further": pfurther,
        "best_cell_mean_power": best.mean_power,
        "best_cell_share": 100 * best.mean_power / best.power_bound,
        "submergence": CFG.hydro.submergence, "vehicle_mass": a, "battery_mass": 0.2 * a,
        "battery_energy": 0.2 * a * 150.0 / 1000.0, "amplitude": CFG.wave.amplitude})


@pytest.mark.slow
def test_notebook_numbers_of_the_paper_grid_and_fig8(tmp_path_factory):
    """Notebook 02's numbers that need the paper grid (shared with the README's slow test)
    and Fig. 8(d)'s exprk4 / tsit5 pairs (five runs at rtol 1e-10)."""
    from gyrowave.plots.convergence import NONLINEAR_RPM, OMEGA

    summary, cube = _paper_grid(tmp_path_factory, "1dof")
    share = cube["mean_power"] / cube["power_bound"]
    i = np.unravel_index(np.nanargmax(share), share.shape)
    tight = {"simulation.solver": "tsit5", "simulation.rtol": 1e-10, "simulation.atol": 1e-11}

    def apart(bg, coupling, substeps):
        cell = {"wave.omega": OMEGA, "pto.damping": bg, "flywheel.spin_rpm": NONLINEAR_RPM}
        a = run(cell, coupling, **{"simulation.substeps": substeps})
        b = run(cell, coupling, **tight)
        return float(np.max(abs(np.degrees(a.precession - b.precession))))

    _check_notebook_numbers({
        "grid_max_share": 100 * float(share[i]),
        "grid_max_share_omega": float(cube["wave.omega"][i[0]]),
        "best_cell_omega": summary["best"]["at"]["wave.omega"],
        "fig8_divergence": max(apart(0.3, "conservative", 3), apart(0.3, "published", 0)),
        "fig8_published_low_damping": max(apart(0.05, "published", 0),
                                          apart(0.1, "published", 0)),
    })
