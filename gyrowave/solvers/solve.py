"""Integrate one trajectory and reduce it to its statistics.

Everything here is written for one trajectory; batches come from ``jax.vmap`` over the
parameter pytree. :class:`SolverSettings` is static (hashable): it fixes the output grid
and the solver, so one compiled function serves every parameter value (and, the exprk4 step
being passed traced by :mod:`gyrowave.solvers.batch`, every step size).

The default solver is ``exprk4`` (:mod:`gyrowave.solvers.expint`): a fixed-step exponential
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
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..physics.derived import power_bound
from ..physics.model import (
    N_STATE,
    WINDOW_EXTREMA,
    WINDOW_SUMS,
    ModelParams,
    friction_slot,
    initial_state,
    mechanical_energy,
    observed,
    sea_omega,
    vector_field,
    with_samples,
)
from ..physics.steady import steady_start_state
from ..sea import SEA_METRICS, window_periods
from . import chaos, expgyro, expint, resolution

# Status codes stored with every result (their one home, JAX-free: gyrowave.solvers.status)
from .status import (  # noqa: E402
    STATUS_INACCURATE,
    STATUS_MAX_STEPS,
    STATUS_NON_FINITE,
    STATUS_OK,
    STATUS_OUTSIDE_MODEL,
    STATUS_SOLVER_FAILED,
)
from .status import STATUS_TEXT as STATUS_TEXT  # noqa: E402  (re-exported)
from .status import STORED_STATUSES as STORED_STATUSES  # noqa: E402  (re-exported)

# |integration_error| above this marks a trajectory inaccurate (status 4, NaN). In the
# validated settings it stays below 4e-5 (exprk4) or 1e-8 (tsit5 at rtol 1e-8).
AUDIT_LIMIT = 1e-3
# |transient_share| above this flags a cell as not settled (run and sweep summaries).
TRANSIENT_FLAG = 0.01
# |power_drift_share| above this flags a cell as not settled too (:func:`not_settled`).
DRIFT_FLAG = 0.01

# The fixed-step solvers: exprk4 (gyrowave.solvers.expint) and exprk4g, its step with the
# gyroscopic block as the linear part (gyrowave.solvers.expgyro)
FIXED_STEP = {"exprk4": None, expgyro.SOLVER: expgyro.stepper}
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
    start: str = "rest"  # 'rest' or 'steady' (simulation.start)
    # the chaos indicator (simulation.lyapunov; exprk4 only): the metrics of
    # gyrowave.solvers.chaos.CHAOS_METRICS besides METRICS
    lyapunov: bool = False

    @property
    def fixed_step(self) -> bool:
        """True for exprk4 and exprk4g (every cell takes the same steps; no save
        buffers)."""
        return self.solver in FIXED_STEP

    @classmethod
    def from_config(cls, cfg) -> SolverSettings:
        """The settings of a config's ``simulation`` section; ``simulation.substeps = 0``
        (automatic) gives the coupling's default
        (:func:`gyrowave.solvers.resolution.default_substeps`). The free-roll model's step
        and the cells' automatic choice are the configuration edge's
        (:func:`gyrowave.edge.solver_settings`, :func:`gyrowave.edge.choose_step`)."""
        s = cfg.simulation
        substeps = s.substeps or resolution.default_substeps(s.dt, s.coupling)
        return cls(duration=s.duration, dt=s.dt, average_from=s.average_from,
                   solver=s.solver, rtol=s.rtol, atol=s.atol, max_steps=s.max_steps,
                   substeps=substeps, max_hull_angle=s.max_hull_angle, start=s.start,
                   lyapunov=s.lyapunov)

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
        """Index of the first output time >= average_from: the earliest a cell's
        statistics window (:func:`window_times`) can start."""
        return int(np.searchsorted(self.ts, self.average_from - 1e-9 * self.dt))

    def as_attrs(self) -> dict:
        """Settings as flat attributes for result files (a flag as 0 or 1: netCDF has no
        booleans); ``lyapunov`` only when on (the files of a run without it are as they
        were before it existed)."""
        return {f"solver_{k}": int(v) if isinstance(v, bool) else v
                for k, v in dataclasses.asdict(self).items()
                if not (k == "lyapunov" and not v)}

    @property
    def metrics(self) -> tuple[str, ...]:
        """The metrics a solve with these settings returns: :data:`METRICS`, and with
        ``lyapunov`` :data:`gyrowave.solvers.chaos.CHAOS_METRICS` after them."""
        return METRICS + (chaos.CHAOS_METRICS if self.lyapunov else ())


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


def outside_reason(stats, max_hull_angle: float, clearance: float | None = None) -> str:
    """Why one result (floats of :func:`statistics`) lies outside the model, in words:
    'pitch 31.2 deg > 10 deg', 'precession 3.21 rad >= pi', and with the hull's
    ``clearance`` [m] (hydro.submergence - auv.diameter / 2) for an irregular sea 'deepest
    trough 0.1934 m >= the hull top's depth 0.1785 m' ('' inside)."""
    parts = []
    trough = stats.get("deepest_trough")
    if clearance is not None and trough is not None and trough >= clearance:
        parts.append(f"deepest trough {trough:.4g} m below the mean surface >= the hull "
                     f"top's depth hydro.submergence - auv.diameter/2 = {clearance:.4g} m: "
                     "the trough would uncover the hull")
    for name in ("pitch", "roll"):
        v = stats.get(f"{name}_amplitude")
        if v is not None and math.degrees(v) > max_hull_angle:
            parts.append(f"{name} {math.degrees(v):.3g} deg > {max_hull_angle:g} deg")
    if stats["precession_min"] <= 0.0:
        parts.append(f"precession {stats['precession_min']:.3g} rad <= 0")
    if stats["precession_max"] >= math.pi:
        parts.append(f"precession {stats['precession_max']:.3g} rad >= pi")
    return ", ".join(parts)


def window_times(omega, duration: float, average_from: float):
    """The statistics window of a cell at wave frequency ``omega`` [rad/s] (traced or
    numpy; docs/theory.md section 4, "Statistics"): ``(t_w, t_m, periods)``.

    The window [t_w, duration] is the largest even number ``periods`` = 2m of whole wave
    periods T = 2 pi / omega that fits after ``average_from``: m = floor((duration -
    average_from) / (2 T)), t_w = duration - 2 m T, and its two halves [t_w, t_m],
    [t_m, duration], t_m = duration - m T, are m whole periods each. Where not even two
    periods fit (m = 0) the window is [average_from, duration] as given, t_m its middle,
    and ``periods`` = 0: its means then carry the 2 omega ripple (the summary line says
    so). t_w and t_m need not be output times: the quadratures are taken at them exactly.
    """
    period = 2 * jnp.pi / omega
    span = duration - average_from
    m = jnp.floor(span / (2 * period) * (1 + 1e-12))
    whole = m >= 1
    t_w = jnp.where(whole, duration - 2 * m * period, average_from)
    t_m = jnp.where(whole, duration - m * period, 0.5 * (average_from + duration))
    return jnp.maximum(t_w, average_from), t_m, 2 * m


def first_window_sample(t_w, s: SolverSettings):
    """Index of the first output time >= t_w [s] (traced): where the window's sampled
    quantities (peaks, extrema, sampled rms values) begin."""
    return jnp.clip(jnp.ceil(t_w / s.dt - 1e-9), 0, s.n_out - 1).astype(jnp.int32)


def not_settled(transient_share, power_drift_share):
    """True where a cell is not settled (numpy arrays or floats, same shape): its stored
    energy changes over the whole-period window by more than :data:`TRANSIENT_FLAG` (1 %)
    of the energy harvested in it, or the mean powers of the window's two halves differ by
    more than :data:`DRIFT_FLAG` (1 %) of the mean. NaN (nothing harvested, a failed
    cell) is not flagged. The one criterion of the run and sweep summary lines and the
    power map's marks (docs/theory.md section 4)."""
    share = np.abs(np.asarray(transient_share, dtype=float))
    drift = np.abs(np.asarray(power_drift_share, dtype=float))
    with np.errstate(invalid="ignore"):
        return (share > TRANSIENT_FLAG) | (drift > DRIFT_FLAG)


