"""Integrate one trajectory and reduce it to its statistics.

Everything here is written for one trajectory; batches come from ``jax.vmap`` over the
parameter pytree. :class:`SolverSettings` is static (hashable): it fixes the output grid
and the solver, so one compiled function serves every parameter value (and, the exprk4 step
being passed traced by :mod:`gyrowave.batch`, every step size).

The default solver is ``exprk4`` (:mod:`gyrowave.expint`): a fixed-step exponential
Runge-Kutta method that integrates the PTO damping term, linear in beta_dot with the rate
B_g / J (1 470 1/s at B_g = 10 N m s), exactly, so its step h = dt / substeps (1/60 s) is
set by the waves and the coupled oscillation (~41 rad/s at 40 000 rpm), not by the
stiffness. On the paper grid it is within 4.3e-4 of the tight adaptive solve in mean
power, at 12 000 steps per cell.

The diffrax solvers (``tsit5``, ``dopri8``, ``kvaerno5``) are adaptive, with PID step
control at ``rtol``/``atol``: the tight reference. Tsit5 rides the explicit stability limit
at the stiff corner (~2 ms steps, 110 000 per 200 s cell); Kvaerno5 (implicit ESDIRK) took
more steps than that and ran ~30x slower there.
"""

from __future__ import annotations

import dataclasses
import math

import diffrax
import jax
import jax.numpy as jnp
import numpy as np

from . import expint
from .model import (
    N_STATE,
    WINDOW_EXTREMA,
    WINDOW_SUMS,
    ModelParams,
    initial_state,
    mechanical_energy,
    observed,
    power_bound,
    vector_field,
)

# Status codes stored with every result.
STATUS_OK = 0
STATUS_SOLVER_FAILED = 1
STATUS_NON_FINITE = 2
STATUS_MAX_STEPS = 3
STATUS_INACCURATE = 4
# A trajectory that integrated well but lies outside the model (:func:`outside_model`): its
# metrics are kept (so a user sees how far outside), its status marks them; maps, best
# cells, summaries and the tuner take only STATUS_OK cells as results.
STATUS_OUTSIDE_MODEL = 5
STATUS_TEXT = {STATUS_OK: "ok", STATUS_SOLVER_FAILED: "solver failure",
               STATUS_NON_FINITE: "non-finite result", STATUS_MAX_STEPS: "max steps reached",
               STATUS_INACCURATE: "inaccurate (energy audit)",
               STATUS_OUTSIDE_MODEL: "outside the model"}
# The statuses whose metrics (and series) are stored; every other one has NaN metrics.
STORED_STATUSES = (STATUS_OK, STATUS_OUTSIDE_MODEL)
# |integration_error| above this marks a trajectory inaccurate (status 4, NaN). In the
# validated settings it stays below 4e-5 (exprk4) or 1e-8 (tsit5 at rtol 1e-8).
AUDIT_LIMIT = 1e-3
# |transient_share| above this flags a cell as not settled (run and sweep summaries).
TRANSIENT_FLAG = 0.01

_SOLVERS = {"kvaerno5": diffrax.Kvaerno5, "tsit5": diffrax.Tsit5, "dopri8": diffrax.Dopri8}


@dataclasses.dataclass(frozen=True)
class SolverSettings:
    """Static settings of a solve: output grid [s], statistics window [s], solver."""

    duration: float = 200.0
    dt: float = 0.05
    average_from: float = 100.0
    solver: str = "exprk4"
    rtol: float = 1e-8
    atol: float = 1e-9
    max_steps: int = 2_000_000
    substeps: int = 3
    # the model's validity check (:func:`outside_model`): the largest pitch or roll
    # amplitude [deg] (simulation.max_hull_angle); check_model False leaves it out (the
    # tuner's iterations, whose result it checks)
    max_hull_angle: float = 10.0
    check_model: bool = True

    @property
    def fixed_step(self) -> bool:
        """True for exprk4 (every cell takes the same steps; no save buffers)."""
        return self.solver == "exprk4"

    @classmethod
    def from_config(cls, cfg) -> SolverSettings:
        s = cfg.simulation
        substeps = s.substeps or expint.auto_substeps(s.dt, s.coupling)
        if cfg.auv.roll and not s.substeps:  # the roll-precession oscillation sets the step
            substeps = max(substeps, roll_substeps(cfg))
        return cls(duration=s.duration, dt=s.dt, average_from=s.average_from,
                   solver=s.solver, rtol=s.rtol, atol=s.atol, max_steps=s.max_steps,
                   substeps=substeps, max_hull_angle=s.max_hull_angle)

    @property
    def n_out(self) -> int:
        """Number of output samples, t = 0, dt, ..., duration."""
        return int(round(self.duration / self.dt)) + 1

    @property
    def ts(self) -> np.ndarray:
        """Output times [s]."""
        return np.linspace(0.0, self.duration, self.n_out)

    @property
    def window_start(self) -> int:
        """Index of the first output time >= average_from (start of the statistics)."""
        return int(np.searchsorted(self.ts, self.average_from - 1e-9 * self.dt))

    def as_attrs(self) -> dict:
        """Settings as flat attributes for result files (a flag as 0 or 1: netCDF has no
        booleans)."""
        return {f"solver_{k}": int(v) if isinstance(v, bool) else v
                for k, v in dataclasses.asdict(self).items()}


