"""The exprk4 step as a diffrax solver: the hand loop's scheme inside ``diffrax.diffeqsolve``.

:class:`ExpRK4` is the five-stage exponential Runge-Kutta method of Hochbruck & Ostermann
(:mod:`gyrowave.solvers.expint`: the same nodes, the same phi-function tableau, imported from
there, and the same arithmetic order) written as a :class:`diffrax.AbstractSolver`, so that
diffrax's machinery (``SaveAt``, its adjoints, events, step-size controllers) can run it.
The linear part is L = -lambda on one state component (``stiff``, the precession rate
beta_dot), lambda = ``rate(args)`` (:func:`gyrowave.physics.model.damping_rate`, B_g / J
[1/s]); N = f - L y, f the model's own :func:`gyrowave.physics.model.vector_field` (no second
copy of the equations: :func:`split_term` wraps it for the hand loop's state layout, a tuple
of per-component lane vectors).

The tableau depends on the step h through z = -h lambda. With ``constant_step`` (the
default) it is computed once per trajectory, in :meth:`ExpRK4.init`, from the first step
(as the hand loop does), and every later step must have that length: run it with
``diffrax.ConstantStepSize`` (dt0 = h) or ``diffrax.StepTo`` on an evenly spaced grid.
``StepTo(ts=k h)`` gives the hand loop's step times to the bit (t_k = float(k) * h);
``ConstantStepSize`` computes t_k = T (k / n), within rounding of them. With
``constant_step=False`` every step computes its own tableau from t1 - t0 (any controller,
clipped steps and events allowed), at the cost of the phi functions in every step.

The solver has no error estimate (fixed steps only) and linear dense output
(:class:`StepEndInterpolation`: exactly the step's end state at its end, so output times
on steps are the states themselves, as in the hand loop).

benchmarks/bench_diffrax_exp.py measures it against the hand loop (benchmarks/README.md,
"diffrax"); tests/test_diffrax_exp.py checks the agreement.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import ClassVar

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp

from ..physics.model import BETA_DOT, damping_rate, vector_field
from .expint import NODES, combine, tableau


@functools.cache
def _explicit_weights():
    # The tableau at z = 0 (classical RK4) as Python floats, so that XLA folds them and
    # zero weights drop out, as in the hand loop (phi_k(0) = 1/k! exactly).
    with jax.ensure_compile_time_eval():
        a, b = tableau(jnp.float64(0.0))
        return (tuple(tuple(float(w) for w in row) for row in a),
                tuple(float(w) for w in b))


def _times_h(row, h):
    # h a_j; None for a weight that is a Python zero (it drops out of the sums)
    return tuple(None if isinstance(w, float) and w == 0.0 else h * w for w in row)


def coefficients(h, lam) -> dict:
    """What one step of length ``h`` [s] needs at the stiff rate ``lam`` [1/s]: h, lambda,
    e^{c z} per node (z = -h lambda), and h times the explicit (z = 0) and stiff (z)
    stage coefficients and weights (None where a weight is zero). A pytree (diffrax keeps it
    as the solver state)."""
    ea, eb = _explicit_weights()
    z = -h * lam
    sa, sb = tableau(z)
    nodes = sorted(set(NODES) | {1.0})
    return dict(h=h, lam=lam, exp={c: jnp.exp(c * z) for c in nodes},
                hea=tuple(_times_h(r, h) for r in ea), hsa=tuple(_times_h(r, h) for r in sa),
                heb=_times_h(eb, h), hsb=_times_h(sb, h))


class StepEndInterpolation(diffrax.LocalLinearInterpolation):
    """diffrax's local linear interpolation, but exactly ``y1`` at ``t1`` (y0 + 1 (y1 - y0)
    can differ from y1 in its last bit): output times that fall on step ends read the
    integrated states themselves."""

    def evaluate(self, t0, t1=None, left: bool = True):
        out = super().evaluate(t0, t1, left)
        if t1 is not None:
            return out
        return jax.tree_util.tree_map(lambda a, b: jnp.where(t0 == self.t1, b, a),
                                      out, self.y1)


class ExpRK4(diffrax.AbstractSolver):
    """Hochbruck & Ostermann's five-stage exponential Runge-Kutta method (stiff order 4) for
    y' = L y + N(t, y), L = -``rate(args)`` on the component ``stiff``: the step of
    :mod:`gyrowave.solvers.expint` (exprk4) as a diffrax solver.

    The state is a tuple (or list) of per-component arrays (:func:`split_term`'s layout),
    or a 1-D array whose entries are the components. ``constant_step`` (static): the
    tableau from the first step, once (module docstring: a constant step is then needed);
    False: from every step's own length.
    """

    term_structure: ClassVar = diffrax.AbstractTerm
    interpolation_cls: ClassVar[Callable[..., StepEndInterpolation]] = StepEndInterpolation
    stiff: int = eqx.field(static=True, default=BETA_DOT)
    rate: Callable = eqx.field(static=True, default=damping_rate)
    constant_step: bool = eqx.field(static=True, default=True)

    def order(self, terms):
        return 4

    def init(self, terms, t0, t1, y0, args):
        return coefficients(t1 - t0, self.rate(args)) if self.constant_step else None

    def step(self, terms, t0, t1, y0, args, solver_state, made_jump):
        del made_jump
        co = solver_state if self.constant_step else coefficients(t1 - t0, self.rate(args))
        as_array = not isinstance(y0, (tuple, list))
        y = tuple(y0[m] for m in range(y0.shape[0])) if as_array else tuple(y0)
        h, lam = co["h"], co["lam"]

        def rhs(t, u):  # N = f - L y, L = -lam on the stiff component
            f = terms.vf(t, jnp.stack(u) if as_array else u, args)
            out = [f[m] for m in range(len(u))]
            out[self.stiff] = out[self.stiff] + lam * u[self.stiff]
            return out

        ns = []
        for i, ci in enumerate(NODES):
            u = y if i == 0 else combine(y, ci, co["hea"][i], co["hsa"][i], ns, co["exp"],
                                          self.stiff)
            ns.append(rhs(t0 + ci * h, u))
        y1 = combine(y, 1.0, co["heb"], co["hsb"], ns, co["exp"], self.stiff)
        y1 = jnp.stack(y1) if as_array else type(y0)(y1)
        return y1, None, dict(y0=y0, y1=y1), solver_state, diffrax.RESULTS.successful

    def func(self, terms, t0, y0, args):
        return terms.vf(t0, y0, args)


def split_term() -> diffrax.ODETerm:
    """The model's :func:`gyrowave.physics.model.vector_field` on the hand loop's state
    layout: a tuple of components in, a tuple of their derivatives out (args: the
    :class:`gyrowave.physics.model.ModelParams`)."""

    def field(t, y, mp):
        f = vector_field(t, jnp.stack(y), mp)
        return tuple(f[m] for m in range(len(y)))

    return diffrax.ODETerm(field)


def solve(mp, y0, h, n_steps: int, saveat: diffrax.SaveAt, controller: str = "constant",
          adjoint=None, solver: ExpRK4 | None = None) -> diffrax.Solution:
    """``n_steps`` steps of ``h`` [s] of :class:`ExpRK4` from ``y0`` (an array of the
    components) at t = 0, the state as :func:`split_term`'s tuple. ``controller``:
    'constant' (``diffrax.ConstantStepSize``, dt0 = h) or 'step_to' (``diffrax.StepTo``
    on t_k = float(k) h, the hand loop's step times). ``sol.ys`` is then a tuple of
    components, each with the saved times first. Not jitted; vmap over ``mp`` and ``y0``.
    ``adjoint``: diffrax's (default ``RecursiveCheckpointAdjoint``)."""
    y = tuple(y0[m] for m in range(y0.shape[0]))
    t1 = jnp.asarray(n_steps, float) * h
    if controller == "constant":
        step = dict(stepsize_controller=diffrax.ConstantStepSize(), dt0=h)
    elif controller == "step_to":
        step = dict(stepsize_controller=diffrax.StepTo(
            ts=jnp.arange(n_steps + 1, dtype=float) * h), dt0=None)
    else:
        raise ValueError(f"controller must be 'constant' or 'step_to', got {controller!r}")
    return diffrax.diffeqsolve(
        split_term(), solver or ExpRK4(), t0=0.0, t1=t1, y0=y, args=mp, saveat=saveat,
        max_steps=n_steps, throw=False,
        adjoint=diffrax.RecursiveCheckpointAdjoint() if adjoint is None else adjoint, **step)