def _diffeqsolve(mp: ModelParams, s: SolverSettings, saveat: diffrax.SaveAt, adjoint=None,
                 y0=None):
    solver = _SOLVERS[s.solver]()
    controller = diffrax.PIDController(rtol=s.rtol, atol=s.atol)
    return diffrax.diffeqsolve(
        diffrax.ODETerm(vector_field), solver, t0=0.0, t1=s.duration, dt0=1e-3,
        y0=initial_state(mp) if y0 is None else y0, args=mp, saveat=saveat,
        stepsize_controller=controller,
        max_steps=s.max_steps, throw=False,
        adjoint=diffrax.RecursiveCheckpointAdjoint() if adjoint is None else adjoint)


def _status(sol, finite):
    code = jnp.where(sol.result == diffrax.RESULTS.successful, STATUS_OK,
                     jnp.where(sol.result == diffrax.RESULTS.max_steps_reached,
                               STATUS_MAX_STEPS, STATUS_SOLVER_FAILED))
    return jnp.where((code == STATUS_OK) & ~finite, STATUS_NON_FINITE, code)


def summarize_window(ys, ts, mp: ModelParams, first=0) -> dict:
    """What the statistics need of the observed output samples of the window, ``ys``
    (n, 9 or 11) at the times ``ts`` (n,) [s], from sample ``first`` on (traced allowed):
    the end states, the :data:`WINDOW_EXTREMA` and the :data:`WINDOW_SUMS`. The
    exponential integrator accumulates the same quantities while it runs
    (:func:`gyrowave.solvers.expint.integrate`)."""
    inside = jnp.arange(ys.shape[0]) >= jnp.asarray(first, int)
    extrema = {}
    for k, (quantity, combine) in WINDOW_EXTREMA.items():
        ident = jnp.inf if combine is jnp.minimum else -jnp.inf
        extrema[k] = combine.reduce(jnp.where(inside, quantity(ys, mp), ident), axis=0)
    sums = {k: jnp.sum(jnp.where(inside, jax.vmap(lambda t, y, q=quantity: q(t, y, mp))(ts, ys),
                                 0.0), axis=0)
            for k, quantity in WINDOW_SUMS.items()}
    return dict(y_start=ys[first], y_end=ys[-1], **extrema, **sums)


