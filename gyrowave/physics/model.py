"""The coupled pitch-precession model: parameters, vector field, energy.

State ``y = (phi, phi_dot, beta, beta_dot, W, D, E_pto, Q, G[, theta, theta_dot][, x])``:

    phi [rad], phi_dot [rad/s]     hull pitch and pitch rate
    beta [rad], beta_dot [rad/s]   gimbal precession angle (pi/2 at rest) and rate
    W [J]      wave work on the hull,            integral of M(t) phi_dot
    D [J]      radiated energy,                  integral of F_rad phi_dot (+ B44 theta_dot^2;
               with a roll damping ratio zeta > 0 B44 includes the viscous roll damping),
               F_rad = B55 phi_dot (constant radiation) or c . x (radiation with memory)
    E_pto [J]  energy absorbed by the PTO,       integral of P = B_g beta_dot^2
    Q [W^2 s]  integral of P^2 (for the rms power)
    G [J]      net work of the coupling terms,   integral of (1 + s) h sin(beta) phi_dot beta_dot
               (zero for the conservative and literal couplings; what the published one creates)
    theta [rad], theta_dot [rad/s] hull roll and roll rate (only with ``roll``)
    x          the n memory states of radiation with memory (``radiation_order`` n > 0,
               ``simulation.radiation = 'state-space'``), the last n slots
    E_f [J]    friction work (only with gimbal friction, ``friction``), the very last slot:
               integral of (b_f beta_dot + tau_f tanh(beta_dot / w)) beta_dot

With gimbal friction the precession equation's left side adds b_f beta_dot + tau_f
tanh(beta_dot / w) and the identity reads dE = W - D - E_pto - E_f + G.

The energy identity dE = W - D - E_pto + G holds exactly for every reading, so its
residual measures the integration error (docs/theory.md section 4).

The five quadratures are integrated by the same solver as the motion, so energy and power
statistics are as accurate as the trajectory (no sampling error).

Equations (docs/theory.md), with M = I55 + A55, h = I_yy psi_dot:

    M phi_ddot + F_rad + C55 phi = r(t) F5 cos(omega t + Phi5) + h beta_dot sin(beta)
    J beta_ddot + B_g beta_dot + C_g(beta) = s h phi_dot sin(beta) [+ h theta_dot cos(beta)]
    R theta_ddot + B44 theta_dot + C44 theta = - h beta_dot cos(beta)       (roll only)

    x' = A x + b phi_dot                                                    (memory only)

with r(t) = min(t / ramp, 1) the linear ramp, R = I44 + A44, F_rad = B55 phi_dot and
M = I55 + A55(omega) for constant radiation, F_rad = c . x and M = I55 + A_inf with memory
(the Cummins equation, its convolution replaced by the state-space fit (A, b, c) of the
table; roll keeps its constant A44, B44 either way), and the readings of eq. 9
(docs/theory.md section 3):

    conservative  s = -1, J = I_zz + I_g   (derived; the default)
    published     s = +1, J = I_zz + I_g   (a reconstruction; creates energy)
    literal       s = -1, J = I_g - I_zz   (as printed; J = 0 for Table I, and then the
                  precession equation is first order: beta_dot = (s h phi_dot sin beta
                  - C_g) / B_g, held in no state; slot 3 of ``y`` stays 0 while integrating
                  and :func:`observed` fills it in every output sample)

Roll is free only with the conservative reading (the roll-precession coupling terms are the
energy-consistent ones of the same Lagrangian).
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..hydro.table import HydroTable
from ..solvers import fastmath
from .derived import (
    momentum,
    pitch_inertia,
    precession_inertia,
    pto_power,
)
from .losses import LossParams, friction_torque, loss_params
from .memory import memory_terms

COUPLING_SIGN = {"conservative": -1.0, "published": 1.0, "literal": -1.0}
# J = I_g + k I_zz: the sign k of the flywheel's transverse inertia in the precession inertia
TRANSVERSE_SIGN = {"conservative": 1.0, "published": 1.0, "literal": -1.0}
N_STATE = 9  # the 1-DOF state; with roll two more: ROLL, ROLL_RATE
BETA_DOT = 3  # index of the precession rate in the state: the stiff, linearly damped one
ROLL, ROLL_RATE = 9, 10


def _as_leaf(x):
    # Concrete values become float64 numpy arrays (exact whatever JAX's x64 setting is at
    # construction); traced values pass through.
    return x if isinstance(x, jax.Array) else np.asarray(x, dtype=np.float64)


def _leaf():
    # Every numeric parameter is an array leaf: a Python float would be static under
    # filter_jit and force a recompile for every new value.
    return eqx.field(converter=_as_leaf)


class SystemParams(eqx.Module):
    """Physical inputs of one trajectory, in config units; every field is a sweepable leaf.

    Attributes
    ----------
    pitch_inertia : I55 [kg m^2];  pitch_restoring : C55 [N m/rad]
    spin_rpm : flywheel spin [rpm];  spin_inertia : I_yy [kg m^2]
    transverse_inertia : I_zz [kg m^2];  pto_damping : B_g [N m s]
    pto_inertia : I_g [kg m^2];  restoring_coefficient : c [N m]
    omega : wave frequency [rad/s];  amplitude : wave amplitude [m]
    ramp : excitation ramp length [s];  coupling_sign : s, -1 conservative/literal,
    +1 published [-];  transverse_sign : k in J = I_g + k I_zz, -1 literal, else +1 [-]
    roll_inertia : I44 [kg m^2];  roll_restoring : C44 [N m/rad];  roll_damping_ratio :
    zeta, viscous roll damping as a fraction of critical [-] (used with ``roll`` only)
    restoring_law : 'sine' | 'linear' | 'none' (static: it is structure, not a value)
    first_order : the literal reading with J = 0 (static): first-order precession
    roll : free roll (static): the state has 11 components instead of 9
    radiation : 'constant' (A55, B55 at omega) | 'state-space' (the Cummins equation: I55 +
    A_inf and the memory states of the table's :class:`~gyrowave.hydro.table.RadiationMemory`,
    appended to the state); static
    """

    pitch_inertia: jax.Array = _leaf()
    pitch_restoring: jax.Array = _leaf()
    spin_rpm: jax.Array = _leaf()
    spin_inertia: jax.Array = _leaf()
    transverse_inertia: jax.Array = _leaf()
    pto_damping: jax.Array = _leaf()
    pto_inertia: jax.Array = _leaf()
    restoring_coefficient: jax.Array = _leaf()
    omega: jax.Array = _leaf()
    amplitude: jax.Array = _leaf()
    ramp: jax.Array = _leaf()
    coupling_sign: jax.Array = _leaf()
    transverse_sign: jax.Array = eqx.field(converter=_as_leaf, default=1.0)
    roll_inertia: jax.Array = eqx.field(converter=_as_leaf, default=0.62)
    roll_restoring: jax.Array = eqx.field(converter=_as_leaf, default=9.4137)
    roll_damping_ratio: jax.Array = eqx.field(converter=_as_leaf, default=0.0)
    # an irregular sea (docs/theory.md section 11; read only when ``sea`` is not 'regular')
    significant_height: jax.Array = eqx.field(converter=_as_leaf, default=0.0)
    peak_period: jax.Array = eqx.field(converter=_as_leaf, default=1.0)
    energy_period: jax.Array = eqx.field(converter=_as_leaf, default=1.0)
    gamma: jax.Array = eqx.field(converter=_as_leaf, default=1.0)
    seed: jax.Array = eqx.field(converter=_as_leaf, default=0.0)
    sea_clearance: jax.Array = eqx.field(converter=_as_leaf, default=np.inf)
    restoring_law: str = eqx.field(static=True, default="sine")
    first_order: bool = eqx.field(static=True, default=False)
    roll: bool = eqx.field(static=True, default=False)
    # 'constant' | 'state-space' (static): the pitch radiation model (simulation.radiation)
    radiation: str = eqx.field(static=True, default="constant")
    # -- losses (docs/theory.md section 14; physics/losses.py): the defaults are ideal
    friction_viscous: jax.Array = eqx.field(converter=_as_leaf, default=0.0)  # b_f [N m s]
    friction_coulomb: jax.Array = eqx.field(converter=_as_leaf, default=0.0)  # tau_f [N m]
    friction_width: jax.Array = eqx.field(converter=_as_leaf, default=0.01)  # w [rad/s]
    pto_efficiency: jax.Array = eqx.field(converter=_as_leaf, default=1.0)  # eta [-]
    gear_ratio: jax.Array = eqx.field(converter=_as_leaf, default=1.0)  # N [-]
    torque_constant: jax.Array = eqx.field(converter=_as_leaf, default=1.0)  # k_t [N m/A]
    winding_resistance: jax.Array = eqx.field(converter=_as_leaf, default=0.0)  # R [ohm]
    bearing_torque: jax.Array = eqx.field(converter=_as_leaf, default=0.0)  # tau_c [N m]
    bearing_viscous: jax.Array = eqx.field(converter=_as_leaf, default=0.0)  # c_v [N m s]
    windage: jax.Array = eqx.field(converter=_as_leaf, default=0.0)  # k_w [N m s^2]
    motor_efficiency: jax.Array = eqx.field(converter=_as_leaf, default=1.0)  # eta_m [-]
    friction: bool = eqx.field(static=True, default=False)  # friction work slot (static)
    reactive_loss: bool = eqx.field(static=True, default=False)  # |P_drive| sum (static)
    sea: str = eqx.field(static=True, default="regular")
    sea_grid: tuple = eqx.field(static=True, default=())
    sea_period: str = eqx.field(static=True, default="peak")
    sea_density: tuple = eqx.field(static=True, default=())
    sea_phases: tuple = eqx.field(static=True, default=())  # a measured elevation's [rad]


def _optional_leaf(x):
    return None if x is None else _as_leaf(x)


def _sea_leaf():
    return eqx.field(converter=_optional_leaf, default=None)


class ModelParams(eqx.Module):
    """Coefficients of the equations of motion for one trajectory (SI units).

    Built by :func:`resolve` once per trajectory, so the vector field never interpolates.
    """

    inertia: jax.Array = _leaf()  # M = I55 + A55(omega) [kg m^2]
    damping: jax.Array = _leaf()  # B55(omega) [N m s]
    restoring: jax.Array = _leaf()  # C55 [N m/rad]
    excitation: jax.Array = _leaf()  # F5 = a |X5(omega)| [N m]
    phase: jax.Array = _leaf()  # Phi5(omega) [rad]
    omega: jax.Array = _leaf()  # [rad/s]
    ramp: jax.Array = _leaf()  # [s]
    momentum: jax.Array = _leaf()  # h = I_yy psi_dot [N m s]
    gimbal_inertia: jax.Array = _leaf()  # J = I_zz + I_g [kg m^2]
    pto_damping: jax.Array = _leaf()  # B_g [N m s]
    restoring_coefficient: jax.Array = _leaf()  # c [N m]
    coupling_sign: jax.Array = _leaf()  # s [-]
    # an irregular sea (static ``sea``; :func:`sea_fields`): the record's components k, the
    # excitation samples on the stage grid filled in by the solve (:func:`with_samples`)
    sea_amplitude: jax.Array | None = _sea_leaf()  # a_k |X5(omega_k)| [N m] (K,)
    sea_phase: jax.Array | None = _sea_leaf()  # phi_k + arg X5(omega_k) [rad] (K,)
    sea_wave_amplitude: jax.Array | None = _sea_leaf()  # a_k [m] (K,)
    sea_wave_phase: jax.Array | None = _sea_leaf()  # phi_k [rad] (K,)
    sea_power_bound: jax.Array | None = _sea_leaf()  # sum_k |a_k X5_k|^2 / (8 B55_k) [W]
    sea_target_height: jax.Array | None = _sea_leaf()  # the stated Hs [m]
    sea_clearance: jax.Array | None = _sea_leaf()  # hull top below the surface [m]
    sea_samples: jax.Array | None = _sea_leaf()  # M(j sea_spacing) [N m], j < N (N,)
    sea: bool = eqx.field(static=True, default=False)
    sea_repeat_period: float = eqx.field(static=True, default=0.0)  # T_r [s]
    sea_k_first: int = eqx.field(static=True, default=0)
    sea_spacing: float = eqx.field(static=True, default=0.0)  # [s]; 0: no samples
    roll_inertia: jax.Array = eqx.field(converter=_as_leaf, default=0.0)  # R = I44 + A44
    # B44 [N m s]: radiation, plus the viscous estimate of roll_damping_ratio
    roll_damping: jax.Array = eqx.field(converter=_as_leaf, default=0.0)
    roll_restoring: jax.Array = eqx.field(converter=_as_leaf, default=0.0)  # C44 [N m/rad]
    restoring_law: str = eqx.field(static=True, default="sine")
    first_order: bool = eqx.field(static=True, default=False)  # literal, J = 0
    roll: bool = eqx.field(static=True, default=False)  # free roll: 11 state components
    # Radiation with memory (simulation.radiation = 'state-space'; docs/theory.md section
    # 12): the memory states x (radiation_order of them, after roll's) obey
    # x' = radiation_a x + radiation_b phi_dot, and the pitch radiation moment is
    # radiation_c . x [N m]; inertia is then I55 + A_inf and damping (B55(omega), the
    # table's) serves the absorption limit only. radiation_order 0: the constant model.
    radiation_a: jax.Array = eqx.field(converter=_as_leaf, default=0.0)  # (n, n) [1/s]
    radiation_b: jax.Array = eqx.field(converter=_as_leaf, default=0.0)  # (n,)
    radiation_c: jax.Array = eqx.field(converter=_as_leaf, default=0.0)  # (n,)
    radiation_order: int = eqx.field(static=True, default=0)  # n
    radiation_blocks: tuple = eqx.field(static=True, default=())  # radiation_a's diagonal
    # blocks (zero outside them: their products are skipped); (): dense
    # the losses (docs/theory.md section 14; the defaults: none)
    loss: LossParams = LossParams()


def resolve(p: SystemParams, table: HydroTable | None, xp=jnp) -> ModelParams:
    """Interpolate the hydrodynamic table at ``p.omega`` and form the model coefficients.

    With ``p.radiation = 'state-space'`` the inertia is I55 + A_inf and the memory states'
    realisation comes from ``table.memory`` (:class:`~gyrowave.hydro.table.RadiationMemory`;
    a ConfigError if it carries none); damping stays the table's B55(omega), for the
    absorption limit.

    ``xp``: jax.numpy (traceable: vmap/jit; an omega outside the table yields NaN
    coefficients) or numpy (the configuration edge's checks: the same numbers, nothing
    compiled). ``table`` None: no hydrodynamics (A55 = B55 = F5 = 0, and A44 = B44 = 0),
    for bounds from the parameters alone (the added masses left out raise every frequency
    of :mod:`gyrowave.physics.derived`).
    """
    if table is None:
        a55 = b55 = amp = phase = xp.zeros_like(p.omega)
    else:
        a55, b55, amp, phase = table.at(p.omega, xp)
    memory = {}
    if p.radiation == "state-space" and table is not None:
        mem = table.radiation_memory()  # raises ConfigError if the table carries none
        a55 = mem.a_inf  # the inertia's added mass: A_inf; the rest is the memory's
        memory = dict(radiation_a=mem.a, radiation_b=mem.b, radiation_c=mem.c,
                      radiation_order=mem.order, radiation_blocks=mem.blocks)
    elif p.radiation not in ("constant", "state-space"):
        raise ValueError(f"radiation {p.radiation!r}; accepted: 'constant', 'state-space'")
    roll = {}
    if p.roll:  # static: the 1-DOF path never interpolates the roll columns
        if table is None:
            r, b44 = p.roll_inertia, xp.zeros_like(p.omega)
        else:
            a44, b44 = table.roll_at(p.omega, xp)
            r = p.roll_inertia + a44
        # radiation B44(omega) plus the viscous estimate 2 zeta sqrt(C44 R) (adds exactly
        # 0.0 at zeta = 0: the radiation-only model bit for bit)
        roll = dict(roll_inertia=r, roll_restoring=p.roll_restoring,
                    roll_damping=b44 + 2.0 * p.roll_damping_ratio
                    * xp.sqrt(p.roll_restoring * r))
    sea = sea_fields(p, table) if (p.sea != "regular" and xp is jnp and table is not None) \
        else {}
    return ModelParams(
        **sea,
        inertia=pitch_inertia(p, a55),
        damping=b55,
        restoring=p.pitch_restoring,
        excitation=p.amplitude * amp,
        phase=phase,
        omega=p.omega,
        ramp=p.ramp,
        momentum=momentum(p),
        gimbal_inertia=precession_inertia(p),
        pto_damping=p.pto_damping,
        restoring_coefficient=p.restoring_coefficient,
        coupling_sign=p.coupling_sign,
        **roll,
        **memory,
        loss=loss_params(p),
        restoring_law=p.restoring_law,
        first_order=p.first_order,
        roll=p.roll,
    )


def restoring_torque(beta, c, law: str):
    """PTO restoring torque C_g(beta) [N m], zero at beta = pi/2."""
    x = beta - jnp.pi / 2
    if law == "sine":
        return -c * fastmath.cos(beta)  # c sin(beta - pi/2), without rounding pi/2
    if law == "linear":
        return c * x
    if law == "none":
        return jnp.zeros_like(x)
    raise ValueError(f"restoring law {law!r}; accepted: 'sine', 'linear', 'none'")


def restoring_potential(beta, c, law: str):
    """V_g(beta) [J] with V_g' = C_g and V_g(pi/2) = 0."""
    x = beta - jnp.pi / 2
    if law == "sine":
        return c * (1.0 - fastmath.sin(beta))  # c (1 - cos(beta - pi/2))
    if law == "linear":
        return 0.5 * c * x**2
    if law == "none":
        return jnp.zeros_like(x)
    raise ValueError(f"restoring law {law!r}; accepted: 'sine', 'linear', 'none'")


