"""A fixed-step exponential Runge-Kutta integrator for the stiff PTO damping.

The precession equation is linear in beta_dot with the rate lambda = B_g / J
(:func:`gyrowave.physics.model.damping_rate`): 1 470 1/s at B_g = 10 N m s. An explicit solver
must then take ~2 ms steps whatever its tolerance. Writing the vector field as

    y' = L y + N(t, y),   L = diag(0, 0, 0, -lambda, 0, 0, 0, 0),   N = f - L y,

an exponential Runge-Kutta method integrates the L part exactly and N explicitly, so the
step is set by the wave and the gyroscopic oscillation, not by lambda. The scheme is
Hochbruck & Ostermann's five-stage method of stiff order four (SIAM J. Numer. Anal. 43,
2005, eq. 5.19). Cox & Matthews' ETDRK4 is one stage cheaper but loses orders on this
problem: on 400 cells of the paper grid at h = 1/80 s its worst mean-power error was
4.1e-3 against 1.7e-4 for this one. For lambda = 0 it is a classical explicit
Runge-Kutta method of order four; every state component but beta_dot uses those weights.

The step is fixed: ``dt / substeps``. Output times fall on steps, so no interpolation is
needed, and every lane of a vmapped batch takes the same steps (no lane waits for a
stiffer one). N is the model's own :func:`gyrowave.physics.model.vector_field` minus the linear
term: there is no second copy of the equations.

Accuracy is a property of the step, not controlled within a run: the step policy
(:mod:`gyrowave.solvers.resolution`: the validated limits, the default and automatic
substeps, the step checks the configuration edge applies) sets it, and every trajectory's
energy audit (``integration_error``, :mod:`gyrowave.solvers.solve`) checks it
afterwards. tests/test_expint.py and benchmarks/README.md have the measured errors.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp

from ..physics.model import (
    BETA_DOT,
    WINDOW_EXTREMA,
    WINDOW_SUMS,
    ModelParams,
    damping_rate,
    initial_state,
    n_states,
    observed,
    vector_field,
)
from . import chaos

# XLA's options for a compiled program that runs this loop (jax.jit's ``compiler_options``):
# 512-bit vectors on a CPU that has them (AVX-512; XLA prefers 256 by default), so each fusion
# of the step runs its lanes in half the vector instructions. Elementwise arithmetic only:
# the same operations per lane, so bit-identical results; 10.8 -> 8.9 core-ns a stage on one
# core here (benchmarks/README.md, "Per-step cost against a numba baseline"). XLA parses
# every backend's options on every backend (one DebugOptions): a GPU compile ignores it.
COMPILER_OPTIONS = {"xla_cpu_prefer_vector_width": "512"}

# phi_k(z) = sum_j z^j / (j + k)!; Taylor terms used below |z| = 1 (truncation < 1e-25).
_TAYLOR_TERMS = 25


@jax.jit
def phi_functions(z):
    """(phi_1, phi_2, phi_3)(z) for real z <= 0, stable for every z (arrays allowed).

    phi_1 = (e^z - 1) / z, phi_{k+1} = (phi_k - 1/k!) / z, with phi_k(0) = 1/k!. The
    recurrence cancels for small |z|, so there the Taylor series is used instead.
    """
    z = jnp.asarray(z)
    small = jnp.abs(z) < 1.0
    zs = jnp.where(small, z, 0.0)
    zl = jnp.where(small, -1.0, z)

    def taylor(k):
        acc = jnp.zeros_like(zs)
        for j in reversed(range(_TAYLOR_TERMS)):
            acc = acc * zs + 1.0 / math.factorial(j + k)
        return acc

    p1 = jnp.expm1(zl) / zl
    p2 = (p1 - 1.0) / zl
    p3 = (p2 - 0.5) / zl
    return tuple(jnp.where(small, taylor(k), p) for k, p in ((1, p1), (2, p2), (3, p3)))


NODES = (0.0, 0.5, 0.5, 1.0, 0.5)


def tableau(z):
    """Stage coefficients ``a[i][j]`` and weights ``b[j]`` of the scheme at z = h L.

    Each is a function of z; the stage i value is e^{c_i z} y + h sum_j a[i][j] N_j and
    the step is e^z y + h sum_j b[j] N_j, with c = :data:`NODES`.
    """
    return _coefficients(phi_functions(z), phi_functions(0.5 * z))


def _coefficients(p, q):
    # the tableau from (phi_1, phi_2, phi_3) at z and at z / 2
    (p1, p2, p3), (q1, q2, q3) = p, q
    a52 = 0.5 * q2 - p3 + 0.25 * p2 - 0.5 * q3
    a54 = 0.25 * q2 - a52
    a = ((),
         (0.5 * q1,),
         (0.5 * q1 - q2, q2),
         (p1 - 2.0 * p2, p2, p2),
         (0.5 * q1 - 2.0 * a52 - a54, a52, a52, a54))
    b = (p1 - 3.0 * p2 + 4.0 * p3, 0.0, 0.0, 4.0 * p3 - p2, 4.0 * p2 - 8.0 * p3)
    return a, b


def coefficients(p, q):
    """The tableau's ``(a, b)`` from ``p`` = (phi_1, phi_2, phi_3)(z) and ``q`` the same at
    z / 2: linear combinations only, so scalars, lane arrays or matrices (one per lane, for
    a matrix linear part: :mod:`gyrowave.solvers.expgyro`) all serve."""
    return _coefficients(p, q)


def _explicit_tableau():
    # The tableau at z = 0 (a classical RK4), phi_k(0) = 1/k!, as Python floats so XLA
    # folds them.
    phi0 = tuple(1.0 / math.factorial(k) for k in (1, 2, 3))
    return _coefficients(phi0, phi0)


def combine(y, ci, coeff_e, coeff_s, ns, e_node, stiff: int = BETA_DOT) -> tuple:
    """A stage (or the step's end): e^{c z} y + sum_j (h a_j) N_j, componentwise; only the
    ``stiff`` component is exponential (``e_node[ci]``, its weights ``coeff_s``), the others
    take the explicit weights ``coeff_e`` (None: a zero weight, skipped)."""
    out = []
    for m in range(len(y)):
        is_stiff = m == stiff
        acc = e_node[ci] * y[m] if is_stiff else y[m]
        for j, n_j in enumerate(ns):
            w = coeff_s[j] if is_stiff else coeff_e[j]
            if w is not None:
                acc = acc + w * n_j[m]
        out.append(acc)
    return tuple(out)


def _stepper(rhs, lam, h):
    # One step of length h [s] (traced allowed) of the scheme for the right-hand side
    # ``rhs`` (N, a list of components) with the stiff rate ``lam``: the stiff
    # coefficients depend on h.
    ea, eb = _explicit_tableau()
    z = -h * lam
    sa, sb = tableau(z)  # coefficients of the stiff component, one set per trajectory
    e_node = {c: jnp.exp(c * z) for c in set(NODES) | {1.0}}

    def times_h(row):  # h a_j, once per trajectory; None for a zero explicit weight
        return tuple(None if isinstance(w, float) and w == 0.0 else h * w for w in row)

    hea, hsa = [times_h(r) for r in ea], [times_h(r) for r in sa]
    heb, hsb = times_h(eb), times_h(sb)

    def step(y, t):
        ns = []
        for i, ci in enumerate(NODES):
            u = y if i == 0 else combine(y, ci, hea[i], hsa[i], ns, e_node)
            ns.append(rhs(t + ci * h, u))
        return combine(y, 1.0, heb, hsb, ns, e_node)

    return step


def _window_identity(s0, mp: ModelParams, window_start) -> dict:
    # The window's running extrema and sums at t = 0 (observed state s0): its values there
    # if the window starts at 0, else (nothing seen yet) the identity of each reduction.
    acc0 = {k: quantity(s0, mp) for k, (quantity, _) in WINDOW_EXTREMA.items()}
    acc0 = {k: jnp.where(window_start == 0, v, jnp.full_like(
                v, jnp.inf if WINDOW_EXTREMA[k][1] is jnp.minimum else -jnp.inf))
            for k, v in acc0.items()}
    sums0 = {k: quantity(0.0, s0, mp) for k, quantity in WINDOW_SUMS.items()}
    acc0.update({k: jnp.where(window_start == 0, v, jnp.zeros_like(v))
                 for k, v in sums0.items()})
    return acc0


def integrate(mp: ModelParams, dt: float, substeps: int, n_out: int, window_start,
              keep_series: bool = False, passive: tuple[int, ...] | None = None,
              marks: tuple = (), y_init=None, lyapunov: bool = False, stepper=None):
    """One trajectory on the output grid t_i = i dt, i < n_out, reduced over its window.

    Returns ``(window, ys)``: ``window`` is the :func:`gyrowave.solvers.solve.summarize_window` of
    the output samples i >= ``window_start``, accumulated while integrating (no history is
    kept), and ``ys`` the observed states (:func:`gyrowave.physics.model.observed`) at every output
    time (n_out, 9 or 11) if ``keep_series``, else None. ``dt`` [s] is the output step,
    ``substeps`` the integration steps per output step (an int, or a traced integer:
    one compiled program then serves every step). Not jitted itself; vmap over ``mp``.

    ``passive``: None, or the state slots (quadratures, 4 to 8) whose derivatives nobody
    asks for: those, and the window's running extrema and sums, then carry no tangent
    (``lax.stop_gradient``), so forward-mode derivatives of the rest cost less. Values
    are unchanged.

    ``window_start`` may be traced (a per-lane index: the whole-period window of
    :func:`gyrowave.solvers.solve.window_times` starts at a different output step in every lane).
    ``marks``: times [s] (traced allowed, 0 <= t <= (n_out - 1) dt) at which the exact
    state is wanted: the state at the output step j = floor(t / dt) is kept while
    integrating and advanced after the loop by ``substeps`` steps of (t - j dt) / substeps
    (no longer than the loop's, so as accurate), so the quadratures there are integrals to
    the time itself, not to an output sample; returned as ``window["marks"]`` (len(marks),
    n_state), observed. ``y_init``: the state at t = 0 (default
    :func:`gyrowave.physics.model.initial_state`, at rest). ``lyapunov`` (static): carry
    a tangent vector and the precession's spectral sums too
    (:func:`gyrowave.solvers.chaos.advance`, over the window from the first mark, t_w, on),
    returned as ``window["chaos"]``; False
    leaves the program as it was. ``stepper``: None (this module's step), or another linear
    part's (:func:`gyrowave.solvers.expgyro.stepper`): ``stepper(mp, n_state, passive)``
    returns ``make(h)``, and that the step ``step(y, t)`` of length h [s] on the components.
    """
    # Strict dtype promotion: the casts standard promotion would insert, written once
    # (substeps and window_start may be per-lane int32; the output index i is int64).
    substeps_i = substeps if isinstance(substeps, int) else jnp.asarray(substeps, int)
    substeps_f = float(substeps) if isinstance(substeps, int) else jnp.asarray(substeps, float)
    window_start = jnp.asarray(window_start, int)
    h = dt / substeps_f
    n_state = n_states(mp)  # static: 9, or 11 with free roll
    lam = damping_rate(mp)

    def rhs(t, y):
        f = vector_field(t, jnp.stack(y), mp)
        out = [f[i] for i in range(n_state)]
        out[BETA_DOT] = out[BETA_DOT] + lam * y[BETA_DOT]  # N = f - L y, L = -lam
        return [jax.lax.stop_gradient(o) if m in (passive or ()) else o
                for m, o in enumerate(out)]

    make = (stepper(mp, n_state, passive) if stepper is not None  # a step of length h
            else lambda h: _stepper(rhs, lam, h))
    step = make(h)
    # the output step j_k at or before each mark, and what is left to it [s]
    mark_step = [jnp.clip(jnp.floor(t / dt), 0, n_out - 1).astype(jnp.int32) for t in marks]

    def advance(carry, i):  # from output time i to i + 1; one loop, so one compiled step
        y, y_start, acc, snaps, tangent = carry
        if tangent is None:
            y = jax.lax.fori_loop(0, substeps, lambda k, y: step(
                y, jnp.asarray(i * substeps_i + jnp.asarray(k, int), float) * h), y)
        else:  # the tangent too, by jvp of the same step (simulation.lyapunov)
            y, tangent = chaos.advance(step, y, tangent, mp, i, dt, h, substeps,
                                       window_start, marks[0] if marks else 0.0)
        snaps = tuple(tuple(jnp.where(i + 1 == jnp.asarray(j, int), a, b) for a, b in zip(y, snap))
                      for j, snap in zip(mark_step, snaps))
        sample = observed(jnp.stack(y), mp)
        inside = i + 1 >= window_start
        t_out = jnp.asarray(i + 1, float) * dt
        acc = {**{k: jnp.where(inside, combine(acc[k], quantity(sample, mp)), acc[k])
                  for k, (quantity, combine) in WINDOW_EXTREMA.items()},
               **{k: jnp.where(inside, acc[k] + quantity(t_out, sample, mp), acc[k])
                  for k, quantity in WINDOW_SUMS.items()}}
        if passive is not None:  # nobody differentiates the running extrema and sums
            acc = jax.lax.stop_gradient(acc)
        y_start = jnp.where(i + 1 == window_start, sample, y_start)
        return (y, y_start, acc, snaps, tangent), (sample if keep_series else None)

    state0 = initial_state(mp) if y_init is None else y_init
    s0 = observed(state0, mp)
    y0 = tuple(state0[m] for m in range(n_state))
    acc0 = _window_identity(s0, mp, window_start)
    tangent0 = chaos.initial(y0, mp) if lyapunov else None
    (y, y_start, acc, snaps, tangent), ys = jax.lax.scan(
        advance, (y0, s0, acc0, tuple(y0 for _ in marks), tangent0), jnp.arange(n_out - 1))
    window = dict(y_start=y_start, y_end=observed(jnp.stack(y), mp), **acc)
    if lyapunov:
        window["chaos"] = tangent
    if marks:  # the exact state at each mark: the rest of the way from its output step
        at = []
        for t, j, snap in zip(marks, mark_step, snaps):
            t_j = jnp.asarray(j, float) * dt
            # cast here, not substeps_f: XLA compiled the shared cast to other last bits
            hk = (t - t_j) / (substeps if isinstance(substeps, int)
                              else jnp.asarray(substeps, float))
            part = make(hk)
            snap = jax.lax.fori_loop(0, substeps, lambda k, y, t_j=t_j, hk=hk, part=part:
                                     part(y, t_j + jnp.asarray(k, float) * hk), snap)
            at.append(observed(jnp.stack(snap), mp))
        window["marks"] = jnp.stack(at)
    return window, (jnp.concatenate([s0[None], ys]) if keep_series else None)

