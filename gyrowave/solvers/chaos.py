"""The chaos indicator: a finite-time Lyapunov exponent and the regime of a trajectory.

With ``simulation.lyapunov = true`` the exprk4 solve (:func:`gyrowave.solvers.expint.
integrate`) carries a tangent vector v beside the state: each integration step is pushed
forward by :func:`jax.jvp` of the same one-step map (the tangent of the discrete flow, no
second integrator), and after every output step the tangent is renormalised (Benettin et
al., Meccanica 15, 1980): the log of its growth, summed over the statistics window and
divided by the window's length, is the largest finite-time Lyapunov exponent ``lyapunov``
[1/s]. The tangent starts at t = 0, so the run's transient (0 to the window) aligns it with
the most unstable direction before anything is summed. Only the dynamical slots count in
its norm (pitch, precession and, with them, roll and the radiation memory states); the
quadratures (wave work, radiated and absorbed energy, ...) feed nothing back and carry no
tangent.

Beside it the solve takes the precession's spectrum at the wave's harmonics, from the
output samples of the window (rectangle rule over the whole periods of [t_w, T], its mean
removed exactly): ``precession_nonlinear_share`` [-], the share of the precession's
variance at the harmonics 2 omega to :data:`HARMONICS` omega (its distortion: none in a
linear response), and ``precession_aperiodic_share`` [-], the share at none of the first
:data:`HARMONICS` harmonics k omega (a period-T response has none: subharmonics,
quasi-periodic or chaotic motion, a transient that has not died). The ``regime``
(:data:`gyrowave.solvers.status.REGIME_TEXT`; docs/theory.md section 15) follows from
these, the precession range and the exponent, by :func:`regime`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ..physics.model import BETA_DOT, ROLL, ROLL_RATE, ModelParams, memory_slots
from . import fastmath
from .status import CHAOS_METRICS as CHAOS_METRICS  # noqa: F401  (re-exported)
from .status import REGIME_CHAOTIC, REGIME_LINEAR, REGIME_NONLINEAR

# The harmonics k omega, k = 1 .. HARMONICS, of the precession's spectrum.
HARMONICS = 8
# The criteria of :func:`regime` (docs/theory.md section 15 has the measurements behind
# them): chaotic above this exponent [1/s] (near-linear cells of the roll grid stay within
# +-0.02 over the 100 s window) with more than this share of the precession's variance off
# the wave's harmonics [-] (every cell inside the model stays below 0.04; the cells whose
# mean power changes by > 1 % between 26 and 52 substeps have 0.17 or more) ...
CHAOTIC_EXPONENT = 0.02
CHAOTIC_APERIODIC = 0.05
# ... linear where the precession's half-range stays within this [rad] (sin beta within
# 0.5 % of 1: the small-angle premise of the linear steady state) and no more than this
# share of its variance lies at the harmonics 2 omega and above [-].
LINEAR_HALF_RANGE = 0.1
LINEAR_SHARE = 1e-3



def dynamic_slots(mp: ModelParams) -> tuple[int, ...]:
    """The state slots of the dynamics (static): phi, phi_dot, beta, beta_dot (not in the
    first-order form, which integrates none), theta, theta_dot with free roll, and the
    radiation memory states. The quadratures (slots 4 to 8, the friction work) are not."""
    slots = [0, 1, 2] + ([] if mp.first_order else [BETA_DOT])
    if mp.roll:
        slots += [ROLL, ROLL_RATE]
    mem = memory_slots(mp)
    return tuple(slots + list(range(mem.start, mem.stop)))


def _norm(v, slots):
    return jnp.sqrt(sum(v[m] ** 2 for m in slots))


def initial(y0: tuple, mp: ModelParams) -> dict:
    """The chaos carry at t = 0: a unit tangent spread evenly over the dynamical slots, the
    log-growth sum and the precession's spectral sums at zero."""
    slots = dynamic_slots(mp)
    one = jnp.ones_like(y0[0]) / jnp.sqrt(float(len(slots)))
    v = tuple(one if m in slots else jnp.zeros_like(y0[m]) for m in range(len(y0)))
    zero = jnp.zeros_like(y0[0])
    k = jnp.zeros(HARMONICS, dtype=zero.dtype)
    return dict(v=v, log_growth=zero, n=zero, b=zero, b2=zero, bc=k, bs=k, c=k, s=k)


def _harmonics(x):
    # (cos k x, sin k x), k = 1 .. HARMONICS, from one sincos by the angle-addition
    # recurrence (a libm cos and sin per harmonic and sample cost more than the tangent)
    s1, c1 = fastmath.sincos(x)
    cos, sin = [c1], [s1]
    for _ in range(HARMONICS - 1):
        c, s = cos[-1], sin[-1]
        cos.append(c * c1 - s * s1)
        sin.append(s * c1 + c * s1)
    return jnp.stack(cos, axis=-1), jnp.stack(sin, axis=-1)