def ramp_factor(t, ramp):
    """r(t) = min(t / ramp, 1) [-]; 1 throughout when ramp = 0."""
    return jnp.where(ramp > 0, jnp.clip(t / jnp.where(ramp > 0, ramp, 1.0), 0.0, 1.0), 1.0)


def sea_fields(p: SystemParams, table: HydroTable) -> dict:
    """The :class:`ModelParams` fields of ``p``'s irregular sea (traceable; one cell): its
    spectrum on the record's grid ``p.sea_grid`` = (T_r [s], k_first, k_last), amplitudes
    a_k = sqrt(2 S_k d_omega), phases of (``p.seed``, k) (:func:`gyrowave.waves.records.
    phases`, cell 0: common random phases across every other axis; a measured elevation's
    own, ``p.sea_phases``), the table's X5 and
    B55 at omega_k, the absorption limit summed over the components."""
    from ..waves import records, spectra  # JAX; only for an irregular sea

    grid = records.FrequencyGrid(*p.sea_grid)
    omega = jnp.asarray(grid.omega)
    if p.sea == "file":
        s, hs = jnp.asarray(p.sea_density), p.significant_height
    else:
        tp = (p.peak_period if p.sea_period == "peak" else
              spectra.peak_period_from_energy_period(p.energy_period, p.gamma))
        s = (spectra.jonswap(omega, p.significant_height, tp, p.gamma) if p.sea == "jonswap"
             else spectra.bretschneider(omega, p.significant_height, tp))
        hs = p.significant_height
    rec = records.record(grid, s, jnp.asarray(p.seed, jnp.int64), 0)
    if p.sea_phases:  # a measured elevation: the file's phases, not the seed's
        rec = records.Record(rec.amplitude, jnp.asarray(p.sea_phases), grid.repeat_period,
                             grid.k_first)
    _, b55, amp, ph = table.at(omega)
    force = rec.amplitude * amp
    return dict(sea_amplitude=force, sea_phase=rec.phase + ph,
                sea_wave_amplitude=rec.amplitude, sea_wave_phase=rec.phase,
                sea_power_bound=jnp.sum(jnp.where(force > 0, force**2, 0.0)
                                        / jnp.where(force > 0, 8.0 * b55, 1.0)),
                sea_target_height=hs,
                sea_clearance=p.sea_clearance, sea=True,
                sea_repeat_period=grid.repeat_period, sea_k_first=grid.k_first)


