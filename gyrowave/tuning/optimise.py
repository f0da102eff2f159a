"""The optimisation: BFGS over every lane at once, limits by an augmented Lagrangian.

In optimistix's manner: :func:`init` sets up the host-side :class:`State` of every lane,
:func:`start_round` begins a round of the augmented Lagrangian (fresh BFGS states at fixed
multipliers), :func:`step` is one iteration of every active lane, :func:`end_round`
updates the multipliers and says whether another round is needed, and :func:`terminate`
chooses each lane's result (the best feasible point seen where it beats the final
iterate), checks its roughness and puts keys near a bound on it. Each decision is a small
pure function of arrays (:func:`normalise_scale`, :func:`inward_from_bounds`,
:func:`at_bound`, :func:`lane_stops`, :func:`multipliers`, :func:`roughness_check`, ...).

The BFGS itself is optimistix's (Armijo backtracking), stepped one iteration at a time by a
jitted, vmapped step over every lane (:func:`bfgs_init`, :func:`bfgs_step`), so that the
history of each start is recorded. Its loss is a ``jax.custom_jvp`` function returning the
(loss, aux) already evaluated by :func:`gyrowave.tuning.lane.evaluate`, whose derivative is
the forward-mode gradient, so linearising it stores k numbers.
"""

from __future__ import annotations

import dataclasses
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..solvers.status import STATUS_OK
from .lane import FAILED_LOSS, Problem, evaluate
from .spec import BOUND_MARGIN, ON_BOUND_U, TuneSettings
from .stops import BEST_SEEN

# |u| of a start moved off a bound its objective rises away from (unit coordinate 0.018)
INWARD_START = 4.0
# The augmented Lagrangian's first penalty weight (raised 3x a round while infeasibility does
# not shrink fast enough)
MU_START = 10.0
# the stops after which a lane runs again in the next limit round: the new multipliers may
# move it off a bound, or along it
RERUN = ("converged", "bound", "iteration limit", "stalled")

_TAGS = frozenset()


# ---------------------------------------------------------------- BFGS on given values


@jax.custom_jvp
def _given(y, given):
    """The loss and aux already computed at the point the solver asks for (``y``)."""
    return given["loss"], given["aux"]


@_given.defjvp
def _given_jvp(primals, tangents):
    _, given = primals
    dy, _ = tangents
    # the forward-mode gradient: linearising stores k numbers, not the trajectory
    return ((given["loss"], given["aux"]),
            (given["aux"]["grad_u"] @ dy, jax.tree.map(jnp.zeros_like, given["aux"])))


@eqx.filter_jit
def bfgs_init(solver, u, loss, aux):
    """optimistix's BFGS state of every lane at u, given (loss, aux) there."""
    def one(y, given):
        f_struct, aux_struct = jax.eval_shape(_given, y, given)
        return solver.init(_given, y, given, {}, f_struct, aux_struct, _TAGS)

    return jax.vmap(one)(u, dict(loss=loss, aux=aux))


@eqx.filter_jit
def bfgs_step(solver, y, state, loss, aux, active):
    """One BFGS iteration of every lane, given (loss, aux) at its ``state.y_eval``; lanes
    not ``active`` keep their state."""
    import optimistix as optx

    def one(y, state, given, active):
        y2, state2, _ = solver.step(_given, y, given, {}, state, _TAGS)
        done, result = solver.terminate(_given, y2, given, {}, state2, _TAGS)
        keep = lambda new, old: jnp.where(active, new, old)  # noqa: E731
        y2 = keep(y2, y)
        state2 = jax.tree.map(keep, state2, state)
        return (y2, state2, done, result == optx.RESULTS.successful,
                state2.aux, state2.f_info.f, state2.num_accepted_steps)

    return jax.vmap(one)(y, state, dict(loss=loss, aux=aux), active)


# ---------------------------------------------------------------- pure helpers


def lanes_where(mask, new, old):
    """``new`` where the lane ``mask`` (lanes,) holds, else ``old`` (lanes, ...); ``new``
    may be a scalar (NaN)."""
    ndim = max(np.ndim(new), np.ndim(old))
    return np.where(mask.reshape((-1,) + (1,) * (ndim - 1)), new, old)


