"""sin and cos for the vector field, in plain multiply-adds that XLA vectorises.

On the CPU, XLA's float64 ``sin`` costs about 10 ns per element (``cos`` the same), while
the rest of a right-hand side of the model costs a few ns: three transcendentals per
evaluation were half the cost of a sweep. :func:`sincos` is the textbook algorithm in
jax.numpy: Cody-Waite reduction by pi/2 in three parts, then the Taylor series of sin and
cos on [-pi/4, pi/4] up to degree 19 and 18 (truncation below 1e-19 there), picked by
quadrant. It returns both from one reduction in about 4 ns on this machine.

Accuracy: within 2.3e-16 of numpy's ``sin``/``cos`` for |x| <= :data:`MAX_ARG` = 2^24 rad
(tests/test_expint.py checks this over that range). Beyond it the reduction would lose
digits, so the result is NaN there rather than a wrong number; a trajectory that got there
is reported as non-finite.
"""

from __future__ import annotations

import math
from decimal import Decimal, localcontext

import jax
import jax.numpy as jnp


def _split(x: Decimal, bits: int, parts: int) -> tuple[float, ...]:
    # x as a sum of floats, all but the last with ``bits`` significant bits, so that
    # j * part is exact for |j| < 2**(53 - bits).
    out = []
    for _ in range(parts - 1):
        m, e = math.frexp(float(x))
        f = math.ldexp(math.floor(m * 2**bits) / 2**bits, e)
        out.append(f)
        x -= Decimal(f)
    out.append(float(x))
    return tuple(out)


with localcontext() as _ctx:  # 60 digits here only, not for the importing program
    _ctx.prec = 60
    _C1, _C2, _C3 = _split(Decimal("1.57079632679489661923132169163975144209858469968755291048747"),
                           28, 3)
MAX_ARG = 2.0**24  # |j| < 2**25 keeps j * _C1 and j * _C2 exact
_SIN = [(-1) ** i / math.factorial(2 * i + 1) for i in range(1, 10)]  # x^3 ... x^19
_COS = [(-1) ** i / math.factorial(2 * i) for i in range(1, 10)]  # x^2 ... x^18


def _horner(coeffs, x):
    acc = coeffs[-1]
    for c in reversed(coeffs[:-1]):
        acc = acc * x + c
    return acc


@jax.custom_jvp
def sincos(x):
    """(sin x, cos x) for float64 ``x`` [rad]; NaN where |x| > :data:`MAX_ARG`.

    Its derivative is the exact one, (cos x, -sin x) dx, from the same values: the
    tuner's forward-mode gradients would otherwise differentiate the polynomial and the
    quadrant selects (2x the cost of the primal per tangent)."""
    return _sincos(x)


@jax.jit
def _sincos(x):
    x = jnp.where(jnp.abs(x) <= MAX_ARG, x, jnp.nan)
    j = jnp.round(x * (2.0 / math.pi))
    r = ((x - j * _C1) - j * _C2) - j * _C3  # x - j pi/2, |r| <= pi/4 (to rounding)
    r2 = r * r
    s = r + r * r2 * _horner(_SIN, r2)
    c = 1.0 + r2 * _horner(_COS, r2)
    q = jnp.bitwise_and(jnp.where(jnp.isfinite(j), j, 0.0).astype(jnp.int32), 3)
    sin = jnp.where(q == 0, s, jnp.where(q == 1, c, jnp.where(q == 2, -s, -c)))
    cos = jnp.where(q == 0, c, jnp.where(q == 1, -s, jnp.where(q == 2, -c, s)))
    # an exact division by a runtime 1.0: XLA then computes sin and cos once, instead of
    # copying the reduction and both polynomials into every fusion that reads them
    one = 1.0 + 0.0 * x
    return sin / one, cos / one


@sincos.defjvp
def _sincos_jvp(primals, tangents):
    (x,), (dx,) = primals, tangents
    sin, cos = sincos(x)
    return (sin, cos), (cos * dx, -sin * dx)


def sin(x):
    """sin x [rad], see :func:`sincos`."""
    return sincos(x)[0]


def cos(x):
    """cos x [rad], see :func:`sincos`."""
    return sincos(x)[1]