def sea_omega(p: ModelParams) -> np.ndarray:
    """The component frequencies omega_k = k 2 pi / T_r [rad/s] of ``p``'s sea (static)."""
    k = np.arange(p.sea_k_first, p.sea_k_first + p.sea_amplitude.shape[-1])
    return k * (2 * np.pi / p.sea_repeat_period)


def with_samples(p: ModelParams, spacing: float) -> ModelParams:
    """``p`` with its sea's excitation sampled at t_j = j ``spacing`` [s] over one repeat
    period by one inverse FFT (``spacing`` dividing T_r: N = T_r / spacing samples), so that
    :func:`wave_moment` looks it up at those times instead of summing the components."""
    from ..waves import records  # JAX; only for an irregular sea

    n = int(round(p.sea_repeat_period / spacing))
    rec = records.Record(p.sea_amplitude, p.sea_phase, p.sea_repeat_period, p.sea_k_first)
    return dataclasses.replace(p, sea_samples=records.elevation_on_period(rec, n),
                               sea_spacing=p.sea_repeat_period / n)


def wave_moment(t, p: ModelParams):
    """Ramped pitch excitation moment M(t) [N m]: the regular wave's, or an irregular sea's
    sum over its components, looked up in its samples where the solve made them
    (:func:`with_samples`: exact at t = j spacing, the exprk4 stage times; t is rounded to
    the nearest sample, modulo the repeat period) or summed directly (adaptive solvers)."""
    if not p.sea:
        return ramp_factor(t, p.ramp) * p.excitation * fastmath.cos(p.omega * t + p.phase)
    if p.sea_samples is not None:
        n = p.sea_samples.shape[-1]
        j = jnp.asarray(jnp.round(t / p.sea_spacing), jnp.int64) % n
        m = p.sea_samples[j]
    else:
        w = jnp.asarray(sea_omega(p))
        m = jnp.sum(p.sea_amplitude * jnp.cos(w * t + p.sea_phase), axis=-1)
    return ramp_factor(t, p.ramp) * m


