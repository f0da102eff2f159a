"""The tuner's lane: the objective at the tuned values, through the sweeps' one solve.

A :class:`Problem` maps the unconstrained u of each tuned key to its value, puts the values
into the lane's :class:`~gyrowave.physics.model.SystemParams`, resolves them and runs
:func:`gyrowave.solvers.solve.trajectory` (the exprk4 scan, or diffrax in ``ForwardMode``); its loss
is -objective / scale plus the augmented-Lagrangian terms of the limits (a log-sum-exp
smooth extremum of each limited metric). :func:`evaluate_batch` pushes the k unit tangents
through every lane at once (forward mode: memory stays flat, a gradient costs about 1 + k
forward solves); :func:`evaluate` spreads the lanes over this process's CPUs in calls of
:data:`LANE_CHUNK`, on a thread pool that it (or the :func:`lane_pool` it is given) closes.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..cpus import available_cpus
from ..physics.derived import power_bound
from ..physics.model import WINDOW_EXTREMA, SystemParams, resolve
from ..solvers import programs
from ..solvers.solve import outside_model, trajectory
from ..solvers.status import STATUS_OK
from .spec import Limit, Tuned

# Loss of a lane whose trajectory failed (status not STATUS_OK): far above any normalised
# loss, so the line search rejects the step; its gradient is zero.
FAILED_LOSS = 1e3
# the most lanes of one forward-mode call (evaluate)
LANE_CHUNK = 64
ARG_AXES = (0, None, 0, 0, None)  # (sp, table, scale, lam, mu): lanes batched, table not


class Problem(eqx.Module):
    """What one lane evaluates; every field static, so one compiled step serves a run.

    ``__call__(u, args) -> (loss, aux)``: the normalised loss
    -objective / scale + augmented-Lagrangian terms, and as aux the objective [W], the
    gradient of the objective with respect to the tuned keys [W per key unit], the
    measured window extrema of the limits and their smooth versions, and the status.
    """

    tuned: tuple[Tuned, ...] = eqx.field(static=True)
    settings: Any = eqx.field(static=True)
    objective: str = eqx.field(static=True)
    limits: tuple[Limit, ...] = eqx.field(static=True)
    smoothing: float = eqx.field(static=True)
    # > 0: each lane is that many sea realisations (a cube's wave.seed axis): the lane's
    # SystemParams leaves carry a leading seed axis, and its objective is their mean
    seeds: int = eqx.field(static=True, default=0)

    def physical(self, u):
        return jnp.stack([t.to_physical(u[i]) for i, t in enumerate(self.tuned)])

    def _evaluate(self, u, args):
        """Loss and aux of one lane at u (no derivatives); with :attr:`seeds`, of its
        realisations: :meth:`_over_seeds`."""
        if not self.seeds:
            return self._evaluate_one(u, args)
        sp, table, scale, lam, mu = args
        losses, aux = jax.vmap(lambda s: self._evaluate_one(u, (s, table, scale, lam, mu))
                               )(sp)
        return self._over_seeds(losses, aux)

    def _over_seeds(self, losses, aux):
        """One lane's loss and aux from those of its seeds (leading axis): the objective
        and the absorption limit their mean (the mean over seeds of the cells' mean power,
        as a power matrix takes it), the loss the seeds' mean (the objective's term is then
        -mean objective / scale; each seed's limit terms averaged); a limit's measured
        extremum the worst seed's, its violation the largest; ok only if every seed is ok
        (else the first failed seed's status); outside the model if any seed is."""
        status = aux["status"]
        ok = status == STATUS_OK
        out = dict(aux)
        out["objective"] = jnp.mean(aux["objective"])
        out["power_bound"] = jnp.mean(aux["power_bound"])
        out["outside_model"] = jnp.max(aux["outside_model"])
        out["status"] = jnp.where(jnp.all(ok), status[0],
                                  status[jnp.argmax(~ok)].astype(status.dtype))
        for lim in self.limits:
            pick = jnp.max if WINDOW_EXTREMA[lim.metric][1] is jnp.maximum else jnp.min
            for name in (f"limit_{lim.metric}", f"smooth_{lim.metric}"):
                out[name] = pick(aux[name])
        if self.limits:
            out["violation"] = jnp.max(aux["violation"], axis=0)
        return jnp.mean(losses), out

    def _evaluate_one(self, u, args):
        """Loss and aux of one cell (one sea realisation) at u."""
        sp, table, scale, lam, mu = args
        x = self.physical(u)
        sp = eqx.tree_at(lambda s: tuple(getattr(s, t.field) for t in self.tuned), sp,
                         tuple(x[i] for i in range(len(self.tuned))))
        if self.settings.fixed_step:  # exprk4: the sweeps' own lane, a scan
            out = trajectory(resolve(sp, table), self.settings, bool(self.limits),
                             differentiated=(self.objective,))
        else:  # the same trajectory; diffrax's while loop takes tangents in ForwardMode
            import diffrax

            out = trajectory(resolve(sp, table), self.settings, bool(self.limits),
                             adjoint=diffrax.ForwardMode())
        ok = out["status"] == STATUS_OK
        obj = out[self.objective]
        loss = -obj / scale
        aux = {"objective": obj, "status": out["status"].astype(jnp.float64),
               "power_bound": out["power_bound"],
               # the iterations run unchecked (settings.check_model False); the result is
               # reported outside the model where its lane is
               "outside_model": outside_model(out, self.settings.max_hull_angle
                                              ).astype(jnp.float64)}
        if self.limits:
            loss = self._limit_terms(sp, table, out, ok, lam, mu, loss, aux)
        loss = jnp.where(ok & jnp.isfinite(loss), loss, FAILED_LOSS)
        return loss, aux

    def _limit_terms(self, sp, table, out, ok, lam, mu, loss, aux):
        """``loss`` plus each limit's augmented-Lagrangian term; the limits' measured and
        smooth extrema and their relative violations put into ``aux``."""
        mp = resolve(sp, table)
        window = out["ys"][self.settings.window_start:]
        g = []
        for k, lim in enumerate(self.limits):
            quantity, combine = WINDOW_EXTREMA[lim.metric]
            q = quantity(window, mp)
            sign = 1.0 if combine is jnp.maximum else -1.0  # the metric's extremum
            # log-sum-exp: max <= tau log sum exp(q / tau) <= max + tau log n, so the
            # smooth value bounds the sampled extremum and exceeds it by <= smoothing
            # (of the scale; a minimum likewise from below)
            tau = self.smoothing * lim.scale / math.log(window.shape[0])
            smooth = sign * tau * jax.nn.logsumexp(sign * q / tau)
            if (sign > 0) != lim.upper:  # max >= VALUE, min <= VALUE: that overshoot is
                smooth = smooth - sign * self.smoothing * lim.scale  # the unsafe side
            smooth = jnp.where(ok, smooth, jnp.nan)
            gk = lim.violation(smooth)
            g.append(gk)
            aux[f"limit_{lim.metric}"] = out[lim.metric]
            aux[f"smooth_{lim.metric}"] = smooth
            # augmented Lagrangian (Rockafellar): (max(0, lam + mu g)^2 - lam^2) / (2 mu)
            loss = loss + (jnp.maximum(0.0, lam[k] + mu * gk) ** 2 - lam[k] ** 2) / (2 * mu)
        aux["violation"] = jnp.stack(g)
        return loss


def unchecked(settings):
    """The tuner's lanes: the settings without the model's validity status (an iteration
    may pass outside the model on its way; the result is checked, ``outside_model``), and
    without the chaos indicator (its starts and results are checked apart,
    :mod:`gyrowave.tuning.chaos_check`)."""
    return dataclasses.replace(settings, check_model=False, lyapunov=False)


@eqx.filter_jit
def evaluate_batch(problem: Problem, u, args):
    """(loss, aux) of every lane at u (lanes, k), aux with the forward-mode derivatives:
    ``grad_u`` = d loss / d u (lanes, k), ``grad_objective_u`` = d objective / d u and
    ``grad`` = d objective / d x [W per key unit].

    The k unit tangents are pushed through the batch together with the primal (``jax.jvp``
    vmapped over the tangents OUTSIDE the vmap over lanes: the tangent batch is the leading
    axis, so each lane array stays contiguous; inside-out it ran 4x slower on the CPU).
    """
    k = u.shape[1]

    def f(uu):
        return jax.vmap(problem._evaluate, in_axes=(0, ARG_AXES))(uu, args)

    basis = jnp.stack([jnp.zeros_like(u).at[:, j].set(1.0) for j in range(k)])
    (loss, aux), (dloss, daux) = jax.vmap(lambda v: jax.jvp(f, (u,), (v,)),
                                          out_axes=((None, None), 0))(basis)
    ok = (aux["status"] == STATUS_OK)[:, None]
    grad_u = jnp.where(ok & jnp.isfinite(dloss.T), dloss.T, 0.0)
    dobj = jnp.where(ok, daux["objective"].T, jnp.nan)
    x = jax.vmap(problem.physical)(u)
    dxdu = jax.vmap(lambda uu: jnp.stack([jax.grad(t.to_physical)(uu[i])
                                          for i, t in enumerate(problem.tuned)]))(u)
    return loss, dict(aux, grad_u=grad_u, grad_objective_u=dobj, grad=dobj / dxdu, x=x)


_COMPILED: set = set()  # (problem, lanes per call) evaluated once in this process


def lane_threads(n: int) -> int:
    """Threads for ``n`` lanes: this process's CPUs, at most one per
    :data:`gyrowave.solvers.batch.LANE_MULTIPLE` lanes."""
    from ..solvers.batch import LANE_MULTIPLE

    return max(1, min(available_cpus(), -(-n // LANE_MULTIPLE)))


@contextlib.contextmanager
def lane_pool(n: int):
    """A thread pool for :func:`evaluate` of ``n`` lanes, shut down on leaving."""
    with ThreadPoolExecutor(lane_threads(n), thread_name_prefix="gyrowave-tune") as pool:
        yield pool


def evaluate(problem: Problem, u, args, pool: ThreadPoolExecutor | None = None):
    """:func:`evaluate_batch` of every lane at u, in calls of at most :data:`LANE_CHUNK`
    lanes spread over this process's CPUs on threads, as the sweeps spread theirs: on
    ``pool`` (a :func:`lane_pool` for as many lanes), or on a pool of this call's own.

    Measured on 2 cores (benchmarks/README.md): a forward-mode call runs on one core, and
    its cost per lane grows with the lanes of a call (the tangents fall out of cache: 3.4
    ms per lane-solve at 64 lanes, 4.8 at 512). Every call has the same number of lanes,
    a multiple of :data:`gyrowave.solvers.batch.LANE_MULTIPLE` (the last lane repeated), so runs
    of 1 to 8 lanes share one compilation; the first call of a shape runs alone (no two
    threads compile it).
    """
    from ..solvers.batch import LANE_MULTIPLE

    n = u.shape[0]
    threads = lane_threads(n)
    calls = threads * -(-n // (threads * LANE_CHUNK))
    # a multiple of 8 lanes, not the solve's buckets (gyrowave.solvers.batch.LANE_BUCKETS):
    # rounding a thread's share of 9 to 32 lanes up to 64 would double its work, and its
    # cost per lane does not fall with more lanes (above); a tune of the same size loads
    # its stored program (gyrowave.solvers.programs)
    share = -(-n // calls)  # lanes a call, rounded up to the lane multiple
    per = -(-share // LANE_MULTIPLE) * LANE_MULTIPLE
    calls = -(-n // per)

    u = np.asarray(u)

    def part(j):  # on a pool thread too: enable_x64 is per thread
        # the lanes are cut on the host (numpy): no small XLA program per cut
        idx = np.minimum(np.arange(j * per, (j + 1) * per), n - 1)
        with jax.enable_x64(True):
            sub = tuple(a if ax is None or a is None
                        else jax.tree.map(lambda v: np.asarray(v)[idx], a)
                        for a, ax in zip(args, ARG_AXES))
            # the stored program where the cache is on (gyrowave.solvers.programs)
            out = programs.run("evaluate_batch", evaluate_batch, (problem, u[idx], sub))
            return jax.tree.map(np.asarray, out)

    key = (problem, per)
    first = [] if key in _COMPILED or calls == 1 else [part(0)]
    _COMPILED.add(key)
    rest = range(len(first), calls)
    if len(rest) <= 1:
        outs = first + [part(j) for j in rest]
    elif pool is not None:
        outs = first + list(pool.map(part, rest))
    else:
        with lane_pool(n) as own:
            outs = first + list(own.map(part, rest))
    return jax.tree.map(lambda *v: np.concatenate(v)[:n], *outs)


def power_scale(sp: SystemParams, table) -> np.ndarray:
    """The absorption limit |F5|^2 / (8 B55) of every lane [W]: the objective's scale."""
    with jax.enable_x64(True):
        return np.asarray(_power_scale_batch(sp, table))


@eqx.filter_jit
def _power_scale_batch(sp: SystemParams, table):
    mp = jax.vmap(lambda p: resolve(p, table))(sp)
    return power_bound(mp)