def unit_coordinates(problem: Problem, x) -> np.ndarray:
    """Where each lane's keys lie in their bounds (lanes, k), 0 at LOW and 1 at HIGH."""
    x = np.asarray(x)
    return np.stack([t.unit_coordinate(x[:, j]) for j, t in enumerate(problem.tuned)], axis=1)


def normalise_scale(loss, aux, scale):
    """The first evaluation renormalised by the start's objective, so the loss starts at
    -1 and BFGS's unit first step is of the right size (exact: the loss is linear in
    1 / scale, and the multipliers are still 0). Returns (loss, aux, the new scale)."""
    p0 = np.asarray(aux["objective"])
    new = np.where(np.isfinite(p0) & (p0 > 0), p0, np.asarray(scale))
    fac = 1.0 / np.asarray(scale) - 1.0 / new
    loss = loss + aux["objective"] * fac
    dobj = np.where(np.isfinite(aux["grad_objective_u"]), aux["grad_objective_u"], 0.0)
    aux = dict(aux, grad_u=aux["grad_u"] + dobj * fac[:, None])
    loss = np.where(aux["status"] == STATUS_OK, loss, FAILED_LOSS)
    return loss, aux, new


def inward_from_bounds(unit, grad_u, running):
    """The keys (lanes, k) on a bound (a start START_MARGIN inside, or a lane that stopped
    there) whose loss falls inward (the objective rises inward, or a limit's penalty pushes
    it off): the sigmoid's slope there would freeze them. Lanes not ``running`` (stopped for
    good) stay."""
    inward = ((unit < BOUND_MARGIN) & (grad_u < 0)) | ((unit > 1 - BOUND_MARGIN) & (grad_u > 0))
    return inward & running[:, None]


def at_bound(unit, grad_objective_u, grad_u, bound_gtol):
    """Lanes at a bound with the objective still rising outward, where only the other keys
    can move: converged there when they are (projected gradient below ``bound_gtol``)."""
    outward = (((unit > 1 - BOUND_MARGIN) & (grad_objective_u > 0))
               | ((unit < BOUND_MARGIN) & (grad_objective_u < 0)))
    projected = np.max(np.where(outward, 0.0, np.abs(grad_u)), axis=1)
    return outward.any(axis=1) & (projected < bound_gtol)


def lane_stops(stop, active, first, last, failed, gmax, done, success, bounded, no_accept,
               restarts, ts: TuneSettings):
    """Each active lane's stop after an iteration ('' running on), and the lanes whose BFGS
    restarts (Hessian reset), with the counts of restarts and of iterations without an
    accepted step. ``first``: the pass that stepped from the start; ``last``: the round's
    last iteration. Returns new (stop, restart, restarts, no_accept)."""
    stop, restarts, no_accept = stop.copy(), restarts.copy(), no_accept.copy()
    restart = np.zeros(len(stop), bool)
    for i in np.flatnonzero(active):
        if failed[i]:
            stop[i] = "failed"
        elif not first and (gmax[i] < ts.gtol or (done[i] and gmax[i] < ts.bound_gtol)):
            stop[i] = "converged"
        elif not first and bounded[i]:
            stop[i] = "bound"
        elif last:
            stop[i] = "iteration limit"
        elif (not first and done[i]) or not success[i] or no_accept[i] >= ts.stall:
            # BFGS stuck (its Cauchy test met by tiny backtracked steps while the gradient
            # is still large, or no step accepted on a sharp ridge): start its Hessian again
            # from the identity, up to `restarts` times
            if restarts[i] < ts.restarts:
                restart[i] = True
                restarts[i] += 1
                no_accept[i] = 0
            else:
                stop[i] = "stalled"
    return stop, restart, restarts, no_accept


def multipliers(lam, mu, violation, worst_prev):
    """The augmented Lagrangian's update: (lam, mu, worst violation). The penalty weight
    triples where the infeasibility did not shrink to a quarter."""
    worst = float(np.max(violation))
    lam = np.maximum(0.0, lam + mu * violation)
    if worst > 0.25 * worst_prev:
        mu *= 3.0  # infeasibility not shrinking fast enough: stiffen the penalty
    return lam, mu, worst


