"""The table's interpolant: the not-a-knot cubic spline, in numpy or jax.numpy.

:func:`spline` is what :class:`gyrowave.hydro.table.HydroTable` interpolates its columns
with (the integrator's, traced; and the configuration edge's numpy image of the same
numbers); :func:`per_distinct` evaluates an interpolation once per distinct frequency of a
block of cells.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np


def slopes(x, y, xp):
    """Node slopes [unit of y per rad/s] of the not-a-knot cubic spline through (x, y)
    (scipy's ``CubicSpline`` default: the third derivative continuous at the second and
    last-but-one nodes); a parabola through 3 nodes, a straight line through 2. ``xp`` is
    numpy or jax.numpy: jax.numpy solves the tridiagonal system densely (n <= a few hundred,
    traced once into the program), numpy as a band (LAPACK's gtsv, single-threaded: the
    configuration edge solves it for every block of a sweep's cells, and a dense solve on
    OpenBLAS's threads cost 2-18 ms each on this 2-core machine, 0.1 ms on one thread)."""
    n = x.shape[0]
    h = xp.diff(x)
    s = xp.diff(y) / h
    if n == 2:
        return xp.stack([s[0], s[0]])
    if n == 3:
        c = (s[1] - s[0]) / (x[2] - x[0])
        return xp.stack([s[0] - c * h[0], s[0] + c * h[0], s[1] + c * h[1]])
    main = xp.concatenate([h[1:2], 2 * (h[:-1] + h[1:]), h[-2:-1]])
    upper = xp.concatenate([h[0:1] + h[1:2], h[:-1]])
    lower = xp.concatenate([h[1:], h[-1:] + h[-2:-1]])
    b0 = ((h[0] + 2 * (h[0] + h[1])) * h[1] * s[0] + h[0] ** 2 * s[1]) / (h[0] + h[1])
    bn = (h[-1] ** 2 * s[-2] + (2 * (h[-2] + h[-1]) + h[-1]) * h[-2] * s[-1]) / (h[-2] + h[-1])
    rhs = xp.concatenate([xp.stack([b0]), 3 * (h[1:] * s[:-1] + h[:-1] * s[1:]),
                          xp.stack([bn])])
    if xp is np:
        from scipy.linalg import solve_banded

        bands = np.stack([np.concatenate([[0.0], upper]), main, np.concatenate([lower, [0.0]])])
        return solve_banded((1, 1), bands, rhs)
    a = xp.diag(main) + xp.diag(upper, 1) + xp.diag(lower, -1)
    return xp.linalg.solve(a, rhs)


def spline(x, y, xe, xp=jnp):
    """The not-a-knot cubic spline through nodes (x, y) at ``xe`` (inside [x[0], x[-1]]:
    callers clip), in the cubic Hermite form; ``xp`` numpy or jax.numpy (traceable and
    differentiable in ``xe`` and ``y``)."""
    d = slopes(x, y, xp)
    i = xp.clip(xp.searchsorted(x, xe, side="right") - 1, 0, x.shape[0] - 2)
    hh = x[i + 1] - x[i]
    t = (xe - x[i]) / hh
    t2, t3 = t * t, t * t * t
    return ((2 * t3 - 3 * t2 + 1) * y[i] + (t3 - 2 * t2 + t) * hh * d[i]
            + (3 * t2 - 2 * t3) * y[i + 1] + (t3 - t2) * hh * d[i + 1])


def per_distinct(f, omega):
    """``f(omega)`` (an array or a tuple of arrays shaped like ``omega``) evaluated once per
    distinct value of a numpy ``omega``: a sweep's cells repeat its few frequencies (10^8
    cells, 100 frequencies), and interpolating each cell again was most of planning them.
    Each value's result is the same numbers as the whole array's."""
    omega = np.asarray(omega, dtype=np.float64)
    if omega.size < 4096:
        return f(omega)
    distinct, where = np.unique(omega.ravel(), return_inverse=True)
    if 4 * distinct.size > omega.size:
        return f(omega)
    out = f(distinct)
    if isinstance(out, tuple):
        return tuple(v[where].reshape(omega.shape) for v in out)
    return out[where].reshape(omega.shape)