def _sampled_mean(window: dict, key: str, mp: ModelParams, s: SolverSettings):
    # Trapezoidal rule over the output samples of the window: the sum of every sample
    # less half of each end sample, times dt, plus the piece from the window's start t_w
    # (exact state y_start) to its first output sample, over the span T - t_w.
    quantity = WINDOW_SUMS[key]
    t0, t1, t_w = window["t_first"], s.ts[-1], window["t_w"]
    q0 = quantity(t0, window["y_first"], mp)
    total = (window[key] - 0.5 * (q0 + quantity(t1, window["y_end"], mp))) * s.dt
    total = total + 0.5 * (quantity(t_w, window["y_start"], mp) + q0) * (t0 - t_w)
    return total / (t1 - t_w)


def _sampled_rms(window: dict, key: str, mp: ModelParams, s: SolverSettings):
    return jnp.sqrt(jnp.maximum(_sampled_mean(window, key, mp, s), 0.0))


def loss_metrics(mean_power, drive_power_abs, friction_power, mp: ModelParams) -> dict:
    """The losses and net power of one result (docs/theory.md, "Losses and net power") [W]:
    ``mean_power`` the gross (mechanical) PTO power, ``drive_power_abs`` the window mean of
    |P_drive|, ``friction_power`` the mean gimbal friction dissipation.

    Generator: the copper loss R I^2, I = tau_pto / (N k_t), tau_pto = B_g beta_dot, has
    the mean R / (N k_t)^2 B_g^2 mean(beta_dot^2) = ``copper_coefficient`` B_g mean_power
    (exact, from the PTO power's own quadrature); electrical = eta mean_power - copper
    loss. Spin motor: (tau_c + c_v omega + k_w omega^2) omega / eta_m to hold the spin
    omega, plus (1 - eta_m) mean |P_drive| on the reactive exchange with the gimbal.
    net = electrical - spin motor. All losses off: electrical = mean_power and net =
    mean_power - 0 exactly."""
    lp = mp.loss
    copper = lp.copper_coefficient * mp.pto_damping * mean_power
    electrical = lp.pto_efficiency * mean_power - copper
    w = lp.spin_rate
    holding = (lp.bearing_torque + lp.bearing_viscous * w + lp.windage * w**2) * w
    spin = holding / lp.motor_efficiency + (1.0 - lp.motor_efficiency) * drive_power_abs
    return dict(electrical_power=electrical, copper_loss=copper, spin_motor_power=spin,
                net_power=electrical - spin, friction_power=friction_power)


