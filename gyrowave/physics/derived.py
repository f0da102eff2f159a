"""Each derived quantity of the model's parameters, defined once.

Every function here takes the parameters (a :class:`~gyrowave.physics.model.SystemParams`
or the resolved :class:`~gyrowave.physics.model.ModelParams`, read by field name, so this
module imports neither) and an array namespace ``xp``: numpy for the configuration edge's
checks (which compile nothing) or jax.numpy inside the solve (traceable). The two give the
same numbers: the operations and their order are the same.

    momentum             h = I_yy psi_dot [N m s]                       (SystemParams)
    precession_inertia   J = I_g + k I_zz [kg m^2]                      (SystemParams)
    pitch_inertia        M = I55 + A55(omega) [kg m^2]                  (SystemParams, A55)
    pto_spring           c of the restoring law, 0 for 'none' [N m]     (ModelParams)
    coupled_frequency    sqrt((|c| + h^2/M) / J) [rad/s]                (ModelParams)
    first_order_rate     (|c| + h^2/M) / B_g [1/s]                      (ModelParams)
    roll_frequencies     sqrt(C44/R), sqrt((|c| + h^2/M + h^2/R) / J)   (ModelParams)
    pto_power            P = B_g beta_dot^2 [W]                         (B_g, beta_dot)
    power_bound          |F5|^2 / (8 B55) [W]                           (ModelParams)
"""

from __future__ import annotations

import math

import numpy as np

RPM_TO_RAD_S = 2.0 * math.pi / 60.0  # [rad/s per rpm]


def momentum(p):
    """h = I_yy psi_dot [N m s] of a :class:`SystemParams` (spin in rpm)."""
    return p.spin_inertia * p.spin_rpm * RPM_TO_RAD_S


def precession_inertia(p):
    """J = I_g + k I_zz [kg m^2] of each cell (k = ``transverse_sign``: -1 for the literal
    reading, whose J = I_g - I_zz is zero for Table I). Numpy or traced leaves."""
    return p.pto_inertia + p.transverse_sign * p.transverse_inertia


def pitch_inertia(p, added_mass):
    """M = I55 + A55 [kg m^2]: the hull's pitch inertia plus the added mass ``added_mass``
    [kg m^2] (at the cell's omega)."""
    return p.pitch_inertia + added_mass


def pto_spring(mp, xp=np):
    """The PTO spring c [N m] of the restoring law about beta = pi/2 (C_g = c (beta -
    pi/2) to first order): ``restoring_coefficient``, zeros for law 'none'."""
    if mp.restoring_law == "none":
        return xp.zeros_like(mp.omega)
    return mp.restoring_coefficient


def _gimbal_stiffness(mp, xp):
    # |c| + h^2/M [N m]: the PTO spring and the gyroscopic stiffness acting on the gimbal
    return xp.abs(pto_spring(mp, xp)) + mp.momentum**2 / mp.inertia


def coupled_frequency(mp, xp=np):
    """The precession-pitch oscillation sqrt((|c| + h^2/M) / J) [rad/s] (docs/theory.md
    section 7; 41 rad/s at 40 000 rpm): the PTO spring c and the gyroscopic stiffness h^2/M
    acting together on the gimbal. inf or NaN where J = 0."""
    return xp.sqrt(_gimbal_stiffness(mp, xp) / mp.gimbal_inertia)


def first_order_rate(mp, xp=np):
    """The explicit rate (|c| + h^2/M) / B_g [1/s] of the literal first-order form: the PTO
    spring and the gyroscopic pitch damping h^2 sin^2(beta)/(B_g M) acting through beta_dot
    = (- h phi_dot sin beta - C_g) / B_g: up to 126.7 1/s on the paper grid (B_g = 0.1 N m
    s, 40 000 rpm, 5.7 rad/s). Zeros where the structure is not first order."""
    if not mp.first_order:
        return xp.zeros(xp.shape(mp.omega))
    return _gimbal_stiffness(mp, xp) / mp.pto_damping


def roll_frequencies(mp, xp=np) -> dict:
    """The free-roll model's frequencies [rad/s]: ``roll``, the roll natural frequency
    sqrt(C44 / R), and ``roll_coupled``, the fastest gyroscopic oscillation sqrt((|c| +
    h^2/M + h^2/R) / J), the pitch and roll loads on the gimbal at |cos beta| = 1 (the
    roll-precession pair alone is h / sqrt(R J): 256 rad/s at 40 000 rpm, six times the
    1-DOF coupled frequency, because R = I44 + A44 ~ 0.63 kg m^2 against M ~ 42 kg m^2).
    Resolved without a table (:func:`gyrowave.physics.model.resolve`), the added masses
    are left out (A44, A55 >= 0): an upper bound from the parameters alone."""
    h2 = mp.momentum**2
    coupled = xp.sqrt((_gimbal_stiffness(mp, xp) + h2 / mp.roll_inertia) / mp.gimbal_inertia)
    return {"roll": xp.sqrt(mp.roll_restoring / mp.roll_inertia), "roll_coupled": coupled}


def pto_power(pto_damping, beta_dot):
    """P = B_g beta_dot^2 [W], the power the PTO of damping ``pto_damping`` B_g [N m s]
    absorbs at the precession rate ``beta_dot`` [rad/s] (arrays broadcast)."""
    return pto_damping * beta_dot**2


def power_bound(mp):
    """Single-mode absorption limit |F5|^2 / (8 B55) [W] (infinite where B55 = 0)."""
    return mp.excitation**2 / (8.0 * mp.damping)