def roughness_check(problem, u, grad_objective_u, objective, args, ts: TuneSettings,
                    pool=None):
    """Compare the autodiff directional derivative with central differences (lanes).

    Along the unit direction v of the objective's gradient in u (or the diagonal where it
    vanishes), with f = objective / scale: AD = grad . v against central differences at the
    steps h = fd_step and h / 2 (the step-size study), and the curvature at h / 2 against
    the curvature at the tiny noise_step. Returns (ok (lanes,), reason per lane, details).
    A smooth objective agrees to O(h^2); a rough one (sensitive, nonlinear regime) does not.
    """
    scale = np.asarray(args[2])
    g = np.asarray(grad_objective_u)
    norm = np.linalg.norm(g, axis=1, keepdims=True)
    diag = np.ones_like(g) / math.sqrt(g.shape[1])
    v = np.where((norm > 1e-12) & np.isfinite(norm), g / np.where(norm > 0, norm, 1), diag)
    h, e = ts.fd_step, ts.noise_step
    steps = (h, -h, h / 2, -h / 2, e, -e)
    with jax.enable_x64(True):
        # the same compiled evaluation as the optimisation (its derivatives unused here):
        # a second, derivative-free compile would cost more than these solves
        f = np.stack([np.asarray(evaluate(problem, jnp.asarray(u + st * v), args, pool)[1]
                                 ["objective"]) for st in steps], axis=1) / scale[:, None]
    f0 = np.asarray(objective) / scale
    ad = np.sum(np.where(np.isfinite(g), g, np.nan) * v, axis=1) / scale
    fd1 = (f[:, 0] - f[:, 1]) / (2 * h)
    fd2 = (f[:, 2] - f[:, 3]) / h
    fd = (4.0 * fd2 - fd1) / 3.0  # Richardson: O(h^4), so a sharp resonance peak passes
    curv2 = (f[:, 2] + f[:, 3] - 2 * f0) / (h / 2) ** 2
    curv0 = (f[:, 4] + f[:, 5] - 2 * f0) / e**2
    # A derivative of 1e-3 of the normalised objective per unit u is the floor: at the
    # optimum AD -> 0 while FD keeps its truncation and rounding error.
    disagree = np.abs(fd - ad) / np.maximum(np.maximum(np.abs(ad), np.abs(fd)), 1e-3)
    noisy = np.abs(curv0 - curv2) > 0.5 * np.maximum(np.abs(curv2), 1e-2)
    ok = (disagree <= ts.check_tolerance) & ~noisy & np.all(np.isfinite(f), axis=1)
    reasons = []
    for i in range(len(ok)):
        if ok[i]:
            reasons.append("")
        elif not np.all(np.isfinite(f[i])):
            reasons.append("the objective fails (non-finite) within a step of the point")
        elif noisy[i]:
            reasons.append(f"the objective is noisy under a change of {e:g} in u: curvature "
                           f"{curv0[i]:.3g} there against {curv2[i]:.3g} at {h / 2:g}")
        else:
            reasons.append(f"autodiff directional derivative {ad[i]:.4g} disagrees with the "
                           f"central differences {fd2[i]:.4g} (h {h / 2:g}), {fd1[i]:.4g} "
                           f"(h {h:g}), extrapolated {fd[i]:.4g}")
    details = dict(ad=ad, fd=fd, fd_fine=fd2, fd_coarse=fd1, curvature=curv2,
                   curvature_tiny=curv0, disagreement=disagree)
    return ok, reasons, details


def append_history(history, aux, loss, problem):
    """One iteration's row of every lane: the tuned values, objective, loss, gradients
    and the limits' measured extrema."""
    rows = {"objective": aux["objective"], "loss": loss}
    for j, t in enumerate(problem.tuned):
        rows[t.key] = aux["x"][:, j]
        rows[f"grad_{t.key}"] = aux["grad"][:, j]
    for lim in problem.limits:
        rows[f"limit_{lim.metric}"] = aux[f"limit_{lim.metric}"]
    for kk, v in rows.items():
        history.setdefault(kk, []).append(np.asarray(v, dtype=float))