def statistics(window: dict, mp: ModelParams, s: SolverSettings) -> dict:
    """Window statistics of one trajectory from its :func:`summarize_window`.

    Means and energies come from the integrated quadratures, so they are exact integrals
    over the whole-period window [t_w, T] of :func:`window_times` (``window["t_w"]``,
    ``window["t_m"]``, ``window["periods"]``; ``y_start``, ``y_mid``: the exact states at
    t_w and t_m); peaks and extrema are taken over the output samples of the window (from
    ``y_first`` at ``t_first``), and ``roll_moment_rms`` [N m] and ``drive_power_rms`` [W]
    are sampled there too (trapezoidal rule; docs/theory.md section 4, "Assumption
    metrics"). ``transient_share`` [-] is the change of stored mechanical energy over the
    window relative to the energy harvested in it, Delta E / (tau mean_power): how far
    the cell is from a settled (periodic) state, zero for a periodic one. NaN where
    nothing is harvested (below 1e-9 of the energy in play). ``power_drift`` [W] is the
    mean power of the window's second half less that of its first (m whole periods
    each), ``power_drift_share`` [-] that over ``mean_power``; ``window_periods`` [-] the
    number of whole periods averaged over (0: the window is not whole periods).
    """
    span = s.ts[-1] - window["t_w"]
    y0, y1 = window["y_start"], window["y_end"]
    d = y1 - y0
    wave_work, radiated, absorbed, power_sq, coupling_work = d[4], d[5], d[6], d[7], d[8]
    e_start, e_end = mechanical_energy(y0, mp), mechanical_energy(y1, mp)
    if mp.loss.friction:  # static: the friction work E_f is dissipated like the PTO's
        friction_work = d[friction_slot(mp)]
        absorbed_all = absorbed + friction_work
    else:
        friction_work, absorbed_all = jnp.zeros_like(absorbed), absorbed
    # Energy balance: dE = W - D - E_pto for the conservative coupling; anything else is
    # energy created (or lost) by the coupling terms. Normalised by the energy dissipated.
    imbalance = (e_end - e_start) - wave_work + radiated + absorbed_all
    # With the coupling's own work G the identity is exact for every reading: what is left
    # is integration error (the accuracy audit of every trajectory), relative to the energy
    # in play (dissipated, or held: without damping nothing is dissipated).
    dissipated = radiated + absorbed_all
    in_play = dissipated + jnp.maximum(e_start, e_end)
    # the two halves' mean powers, m whole periods each
    e_mid = window["y_mid"][6]
    drift = ((y1[6] - e_mid) / (s.ts[-1] - window["t_m"])
             - (e_mid - y0[6]) / (window["t_m"] - window["t_w"]))
    if mp.sea:  # halves of whole repeat periods only (m >= 2)
        drift = jnp.where(window["periods"] >= 2, drift, jnp.nan)
    mean_power = absorbed / span
    return dict(
        mean_power=mean_power,
        rms_power=jnp.sqrt(jnp.maximum(power_sq, 0.0) / span),
        peak_power=window["peak_power"],
        power_bound=mp.sea_power_bound if mp.sea else power_bound(mp),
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
        power_drift=drift,
        power_drift_share=jnp.where(absorbed > 1e-9 * in_play, drift * span / absorbed,
                                    jnp.nan),
        window_periods=window["periods"] * jnp.ones_like(absorbed),
        **sea_statistics(absorbed / span, mp),
        **loss_metrics(mean_power, _sampled_mean(window, "drive_power_abs", mp, s),
                       friction_work / span, mp),
    )


