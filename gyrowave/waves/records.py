"""Periodic records of an irregular sea: a spectrum discretised on the grid of the record's
repeat period, its elevation eta(t), its pitch excitation M(t) and its deepest trough.

Units: omega [rad/s], t [s], S [m^2 s/rad], amplitudes [m], phases [rad], M [N m].

The grid (as WecOptTool's): a record repeats after T_r [s]; its components sit at

    omega_k = k d_omega,  d_omega = 2 pi / T_r,  k = k_first, ..., k_last  (k_first >= 1)

so every component makes a whole number k of cycles in T_r, and any average over T_r of a
product of two components is exact (cross terms vanish, no leakage): the mean of eta^2 over
T_r is sum a_k^2 / 2 = sum S(omega_k) d_omega = m0 of the discretised spectrum, whatever the
phases. :func:`frequency_grid` builds it from the frequency range [omega_min, omega_max] and
either the number of components or T_r (the other follows: T_r = 2 pi components /
(omega_max - omega_min)).

Amplitudes a_k = sqrt(2 S(omega_k) d_omega) (deterministic: the realised Hm0 of every record
is the discretised spectrum's, whatever the seed; the seed moves only the phases). Phases
phi_k = 2 pi U_k, U_k uniform on [0, 1) from the counter-based key

    fold_in(fold_in(PRNGKey(seed), cell), k)          (jax.random, threefry)

so a component's phase depends on (seed, cell, k) only: the same at any chunk size, batch
position or executor, and shared by two grids that both hold component k. Pass the same
``cell`` to several cells for common random phases (e.g. across a power matrix's Hs axis).

eta(t) = sum a_k cos(omega_k t + phi_k) [m];
M(t) = sum a_k |X5(omega_k)| cos(omega_k t + phi_k + arg X5(omega_k)) [N m], X5 the pitch
excitation per metre of wave amplitude of the hydrodynamic table (interpolated as the table
does, :meth:`gyrowave.hydro.table.HydroTable.at`); a grid outside the table is refused
(:func:`excitation_coefficients`), never extrapolated.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..config import ConfigError
from ..sea import file_kind
from . import spectra

#: Seeds are unsigned 32-bit integers (jax.random.PRNGKey takes them exactly).
SEED_RANGE = (0, 2**32 - 1)
_EPS = 1e-9  # relative slack when a range end falls on a grid frequency (round-off)


@dataclass(frozen=True)
class FrequencyGrid:
    """Components k = k_first..k_last at omega_k = k 2 pi / repeat_period [rad/s]."""

    repeat_period: float  # T_r [s]
    k_first: int
    k_last: int

    @property
    def d_omega(self) -> float:
        """Component spacing 2 pi / T_r [rad/s]."""
        return 2 * math.pi / self.repeat_period

    @property
    def components(self) -> int:
        """The number of components [-]."""
        return self.k_last - self.k_first + 1

    @property
    def k(self) -> np.ndarray:
        """The component indices [-]: frequency k d_omega each."""
        return np.arange(self.k_first, self.k_last + 1)

    @property
    def omega(self) -> np.ndarray:
        """The component frequencies [rad/s]."""
        return self.k * self.d_omega


def frequency_grid(omega_min: float, omega_max: float, *, components: int | None = None,
                   repeat_period: float | None = None) -> FrequencyGrid:
    """The grid of a record: components in [omega_min, omega_max] [rad/s] on multiples of
    d_omega = 2 pi / T_r. State exactly one of ``components`` (then d_omega = (omega_max -
    omega_min) / components, T_r = 2 pi / d_omega, k_first = ceil(omega_min / d_omega)) or
    ``repeat_period`` T_r [s] (then every multiple of d_omega in the range). Raises
    ConfigError naming the key."""
    if not (math.isfinite(omega_min) and omega_min > 0):
        raise ConfigError(f"wave.omega_min = {omega_min}; accepted: > 0 rad/s (no mean "
                          "component)")
    if not (math.isfinite(omega_max) and omega_max > omega_min):
        raise ConfigError(f"wave.omega_max = {omega_max}; accepted: > wave.omega_min = "
                          f"{omega_min:g} rad/s")
    if (components is None) == (repeat_period is None):
        raise ConfigError("state exactly one of wave.components and the record's repeat "
                          "period [s]")
    if components is not None:
        if isinstance(components, bool) or int(components) != components or components < 1:
            raise ConfigError(f"wave.components = {components}; accepted: a whole number >= 1")
        d = (omega_max - omega_min) / int(components)
        k_first = math.ceil(omega_min / d * (1 - _EPS))
        return FrequencyGrid(2 * math.pi / d, k_first, k_first + int(components) - 1)
    if not (math.isfinite(repeat_period) and repeat_period > 0):
        raise ConfigError(f"repeat period = {repeat_period}; accepted: > 0 s")
    d = 2 * math.pi / repeat_period
    k_first = math.ceil(omega_min / d * (1 - _EPS))
    k_last = math.floor(omega_max / d * (1 + _EPS))
    if k_last < k_first:
        raise ConfigError(f"repeat period = {repeat_period:g} s puts no component in "
                          f"wave.omega_min..wave.omega_max = {omega_min:g}..{omega_max:g} "
                          f"rad/s (spacing {d:g} rad/s); accepted: > "
                          f"{2 * math.pi / (omega_max - omega_min):g} s or a range holding a "
                          "multiple of 2 pi / T_r")
    return FrequencyGrid(float(repeat_period), k_first, k_last)


def check_seed(seed) -> int:
    """``wave.seed`` as an int in :data:`SEED_RANGE`, or ConfigError."""
    lo, hi = SEED_RANGE
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not lo <= seed <= hi:
        raise ConfigError(f"wave.seed = {seed!r}; accepted: a whole number {lo} to {hi}")
    return int(seed)


def amplitudes(s, d_omega):
    """a_k = sqrt(2 S_k d_omega) [m] of spectral densities S_k [m^2 s/rad] on a grid of
    spacing d_omega [rad/s] (0 where S = 0, with a finite gradient)."""
    e = 2.0 * s * d_omega
    pos = e > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, e, 1.0)), 0.0)


def phases(seed, cell, k):
    """phi_k [rad] in [0, 2 pi): uniform from fold_in(fold_in(PRNGKey(seed), cell), k), for
    the component indices ``k`` (int array). ``seed`` and ``cell`` may be traced (vmap)."""
    key = jax.random.fold_in(jax.random.PRNGKey(seed), cell)

    def one(kk):
        return jax.random.uniform(jax.random.fold_in(key, kk), (), dtype=jnp.float64)

    return 2 * jnp.pi * jax.vmap(one)(jnp.asarray(k))


class Record(eqx.Module):
    """A periodic sea record on a :class:`FrequencyGrid`: amplitudes [m] and phases [rad] of
    the components k_first..k_last (a pytree; vmap over cells batches the two arrays)."""

    amplitude: jnp.ndarray
    phase: jnp.ndarray
    repeat_period: float = eqx.field(static=True)
    k_first: int = eqx.field(static=True)

    @property
    def k(self) -> np.ndarray:
        """The component indices [-]: frequency k d_omega each."""
        return np.arange(self.k_first, self.k_first + self.amplitude.shape[-1])

    @property
    def d_omega(self) -> float:
        """Component spacing 2 pi / T_r [rad/s]."""
        return 2 * math.pi / self.repeat_period

    @property
    def omega(self) -> np.ndarray:
        """Component frequencies [rad/s]."""
        return self.k * self.d_omega


def record(grid: FrequencyGrid, s, seed, cell=0) -> Record:
    """The record of spectral densities ``s`` [m^2 s/rad] at ``grid.omega``, with the phases
    of (``seed``, ``cell``). Traceable in ``s``, ``seed`` and ``cell``."""
    return Record(amplitudes(jnp.asarray(s), grid.d_omega), phases(seed, cell, grid.k),
                  grid.repeat_period, grid.k_first)


def sea_record(grid: FrequencyGrid, spectrum: str, significant_height, peak_period,
               gamma=None, seed=0, cell=0, normalisation="iec") -> Record:
    """The record of a named spectrum (:func:`gyrowave.waves.spectra.spectrum`) on ``grid``:
    ``significant_height`` Hs [m], ``peak_period`` Tp [s], ``gamma`` (JONSWAP only)."""
    s = spectra.spectrum(spectrum, jnp.asarray(grid.omega), significant_height, peak_period,
                         gamma, normalisation)
    return record(grid, s, seed, cell)


def discretised_m0(rec: Record):
    """m0 of the record's components, sum a_k^2 / 2 [m^2] (= the mean of eta^2 over T_r)."""
    return jnp.sum(rec.amplitude**2, axis=-1) / 2