class BestFeasible:
    """The best feasible point each lane has evaluated (every round and restart): status
    ok, inside the bounds, every limit met as measured (:meth:`Limit.met`), the highest
    objective. ``u`` (lanes, k), ``aux`` (lane values of an evaluation's aux), ``at``: the
    iteration it was seen (-1: none yet)."""

    def __init__(self, problem: Problem, n: int, k: int):
        self.problem = problem
        self.u = np.full((n, k), np.nan)
        self.objective = np.full(n, -np.inf)
        self.aux: dict[str, np.ndarray] | None = None
        self.at = np.full(n, -1)

    def feasible(self, aux) -> np.ndarray:
        obj = np.asarray(aux["objective"])
        x = np.asarray(aux["x"])
        ok = (np.asarray(aux["status"]) == STATUS_OK) & np.isfinite(obj) & (obj > 0)
        for j, t in enumerate(self.problem.tuned):  # (a fresh state's zeros are not points)
            ok &= (x[:, j] >= t.lo) & (x[:, j] <= t.hi)
        for lim in self.problem.limits:
            ok &= lim.met(aux[f"limit_{lim.metric}"])
        return ok

    def see(self, u, aux, iteration, lanes=None) -> None:
        """Keep each lane's point where it is feasible and better; ``iteration``: each
        lane's iterations so far (an array, or one int for all)."""
        obj = np.asarray(aux["objective"])
        better = self.feasible(aux) & (obj > self.objective)
        if lanes is not None:
            better &= lanes
        if not better.any():
            return
        aux = {kk: np.asarray(v) for kk, v in aux.items()}
        if self.aux is None:
            self.aux = {}
        for kk, v in aux.items():
            if kk not in self.aux:
                self.aux[kk] = np.full(v.shape, np.nan)
            self.aux[kk] = lanes_where(better, v, self.aux[kk])
        self.u = np.where(better[:, None], np.asarray(u), self.u)
        self.objective = np.where(better, obj, self.objective)
        self.at = np.where(better, iteration, self.at)


# ---------------------------------------------------------------- init, step, terminate


@dataclasses.dataclass
class Run:
    """Host-side record of a vmapped optimisation (lanes = groups x starts)."""

    history: dict[str, list]
    y: np.ndarray
    aux: dict[str, np.ndarray]
    stop: list[str]
    trustworthy: np.ndarray
    reasons: list[str]
    iterations: np.ndarray
    lam: np.ndarray
    evaluations: int  # lane evaluations with gradient
    probes: int  # lane evaluations without gradient (finite differences)
    # lanes whose result is the best feasible point seen on the way (the final iterate
    # missed a limit or had less power); with its iteration (-1: none)
    best_seen: np.ndarray | None = None
    # each lane's stop as the optimisation ended (stop: the returned point's reason)
    final_stop: list[str] | None = None


@dataclasses.dataclass
class State:
    """Every lane's optimisation between iterations (host side, and the BFGS state)."""

    problem: Problem
    solver: object
    args: tuple  # (sp, table, scale, None, None): the scale renormalised in round 0
    y: object  # (lanes, k) u of the current iterates
    lam: np.ndarray  # (lanes, limits) the multipliers
    mu: float  # the penalty weight
    best: BestFeasible
    lane_stop: np.ndarray  # each lane's stop reason, '' while it runs
    trustworthy: np.ndarray
    reasons: list[str]
    iterations: np.ndarray
    restarts: np.ndarray
    history: dict = dataclasses.field(default_factory=dict)
    aux: dict = dataclasses.field(default_factory=dict)  # each lane's last values
    bfgs: object = None
    active: np.ndarray | None = None
    no_accept: np.ndarray | None = None
    last_accepted: np.ndarray | None = None
    evaluations: int = 0
    probes: int = 0
    steps: int = 0  # passes that evaluated a new point (the progress bar's count)
    worst_prev: float = np.inf

    @property
    def lane_args(self):
        """The evaluation's args at the current multipliers."""
        a = self.args
        return (a[0], a[1], a[2], jnp.asarray(self.lam), jnp.asarray(self.mu))


