"""Single runs: ``gyrowave.simulate(...)`` and the run file of ``gyrowave simulate``.

(The module is ``gyrowave.study.run``; ``gyrowave.simulate`` is the function.)

A run file (HDF5) holds the time series ``t`` [s], ``pitch`` [rad], ``pitch_rate`` [rad/s],
``precession`` [rad], ``precession_rate`` [rad/s] and ``power`` [W] at every
``simulation.dt``, and as attributes the summary (``mean_power``, ``rms_power``,
``peak_power``, ``power_bound`` [W], ``energy_residual`` [-], ...), the resolved config as
TOML text (``config``), the gyrowave version and the solver settings, and
``precession_note`` (what the gimbal did, when worth a word: locked at 0 or pi, or swung
beyond (0, pi); '' otherwise). A run outside the model (status 5: its metrics computed and
kept, not a result) adds ``outside_reason``, in words; an irregular sea's run adds
``hull_clearance`` [m], the depth of the hull's top (hydro.submergence - auv.diameter / 2)
that its record's ``deepest_trough`` [m] must stay above.
"""

from __future__ import annotations

import dataclasses
import datetime
import math
from pathlib import Path
from typing import Any

import h5py
import jax
import numpy as np

from .. import __version__, edge
from ..compile_cache import enable_compile_cache
from ..config import Config, ConfigError, assemble, config_from_toml
from ..hydro.table import HydroTable
from ..physics.derived import pto_power
from ..solvers.batch import broadcast_params, solve_batch
from ..solvers.solve import METRIC_UNITS, METRICS, SolverSettings, not_settled, outside_reason
from ..solvers.status import (
    CHAOS_METRICS,
    CHAOS_UNITS,
    REGIME_CODES_JSON,
    REGIME_TEXT,
    STATUS_INACCURATE,
    STATUS_MAX_STEPS,
    STATUS_NON_FINITE,
    STATUS_OK,
    STATUS_OUTSIDE_MODEL,
    STATUS_SOLVER_FAILED,
    STATUS_TEXT,
    regime_code,
    regime_text,
)

SERIES = {"t": "s", "pitch": "rad", "pitch_rate": "rad/s", "precession": "rad",
          "precession_rate": "rad/s", "power": "W"}


# What to change when a trajectory fails (status code -> hint on the summary line).
FAILURE_HINTS = {
    STATUS_INACCURATE: "the energy audit found an integration error above 1e-3: take a "
                       "smaller step (raise simulation.substeps, or simulation.solver = "
                       "'tsit5') or a smaller wave.amplitude",
    STATUS_NON_FINITE: "the trajectory diverged: take a smaller step (raise "
                       "simulation.substeps, or simulation.solver = 'tsit5') or a smaller "
                       "wave.amplitude",
    STATUS_MAX_STEPS: "raise simulation.max_steps, or use simulation.solver = 'exprk4' "
                      "(fixed step)",
    STATUS_SOLVER_FAILED: "try simulation.solver = 'exprk4' or another adaptive solver",
}
# The gimbal counts as locked when its precession stays within this of 0 or pi [rad]
# over the whole statistics window: sin(beta) ~ 0 there, so the coupling, and the power,
# vanish (docs/theory.md section 4: law 'none' drifts to beta = pi).
LOCK_TOLERANCE = 1e-3


def precession_note(summary: dict) -> str:
    """What the gimbal did over the statistics window, when worth a word ('' otherwise):
    locked at an end of (0, pi) (no coupling, no power), or swinging beyond (0, pi)."""
    lo, hi = summary.get("precession_min"), summary.get("precession_max")
    if lo is None or hi is None or not (np.isfinite(lo) and np.isfinite(hi)):
        return ""
    for end, name in ((0.0, "0"), (np.pi, "pi")):
        if abs(lo - end) <= LOCK_TOLERANCE and abs(hi - end) <= LOCK_TOLERANCE:
            return (f"gimbal locked at beta = {name} over the window (sin beta = 0: no "
                    f"coupling, no power; a restoring law, pto.restoring_law, holds it "
                    f"near pi/2)")
    if lo <= 0.0 or hi >= np.pi:
        return (f"precession left (0, pi) (beta from {lo:.3g} to {hi:.3g} rad): the "
                "gimbal passed a lock point")
    return ""