def _precession_drive(y, p: ModelParams, sb):
    """The gyroscopic torque on the gimbal [N m]: s h phi_dot sin(beta), plus
    h theta_dot cos(beta) with free roll."""
    drive = p.coupling_sign * p.momentum * sb * y[..., 1]
    if p.roll:
        drive = drive + p.momentum * fastmath.cos(y[..., 2]) * y[..., ROLL_RATE]
    return drive


def _first_order_rate(y, p: ModelParams, sb):
    # beta_dot of the literal reading with J = 0: B_g beta_dot = drive - C_g(beta). A cell
    # whose J is not 0 here has the wrong structure: NaN (a failed cell), never a number.
    rate = (_precession_drive(y, p, sb)
            - restoring_torque(y[..., 2], p.restoring_coefficient, p.restoring_law)
            ) / p.pto_damping
    return jnp.where(p.gimbal_inertia == 0, rate, jnp.nan)


def precession_rate(y, p: ModelParams):
    """beta_dot [rad/s] of the state ``y`` (state on the last axis): ``y[..., 3]``, or in
    the first-order form the rate the precession equation gives."""
    if p.first_order:
        return _first_order_rate(y, p, fastmath.sin(y[..., 2]))
    return y[..., BETA_DOT]


def observed(y, p: ModelParams):
    """``y`` with slot 3 holding beta_dot [rad/s] for every reading (the first-order form
    integrates no beta_dot, so its slot stays 0 while integrating). Leading axes allowed."""
    if not p.first_order:
        return y
    return y.at[..., BETA_DOT].set(precession_rate(y, p))