def init(problem: Problem, y0: np.ndarray, args, ts: TuneSettings) -> State:
    """Every lane at its start ``y0`` (lanes, k), no multipliers, nothing evaluated."""
    import optimistix as optx

    n, k = y0.shape
    return State(problem=problem, solver=optx.BFGS(rtol=ts.rtol, atol=ts.atol), args=args,
                 y=jnp.asarray(y0), lam=np.zeros((n, max(len(problem.limits), 1))),
                 mu=MU_START, best=BestFeasible(problem, n, k),
                 lane_stop=np.array([""] * n, dtype=object), trustworthy=np.ones(n, bool),
                 reasons=[""] * n, iterations=np.zeros(n, int), restarts=np.zeros(n, int))


def start_round(s: State, rnd: int, pool=None):
    """Evaluate every lane at its iterate, move keys frozen on a bound inside, and start
    fresh BFGS states there; returns the (loss, aux) the round's first step takes."""
    problem, n = s.problem, s.y.shape[0]
    with jax.enable_x64(True):
        loss, aux = evaluate(problem, s.y, s.lane_args, pool)
        if rnd == 0:
            loss, aux, scale = normalise_scale(loss, aux, s.args[2])
            s.args = (s.args[0], s.args[1], jnp.asarray(scale), None, None)
        s.best.see(s.y, aux, s.iterations)
        inward = inward_from_bounds(unit_coordinates(problem, aux["x"]),
                                    np.asarray(aux["grad_u"]), s.lane_stop == "")
        if inward.any():
            unit = unit_coordinates(problem, aux["x"])
            s.y = jnp.asarray(np.where(inward, np.where(
                unit < 0.5, -1.0, 1.0) * INWARD_START, np.asarray(s.y)))
            loss, aux = evaluate(problem, s.y, s.lane_args, pool)
            s.evaluations += n
            loss = np.where(np.asarray(aux["status"]) == STATUS_OK, loss, FAILED_LOSS)
            s.best.see(s.y, aux, s.iterations)
        s.bfgs = bfgs_init(s.solver, s.y, loss, aux)
    s.active = s.lane_stop == ""
    s.no_accept = np.zeros(n, int)
    s.last_accepted = np.zeros(n, int)
    return loss, aux


def step(s: State, it: int, ts: TuneSettings, loss=None, aux=None, pool=None) -> None:
    """Iteration ``it`` of the round for every active lane: evaluate at the point BFGS
    asks for (at ``it`` 0 the round's start, ``loss`` and ``aux``), step, record, decide
    each lane's stop or restart, and check the roughness every ``check_every``."""
    problem, n, a = s.problem, s.y.shape[0], s.lane_args
    with jax.enable_x64(True):
        if it > 0:  # the first step takes the evaluation at the start
            loss, aux = evaluate(problem, s.bfgs.y_eval, a, pool)
        s.y, s.bfgs, done, success, aux, loss, accepted = bfgs_step(
            s.solver, s.y, s.bfgs, loss, aux, jnp.asarray(s.active))
    s.evaluations += int(s.active.sum())
    stepped = {kk: np.asarray(v) for kk, v in aux.items()}
    stepped["loss"] = np.asarray(loss)
    if s.aux:
        # a lane that did not step keeps its last values: in a new limit round its state
        # is a fresh one, whose aux is optimistix's placeholder of zeros
        stepped = {kk: lanes_where(s.active, v, s.aux[kk]) for kk, v in stepped.items()}
    s.aux = aux_np = stepped
    y_np, done, success, accepted = (np.asarray(s.y), np.asarray(done), np.asarray(success),
                                     np.asarray(accepted))
    # a lane's iterations: its value + gradient solves after the start (tune.iterations of
    # them at most a round; the pass it = 0 steps from the start's)
    if it > 0:
        s.iterations += s.active
        s.steps += 1
    s.best.see(y_np, aux_np, s.iterations, lanes=s.active)
    append_history(s.history, aux_np, aux_np["loss"], problem)
    s.no_accept = np.where(accepted > s.last_accepted, 0, s.no_accept + 1)
    s.last_accepted = accepted
    bounded = at_bound(unit_coordinates(problem, aux_np["x"]), aux_np["grad_objective_u"],
                       aux_np["grad_u"], ts.bound_gtol)
    s.lane_stop, restart, s.restarts, s.no_accept = lane_stops(
        s.lane_stop, s.active, it == 0, it == ts.iterations, aux_np["status"] != STATUS_OK,
        np.max(np.abs(aux_np["grad_u"]), axis=1), done, success, bounded, s.no_accept,
        s.restarts, ts)
    if restart.any():
        with jax.enable_x64(True):
            fresh = bfgs_init(s.solver, s.y, s.bfgs.f_info.f, s.bfgs.aux)
            mask = jnp.asarray(restart)
            s.bfgs = jax.tree.map(
                lambda a, b: jnp.where(mask.reshape((-1,) + (1,) * (a.ndim - 1)), a, b),
                fresh, s.bfgs)
    if it > 0 and ts.check_every and it % ts.check_every == 0:
        ok, why, _ = roughness_check(problem, y_np, aux_np["grad_objective_u"],
                                     aux_np["objective"], a, ts, pool)
        s.probes += 6 * n
        for i in np.flatnonzero(s.active & ~ok & (s.lane_stop == "")):
            s.lane_stop[i] = "untrustworthy gradient"
            s.trustworthy[i] = False
            s.reasons[i] = f"along the path (iteration {s.iterations[i]}): {why[i]}"
    s.active = s.active & (s.lane_stop == "")