# Largest omega h [rad] of the free-roll model's fastest oscillation at which exprk4 is
# validated. On the paper grid at omega h = 1.1 (13 substeps at 40 000 rpm) 3 of 8 000 cells
# failed the energy audit (B_g 0.1 N m s, 40 000 rpm; worst |integration_error| 1e-3); at
# 0.55 (26 substeps) none did, the worst being 3.7e-5.
MAX_PHASE_PER_STEP_ROLL = 0.55


def roll_substeps(cfg) -> int:
    """exprk4 substeps per output step that resolve the free-roll model's fastest
    oscillation (:func:`gyrowave.model.roll_frequencies`, bounded from the config alone) at
    omega h <= :data:`MAX_PHASE_PER_STEP_ROLL`: 25 at 40 000 rpm, dt 0.05 s."""
    from .model import roll_frequencies, system_params

    f = roll_frequencies(system_params(cfg))
    fastest = float(max(np.max(v) for v in f.values()))
    return max(1, math.ceil(fastest * cfg.simulation.dt / MAX_PHASE_PER_STEP_ROLL - 1e-9))


def outside_model(stats, max_hull_angle: float):
    """True where a result lies outside the model (numpy or JAX arrays of the metrics of
    :func:`statistics`; a mapping missing ``roll_amplitude`` counts it 0).

    The model is linear seakeeping (small hull angles: docs/theory.md section 3.6) with a
    gimbal that works in (0, pi): outside it is a pitch or roll amplitude above
    ``max_hull_angle`` [deg], or a precession that reaches 0 or pi within the window.
    """
    bound = math.radians(max_hull_angle)
    return ((stats["pitch_amplitude"] > bound) | (stats.get("roll_amplitude", 0.0) > bound)
            | (stats["precession_min"] <= 0.0) | (stats["precession_max"] >= math.pi))


def outside_reason(stats, max_hull_angle: float) -> str:
    """Why one result (floats of :func:`statistics`) lies outside the model, in words:
    'pitch 31.2 deg > 10 deg', 'precession 3.21 rad >= pi' ('' inside)."""
    parts = []
    for name in ("pitch", "roll"):
        v = stats.get(f"{name}_amplitude")
        if v is not None and math.degrees(v) > max_hull_angle:
            parts.append(f"{name} {math.degrees(v):.3g} deg > {max_hull_angle:g} deg")
    if stats["precession_min"] <= 0.0:
        parts.append(f"precession {stats['precession_min']:.3g} rad <= 0")
    if stats["precession_max"] >= math.pi:
        parts.append(f"precession {stats['precession_max']:.3g} rad >= pi")
    return ", ".join(parts)


def _diffeqsolve(mp: ModelParams, s: SolverSettings, saveat: diffrax.SaveAt, adjoint=None):
    solver = _SOLVERS[s.solver]()
    controller = diffrax.PIDController(rtol=s.rtol, atol=s.atol)
    return diffrax.diffeqsolve(
        diffrax.ODETerm(vector_field), solver, t0=0.0, t1=s.duration, dt0=1e-3,
        y0=initial_state(mp), args=mp, saveat=saveat, stepsize_controller=controller,
        max_steps=s.max_steps, throw=False,
        adjoint=diffrax.RecursiveCheckpointAdjoint() if adjoint is None else adjoint)


def _status(sol, finite):
    code = jnp.where(sol.result == diffrax.RESULTS.successful, STATUS_OK,
                     jnp.where(sol.result == diffrax.RESULTS.max_steps_reached,
                               STATUS_MAX_STEPS, STATUS_SOLVER_FAILED))
    return jnp.where((code == STATUS_OK) & ~finite, STATUS_NON_FINITE, code)