@jax.jit
def vector_field(t, y, p: ModelParams):
    """dy/dt for the state of this module's docstring: a pure function of (t, y, args)."""
    phi, phi_dot, beta = y[0], y[1], y[2]
    m = wave_moment(t, p)
    sb = fastmath.sin(beta)  # shares its reduction with the cos of restoring_torque
    gyro = p.momentum * sb
    if p.first_order:
        beta_dot = _first_order_rate(y, p, sb)
        beta_ddot = jnp.zeros_like(beta_dot)  # slot 3 is not integrated
    else:
        beta_dot = y[BETA_DOT]
        beta_ddot = (_precession_drive(y, p, sb) - p.pto_damping * beta_dot
                     - restoring_torque(beta, p.restoring_coefficient, p.restoring_law)
                     ) / p.gimbal_inertia
    friction = []
    if p.loss.friction:  # static: the lossless arithmetic above is untouched
        if p.first_order:
            raise ValueError("gimbal friction needs the second-order precession (J > 0)")
        torque = friction_torque(beta_dot, p.loss)
        beta_ddot = beta_ddot - torque / p.gimbal_inertia
        friction = [torque * beta_dot]
    memory = []
    if p.radiation_order:  # static: the constant model's arithmetic is untouched below
        force, memory = memory_terms(y, p, phi_dot, memory_slots(p).start)
        phi_ddot = (m - force - p.restoring * phi + gyro * beta_dot) / p.inertia
        radiated = force * phi_dot
    else:
        phi_ddot = (m - p.damping * phi_dot - p.restoring * phi + gyro * beta_dot) / p.inertia
        radiated = p.damping * phi_dot**2
    power = pto_power(p.pto_damping, beta_dot)
    coupling_work = (1.0 + p.coupling_sign) * gyro * phi_dot * beta_dot
    roll = []
    if p.roll:
        theta, theta_dot = y[ROLL], y[ROLL_RATE]
        reaction = -p.momentum * beta_dot * fastmath.cos(beta)  # roll_moment
        theta_ddot = (reaction - p.roll_damping * theta_dot - p.roll_restoring * theta
                      ) / p.roll_inertia
        radiated = radiated + p.roll_damping * theta_dot**2
        roll = [theta_dot, theta_ddot]
    return jnp.stack([phi_dot, phi_ddot, beta_dot, beta_ddot, m * phi_dot, radiated, power,
                      power**2, coupling_work, *roll, *memory, *friction])