def end_round(s: State, rnd: int, rounds: int, ts: TuneSettings) -> bool:
    """After a round with limits: True where every lane is feasible (done); else the
    multipliers updated and the lanes that ran normally set to run again."""
    viol = np.nan_to_num(s.aux["violation"], nan=0.0)
    if float(np.max(viol)) <= ts.limit_tolerance and (rnd > 0 or not np.any(s.lam)):
        return True
    s.lam, s.mu, s.worst_prev = multipliers(s.lam, s.mu, viol, s.worst_prev)
    if rnd < rounds - 1:  # another round for every lane that ran normally, one that
        # stopped on a bound included: the new multipliers may move it off, or along it
        s.lane_stop = np.array(["" if x in RERUN else x for x in s.lane_stop], dtype=object)
    return False


def best_seen_instead(s: State):
    """Never worse than a point seen: where the final iterate misses a limit, or has less
    power than the best feasible point the lane evaluated (its start, or an iterate of an
    earlier round or before a restart), that point is the lane's result. Returns (y, aux,
    stop, worse): the stop reason the returned point's, not the final's."""
    y, aux, stop, best = np.asarray(s.y), s.aux, list(s.lane_stop), s.best
    final_ok = best.feasible(aux)
    worse = (best.at >= 0) & (~final_ok | (np.asarray(aux["objective"]) < best.objective))
    for i in np.flatnonzero(worse):
        stop[i] = (f"{BEST_SEEN}, iteration {int(best.at[i])} (final iterate: {stop[i]}, "
                   f"{'less power' if final_ok[i] else 'infeasible'})")
    if worse.any():
        y = np.where(worse[:, None], best.u, y)
        aux = {kk: lanes_where(worse, best.aux.get(kk, np.nan), v) for kk, v in aux.items()}
    return y, aux, stop, worse


def terminate(s: State, ts: TuneSettings, pool=None) -> Run:
    """Each lane's result: the best feasible point seen where it beats the final iterate,
    the roughness check there, a converged point near a bound reported on it."""
    problem, n = s.problem, s.y.shape[0]
    final_stop = list(s.lane_stop)  # the optimisation's own stop, before the result is chosen
    y, aux, stop, worse = best_seen_instead(s)
    a = s.lane_args
    ok, why, _ = roughness_check(problem, np.asarray(y), aux["grad_objective_u"],
                                 aux["objective"], a, ts, pool)
    s.probes += 6 * n
    for i in range(n):
        if not ok[i] and s.trustworthy[i] and stop[i] != "failed":
            s.trustworthy[i] = False
            s.reasons[i] = f"at the result: {why[i]}"
            stop[i] = "untrustworthy gradient"
    # a converged point within BOUND_MARGIN of a bound: the optimum lies on the bound
    for i in range(n):
        if stop[i] == "converged":
            su = np.array([t.unit_coordinate(aux["x"][i, j])
                           for j, t in enumerate(problem.tuned)])
            if np.any((su < BOUND_MARGIN) | (su > 1 - BOUND_MARGIN)):
                stop[i] = "bound"
    y, aux, snapped = onto_bounds(problem, y, aux, a, s.best, ts.rtol, pool)
    return Run(history={kk: np.stack(v) for kk, v in s.history.items()}, y=np.asarray(y),
               aux=aux, stop=stop, trustworthy=s.trustworthy, reasons=s.reasons,
               iterations=s.iterations, lam=s.lam, evaluations=s.evaluations + snapped,
               probes=s.probes, best_seen=np.where(worse, s.best.at, -1),
               final_stop=final_stop)