def loss_text(s) -> str:
    """', net power 1.1 W (electrical 1.2 W, spin motor 0.1 W, friction 0.05 W)' for a
    result (a mapping of metrics) with losses; '' where net power is the gross mean power
    (every loss off, or a result from before the losses)."""
    if "net_power" not in s or not (s["net_power"] != s["mean_power"]
                                    or s.get("friction_power", 0.0) != 0.0):
        return ""
    return (f", net power {s['net_power']:.4g} W (electrical {s['electrical_power']:.4g} W, "
            f"spin motor {s['spin_motor_power']:.4g} W, friction "
            f"{s.get('friction_power', 0.0):.4g} W)")


@dataclasses.dataclass
class RunResult:
    """One simulated trajectory: the series (SI units), its summary and how it was made."""

    config: Config
    series: dict[str, np.ndarray]
    summary: dict[str, Any]
    solver: SolverSettings
    hydro_source: str = "default"
    version: str = __version__

    def __getattr__(self, name):
        series = self.__dict__.get("series", {})
        if name in series:
            return series[name]
        summary = self.__dict__.get("summary", {})
        if name in summary:
            return summary[name]
        raise AttributeError(name)

    def __dir__(self):  # the series and metrics complete like attributes (Jupyter's tab)
        return sorted(set(super().__dir__()) | set(self.series) | set(self.summary))

    def __repr__(self) -> str:
        return f"<RunResult: {self.summary_line()}>"

    def _repr_html_(self) -> str:
        from ..summaries import run_summary  # below the results: no cycle through report

        return run_summary(self.attributes(), "RunResult")._repr_html_()

    @property
    def ok(self) -> bool:
        return int(self.summary["status"]) == STATUS_OK

    def summary_line(self) -> str:
        """One line: the wave and settings, the powers (gross; with losses also net,
        electrical, spin motor and friction), the limit, the audit and any flag."""
        from ..config import wave_text  # the wave as stated: T and H beside omega

        s, c = self.summary, self.config
        head = (f"{wave_text(c.wave, fmt='g')}, B_g {c.pto.damping:g} N m s, "
                f"{c.flywheel.spin_rpm:g} rpm, {c.simulation.coupling}")
        status = int(s["status"])
        outside = ""
        if status == STATUS_OUTSIDE_MODEL:  # its metrics, marked: not a result
            outside = f"OUTSIDE THE MODEL ({self.outside_reason()}; not a result): "
        elif not self.ok:
            hint = FAILURE_HINTS.get(status)
            return (f"{head}: FAILED ({STATUS_TEXT.get(status, status)})"
                    + (f"; {hint}" if hint else ""))
        share = s.get("transient_share", 0.0)
        drift = s.get("power_drift_share", float("nan"))
        transient = (f", NOT SETTLED (transient share {share:+.1%}; the halves' means differ "
                     f"by {drift:+.2%} (power_drift): try simulation.start = 'steady')"
                     if not_settled(share, drift) else "")
        if s.get("window_periods", 1) == 0:
            transient += (", NOT WHOLE PERIODS (the window holds fewer than two wave periods: "
                          "lengthen simulation.duration)")
        note = precession_note(s)
        if math.isfinite(s.get("energy_flux", math.nan)):  # an irregular sea's statistics
            transient += (f", Hm0 {s['hm0_record']:.4g} m (target {s['hm0_target']:.4g} m), "
                          f"J {s['energy_flux']:.4g} W/m, capture width "
                          f"{s['capture_width']:.3g} m, {s['bound_share']:.3%} of the limit "
                          "over the spectrum")
        return (f"{head}: {outside}mean power {s['mean_power']:.4g} W (rms {s['rms_power']:.4g} W, "
                f"peak {s['peak_power']:.4g} W){loss_text(s)}, absorption limit "
                f"{s['power_bound']:.4g} W, energy residual {s['energy_residual']:.2e}"
                f"{regime_text(s)}{transient}" + (f"; note: {note}" if note else ""))

    def outside_reason(self) -> str:
        """Why the run lies outside the model, in words ('' when it does not; status 5):
        the hull angle, the precession's range, an irregular record's deepest trough against
        the hull's clearance (:func:`gyrowave.solvers.solve.outside_reason`)."""
        if int(self.summary["status"]) != STATUS_OUTSIDE_MODEL:
            return ""
        c = self.config
        clearance = edge.hull_clearance(c) if math.isfinite(
            self.summary.get("deepest_trough", math.nan)) else None
        return outside_reason(self.summary, c.simulation.max_hull_angle, clearance)

    def attributes(self) -> dict[str, Any]:
        """The run file's attributes (see module docstring), but ``created``."""
        a: dict[str, Any] = dict(self.summary)
        a["status_text"] = STATUS_TEXT[int(self.summary["status"])]
        if a["status_text"] == STATUS_TEXT[STATUS_OUTSIDE_MODEL]:  # why, in words
            a["outside_reason"] = self.outside_reason()
        if math.isfinite(self.summary.get("deepest_trough", math.nan)):  # an irregular sea
            a["hull_clearance"] = edge.hull_clearance(self.config)
            a["units_hull_clearance"] = "m"
        a["precession_note"] = precession_note(self.summary)
        for k, u in METRIC_UNITS.items():
            a[f"units_{k}"] = u
        if "regime" in self.summary:  # the chaos indicator (simulation.lyapunov)
            a.update({f"units_{k}": CHAOS_UNITS[k] for k in CHAOS_METRICS})
            a["regime"] = regime_code(float(self.summary["regime"]))
            a["regime_text"] = REGIME_TEXT[a["regime"]]
            a["regime_codes"] = REGIME_CODES_JSON
        a["config"] = self.config.to_toml()
        a["gyrowave_version"] = self.version
        a["hydro_source"] = self.hydro_source
        a.update(self.solver.as_attrs())
        return a

    def to_hdf5(self, path: str | Path) -> None:
        """Write the run file (see module docstring)."""
        with h5py.File(path, "w") as f:
            for name, unit in SERIES.items():
                d = f.create_dataset(name, data=self.series[name])
                d.attrs["units"] = unit
            for k, v in self.attributes().items():
                f.attrs[k] = v
            f.attrs["created"] = datetime.datetime.now(datetime.UTC).isoformat()

    @classmethod
    def from_hdf5(cls, path: str | Path) -> RunResult:
        """Read a run file written by :meth:`to_hdf5`."""
        try:
            with h5py.File(path, "r") as f:
                series = {k: f[k][()] for k in SERIES}
                attrs = dict(f.attrs)
        except (OSError, KeyError) as e:
            raise ConfigError(f"{path}: not a gyrowave run file: {e}") from None
        if "config" not in attrs:
            raise ConfigError(f"{path}: not a gyrowave run file (no 'config' attribute)")
        cfg = config_from_toml(attrs["config"])
        summary = {k: attrs[k] for k in (*METRICS, *CHAOS_METRICS, "status", "num_steps")
                   if k in attrs}
        return cls(cfg, series, summary, edge.solver_settings(cfg),
                   str(attrs.get("hydro_source", "")), str(attrs.get("gyrowave_version", "")))