def discretised_significant_height(rec: Record):
    """Hm0 = 4 sqrt(sum a_k^2 / 2) [m] of the record (the same for every seed)."""
    return spectra.significant_height(discretised_m0(rec))


def _cos_sum(amp, phase, omega, t):
    t = jnp.asarray(t, dtype=float)
    return jnp.sum(amp * jnp.cos(omega * t[..., None] + phase), axis=-1)


def elevation(rec: Record, t):
    """eta(t) = sum a_k cos(omega_k t + phi_k) [m] at times ``t`` [s] (any shape)."""
    return _cos_sum(rec.amplitude, rec.phase, jnp.asarray(rec.omega), t)


def excitation_coefficients(table, grid: FrequencyGrid):
    """(|X5| [N m/m], arg X5 [rad]) at the grid's frequencies from the hydrodynamic table
    (:class:`gyrowave.hydro.table.HydroTable`, interpolated by its :meth:`at`). A component
    outside the table is refused (ConfigError naming the range keys), never extrapolated."""
    lo, hi = table.omega_range
    w = grid.omega
    if w[0] < lo or w[-1] > hi:
        raise ConfigError(f"wave.omega_min..wave.omega_max: the record's components span "
                          f"{w[0]:g} to {w[-1]:g} rad/s, outside the hydrodynamic table "
                          f"({table.source}); accepted: {lo:g} to {hi:g} rad/s (no "
                          "extrapolation)")
    _, _, amp, ph = table.at(jnp.asarray(w))
    return amp, ph