def roll_moment(y, p: ModelParams):
    """The roll reaction moment on the hull, - h beta_dot cos(beta) [N m] (eq. 8, row 1),
    of an observed state (slot 3 = beta_dot; leading axes allowed). The 1-DOF model drops
    it; with free roll it drives the roll equation."""
    return -p.momentum * y[..., BETA_DOT] * fastmath.cos(y[..., 2])


def drive_power(t, y, p: ModelParams):
    """Power the spin motor delivers to hold psi_dot constant [W], of the observed state
    ``y`` (1-D) at time t [s]: h d/dt(phi_dot cos beta + theta_dot sin beta), a total
    derivative (no net work over a long window). Not part of the energy identity: the
    prescribed spin does no virtual work on phi, beta or theta (docs/theory.md section 3.2).
    """
    f = vector_field(t, y, p)
    beta, beta_dot = y[2], y[BETA_DOT]
    cb, sb = fastmath.cos(beta), fastmath.sin(beta)
    rate = f[1] * cb - y[1] * beta_dot * sb
    if p.roll:
        rate = rate + f[ROLL_RATE] * sb + y[ROLL_RATE] * beta_dot * cb
    return p.momentum * rate


def damping_rate(p: ModelParams):
    """B_g / J [1/s]: minus the derivative of the precession acceleration with respect to
    the precession rate. The vector field is linear in beta_dot there, with this constant
    rate; the exponential integrator (:mod:`gyrowave.solvers.expint`) treats that term exactly.
    Zero for the first-order form (no beta_dot is integrated)."""
    if p.first_order:
        return jnp.zeros_like(p.pto_damping)
    if p.loss.friction:  # the viscous friction is linear in beta_dot too: exact with B_g
        return (p.pto_damping + p.loss.friction_viscous) / p.gimbal_inertia
    return p.pto_damping / p.gimbal_inertia