def sea_statistics(mean_power, mp: ModelParams) -> dict:
    """The irregular sea's metrics of one cell (NaN for a regular wave: :data:`SEA_METRICS`;
    docs/theory.md section 11): ``hm0_record`` [m], 4 sqrt(sum a_k^2 / 2), the record's
    Hm0 (its mean eta^2 over T_r, exactly; the same for every seed: the amplitudes are
    deterministic), beside ``hm0_target`` [m], the stated Hs; ``energy_flux`` J [W/m]
    (:func:`gyrowave.waves.spectra.energy_flux` of the record's m_-1 = sum a_k^2 / (2
    omega_k)); ``capture_width`` P / J [m]; ``bound_share`` P / limit [-], the limit summed
    over the components (``power_bound``); ``deepest_trough`` [m], the depth below the
    mean surface of the record's deepest trough (:func:`gyrowave.waves.records.
    deepest_trough`)."""
    nan = jnp.full_like(mean_power, jnp.nan)
    if not mp.sea:
        return dict.fromkeys(SEA_METRICS, nan)
    from ..waves import records, spectra  # JAX; only for an irregular sea

    a = mp.sea_wave_amplitude
    flux = spectra.energy_flux(jnp.sum(a**2 / (2 * jnp.asarray(sea_omega(mp)))))
    rec = records.Record(a, mp.sea_wave_phase, mp.sea_repeat_period, mp.sea_k_first)
    return dict(hm0_record=spectra.significant_height(records.discretised_m0(rec)),
                hm0_target=mp.sea_target_height + 0.0 * mean_power, energy_flux=flux,
                capture_width=mean_power / flux, bound_share=mean_power / mp.sea_power_bound,
                deepest_trough=-records.deepest_trough(rec))


