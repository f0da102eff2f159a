"""The irregular sea's configuration rules, JAX-free: what the ``[wave]`` spectrum keys must
satisfy together with the rest of the configuration (docs/theory.md section 11).

:mod:`gyrowave.config` calls :func:`check_sea_keys` once per config (numbers only: no
table, nothing compiled); the edge (:mod:`gyrowave.edge`) then builds each record
(:mod:`gyrowave.waves.records`), checks its components against the hydrodynamic table and
its deepest trough against the hull.

The record's repeat period T_r (:func:`repeat_period`): the target 2 pi components /
(omega_max - omega_min) rounded to a whole even number of output steps simulation.dt, so
that the statistics window (a whole number of T_r ending at simulation.duration) and its
halves start on output samples, and the exprk4 stage grid (h / 2) holds T_r whole.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

#: The spectra that make a sea irregular (``wave.spectrum`` other than "regular").
IRREGULAR = ("jonswap", "bretschneider", "file")
#: The keys an irregular sea reads (none is read for a regular wave).
SEA_KEYS = ("spectrum", "significant_height", "peak_period", "energy_period", "gamma",
            "seed", "components", "omega_min", "omega_max", "spectrum_file")
#: An irregular sea's metrics of a cell (:func:`gyrowave.solvers.solve.sea_statistics`): NaN
#: for a regular wave.
SEA_METRICS = ("hm0_record", "hm0_target", "energy_flux", "capture_width", "bound_share",
               "deepest_trough")
#: The keys a regular wave reads (none is read for an irregular sea).
REGULAR_KEYS = ("omega", "amplitude", "height", "period")
#: The header of a measured-elevation CSV for wave.spectrum = "file" (gyrowave.waves.elevation).
ELEVATION_HEADER = ("t [s]", "eta [m]")


def file_kind(path: str | Path) -> str:
    """What a wave.spectrum_file holds, from its header (its first row that is not a '#'
    comment): 'elevation' for :data:`ELEVATION_HEADER` (``t [s],eta [m]``), else
    'spectrum' (a CSV of S(omega), whose reader checks its header and says what it accepts;
    also where the file cannot be read or is empty: that reader says so)."""
    try:
        lines = Path(path).read_text().splitlines()
    except (OSError, UnicodeDecodeError):
        return "spectrum"
    rows = [ln for ln in lines if ln.strip() and not ln.lstrip().startswith("#")]
    if rows and tuple(h.strip() for h in next(csv.reader(rows[:1]))) == ELEVATION_HEADER:
        return "elevation"
    return "spectrum"


def is_irregular(wave) -> bool:
    """True where ``wave`` (a WaveConfig) states an irregular sea."""
    return wave.spectrum in IRREGULAR


def repeat_period(components: int, omega_min: float, omega_max: float, dt: float) -> float:
    """T_r [s]: 2 pi ``components`` / (``omega_max`` - ``omega_min``) [rad/s] rounded to the
    nearest whole even number (>= 2) of output steps ``dt`` [s]."""
    target = 2 * math.pi * components / (omega_max - omega_min)
    return 2 * dt * max(1, round(target / (2 * dt)))


def window_periods(t_r: float, duration: float, earliest: float) -> int:
    """The number m of whole repeat periods ``t_r`` [s] averaged over: the largest even
    number that fits in [``earliest``, ``duration``] [s], or 1 where only one fits (0: none
    fits). The window is [duration - m t_r, duration]."""
    fit = math.floor((duration - earliest) / t_r * (1 + 1e-12))
    return fit if fit <= 1 else 2 * (fit // 2)


def sea_text(wave, leave_out=()) -> str:
    """An irregular sea as stated: 'jonswap Hs 0.15 m, Tp 2.5 s, gamma 3.3, seed 0'
    (``leave_out``: keys a line already states, e.g. a cube's axes)."""
    parts = [wave.spectrum if wave.spectrum != "file" else f"spectrum {wave.spectrum_file}"]
    for key, label, unit in (("significant_height", "Hs", " m"), ("peak_period", "Tp", " s"),
                             ("energy_period", "Te", " s"), ("gamma", "gamma", ""),
                             ("seed", "seed", "")):
        v = getattr(wave, key)
        if v is not None and f"wave.{key}" not in leave_out:
            parts.append(f"{label} {v:g}{unit}")
    return ", ".join(parts)


def _differs(wave, defaults, names):
    return [n for n in names if getattr(wave, n) != getattr(defaults, n)]


def check_sea_keys(wave, simulation, defaults) -> str | None:
    """What is wrong with the ``[wave]`` sea keys of a config (``wave``, ``simulation``:
    its sections; ``defaults``: the WaveConfig of the defaults), in words, or None.

    A regular wave takes no sea key; an irregular sea takes no regular key (values other
    than the defaults count as given), states Hs and exactly one of Tp, Te (named
    spectra; the file spectrum none of Hs, Tp, Te, gamma), gamma for JONSWAP only, the
    state-space radiation model (``simulation.radiation``),
    omega_min < omega_max, simulation.ramp <= simulation.average_from, the start at rest,
    and a duration that holds simulation.average_from plus one repeat period. A measured
    elevation file (:func:`file_kind`) takes neither wave.components nor wave.seed, and its
    repeat period (the file's length) is checked where it is read
    (:func:`gyrowave.waves.elevation.elevation_record`).
    """
    if not is_irregular(wave):
        given = _differs(wave, defaults, SEA_KEYS)
        if given:
            return (f"{', '.join('wave.' + g for g in given)}: sea-state key(s) are read only "
                    "for an irregular sea; set wave.spectrum = 'jonswap', 'bretschneider' or "
                    "'file' (now 'regular': one wave, wave.omega and wave.amplitude)")
        return None
    given = _differs(wave, defaults, REGULAR_KEYS)
    if given:
        return (f"{', '.join('wave.' + g for g in given)}: regular-wave key(s) are not read "
                f"for wave.spectrum = {wave.spectrum!r} (the sea is given by its spectrum); "
                "remove them")
    if getattr(simulation, "radiation", "state-space") != "state-space":
        return (f"wave.spectrum = {wave.spectrum!r} needs simulation.radiation = "
                "'state-space' (the radiation with memory); the constant-coefficient model "
                "(simulation.radiation = 'constant') is for one regular wave only")
    named = wave.spectrum != "file"
    stated = {n: getattr(wave, n) for n in ("significant_height", "peak_period",
                                            "energy_period", "gamma")}
    if named:
        if wave.significant_height is None:
            return f"wave.spectrum = {wave.spectrum!r} needs wave.significant_height [m]"
        if (wave.peak_period is None) == (wave.energy_period is None):
            return (f"wave.spectrum = {wave.spectrum!r} needs exactly one of wave.peak_period "
                    "and wave.energy_period [s]")
        if wave.spectrum == "jonswap" and wave.gamma is None:
            return "wave.spectrum = 'jonswap' needs wave.gamma (1 to 7; no default rule)"
        if wave.spectrum == "bretschneider" and wave.gamma is not None:
            return ("wave.gamma is a JONSWAP parameter; wave.spectrum = 'bretschneider' takes "
                    "none (it is JONSWAP with gamma = 1)")
        if wave.spectrum_file is not None:
            return (f"wave.spectrum_file is read only with wave.spectrum = 'file' (here "
                    f"{wave.spectrum!r})")
    else:
        extra = [k for k, v in stated.items() if v is not None]
        if extra:
            return (f"wave.spectrum = 'file' takes its spectrum from wave.spectrum_file; "
                    f"{', '.join('wave.' + k for k in extra)} must not be given")
        if wave.spectrum_file is None:
            return ("wave.spectrum = 'file' needs wave.spectrum_file (a CSV of S(omega), or "
                    "of a measured elevation eta(t))")
        if file_kind(wave.spectrum_file) == "elevation":
            fixed = _differs(wave, defaults, ("components", "seed"))
            if fixed:
                return (f"{', '.join('wave.' + g for g in fixed)}: the measured elevation "
                        f"{wave.spectrum_file} sets its record's components (its FFT over "
                        "its length) and their phases; remove them")
    if not wave.omega_min < wave.omega_max:
        return (f"wave.omega_min = {wave.omega_min:g} rad/s must be < wave.omega_max = "
                f"{wave.omega_max:g} rad/s")
    if simulation.ramp > simulation.average_from:
        return (f"simulation.ramp = {simulation.ramp:g} s must be <= simulation.average_from "
                f"= {simulation.average_from:g} s for an irregular sea (the ramp is excluded "
                "from the statistics window)")
    if simulation.start != "rest":
        return ("simulation.start = 'steady' is the regular wave's linear steady state; an "
                "irregular sea starts at rest (simulation.start = 'rest')")
    if wave.spectrum == "file" and file_kind(wave.spectrum_file) == "elevation":
        return None  # its repeat period is the file's length: checked where it is read
    t_r = repeat_period(wave.components, wave.omega_min, wave.omega_max, simulation.dt)
    earliest = simulation.average_from
    if window_periods(t_r, simulation.duration, earliest) < 1:
        return (f"simulation.duration = {simulation.duration:g} s cannot hold the statistics "
                f"window of one repeat period T_r = {t_r:g} s (wave.components = "
                f"{wave.components} over wave.omega_min..wave.omega_max = "
                f"{wave.omega_min:g}..{wave.omega_max:g} rad/s) after "
                f"simulation.average_from = {earliest:g} s; accepted: "
                f"simulation.duration >= {earliest + t_r:g} s, or fewer components")
    return None