def n_states(p: SystemParams | ModelParams | None = None) -> int:
    """The number of state components of ``p``'s model: :data:`N_STATE` (9), or 11 with
    free roll (``p.roll``, static), plus the memory states of a :class:`ModelParams` with
    radiation with memory (``p.radiation_order``, static; a :class:`SystemParams` does
    not know their number, the table's fit does: not counted), plus one, the last, for the
    friction work with gimbal friction (``p.friction``, static); 9 for None."""
    n = N_STATE + (2 if p is not None and p.roll else 0)
    n = n + (1 if p is not None and _has_friction(p) else 0)
    return n + (p.radiation_order if isinstance(p, ModelParams) else 0)


def _has_friction(p) -> bool:
    return p.loss.friction if isinstance(p, ModelParams) else p.friction


def friction_slot(p: ModelParams) -> int:
    """The slot of the friction work E_f [J], the last (only with ``p.loss.friction``)."""
    if not p.loss.friction:
        raise ValueError("no friction slot: the model has no gimbal friction")
    return n_states(p) - 1


def memory_slots(p: ModelParams) -> slice:
    """Where the memory states sit in the state: the last ``p.radiation_order`` slots,
    after roll's (an empty slice for the constant model)."""
    start = N_STATE + (2 if p.roll else 0)
    return slice(start, start + p.radiation_order)


