"""The "file" sea from a measured elevation: a CSV of eta(t) as the record itself.

``wave.spectrum = "file"`` reads ``wave.spectrum_file``; its header says what it holds (the
first line that is not a ``#`` comment): ``omega [rad/s],S [m^2 s/rad]``
or ``f [Hz],S [m^2/Hz]``, a spectrum (:func:`gyrowave.waves.records.read_spectrum_csv`,
random phases from ``wave.seed``), or :data:`ELEVATION_HEADER` ``t [s],eta [m]``, a measured
elevation, read here
(:func:`gyrowave.sea.file_kind` tells them apart).

The elevation's N samples eta_j at t_j = t_0 + j dt_f (uniform: :func:`read_elevation_csv`)
are one period of the record: its repeat period is the file's length T_r = N dt_f [s], so
the record's grid is the FFT's (omega_k = k 2 pi / T_r, every component a whole number k of
cycles in T_r) and the record repeats the file. With c_k the k-th coefficient of the real FFT
of eta_j,

    a_k = 2 |c_k| / N [m],   phi_k = arg c_k [rad],   eta_j = mean + sum_k a_k cos(omega_k
    (t_j - t_0) + phi_k)   (k = 1 .. N/2, the Nyquist bin's a_k = |c_k| / N),

exactly (the inverse FFT). The record keeps the components in wave.omega_min..wave.omega_max
(the solve's band; it must lie strictly below the file's Nyquist frequency pi / dt_f: a
component the samples cannot hold is refused, not invented), drops the mean (the elevation is
about the mean surface), and takes the file's first row as the solve's t = 0. Everything else
is the spectrum path's, unchanged: the amplitudes enter as the densities S_k = a_k^2 / (2
d_omega) whose a_k = sqrt(2 S_k d_omega) the solve forms, and the file's phases replace the
seed's. The record's Hm0 = 4 sqrt(sum a_k^2 / 2) over the band; its target (the cell's
``hm0_target``) is the file's 4 sqrt(m0), m0 the variance of eta_j (Parseval: the sum over
every bin), so what the band leaves out shows as hm0_record < hm0_target.

The repeat period must be a whole even number of simulation.dt (the statistics window and
the exprk4 stage grid hold it whole, :func:`gyrowave.sea.repeat_period`), and the run must
hold simulation.average_from plus one T_r (:func:`gyrowave.sea.window_periods`): both are
refused otherwise (nothing is resampled, cut or extrapolated).

Units: t [s], eta [m], omega [rad/s], amplitudes [m], phases [rad], S [m^2 s/rad].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import ConfigError
from ..sea import ELEVATION_HEADER
from . import records

__all__ = ["ELEVATION_HEADER", "ElevationRecord", "elevation_record", "read_elevation_csv"]

#: The fewest samples an elevation file may have.
MIN_SAMPLES = 8
#: |t_j - t_0 - j dt_f| <= UNIFORM_TOL dt_f (dt_f = (t_last - t_0) / (N - 1)): uniform.
UNIFORM_TOL = 1e-6


def read_elevation_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """(t [s], eta [m]) of an elevation CSV (header :data:`ELEVATION_HEADER`; '#' lines are
    comments): at least :data:`MIN_SAMPLES` rows, every value finite, t uniformly sampled
    (|t_j - t_0 - j dt_f| <= 1e-6 dt_f, dt_f = (t_last - t_0) / (N - 1) > 0). Errors name the
    file, the line and the accepted rule."""
    path = Path(path)
    header, rows = records.csv_rows(path, "elevation")
    if header != ELEVATION_HEADER:
        raise ConfigError(f"{path}, line {rows[0][0]}: header is {','.join(header)}; expected "
                          f"{','.join(ELEVATION_HEADER)} (a measured elevation)")
    values, lines = [], []
    for line, _, t, eta in records.number_pairs(path, rows, header):
        for name, v in (("t [s]", t), ("eta [m]", eta)):
            if not math.isfinite(v):
                raise ConfigError(f"{path}, line {line}: {name} = {v}; accepted: finite")
        values.append((t, eta))
        lines.append(line)
    n = len(values)
    if n < MIN_SAMPLES:
        raise ConfigError(f"{path}: {n} sample(s); an elevation record needs at least "
                          f"{MIN_SAMPLES}")
    arr = np.array(values)
    t = arr[:, 0]
    dt_f = (t[-1] - t[0]) / (n - 1)
    off = np.abs(t - t[0] - np.arange(n) * dt_f) if dt_f > 0 else np.full(n, np.inf)
    bad = np.flatnonzero(off > UNIFORM_TOL * abs(dt_f))
    if dt_f <= 0 or bad.size:
        j = int(bad[0]) if bad.size else n - 1
        raise ConfigError(f"{path}, line {lines[j]}: t = {t[j]:g} s is off the uniform "
                          f"sampling t_0 + j dt = {t[0] + j * dt_f:g} s (dt = {dt_f:g} s from "
                          f"the first and last rows); accepted: uniformly sampled, increasing "
                          f"times (|t_j - t_0 - j dt| <= {UNIFORM_TOL:g} dt), nothing is "
                          "resampled")
    return t, arr[:, 1]


@dataclass(frozen=True)
class ElevationRecord:
    """A measured elevation as a record: its grid (T_r = N dt_f), the components in the band
    (amplitudes [m], phases [rad] relative to the file's first row), the file's sample
    spacing dt_f [s], mean [m] and significant height 4 sqrt(m0) [m]."""

    grid: records.FrequencyGrid
    amplitude: np.ndarray
    phase: np.ndarray
    sample_spacing: float
    mean: float
    file_significant_height: float

    @property
    def density(self) -> np.ndarray:
        """S_k = a_k^2 / (2 d_omega) [m^2 s/rad]: the densities whose amplitudes are a_k."""
        return self.amplitude**2 / (2 * self.grid.d_omega)


def elevation_record(t, eta, omega_min: float, omega_max: float, dt: float,
                     source: str = "the elevation file") -> ElevationRecord:
    """The record of samples ``eta`` [m] at uniform times ``t`` [s] (as
    :func:`read_elevation_csv` returns them): repeat period N dt_f, which must be a whole
    even number of ``dt`` (simulation.dt [s]); the FFT's components in ``omega_min`` ..
    ``omega_max`` [rad/s], strictly below the Nyquist frequency pi / dt_f (module
    docstring). ConfigError naming the file, the key and the rule otherwise."""
    t = np.asarray(t, dtype=float)
    eta = np.asarray(eta, dtype=float)
    n = eta.size
    dt_f = (t[-1] - t[0]) / (n - 1)
    t_r = n * dt_f
    steps = t_r / (2 * dt)
    if abs(steps - round(steps)) > 1e-9 * max(1.0, steps) or round(steps) < 1:
        raise ConfigError(f"{source}: its length N dt = {n} x {dt_f:g} s = {t_r:g} s (the "
                          f"record's repeat period) is not a whole even number of "
                          f"simulation.dt = {dt:g} s; accepted: N dt_file = 2 m "
                          f"simulation.dt (m whole), e.g. an even number of rows sampled at "
                          f"simulation.dt; nothing is resampled")
    t_r = 2 * dt * round(steps)
    nyquist = math.pi / dt_f
    if omega_max >= nyquist:
        raise ConfigError(f"wave.omega_max = {omega_max:g} rad/s reaches the Nyquist "
                          f"frequency pi / dt = {nyquist:g} rad/s of {source} (dt = "
                          f"{dt_f:g} s); accepted: wave.omega_max < {nyquist:g} rad/s, or a "
                          "file sampled finer")
    grid = records.frequency_grid(omega_min, omega_max, repeat_period=t_r)
    c = np.fft.rfft(eta)
    k = grid.k
    amp = 2 * np.abs(c[k]) / n
    mean = float(eta.mean())
    m0 = float(np.mean((eta - mean) ** 2))
    return ElevationRecord(grid, amp, np.angle(c[k]), float(dt_f), mean, 4 * math.sqrt(m0))
