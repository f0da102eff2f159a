"""The loss coefficients of one trajectory (docs/theory.md section 14, "Losses and net
power"): gimbal friction in the precession equation, the generator and the spin motor in
the statistics. Every default is the ideal device (no loss)."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np


def _as_leaf(x):
    return x if isinstance(x, jax.Array) else np.asarray(x, dtype=np.float64)


def _leaf(default):
    return eqx.field(converter=_as_leaf, default=default)


class LossParams(eqx.Module):
    """The losses of :class:`gyrowave.physics.model.ModelParams` (its ``loss``), SI units.

    Gimbal friction (in the motion only with ``friction``, static: then the state carries
    one more slot, the friction work, the last): the torque b_f beta_dot + tau_f
    tanh(beta_dot / w). The generator (eta, or the two-port's R / (N k_t)^2) and the spin
    motor (tau_c, c_v, k_w at the spin psi_dot, eta_m) enter the statistics only;
    ``reactive_loss`` (static) takes the window sum of |P_drive| their loss needs.
    """

    friction_viscous: jax.Array = _leaf(0.0)  # b_f [N m s]
    friction_coulomb: jax.Array = _leaf(0.0)  # tau_f [N m]
    friction_width: jax.Array = _leaf(0.01)  # w [rad/s]
    pto_efficiency: jax.Array = _leaf(1.0)  # eta [-]
    copper_coefficient: jax.Array = _leaf(0.0)  # R / (N k_t)^2 [W/(N m)^2]
    spin_rate: jax.Array = _leaf(0.0)  # psi_dot [rad/s]
    bearing_torque: jax.Array = _leaf(0.0)  # tau_c [N m]
    bearing_viscous: jax.Array = _leaf(0.0)  # c_v [N m s]
    windage: jax.Array = _leaf(0.0)  # k_w [N m s^2]
    motor_efficiency: jax.Array = _leaf(1.0)  # eta_m [-]
    friction: bool = eqx.field(static=True, default=False)
    reactive_loss: bool = eqx.field(static=True, default=False)


def loss_params(p) -> LossParams:
    """The :class:`LossParams` of a :class:`~gyrowave.physics.model.SystemParams` (config
    units: the spin in rpm becomes psi_dot [rad/s]; the two-port's N, k_t, R its copper
    coefficient R / (N k_t)^2)."""
    return LossParams(
        friction_viscous=p.friction_viscous, friction_coulomb=p.friction_coulomb,
        friction_width=p.friction_width, pto_efficiency=p.pto_efficiency,
        copper_coefficient=p.winding_resistance / (p.gear_ratio * p.torque_constant) ** 2,
        spin_rate=p.spin_rpm * (2.0 * np.pi / 60.0), bearing_torque=p.bearing_torque,
        bearing_viscous=p.bearing_viscous, windage=p.windage,
        motor_efficiency=p.motor_efficiency, friction=p.friction,
        reactive_loss=p.reactive_loss)


def friction_torque(beta_dot, lp: LossParams):
    """Gimbal friction torque on the precession axis [N m]: b_f beta_dot + tau_f
    tanh(beta_dot / w), viscous plus Coulomb smoothed over the width w [rad/s] (smooth, so
    the solvers and the tuner's derivatives stay well-behaved); it opposes beta_dot, and
    its power torque x beta_dot >= 0 is dissipated (the friction quadrature)."""
    return (lp.friction_viscous * beta_dot
            + lp.friction_coulomb * jnp.tanh(beta_dot / lp.friction_width))