def summarize_window(ys, ts, mp: ModelParams) -> dict:
    """What the statistics need of the observed output samples of the window, ``ys``
    (n, 9 or 11) at the times ``ts`` (n,) [s]: the end states, the :data:`WINDOW_EXTREMA`
    and the :data:`WINDOW_SUMS`. The exponential integrator accumulates the same
    quantities while it runs (:func:`gyrowave.expint.integrate`)."""
    extrema = {k: combine.reduce(quantity(ys, mp), axis=0)
               for k, (quantity, combine) in WINDOW_EXTREMA.items()}
    sums = {k: jnp.sum(jax.vmap(lambda t, y, q=quantity: q(t, y, mp))(ts, ys), axis=0)
            for k, quantity in WINDOW_SUMS.items()}
    return dict(y_start=ys[0], y_end=ys[-1], **extrema, **sums)


def _sampled_rms(window: dict, key: str, mp: ModelParams, s: SolverSettings):
    # Trapezoidal rule over the output samples of the window: the sum of every sample
    # less half of each end sample, times dt, over the span.
    quantity = WINDOW_SUMS[key]
    ts = s.ts
    t0, t1 = ts[s.window_start], ts[-1]
    total = (window[key] - 0.5 * (quantity(t0, window["y_start"], mp)
                                  + quantity(t1, window["y_end"], mp))) * s.dt
    return jnp.sqrt(jnp.maximum(total, 0.0) / (t1 - t0))


def statistics(window: dict, mp: ModelParams, s: SolverSettings) -> dict:
    """Window statistics of one trajectory from its :func:`summarize_window`.

    Means and energies come from the integrated quadratures, so they are exact integrals
    over [t_w, T] with t_w the first output time >= average_from; peaks and extrema are
    taken over the output samples of the window, and ``roll_moment_rms`` [N m] and
    ``drive_power_rms`` [W] are sampled there too (trapezoidal rule; docs/theory.md
    section 4, "Assumption metrics"). ``transient_share`` [-] is the change of stored
    mechanical energy over the window relative to the energy harvested in it,
    Delta E / (tau mean_power): how far the cell is from a settled (periodic) state. NaN
    where nothing is harvested (below 1e-9 of the energy in play).
    """
    ts = s.ts
    span = ts[-1] - ts[s.window_start]
    y0, y1 = window["y_start"], window["y_end"]
    d = y1 - y0
    wave_work, radiated, absorbed, power_sq, coupling_work = d[4], d[5], d[6], d[7], d[8]
    e_start, e_end = mechanical_energy(y0, mp), mechanical_energy(y1, mp)
    # Energy balance: dE = W - D - E_pto for the conservative coupling; anything else is
    # energy created (or lost) by the coupling terms. Normalised by the energy dissipated.
    imbalance = (e_end - e_start) - wave_work + radiated + absorbed
    # With the coupling's own work G the identity is exact for every reading: what is left
    # is integration error (the accuracy audit of every trajectory), relative to the energy
    # in play (dissipated, or held: without damping nothing is dissipated).
    dissipated = radiated + absorbed
    in_play = dissipated + jnp.maximum(e_start, e_end)
    return dict(
        mean_power=absorbed / span,
        rms_power=jnp.sqrt(jnp.maximum(power_sq, 0.0) / span),
        peak_power=window["peak_power"],
        power_bound=power_bound(mp),
        energy_residual=imbalance / dissipated,
        energy_created=imbalance,
        integration_error=(imbalance - coupling_work) / in_play,
        wave_work=wave_work,
        precession_min=window["precession_min"],
        precession_max=window["precession_max"],
        pitch_amplitude=window["pitch_amplitude"],
        roll_amplitude=window["roll_amplitude"],
        roll_moment_rms=_sampled_rms(window, "roll_moment_sq", mp, s),
        drive_power_rms=_sampled_rms(window, "drive_power_sq", mp, s),
        # undefined (NaN) where the harvest is nil: below 1e-9 of the energy in play (at
        # h = 0 rounding leaves ~1e-30 J)
        transient_share=jnp.where(absorbed > 1e-9 * in_play, (e_end - e_start) / absorbed,
                                  jnp.nan),
    )