def advance(step, y: tuple, carry: dict, mp: ModelParams, i, dt: float, h, substeps,
            window_start, t_w) -> tuple[tuple, dict]:
    """One output step, i to i + 1, of the state and its tangent: ``substeps`` steps of the
    one-step map ``step(y, t)`` and of its :func:`jax.jvp`, then the renormalisation (its
    log growth summed where the step lies in the window, i >= ``window_start``) and the
    precession sample at t_i (the rectangle rule's left end) summed likewise. The window
    [t_w, T] starts up to one output step before the output sample ``window_start``: the
    step before it counts with the weight of its share in the window, so that the sums are
    over the whole periods of [t_w, T] to second order in dt."""
    slots = dynamic_slots(mp)
    substeps_i = substeps if isinstance(substeps, int) else jnp.asarray(substeps, int)
    i = jnp.asarray(i, int)
    part = jnp.clip(jnp.asarray(window_start, float) - t_w / dt, 0.0, 1.0)
    w = jnp.where(i >= window_start, 1.0, jnp.where(i + 1 == window_start, part, 0.0))
    t_i = jnp.asarray(i, float) * dt
    b = y[2] - jnp.pi / 2
    cos, sin = _harmonics(mp.omega * t_i)

    def body(j, yv):
        t = jnp.asarray(i * substeps_i + jnp.asarray(j, int), float) * h
        y, v = jax.jvp(lambda u: step(u, t), (yv[0],), (yv[1],))
        # the quadratures' tangents feed nothing: dropped, so nobody computes them
        return y, tuple(v[m] if m in slots else yv[1][m] for m in range(len(v)))

    y, v = jax.lax.fori_loop(0, substeps, body, (y, carry["v"]))
    growth = _norm(v, slots)
    v = tuple(v[m] / growth if m in slots else jnp.zeros_like(v[m]) for m in range(len(v)))
    out = dict(v=v, log_growth=carry["log_growth"] + w * jnp.log(growth), n=carry["n"] + w,
               b=carry["b"] + w * b, b2=carry["b2"] + w * b * b,
               bc=carry["bc"] + w * b * cos, bs=carry["bs"] + w * b * sin,
               c=carry["c"] + w * cos, s=carry["s"] + w * sin)
    return y, out


def metrics(carry: dict, precession_min, precession_max, dt: float) -> dict:
    """The chaos metrics of one trajectory from its final carry (:data:`CHAOS_METRICS`):
    the exponent [1/s], the two spectral shares [-] and the :func:`regime` code."""
    n = carry["n"]
    lam = carry["log_growth"] / (n * dt)
    mean = carry["b"] / n
    var = carry["b2"] / n - mean**2
    # Fourier coefficients of the mean-free precession: the mean's leakage into each
    # harmonic over a window of not quite whole periods taken out exactly
    ck = 2.0 * (carry["bc"] - mean * carry["c"]) / n
    sk = 2.0 * (carry["bs"] - mean * carry["s"]) / n
    power = 0.5 * (ck**2 + sk**2)
    safe = jnp.where(var > 0, var, 1.0)
    nonlinear = jnp.where(var > 0, jnp.clip(jnp.sum(power[1:]) / safe, 0.0, 1.0), 0.0)
    aperiodic = jnp.where(var > 0, jnp.clip(1.0 - jnp.sum(power) / safe, 0.0, 1.0), 0.0)
    code = regime(lam, aperiodic, 0.5 * (precession_max - precession_min), nonlinear)
    return dict(lyapunov=lam, regime=code, precession_nonlinear_share=nonlinear,
                precession_aperiodic_share=aperiodic)


def regime(lyapunov, aperiodic_share, half_range, nonlinear_share, xp=jnp):
    """The regime code [-] (float; NaN where the exponent is): chaotic (2) where
    ``lyapunov`` [1/s] exceeds :data:`CHAOTIC_EXPONENT` and the precession's
    ``aperiodic_share`` [-] (its variance off the wave's harmonics) exceeds
    :data:`CHAOTIC_APERIODIC`: a positive exponent and a broadband spectrum; else linear
    (0) where the precession's ``half_range`` [rad] is within :data:`LINEAR_HALF_RANGE` and its
    ``nonlinear_share`` [-] (the variance at harmonics 2 omega and above) within
    :data:`LINEAR_SHARE`; else nonlinear periodic (1)."""
    linear = (half_range <= LINEAR_HALF_RANGE) & (nonlinear_share <= LINEAR_SHARE)
    chaotic = (lyapunov > CHAOTIC_EXPONENT) & (aperiodic_share > CHAOTIC_APERIODIC)
    code = xp.where(chaotic, float(REGIME_CHAOTIC),
                    xp.where(linear, float(REGIME_LINEAR), float(REGIME_NONLINEAR)))
    return xp.where(xp.isnan(lyapunov), xp.nan, code)