def excitation_moment(rec: Record, excitation, t):
    """M(t) = sum a_k |X5_k| cos(omega_k t + phi_k + arg X5_k) [N m] at ``t`` [s];
    ``excitation`` = (|X5| [N m/m], arg X5 [rad]) from :func:`excitation_coefficients`."""
    amp, ph = excitation
    return _cos_sum(rec.amplitude * amp, rec.phase + ph, jnp.asarray(rec.omega), t)


def _periodic_samples(rec: Record, amp, phase, n: int):
    """sum amp_k cos(omega_k t_j + phase_k) at t_j = j T_r / n, j = 0..n-1, by one inverse
    real FFT (n > 2 k_last)."""
    k_last = rec.k_first + rec.amplitude.shape[-1] - 1
    if n < 2 * k_last + 2:
        raise ValueError(f"n = {n} samples per period; at least 2 k_last + 2 = "
                         f"{2 * k_last + 2} needed")
    # the casts standard promotion makes, explicit (the suite runs with strict promotion)
    phase = jnp.asarray(phase)
    phase = phase.astype(np.promote_types(phase.dtype, np.complex64))
    coeff = ((n / 2) * amp).astype(phase.dtype) * jnp.exp(1j * phase)
    spec = jnp.zeros(amp.shape[:-1] + (n // 2 + 1,), dtype=coeff.dtype)
    spec = spec.at[..., rec.k_first:k_last + 1].set(coeff)
    return jnp.fft.irfft(spec, n=n, axis=-1)


def elevation_on_period(rec: Record, n: int):
    """eta at t_j = j T_r / n [m], j = 0..n-1 (inverse FFT; n > 2 k_last)."""
    return _periodic_samples(rec, rec.amplitude, rec.phase, n)


def excitation_on_period(rec: Record, excitation, n: int):
    """M at t_j = j T_r / n [N m], j = 0..n-1 (inverse FFT; n > 2 k_last)."""
    amp, ph = excitation
    return _periodic_samples(rec, rec.amplitude * amp, rec.phase + ph, n)


def deepest_trough(rec: Record, oversample: int = 8, newton_steps: int = 3):
    """min over t of eta(t) [m] (negative: the deepest trough below the mean surface).

    Cheap: eta sampled on n >= 2 oversample (k_last + 1) points of T_r by one inverse FFT
    (n a power of 2), then Newton steps on eta'(t) = 0 from the lowest sample (each step
    clipped to one sample spacing, and taken only where eta'' > 0), with the direct sums of
    eta' and eta''. Traceable (vmap over records of one grid).
    """
    k_last = rec.k_first + rec.amplitude.shape[-1] - 1
    n = 1 << math.ceil(math.log2(2 * oversample * (k_last + 1)))
    samples = elevation_on_period(rec, n)
    h = rec.repeat_period / n
    t = jnp.asarray(jnp.argmin(samples, axis=-1), dtype=float) * h
    w = jnp.asarray(rec.omega)
    for _ in range(newton_steps):
        arg = w * t[..., None] + rec.phase
        d1 = -jnp.sum(rec.amplitude * w * jnp.sin(arg), axis=-1)
        d2 = -jnp.sum(rec.amplitude * w**2 * jnp.cos(arg), axis=-1)
        step = jnp.where(d2 > 0, -d1 / jnp.where(d2 > 0, d2, 1.0), 0.0)
        t = t + jnp.clip(step, -h, h)
    return jnp.minimum(elevation(rec, t), jnp.min(samples, axis=-1))


def uncovers_hull(rec: Record, clearance):
    """True where the record's deepest trough reaches the hull top: -min eta >= clearance,
    ``clearance`` = hydro.submergence - auv.diameter / 2 [m] (0.1785 m for the defaults; the
    regular wave's rule a >= clearance, applied to each record's deepest trough)."""
    return -deepest_trough(rec) >= clearance


# ---- the "file" spectrum: a CSV of S(omega) ------------------------------------------------

#: Accepted headers of a spectrum CSV: (omega column, S column) -> factors to (rad/s, m^2 s/rad).
SPECTRUM_HEADERS = {
    ("omega [rad/s]", "S [m^2 s/rad]"): (1.0, 1.0),
    ("f [Hz]", "S [m^2/Hz]"): (2 * math.pi, 1 / (2 * math.pi)),
}


def csv_rows(path: Path, what: str) -> tuple[tuple[str, ...], list[tuple[int, str]]]:
    """A two-column CSV's header (its first non-comment line, split) and its other
    non-comment lines as (line number, text); '#' lines are comments. ``what`` names the
    file's kind in the errors ("spectrum", "elevation")."""
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"wave.spectrum_file: cannot read {path}: {e}") from None
    rows = [(i, ln) for i, ln in enumerate(text.splitlines(), start=1)
            if ln.strip() and not ln.lstrip().startswith("#")]
    if not rows:
        raise ConfigError(f"{path}: empty {what} file")
    return tuple(h.strip() for h in next(csv.reader([rows[0][1]]))), rows


def number_pairs(path: Path, rows, header: tuple[str, ...]):
    """Yield (line, cells, x, y) for each data row of :func:`csv_rows`, one at a time (so a
    caller's checks of a row come before the next row's parse errors): two values a row,
    both numbers; errors name the file and the line."""
    for line, text_row in rows[1:]:
        cells = next(csv.reader([text_row]))
        if len(cells) != 2:
            raise ConfigError(f"{path}, line {line}: {len(cells)} value(s); expected 2 "
                              f"({','.join(header)})")
        try:
            x, y = (float(c) for c in cells)
        except ValueError:
            raise ConfigError(f"{path}, line {line}: not numbers: {text_row.strip()}") from None
        yield line, cells, x, y


def read_spectrum_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """(omega [rad/s], S [m^2 s/rad]) from a CSV whose header is one of
    :data:`SPECTRUM_HEADERS` (``omega [rad/s],S [m^2 s/rad]``, or MHKiT's convention
    ``f [Hz],S [m^2/Hz]``, converted: omega = 2 pi f, S(omega) = S(f) / (2 pi)). Lines
    starting with '#' are comments. Frequencies positive and strictly increasing, S finite
    and >= 0, at least 2 rows; errors name the file and the line."""
    path = Path(path)
    header, rows = csv_rows(path, "spectrum")
    accepted = " or ".join(",".join(h) for h in SPECTRUM_HEADERS)
    if header not in SPECTRUM_HEADERS:
        raise ConfigError(f"{path}, line {rows[0][0]}: header is {','.join(header)}; expected "
                          f"{accepted} (units in the header)")
    fw, fs = SPECTRUM_HEADERS[header]
    values = []
    for line, cells, x, s in number_pairs(path, rows, header):
        if not (math.isfinite(x) and x > 0):
            raise ConfigError(f"{path}, line {line}: {header[0]} = {cells[0].strip()}; "
                              "accepted: finite and > 0")
        if not (math.isfinite(s) and s >= 0):
            raise ConfigError(f"{path}, line {line}: {header[1]} = {cells[1].strip()}; "
                              "accepted: finite and >= 0")
        if values and x <= values[-1][0]:
            raise ConfigError(f"{path}, line {line}: {header[0]} = {cells[0].strip()} is not "
                              f"above the previous row's {values[-1][0]:g}; the frequencies "
                              "must increase strictly")
        values.append((x, s))
    if len(values) < 2:
        raise ConfigError(f"{path}: a spectrum needs at least 2 rows of values")
    arr = np.array(values)
    return arr[:, 0] * fw, arr[:, 1] * fs


def file_spectrum(omega_file, s_file, omega, source="the spectrum file"):
    """S at ``omega`` [rad/s], linear between the file's rows (``omega_file`` [rad/s],
    ``s_file`` [m^2 s/rad]); a frequency outside the file's range is refused (ConfigError),
    never extrapolated (nor taken as 0)."""
    w = np.asarray(omega, dtype=float)
    lo, hi = float(omega_file[0]), float(omega_file[-1])
    if w.min() < lo * (1 - _EPS) or w.max() > hi * (1 + _EPS):
        raise ConfigError(f"wave.omega_min..wave.omega_max: the record's components span "
                          f"{w.min():g} to {w.max():g} rad/s, outside {source} ({lo:g} to "
                          f"{hi:g} rad/s); no extrapolation")
    return jnp.interp(jnp.asarray(w), jnp.asarray(omega_file), jnp.asarray(s_file))


# ---- one entry point with the key names (for the config wiring) --------------------

#: Spectra a record can be built from: the named formulas and "file" (a CSV of S(omega)).
RECORD_SPECTRA = spectra.SPECTRA + ("file",)


def sea_state_record(spectrum: str, *, omega_min: float, omega_max: float,
                     components: int | None = None, repeat_period: float | None = None,
                     significant_height: float | None = None,
                     peak_period: float | None = None, energy_period: float | None = None,
                     gamma: float | None = None, seed: int = 0, cell: int = 0,
                     spectrum_file: str | Path | None = None, table=None,
                     normalisation: str = "iec") -> tuple[FrequencyGrid, Record]:
    """Check a sea state's keys (Python values, ConfigError naming the key) and build its
    grid and record: the keys are those of issue 18's ``[wave]`` section (``spectrum``,
    ``significant_height`` [m], ``peak_period`` or ``energy_period`` [s], ``gamma``,
    ``seed``, ``components``, ``omega_min`` / ``omega_max`` [rad/s]; ``spectrum_file`` for
    ``spectrum = "file"``, which takes none of Hs, Tp, Te, gamma). With ``table`` (a
    HydroTable) the grid is also checked against the table's range (no extrapolation)."""
    if spectrum not in RECORD_SPECTRA:
        raise ConfigError(f"wave.spectrum = {spectrum!r}; accepted here: "
                          f"{', '.join(RECORD_SPECTRA)}")
    grid = frequency_grid(omega_min, omega_max, components=components,
                          repeat_period=repeat_period)
    seed = check_seed(seed)
    if isinstance(cell, bool) or not isinstance(cell, (int, np.integer)) or cell < 0:
        raise ConfigError(f"cell index = {cell!r}; accepted: a whole number >= 0")
    if table is not None:
        excitation_coefficients(table, grid)
    if spectrum == "file":
        given = [k for k, v in (("wave.significant_height", significant_height),
                                ("wave.peak_period", peak_period),
                                ("wave.energy_period", energy_period),
                                ("wave.gamma", gamma)) if v is not None]
        if given:
            raise ConfigError(f"wave.spectrum = 'file' takes its spectrum from "
                              f"wave.spectrum_file; {', '.join(given)} must not be given")
        if spectrum_file is None:
            raise ConfigError("wave.spectrum = 'file' needs wave.spectrum_file (a CSV of "
                              "S(omega))")
        if file_kind(spectrum_file) == "elevation":
            raise ConfigError(f"{spectrum_file} is a measured elevation (header t [s],eta [m]): "
                              "its record is gyrowave.waves.elevation.elevation_record's (the "
                              "grid of the file's length, the file's phases), not a spectrum's")
        w_file, s_file = read_spectrum_csv(spectrum_file)
        s = file_spectrum(w_file, s_file, grid.omega, source=str(spectrum_file))
        return grid, record(grid, s, seed, cell)
    if spectrum_file is not None:
        raise ConfigError(f"wave.spectrum_file is read only with wave.spectrum = 'file' "
                          f"(here {spectrum!r})")
    tp = spectra.check_sea_state(significant_height, peak_period, energy_period, gamma,
                                 spectrum)
    return grid, sea_record(grid, spectrum, float(significant_height), tp,
                            None if gamma is None else float(gamma), seed, cell,
                            normalisation)