METRICS = ("mean_power", "rms_power", "peak_power", "power_bound", "energy_residual",
           "energy_created", "integration_error", "wave_work", "precession_min", "precession_max",
           "pitch_amplitude", "roll_amplitude", "roll_moment_rms", "drive_power_rms",
           "transient_share")
METRIC_UNITS = {"mean_power": "W", "rms_power": "W", "peak_power": "W", "power_bound": "W",
                "energy_residual": "1", "energy_created": "J", "integration_error": "1",
                "wave_work": "J",
                "precession_min": "rad", "precession_max": "rad", "pitch_amplitude": "rad",
                "roll_amplitude": "rad",
                "roll_moment_rms": "N m", "drive_power_rms": "W", "transient_share": "1",
                "status": "1"}
# Metrics that may be non-finite in a good trajectory: the limit is infinite where B55 = 0,
# the transient share undefined where nothing is harvested (h = 0 or B_g = 0).
MAY_BE_NONFINITE = ("power_bound", "transient_share")


# The quadrature slot (gyrowave.model; the quadratures are slots 4 to N_STATE - 1) each
# differentiable window mean is made of.
QUADRATURE_SLOT = {"mean_power": 6, "rms_power": 7}


def trajectory(mp: ModelParams, s: SolverSettings, full_series: bool = True,
               adjoint=None, differentiated: tuple[str, ...] | None = None,
               substeps=None) -> dict:
    """Solve one trajectory: statistics, status, steps and, with ``full_series``, the
    observed state (:func:`gyrowave.model.observed`) at every output time ``ys``
    (n_out, 9, or 11 with free roll).

    ``s.fixed_step`` (exprk4) integrates with the fixed-step exponential method of
    :mod:`gyrowave.expint` and reduces the window while it runs; the diffrax solvers save
    the window's output samples and reduce them after (the step sequence does not depend
    on the output times). Not jitted itself; wrap with :func:`jax.jit` (``s`` static) or
    vmap it. A failed solve has status != 0 and NaN statistics (never a number).
    ``adjoint``: diffrax's, for the adaptive solvers (``diffrax.ForwardMode()`` lets the
    tuner push tangents through them; default RecursiveCheckpointAdjoint).
    ``differentiated``: with exprk4, the metrics of :data:`QUADRATURE_SLOT` (and the
    series) whose derivatives are wanted; the other quadratures and the window's running
    reductions then carry no tangent (their values are unchanged; their derivatives are
    zero). None: every output differentiable. ``substeps``: exprk4's steps per output
    step, in place of ``s.substeps`` (may be traced: one compiled program for every step).
    """
    i0 = s.window_start
    if s.fixed_step:
        passive = None if differentiated is None else tuple(
            sorted(set(range(4, N_STATE)) - {QUADRATURE_SLOT[k] for k in differentiated}))
        substeps = s.substeps if substeps is None else substeps
        window, ys = expint.integrate(mp, s.dt, substeps, s.n_out, i0, full_series, passive)
        num_steps = jnp.asarray((s.n_out - 1) * substeps)
        finite = jnp.all(jnp.isfinite(window["y_end"]))
    else:
        first = 0 if full_series else i0
        sol = _diffeqsolve(mp, s, diffrax.SaveAt(ts=jnp.asarray(s.ts[first:])), adjoint)
        ys, num_steps = observed(sol.ys, mp), sol.stats["num_steps"]
        window = summarize_window(ys[i0 - first:], jnp.asarray(s.ts[i0:]), mp)
        finite = jnp.all(jnp.isfinite(ys))
    stats = statistics(window, mp, s)
    finite = finite & jnp.all(
        jnp.stack([jnp.isfinite(v) for k, v in stats.items() if k not in MAY_BE_NONFINITE]))
    status = (jnp.where(finite, STATUS_OK, STATUS_NON_FINITE) if s.fixed_step
              else _status(sol, finite))
    status = jnp.where((status == STATUS_OK) & (jnp.abs(stats["integration_error"]) > AUDIT_LIMIT),
                       STATUS_INACCURATE, status)
    stats = {k: jnp.where(status == STATUS_OK, v, jnp.nan) for k, v in stats.items()}
    if s.check_model:  # outside the model: its metrics kept, its status marks them
        status = jnp.where((status == STATUS_OK) & outside_model(stats, s.max_hull_angle),
                           STATUS_OUTSIDE_MODEL, status)
    out = dict(status=status, num_steps=num_steps, **stats)
    if full_series:
        out["ys"] = ys
    return out