def initial_state(p: ModelParams | None = None, dtype=None):
    """At rest, upright gimbal: phi = 0, beta = pi/2, all rates and quadratures zero (and
    theta = theta_dot = 0 with free roll)."""
    n = n_states(p)
    return jnp.zeros(n, dtype=dtype).at[2].set(jnp.pi / 2)


def mechanical_energy(y, p: ModelParams):
    """E = 1/2 M phi_dot^2 + 1/2 C55 phi^2 + 1/2 J beta_dot^2 + V_g(beta)
    [+ 1/2 R theta_dot^2 + 1/2 C44 theta^2] [J] of an observed state (:func:`observed`).

    The first-order form has J = 0: no precession kinetic energy. ``y`` may carry leading
    batch/time axes (state on the last axis).
    """
    phi, phi_dot, beta, beta_dot = y[..., 0], y[..., 1], y[..., 2], y[..., 3]
    e = (0.5 * p.inertia * phi_dot**2 + 0.5 * p.restoring * phi**2
         + restoring_potential(beta, p.restoring_coefficient, p.restoring_law))
    if not p.first_order:
        e = e + 0.5 * p.gimbal_inertia * beta_dot**2
    if p.roll:
        e = (e + 0.5 * p.roll_inertia * y[..., ROLL_RATE]**2
             + 0.5 * p.roll_restoring * y[..., ROLL]**2)
    return e


# The extrema the statistics take over the output samples of the window: the quantity of
# one sample (state y on the last axis) and how samples combine.
WINDOW_EXTREMA = {
    "peak_power": (lambda y, mp: pto_power(mp.pto_damping, y[..., 3]), jnp.maximum),
    "precession_min": (lambda y, mp: y[..., 2], jnp.minimum),
    "precession_max": (lambda y, mp: y[..., 2], jnp.maximum),
    "pitch_amplitude": (lambda y, mp: jnp.abs(y[..., 0]), jnp.maximum),
    # |theta| with free roll; 0 in the 1-DOF model, which holds roll at zero
    "roll_amplitude": (lambda y, mp: jnp.abs(y[..., ROLL]) if mp.roll
                       else jnp.zeros_like(y[..., 0]), jnp.maximum),
}

# The sums the statistics take over the output samples of the window, for rms values by the
# trapezoidal rule on the output grid (docs/theory.md section 4, "Assumption metrics", has
# the sampling error):
# the quantity of one observed sample y (1-D) at its time t [s].
WINDOW_SUMS = {
    "roll_moment_sq": lambda t, y, mp: roll_moment(y, mp) ** 2,  # [N^2 m^2]
    "drive_power_sq": lambda t, y, mp: drive_power(t, y, mp) ** 2,  # [W^2]
    # |P_drive|: the spin motor's loss on the reactive exchange (docs/theory.md, "Losses")
    # [W]; taken only with ``reactive_loss`` (static), so the lossless program is unchanged
    "drive_power_abs": lambda t, y, mp: (jnp.abs(drive_power(t, y, mp)) if mp.loss.reactive_loss
                                         else jnp.zeros_like(y[..., 0])),
}