def simulate(config: Config | str | Path | None = None,
             overrides: dict[str, Any] | list[str] | None = None, *,
             table: HydroTable | None = None) -> RunResult:
    """Simulate one trajectory.

    Parameters
    ----------
    config : a :class:`Config`, a path to a TOML file, or None for the defaults (Table I).
    overrides : ``{"wave.omega": 4.76, ...}`` or ``["wave.omega=4.76", ...]``.
    table : a :class:`HydroTable` to use instead of ``hydro.source``.

    Returns
    -------
    RunResult with the series at every ``simulation.dt`` and the window summary.
    Float64 is used throughout (JAX's x64 mode is enabled for the call only). JAX's
    persistent compilation cache is used as by the CLI (:mod:`gyrowave.compile_cache`).
    """
    cfg = assemble(config, overrides).config
    enable_compile_cache()  # as the CLI: a restarted process finds the programs compiled
    with jax.enable_x64(True):
        plan = edge.prepare(cfg, table)  # the configuration edge, as for a sweep's cells
        table, settings = plan.table, plan.settings
        # One lane of the batched solve that sweeps use, so a sweep cell equals this run
        # bit for bit (vmapped and unbatched code round differently).
        lanes = broadcast_params(plan.params, {}, n=1)
        out = {k: v[0] for k, v in solve_batch(lanes, table, settings, with_series=True).items()}
    ys = out["ys"]
    beta_dot = ys[:, 3]
    series = dict(t=settings.ts, pitch=ys[:, 0], pitch_rate=ys[:, 1], precession=ys[:, 2],
                  precession_rate=beta_dot, power=pto_power(cfg.pto.damping, beta_dot))
    summary = {k: float(out[k]) for k in settings.metrics}
    summary["status"] = int(out["status"])
    summary["num_steps"] = int(out["num_steps"])
    return RunResult(cfg, series, summary, settings, table.source)