def sea_window(mp: ModelParams, s: SolverSettings):
    """The statistics window of an irregular sea (static numbers): ``(t_w, t_m, m)``, m =
    :func:`gyrowave.sea.window_periods` whole repeat periods T_r ending at the duration
    after ``s.average_from``; t_m the middle (m / 2 periods each side; for m = 1 the
    halves are not whole periods and ``power_drift`` is NaN)."""
    t_r = mp.sea_repeat_period
    m = window_periods(t_r, s.duration, s.average_from)
    t_w = s.duration - m * t_r
    return t_w, s.duration - (m // 2 if m >= 2 else 0.5) * t_r, m


METRICS = ("mean_power", "rms_power", "peak_power", "power_bound", "energy_residual",
           "energy_created", "integration_error", "wave_work", "precession_min", "precession_max",
           "pitch_amplitude", "roll_amplitude", "roll_moment_rms", "drive_power_rms",
           "transient_share", "power_drift", "power_drift_share", "window_periods",
           *SEA_METRICS,
           # losses and net power (docs/theory.md, "Losses and net power")
           "electrical_power", "copper_loss", "spin_motor_power", "net_power",
           "friction_power")
METRIC_UNITS = {"mean_power": "W", "rms_power": "W", "peak_power": "W", "power_bound": "W",
                "energy_residual": "1", "energy_created": "J", "integration_error": "1",
                "wave_work": "J",
                "precession_min": "rad", "precession_max": "rad", "pitch_amplitude": "rad",
                "roll_amplitude": "rad",
                "roll_moment_rms": "N m", "drive_power_rms": "W", "transient_share": "1",
                "power_drift": "W", "power_drift_share": "1", "window_periods": "1",
                "electrical_power": "W", "copper_loss": "W", "spin_motor_power": "W",
                "net_power": "W", "friction_power": "W",
                "hm0_record": "m", "hm0_target": "m", "energy_flux": "W/m",
                "capture_width": "m", "bound_share": "1", "deepest_trough": "m",
                "status": "1"}
# Metrics that may be non-finite in a good trajectory: the limit is infinite where B55 = 0,
# the transient share undefined where nothing is harvested (h = 0 or B_g = 0).
MAY_BE_NONFINITE = ("power_bound", "transient_share", "power_drift_share", "power_drift",
                    *SEA_METRICS)


# The quadrature slot (gyrowave.physics.model; the quadratures are slots 4 to N_STATE - 1) each
# differentiable window mean is made of.
QUADRATURE_SLOT = {"mean_power": 6, "rms_power": 7,
                   # the losses are functions of mean_power (generator) and of the spin and
                   # the window's mean |P_drive| (spin motor): NEEDS_SUMS
                   "electrical_power": 6, "net_power": 6}
# Differentiated metrics that read the window's running sums (mean |P_drive|): with one of
# them every output stays differentiable (no passive slot, no stopped sums).
NEEDS_SUMS = ("net_power",)


def trajectory(mp: ModelParams, s: SolverSettings, full_series: bool = True,
               adjoint=None, differentiated: tuple[str, ...] | None = None,
               substeps=None) -> dict:
    """Solve one trajectory: statistics, status, steps and, with ``full_series``, the
    observed state (:func:`gyrowave.physics.model.observed`) at every output time ``ys``
    (n_out, 9, or 11 with free roll).

    ``s.fixed_step`` (exprk4) integrates with the fixed-step exponential method of
    :mod:`gyrowave.solvers.expint` and reduces the window while it runs; the diffrax solvers save
    the window's output samples and reduce them after (the step sequence does not depend
    on the output times). Not jitted itself; wrap with :func:`jax.jit` (``s`` static) or
    vmap it. A failed solve has status != STATUS_OK and NaN statistics (never a number).
    ``adjoint``: diffrax's, for the adaptive solvers (``diffrax.ForwardMode()`` lets the
    tuner push tangents through them; default RecursiveCheckpointAdjoint).
    ``differentiated``: with exprk4, the metrics of :data:`QUADRATURE_SLOT` (and the
    series) whose derivatives are wanted; the other quadratures and the window's running
    reductions then carry no tangent (their values are unchanged; their derivatives are
    zero). None: every output differentiable. ``substeps``: exprk4's steps per output
    step, in place of ``s.substeps`` (may be traced: one compiled program for every step).

    The statistics window is each lane's own (:func:`window_times`, from its omega);
    ``s.start`` 'steady' starts from :func:`gyrowave.physics.steady.steady_start_state` with the
    forcing at full amplitude from t = 0 (the ramp is not applied: the state already
    holds the full response), 'rest' from rest with the ramp.
    """
    if s.start == "steady":
        mp = eqx.tree_at(lambda m: m.ramp, mp, jnp.zeros_like(mp.ramp))
        y_init = steady_start_state(mp)
    else:
        y_init = None
    if mp.sea:  # the window: whole repeat periods; exprk4 looks M up on its stage grid
        t_w, t_m, periods = (jnp.asarray(v, float) for v in sea_window(mp, s))
        if s.fixed_step:
            if not isinstance(substeps if substeps is not None else s.substeps, int):
                raise ValueError("an irregular sea needs static exprk4 substeps")
            mp = with_samples(mp, s.dt / (substeps or s.substeps) / 2)
    else:
        t_w, t_m, periods = window_times(mp.omega, s.duration, s.average_from)
    i_w = first_window_sample(t_w, s)
    i0 = s.window_start  # static: no cell's window starts earlier
    if differentiated is not None and set(differentiated) & set(NEEDS_SUMS):
        differentiated = None
    if s.fixed_step:
        passive = None if differentiated is None else tuple(
            sorted(set(range(4, N_STATE)) - {QUADRATURE_SLOT[k] for k in differentiated}))
        substeps = s.substeps if substeps is None else substeps
        window, ys = expint.integrate(mp, s.dt, substeps, s.n_out, i_w, full_series, passive,
                                      marks=(t_w, t_m), y_init=y_init,
                                      lyapunov=s.lyapunov, stepper=FIXED_STEP[s.solver])
        window["y_first"] = window["y_start"]
        window["y_start"], window["y_mid"] = window["marks"][0], window["marks"][1]
        num_steps = jnp.asarray((s.n_out - 1) * substeps)
        finite = jnp.all(jnp.isfinite(window["y_end"]))
    else:
        first = 0 if full_series else i0
        saveat = diffrax.SaveAt(subs=[diffrax.SubSaveAt(ts=jnp.asarray(s.ts[first:])),
                                      diffrax.SubSaveAt(ts=jnp.stack([t_w, t_m]))])
        sol = _diffeqsolve(mp, s, saveat, adjoint, y_init)
        ys, marks = observed(sol.ys[0], mp), observed(sol.ys[1], mp)
        num_steps = sol.stats["num_steps"]
        window = summarize_window(ys[i0 - first:], jnp.asarray(s.ts[i0:]), mp, i_w - i0)
        window.update(y_first=window["y_start"], y_start=marks[0], y_mid=marks[1])
        finite = jnp.all(jnp.isfinite(ys))
    window.update(t_w=t_w, t_m=t_m, periods=periods, t_first=jnp.asarray(i_w, float) * s.dt)
    stats = statistics(window, mp, s)
    finite = finite & jnp.all(
        jnp.stack([jnp.isfinite(v) for k, v in stats.items() if k not in MAY_BE_NONFINITE]))
    if s.lyapunov:  # static: the chaos indicator's metrics (exprk4 only),
        # after the finiteness check: they never fail a trajectory
        if not s.fixed_step:
            raise ValueError("simulation.lyapunov needs the exprk4 solver")
        stats.update(chaos.metrics(window["chaos"], stats["precession_min"],
                                   stats["precession_max"], s.dt))
    status = (jnp.where(finite, STATUS_OK, STATUS_NON_FINITE) if s.fixed_step
              else _status(sol, finite))
    status = jnp.where((status == STATUS_OK) & (jnp.abs(stats["integration_error"]) > AUDIT_LIMIT),
                       STATUS_INACCURATE, status)
    stats = {k: jnp.where(status == STATUS_OK, v, jnp.nan) for k, v in stats.items()}
    if s.check_model:  # outside the model: its metrics kept, its status marks them
        status = jnp.where((status == STATUS_OK) & outside_model(stats, s.max_hull_angle),
                           STATUS_OUTSIDE_MODEL, status)
    if mp.sea:  # a record whose deepest trough uncovers the hull: outside the model
        status = jnp.where((status == STATUS_OK)
                           & (stats["deepest_trough"] >= mp.sea_clearance),
                           STATUS_OUTSIDE_MODEL, status)
    out = dict(status=status, num_steps=num_steps, **stats)
    if full_series:
        out["ys"] = ys
    return out