def optimise(problem: Problem, y0: np.ndarray, args, ts: TuneSettings, progress=None,
             pool=None, frozen: dict[int, str] | None = None) -> Run:
    """Maximise ``problem``'s objective from every lane's start ``y0`` (lanes, k): BFGS
    rounds of the augmented Lagrangian (one without limits), ``ts.iterations`` each.
    ``progress(steps, lanes_active, aux)`` is called every iteration; ``pool``: a
    :func:`gyrowave.tuning.lane.lane_pool` for the lanes' evaluations. ``frozen``: lane ->
    reason, the lanes that take no step (a chaotic start: stop 'chaotic start',
    untrustworthy, evaluated at the start only)."""
    s = init(problem, y0, args, ts)
    for i, why in (frozen or {}).items():
        s.lane_stop[i], s.trustworthy[i], s.reasons[i] = "chaotic start", False, why
    rounds = ts.limit_rounds if problem.limits else 1
    for rnd in range(rounds):
        loss, aux = start_round(s, rnd, pool)
        for it in range(ts.iterations + 1):
            step(s, it, ts, loss, aux, pool)
            if progress is not None:
                progress(s.steps, int(s.active.sum()), s.aux)
            if not s.active.any():
                break
        if not problem.limits or end_round(s, rnd, rounds, ts):
            break
    return terminate(s, ts, pool)


def onto_bounds(problem: Problem, y, aux, args, best: BestFeasible, rtol: float = 0.0,
                pool=None):
    """Each lane's keys within BOUND_MARGIN of a bound put exactly on it (u =
    +-ON_BOUND_U; the sigmoid only ever comes START_MARGIN near a bound, so a spin bound
    of 40 000 rpm was reported as 39 999.9), evaluated there, and kept where the lane is
    no worse for it: status ok, the objective lower by at most ``rtol`` of it (the
    tuner's own Cauchy tolerance: a best feasible iterate 1.5e-6 below a damping bound of
    10, with a limit, lost 1.3e-6 of its power there and stayed 9.999985, printed as 10),
    and every limit met that was. Returns (y, aux, lane evaluations spent)."""
    y = np.asarray(y)
    unit = unit_coordinates(problem, aux["x"])
    near = (unit < BOUND_MARGIN) | (unit > 1 - BOUND_MARGIN)
    on = np.abs(y) >= ON_BOUND_U
    move = near & ~on
    if not move.any():
        return y, aux, 0
    u = np.where(move, np.where(unit < 0.5, -ON_BOUND_U, ON_BOUND_U), y)
    with jax.enable_x64(True):
        loss, new = evaluate(problem, jnp.asarray(u), args, pool)
    new = {kk: np.asarray(v) for kk, v in new.items()}
    new["loss"] = np.asarray(loss)
    obj, obj0 = new["objective"], np.asarray(aux["objective"])
    keep = ((new["status"] == STATUS_OK) & np.isfinite(obj)
            & (obj >= obj0 - rtol * np.abs(obj0)) & move.any(axis=1))
    was = best.feasible(aux)
    keep &= best.feasible(new) | ~was
    for lim in problem.limits:  # a limit met before stays met
        keep &= lim.met(new[f"limit_{lim.metric}"]) | ~lim.met(aux[f"limit_{lim.metric}"])
    y = np.where(keep[:, None], u, y)
    aux = {kk: lanes_where(keep, new.get(kk, np.nan), v) for kk, v in aux.items()}
    return y, aux, len(y)
