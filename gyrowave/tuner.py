"""The PTO tuner (``gyrowave.tune``; the module is ``gyrowave.tuner``): gradient-based
optimisation of the tuned keys (B_g, spin, ...) through the same batched lane the sweeps use.

    gyrowave.tune(config=None, overrides=None, tune={"pto.damping": (0.1, 10.0), ...},
                  source=None, per=None, limits=(), objective="mean_power") -> TuneResult

How it works (docs/theory.md, "Gradients and the tuner"):

- **Bounds by reparameterisation.** Each tuned key x in [LOW, HIGH] is x = LOW + (HIGH - LOW)
  sigmoid(u), or on a log scale x = exp(log LOW + (log HIGH - log LOW) sigmoid(u)) where
  HIGH / LOW > 10 (a decade or more; :func:`parse_tune` says which). The optimiser works on
  the unconstrained u, so every evaluated point is inside the bounds.
- **Gradients in forward mode.** One evaluation is the sweeps' lane
  (:func:`gyrowave.physics.model.resolve` then :func:`gyrowave.solvers.solve.trajectory`, the
  exprk4 scan
  by default) pushed forward along the k tuned directions at once (``jax.vmap`` of
  ``jax.jvp``): the primal and k tangents run through the scan together, so memory stays
  flat (no stored trajectory) and a gradient costs about 1 + k forward solves (only the
  objective's quadrature carries a tangent; :func:`evaluate` spreads the lanes over the
  CPUs in calls of :data:`LANE_CHUNK`). The adaptive diffrax solvers take the same route
  through ``diffrax.ForwardMode``.
- **The optimiser** is optimistix's BFGS (Armijo backtracking), stepped one iteration at a
  time by a jitted, vmapped step over every start (and every ``per`` value), so that the
  history of each start is recorded. Its loss is a ``jax.custom_jvp`` function whose
  derivative is the forward-mode Jacobian above, so linearising it stores k numbers.
- **Limits** (``peak_power <= 500``, ``precession_min >= 0.5`` ...) are handled by an
  augmented Lagrangian on a smooth extremum (log-sum-exp over the window's output samples
  of the same quantity :data:`gyrowave.physics.model.WINDOW_EXTREMA` reduces, a smooth maximum or
  minimum as the metric is one), which bounds the true sampled extremum from the limit's
  safe side (shifted by its largest overshoot for a ``>=`` on a maximum or ``<=`` on a
  minimum); the result is checked against the true extrema.
- **Roughness.** Along the path and at the result the autodiff directional derivative is
  compared with central finite differences at two steps and the curvature at a tiny step;
  a rough objective (the paper's nonlinear regime, its Fig. 8d) is reported untrustworthy.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from . import edge
from .config import STATED, Config, ConfigError, load_config, parse_set, read_toml
from .edge import CONFIG_FIELDS, system_params
from .physics.derived import power_bound
from .physics.model import WINDOW_EXTREMA, SystemParams, resolve
from .solvers.solve import outside_model, trajectory
from .spelling import python_names

# a stated key (wave.period) -> the key the model reads (wave.omega)
RESOLVED_KEY = {stated: resolved for stated, (resolved, _, _) in STATED.items()}
OBJECTIVES = ("mean_power", "rms_power")
LIMIT_METRICS = tuple(WINDOW_EXTREMA)  # peak_power, precession_min/max, pitch_amplitude
STOP_REASONS = ("converged", "iteration limit", "bound", "stalled", "untrustworthy gradient",
                "failed")
# A start value on a bound is moved this far inside it (in the [0, 1] coordinate of the
# bounds): the sigmoid map never reaches a bound. 1e-4 cost up to 2e-4 of a bound cell's
# power on the paper cube (spin at 40 000 rpm); 1e-6 keeps it within ~2e-6.
START_MARGIN = 1e-6
# |u| of a start moved off a bound its objective rises away from (unit coordinate 0.018)
INWARD_START = 4.0
# Within this of a bound (same coordinate) a converged parameter is reported at the bound.
BOUND_MARGIN = 2e-3
# The augmented Lagrangian's first penalty weight (raised 3x a round while infeasibility does
# not shrink fast enough)
MU_START = 10.0
# A limit is met where its relative violation, as gyrowave simulate measures the metric, is
# at most this ("to 1 %"): the result, the best feasible iterate and the cube's feasible
# cells are all judged by it.
LIMIT_MET = 0.01
# u of a key reported on a bound: sigmoid(+-1000) is exactly 1 or 0 in float64, so the key
# is exactly the bound (a start or an iterate only ever comes START_MARGIN near it)
ON_BOUND_U = 1000.0
# Loss of a lane whose trajectory failed (status != 0): far above any normalised loss, so
# the line search rejects the step; its gradient is zero.
FAILED_LOSS = 1e3


@dataclasses.dataclass(frozen=True)
class TuneSettings:
    """The ``[tune]`` section of a config: stopping criteria and checks (defaults here).

    iterations        BFGS iterations per start, each one value + gradient solve [-] (40)
    rtol, atol        optimistix Cauchy criterion: converged when both the change of u and of
                      the normalised loss are below atol + rtol |.| (1e-5, 1e-6), and the
                      gradient below bound_gtol
    gtol              converged when max |d loss / d u| < gtol (normalised loss) (1e-6)
    bound_gtol        at a bound the objective still rises through: converged ("bound") when
                      the gradient of the other keys is below this; and the Cauchy test
                      counts as converged only with max |d loss / d u| below it (1e-4)
    starts            starting points taken from a cube's distinct local maxima (4)
    stall             iterations without an accepted step before BFGS restarts (12)
    restarts          BFGS restarts (Hessian reset) of a stuck start before "stalled" (2)
    limit_rounds      augmented-Lagrangian rounds when limits are given (6)
    limit_tolerance   accepted violation of a smoothed limit, relative to its scale (1e-3)
    smoothing         the smooth maximum exceeds the sampled one by at most this, relative:
                      a smaller one is closer to the hard maximum but rougher (2e-2)
    check_every       roughness check every N iterations along the path, and at the end (15)
    check_tolerance   accepted |AD - FD| / scale of a directional derivative (0.05)
    fd_step           central-difference step in u (and half of it for the study) (1e-3)
    noise_step        tiny step for the noise test of the curvature, in u (1e-5)
    """

    iterations: int = 40
    rtol: float = 1e-5
    atol: float = 1e-6
    gtol: float = 1e-6
    bound_gtol: float = 1e-4
    starts: int = 4
    stall: int = 12
    restarts: int = 2
    limit_rounds: int = 6
    limit_tolerance: float = 1e-3
    smoothing: float = 2e-2
    check_every: int = 15
    check_tolerance: float = 0.05
    fd_step: float = 1e-3
    noise_step: float = 1e-5

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], origin: str = "[tune]") -> TuneSettings:
        """Validated settings from the ``[tune]`` table (raises :class:`ConfigError`)."""
        fields = {f.name: f for f in dataclasses.fields(cls)}
        out = {}
        for name, v in values.items():
            if name not in fields:
                raise ConfigError(f"{origin}: unknown key tune.{name}; keys: "
                                  f"{', '.join('tune.' + k for k in fields)}")
            t = int if fields[name].type in (int, "int") else float
            if isinstance(v, bool) or not isinstance(v, (int, float)) or (
                    t is int and not float(v).is_integer()):
                kind = "an integer" if t is int else "a number"
                raise ConfigError(f"tune.{name} = {v!r}: expected {kind}")
            v = t(v)
            zero_ok = name in ("atol", "iterations", "check_every", "restarts")
            if not math.isfinite(v) or v < 0 or (v == 0 and not zero_ok):
                raise ConfigError(f"tune.{name} = {v!r}: accepted: {'>=' if zero_ok else '>'} 0")
            out[name] = v
        return cls(**out)


@dataclasses.dataclass(frozen=True)
class Tuned:
    """One tuned key: config key, :class:`SystemParams` field, bounds [key units], scale."""

    key: str
    field: str
    lo: float
    hi: float
    log: bool

    def to_physical(self, u):
        s = jax.nn.sigmoid(u)
        if self.log:  # exp(log) rounds: clip to the bounds (only ever by an ulp)
            x = jnp.exp(math.log(self.lo) + s * (math.log(self.hi) - math.log(self.lo)))
        else:
            x = self.lo + s * (self.hi - self.lo)
        # exactly the bound where the sigmoid saturates (u = +-ON_BOUND_U): lo + (hi - lo)
        # and exp(log hi) may miss hi by an ulp, below it, where no clip would catch it
        x = jnp.where(s >= 1.0, self.hi, jnp.where(s <= 0.0, self.lo, x))
        return jnp.clip(x, self.lo, self.hi)

    def describe_bound(self, x: float) -> str:
        """'at its upper bound 40000' where ``x`` is exactly a bound, else ''."""
        if x == self.hi:
            return f"at its upper bound {_exact(self.hi)}"
        if x == self.lo:
            return f"at its lower bound {_exact(self.lo)}"
        return ""

    def unit_coordinate(self, x) -> np.ndarray:
        """Where x lies in the bounds, 0 at LOW and 1 at HIGH (log or linear) [-]."""
        x = np.asarray(x, dtype=float)
        if self.log:
            return (np.log(x) - math.log(self.lo)) / (math.log(self.hi) - math.log(self.lo))
        return (x - self.lo) / (self.hi - self.lo)

    def to_internal(self, x) -> np.ndarray:
        s = np.clip(self.unit_coordinate(x), START_MARGIN, 1.0 - START_MARGIN)
        return np.log(s) - np.log1p(-s)


def _exact(v: float) -> str:
    """A bound as it was given, every digit and no more (40000, 0.1, 2.5e-05 as 0.000025)."""
    return np.format_float_positional(float(v), trim="-")


def value_text(x: float, t: Tuned | None = None, digits: int = 5) -> str:
    """A tuned value in the bounds' style, positional, ``digits`` significant digits
    (100000, not 1e+05; 36725, 5.7336); where those read as a bound of ``t`` that ``x``
    is not exactly (9.999985 as 10), as many more as tell it apart."""
    x = float(x)
    bounds = () if t is None else tuple(b for b in (t.lo, t.hi) if b != x)
    for d in range(digits, 18):
        text = np.format_float_positional(x, precision=d, unique=False, fractional=False,
                                          trim="-")
        if all(text != _exact(b) for b in bounds):
            return text
    return _exact(x)


def parse_tune(items: Mapping[str, tuple[float, float]] | Sequence[str],
               cfg: Config) -> tuple[Tuned, ...]:
    """``--tune KEY=LOW:HIGH`` items (or ``{key: (low, high)}``) as validated :class:`Tuned`.

    Refused (:class:`ConfigError` naming the key): a key a sweep may not vary, LOW >= HIGH,
    and a bound outside the key's accepted range (:func:`gyrowave.config.key_info`).
    Log scale where LOW > 0 and HIGH / LOW > 10.
    """
    if not isinstance(items, Mapping):
        pairs = {}
        for item in items:
            if "=" not in item or ":" not in item.split("=", 1)[1]:
                raise ConfigError(f"--tune {item!r}: expected KEY=LOW:HIGH, "
                                  "e.g. pto.damping=0.1:10")
            key, rng = item.split("=", 1)
            lo, hi = rng.split(":", 1)
            try:
                pairs[key.strip()] = (float(lo), float(hi))
            except ValueError:
                raise ConfigError(f"--tune {item!r}: LOW and HIGH must be numbers") from None
        items = pairs
    if not items:
        raise ConfigError("nothing to tune: give --tune KEY=LOW:HIGH (e.g. pto.damping=0.1:10)")
    out = []
    for key, (lo, hi) in items.items():
        if key not in CONFIG_FIELDS:
            raise ConfigError(f"--tune {key}: not a tunable key; tunable: "
                              f"{', '.join(CONFIG_FIELDS)}")
        lo, hi = float(lo), float(hi)
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo >= hi:
            raise ConfigError(f"--tune {key}={lo:g}:{hi:g}: LOW must be < HIGH (both finite)")
        for v in (lo, hi):
            try:
                cfg.replace(**{key: v})
            except ConfigError as e:
                raise ConfigError(f"--tune {key}={lo:g}:{hi:g}: {e}") from None
        out.append(Tuned(key, CONFIG_FIELDS[key], lo, hi, log=lo > 0 and hi / lo > 10.0))
    return tuple(out)


@dataclasses.dataclass(frozen=True)
class Limit:
    """``METRIC <= VALUE`` or ``METRIC >= VALUE`` on a window extremum (SI units)."""

    metric: str
    upper: bool
    value: float

    def __str__(self) -> str:
        # every digit: the record's limits attribute is read back from this text
        return f"{self.metric}{'<=' if self.upper else '>='}{_exact(self.value)}"

    @property
    def scale(self) -> float:
        """What "relative" means for this limit: the value itself, or for the precession
        angle its excursion from upright, pi/2 [units of the metric]."""
        if self.metric.startswith("precession"):
            return max(abs(self.value - math.pi / 2), 1e-3)
        return max(abs(self.value), 1e-12)

    def violation(self, measured):
        """Relative violation (> 0 violated) of a measured value."""
        d = measured - self.value if self.upper else self.value - measured
        return d / self.scale

    def met(self, measured):
        """Whether a measured value meets the limit to :data:`LIMIT_MET` (NaN: not)."""
        v = np.asarray(self.violation(np.asarray(measured, dtype=float)))
        return np.isfinite(v) & (v <= LIMIT_MET)


def parse_limit(item: str) -> Limit:
    """One ``--limit METRIC<=VALUE`` or ``METRIC>=VALUE`` (raises :class:`ConfigError`)."""
    for op in ("<=", ">="):
        if op in item:
            metric, raw = (s.strip() for s in item.split(op, 1))
            break
    else:
        raise ConfigError(f"--limit {item!r}: expected METRIC<=VALUE or METRIC>=VALUE")
    if metric not in LIMIT_METRICS:
        raise ConfigError(f"--limit {item!r}: {metric!r} is not a limited metric; accepted: "
                          f"{', '.join(LIMIT_METRICS)}")
    try:
        value = float(raw)
    except ValueError:
        raise ConfigError(f"--limit {item!r}: VALUE must be a number") from None
    if not math.isfinite(value):
        raise ConfigError(f"--limit {item!r}: VALUE must be finite")
    return Limit(metric, op == "<=", value)


# ---------------------------------------------------------------- the differentiated lane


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

    def physical(self, u):
        return jnp.stack([t.to_physical(u[i]) for i, t in enumerate(self.tuned)])

    def _evaluate(self, u, args):
        """Loss and aux of one lane at u (no derivatives)."""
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
        ok = out["status"] == 0
        obj = out[self.objective]
        loss = -obj / scale
        aux = {"objective": obj, "status": out["status"].astype(jnp.float64),
               "power_bound": out["power_bound"],
               # the iterations run unchecked (settings.check_model False); the result is
               # reported outside the model where its lane is
               "outside_model": outside_model(out, self.settings.max_hull_angle
                                              ).astype(jnp.float64)}
        if self.limits:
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
        loss = jnp.where(ok & jnp.isfinite(loss), loss, FAILED_LOSS)
        return loss, aux


# ---------------------------------------------------------------- the vmapped optimisation

_TAGS = frozenset()
# the most lanes of one forward-mode call (tuner.evaluate)
LANE_CHUNK = 64
_ARG_AXES = (0, None, 0, 0, None)  # (sp, table, scale, lam, mu): lanes batched, table not


@eqx.filter_jit
def _evaluate_batch(problem: Problem, u, args):
    """(loss, aux) of every lane at u (lanes, k), aux with the forward-mode derivatives:
    ``grad_u`` = d loss / d u (lanes, k), ``grad_objective_u`` = d objective / d u and
    ``grad`` = d objective / d x [W per key unit].

    The k unit tangents are pushed through the batch together with the primal (``jax.jvp``
    vmapped over the tangents OUTSIDE the vmap over lanes: the tangent batch is the leading
    axis, so each lane array stays contiguous; inside-out it ran 4x slower on the CPU).
    """
    k = u.shape[1]

    def f(uu):
        return jax.vmap(problem._evaluate, in_axes=(0, _ARG_AXES))(uu, args)

    basis = jnp.stack([jnp.zeros_like(u).at[:, j].set(1.0) for j in range(k)])
    (loss, aux), (dloss, daux) = jax.vmap(lambda v: jax.jvp(f, (u,), (v,)),
                                          out_axes=((None, None), 0))(basis)
    ok = (aux["status"] == 0)[:, None]
    grad_u = jnp.where(ok & jnp.isfinite(dloss.T), dloss.T, 0.0)
    dobj = jnp.where(ok, daux["objective"].T, jnp.nan)
    x = jax.vmap(problem.physical)(u)
    dxdu = jax.vmap(lambda uu: jnp.stack([jax.grad(t.to_physical)(uu[i])
                                          for i, t in enumerate(problem.tuned)]))(u)
    return loss, dict(aux, grad_u=grad_u, grad_objective_u=dobj, grad=dobj / dxdu, x=x)


_COMPILED: set = set()  # (problem, lanes per call) evaluated once in this process


def evaluate(problem: Problem, u, args):
    """:func:`_evaluate_batch` of every lane at u, in calls of at most :data:`LANE_CHUNK`
    lanes spread over this process's CPUs on threads, as the sweeps spread theirs.

    Measured on 2 cores (benchmarks/README.md): a forward-mode call runs on one core, and
    its cost per lane grows with the lanes of a call (the tangents fall out of cache: 3.4
    ms per lane-solve at 64 lanes, 4.8 at 512). Every call has the same number of lanes,
    a multiple of :data:`gyrowave.solvers.batch.LANE_MULTIPLE` (the last lane repeated), so runs
    of 1 to 8 lanes share one compilation; the first call of a shape runs alone (no two
    threads compile it).
    """
    from .solvers.batch import LANE_MULTIPLE, padded_lanes
    from .sweeper import available_cpus

    n = u.shape[0]
    threads = max(1, min(available_cpus(), -(-n // LANE_MULTIPLE)))
    calls = threads * -(-n // (threads * LANE_CHUNK))
    per = padded_lanes(-(-n // calls))
    calls = -(-n // per)

    u = np.asarray(u)

    def part(j):  # on a pool thread too: enable_x64 is per thread
        # the lanes are cut on the host (numpy): no small XLA program per cut
        idx = np.minimum(np.arange(j * per, (j + 1) * per), n - 1)
        with jax.enable_x64(True):
            sub = tuple(a if ax is None or a is None
                        else jax.tree.map(lambda v: np.asarray(v)[idx], a)
                        for a, ax in zip(args, _ARG_AXES))
            return jax.tree.map(np.asarray, _evaluate_batch(problem, u[idx], sub))

    key = (problem, per)
    first = [] if key in _COMPILED or calls == 1 else [part(0)]
    _COMPILED.add(key)
    rest = range(len(first), calls)
    outs = first + (list(_pool(threads).map(part, rest)) if len(rest) > 1
                    else [part(j) for j in rest])
    return jax.tree.map(lambda *v: np.concatenate(v)[:n], *outs)


_POOLS: dict = {}


def _pool(threads: int):
    from concurrent.futures import ThreadPoolExecutor

    if threads not in _POOLS:
        _POOLS[threads] = ThreadPoolExecutor(threads, thread_name_prefix="gyrowave-tune")
    return _POOLS[threads]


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
def _init(solver, u, loss, aux):
    def one(y, given):
        f_struct, aux_struct = jax.eval_shape(_given, y, given)
        return solver.init(_given, y, given, {}, f_struct, aux_struct, _TAGS)

    return jax.vmap(one)(u, dict(loss=loss, aux=aux))


@eqx.filter_jit
def _step(solver, y, state, loss, aux, active):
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


def roughness_check(problem, u, grad_objective_u, objective, args, ts: TuneSettings):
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
        f = np.stack([np.asarray(evaluate(problem, jnp.asarray(u + st * v), args)[1]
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


@dataclasses.dataclass
class _Run:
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


# the stop reason of a result that is the best feasible point a lane evaluated (and of one
# that is the cube's best feasible cell), not its final iterate
BEST_SEEN = "best feasible point seen"
BEST_CELL = "the cube's best feasible cell"


def stop_kind(reason: str) -> str:
    """A stop reason without its details ('best feasible point seen, iteration 52 (final
    iterate: bound, infeasible)' -> 'best feasible point seen'), for counts."""
    return reason.split(" (")[0].split(", iteration")[0]


class _BestFeasible:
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
        ok = (np.asarray(aux["status"]) == 0) & np.isfinite(obj) & (obj > 0)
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
            m = better.reshape((-1,) + (1,) * (v.ndim - 1))
            self.aux[kk] = np.where(m, v, self.aux[kk])
        self.u = np.where(better[:, None], np.asarray(u), self.u)
        self.objective = np.where(better, obj, self.objective)
        self.at = np.where(better, iteration, self.at)


def _optimise(problem: Problem, y0: np.ndarray, args, ts: TuneSettings,
              progress=None) -> _Run:
    import optimistix as optx

    n, k = y0.shape
    best = _BestFeasible(problem, n, k)
    m = len(problem.limits)
    solver = optx.BFGS(rtol=ts.rtol, atol=ts.atol)
    history: dict[str, list] = {}
    y = jnp.asarray(y0)
    lam = np.zeros((n, max(m, 1)))
    mu = MU_START
    trustworthy = np.ones(n, bool)
    reasons = [""] * n
    iterations = np.zeros(n, int)
    restarts = np.zeros(n, int)
    evaluations = probes = 0
    rounds = ts.limit_rounds if m else 1
    steps = 0  # passes that evaluated a new point (the progress bar's count)
    aux_np: dict[str, np.ndarray] = {}
    worst_prev = np.inf
    lane_stop = np.array([""] * n, dtype=object)
    for rnd in range(rounds):
        a = (args[0], args[1], args[2], jnp.asarray(lam), jnp.asarray(mu))
        with jax.enable_x64(True):
            loss, aux = evaluate(problem, y, a)
            if rnd == 0:
                # normalise by the start's objective, so the loss starts at -1 and BFGS's
                # unit first step is of the right size (exact: the loss is linear in
                # 1 / scale, and the multipliers are still 0)
                p0 = np.asarray(aux["objective"])
                new = np.where(np.isfinite(p0) & (p0 > 0), p0, np.asarray(a[2]))
                fac = 1.0 / np.asarray(a[2]) - 1.0 / new
                loss = loss + aux["objective"] * fac
                dobj = np.where(np.isfinite(aux["grad_objective_u"]),
                                aux["grad_objective_u"], 0.0)
                aux = dict(aux, grad_u=aux["grad_u"] + dobj * fac[:, None])
                loss = np.where(aux["status"] == 0, loss, FAILED_LOSS)
                args = (args[0], args[1], jnp.asarray(new), None, None)
                a = (args[0], args[1], args[2], jnp.asarray(lam), jnp.asarray(mu))
            best.see(y, aux, iterations)
            # a point on a bound (a start START_MARGIN inside, or a lane that stopped
            # there) whose loss falls inward (the objective rises inward, or a limit's
            # penalty pushes it off): the sigmoid's slope there would freeze it, so move
            # it inside; lanes that already stopped for good stay
            unit = np.stack([t.unit_coordinate(np.asarray(aux["x"])[:, j])
                             for j, t in enumerate(problem.tuned)], axis=1)
            gl = np.asarray(aux["grad_u"])
            inward = (((unit < BOUND_MARGIN) & (gl < 0)) | ((unit > 1 - BOUND_MARGIN) & (gl > 0)))
            inward &= (lane_stop == "")[:, None]
            if inward.any():
                y = jnp.asarray(np.where(inward, np.where(
                    unit < 0.5, -1.0, 1.0) * INWARD_START, np.asarray(y)))
                loss, aux = evaluate(problem, y, a)
                evaluations += n
                loss = np.where(np.asarray(aux["status"]) == 0, loss, FAILED_LOSS)
                best.see(y, aux, iterations)
            state = _init(solver, y, loss, aux)
        active = lane_stop == ""
        no_accept = np.zeros(n, int)
        last_accepted = np.zeros(n, int)
        for it in range(ts.iterations + 1):
            with jax.enable_x64(True):
                if it > 0:  # the first step takes the evaluation at the start
                    loss, aux = evaluate(problem, state.y_eval, a)
                y, state, done, success, aux, loss, accepted = _step(
                    solver, y, state, loss, aux, jnp.asarray(active))
            evaluations += int(active.sum())
            stepped = {kk: np.asarray(v) for kk, v in aux.items()}
            stepped["loss"] = np.asarray(loss)
            if aux_np:
                # a lane that did not step keeps its last values: in a new limit round its
                # state is a fresh one, whose aux is optimistix's placeholder of zeros
                stepped = {kk: np.where(active.reshape((-1,) + (1,) * (v.ndim - 1)), v,
                                        aux_np[kk]) for kk, v in stepped.items()}
            aux_np = stepped
            y_np, done, success, accepted = (np.asarray(y), np.asarray(done),
                                             np.asarray(success), np.asarray(accepted))
            # a lane's iterations: its value + gradient solves after the start (tune.
            # iterations of them at most a round; the pass it = 0 steps from the start's)
            if it > 0:
                iterations += active
                steps += 1
            best.see(y_np, aux_np, iterations, lanes=active)
            _append(history, aux_np, aux_np["loss"], problem)
            no_accept = np.where(accepted > last_accepted, 0, no_accept + 1)
            last_accepted = accepted
            gmax = np.max(np.abs(aux_np["grad_u"]), axis=1)
            failed = aux_np["status"] != 0
            # at a bound with the objective still rising outward, only the other keys can
            # move: converged there when they are (projected gradient below bound_gtol)
            unit = np.stack([t.unit_coordinate(aux_np["x"][:, j])
                             for j, t in enumerate(problem.tuned)], axis=1)
            gx = aux_np["grad_objective_u"]
            outward = (((unit > 1 - BOUND_MARGIN) & (gx > 0))
                       | ((unit < BOUND_MARGIN) & (gx < 0)))
            projected = np.max(np.where(outward, 0.0, np.abs(aux_np["grad_u"])), axis=1)
            at_bound = outward.any(axis=1) & (projected < ts.bound_gtol)
            restart = np.zeros(n, bool)
            for i in np.flatnonzero(active):
                if failed[i]:
                    lane_stop[i] = "failed"
                elif it > 0 and (gmax[i] < ts.gtol or (done[i] and gmax[i] < ts.bound_gtol)):
                    lane_stop[i] = "converged"
                elif it > 0 and at_bound[i]:
                    lane_stop[i] = "bound"
                elif it == ts.iterations:
                    lane_stop[i] = "iteration limit"
                elif (it > 0 and done[i]) or not success[i] or no_accept[i] >= ts.stall:
                    # BFGS stuck (its Cauchy test met by tiny backtracked steps while the
                    # gradient is still large, or no step accepted on a sharp ridge): start
                    # its Hessian again from the identity, up to `restarts` times
                    if restarts[i] < ts.restarts:
                        restart[i] = True
                        restarts[i] += 1
                        no_accept[i] = 0
                    else:
                        lane_stop[i] = "stalled"
            if restart.any():
                with jax.enable_x64(True):
                    fresh = _init(solver, y, state.f_info.f, state.aux)
                    mask = jnp.asarray(restart)
                    state = jax.tree.map(
                        lambda a, b: jnp.where(mask.reshape((-1,) + (1,) * (a.ndim - 1)), a, b),
                        fresh, state)
            if it > 0 and ts.check_every and it % ts.check_every == 0:
                ok, why, _ = roughness_check(problem, y_np, aux_np["grad_objective_u"],
                                             aux_np["objective"], a, ts)
                probes += 6 * n
                for i in np.flatnonzero(active & ~ok & (lane_stop == "")):
                    lane_stop[i] = "untrustworthy gradient"
                    trustworthy[i] = False
                    reasons[i] = f"along the path (iteration {iterations[i]}): {why[i]}"
            active = active & (lane_stop == "")
            if progress is not None:
                progress(steps, int(active.sum()), aux_np)
            if not active.any():
                break
        if not m:
            break
        # augmented Lagrangian: update the multipliers; stop once every lane is feasible
        viol = np.nan_to_num(aux_np["violation"], nan=0.0)
        worst = float(np.max(viol))
        if worst <= ts.limit_tolerance and (rnd > 0 or not np.any(lam)):
            break
        lam = np.maximum(0.0, lam + mu * viol)
        if worst > 0.25 * worst_prev:
            mu *= 3.0  # infeasibility not shrinking fast enough: stiffen the penalty
        worst_prev = worst
        if rnd < rounds - 1:  # another round for every lane that ran normally, one that
            # stopped on a bound included: the new multipliers may move it off, or along it
            rerun = ("converged", "bound", "iteration limit", "stalled")
            lane_stop = np.array(["" if s in rerun else s for s in lane_stop], dtype=object)
    stop = list(lane_stop)
    final_stop = list(stop)  # the optimisation's own stop, before the result is chosen
    # never worse than a point seen: where the final iterate misses a limit, or has less
    # power than the best feasible point the lane evaluated (its start, or an iterate of
    # an earlier round or before a restart), that point is the lane's result
    y = np.asarray(y)
    final_ok = best.feasible(aux_np)
    worse = (best.at >= 0) & (~final_ok | (np.asarray(aux_np["objective"]) < best.objective))
    for i in np.flatnonzero(worse):  # the reason is the returned point's, not the final's
        stop[i] = (f"{BEST_SEEN}, iteration {int(best.at[i])} (final iterate: {stop[i]}, "
                   f"{'less power' if final_ok[i] else 'infeasible'})")
    if worse.any():
        y = np.where(worse[:, None], best.u, y)
        aux_np = {kk: np.where(worse.reshape((-1,) + (1,) * (v.ndim - 1)),
                               best.aux.get(kk, np.nan), v) for kk, v in aux_np.items()}
    # the result: the roughness check at each lane's final point
    a = (args[0], args[1], args[2], jnp.asarray(lam), jnp.asarray(mu))
    ok, why, _ = roughness_check(problem, np.asarray(y), aux_np["grad_objective_u"],
                                 aux_np["objective"], a, ts)
    probes += 6 * n
    for i in range(n):
        if not ok[i] and trustworthy[i] and stop[i] != "failed":
            trustworthy[i] = False
            reasons[i] = f"at the result: {why[i]}"
            stop[i] = "untrustworthy gradient"
    # a converged point within BOUND_MARGIN of a bound: the optimum lies on the bound
    for i in range(n):
        if stop[i] == "converged":
            s = np.array([t.unit_coordinate(aux_np["x"][i, j])
                          for j, t in enumerate(problem.tuned)])
            if np.any((s < BOUND_MARGIN) | (s > 1 - BOUND_MARGIN)):
                stop[i] = "bound"
    y, aux_np, snapped = _onto_bounds(problem, y, aux_np, a, best, ts.rtol)
    evaluations += snapped
    return _Run(history={kk: np.stack(v) for kk, v in history.items()}, y=np.asarray(y),
                aux=aux_np, stop=stop, trustworthy=trustworthy, reasons=reasons,
                iterations=iterations, lam=lam, evaluations=evaluations, probes=probes,
                best_seen=np.where(worse, best.at, -1), final_stop=final_stop)


def _onto_bounds(problem: Problem, y, aux, args, best: _BestFeasible, rtol: float = 0.0):
    """Each lane's keys within BOUND_MARGIN of a bound put exactly on it (u =
    +-ON_BOUND_U; the sigmoid only ever comes START_MARGIN near a bound, so a spin bound
    of 40 000 rpm was reported as 39 999.9), evaluated there, and kept where the lane is
    no worse for it: status ok, the objective lower by at most ``rtol`` of it (the
    tuner's own Cauchy tolerance: a best feasible iterate 1.5e-6 below a damping bound of
    10, with a limit, lost 1.3e-6 of its power there and stayed 9.999985, printed as 10),
    and every limit met that was. Returns (y, aux, lane evaluations spent)."""
    y = np.asarray(y)
    unit = np.stack([t.unit_coordinate(np.asarray(aux["x"])[:, j])
                     for j, t in enumerate(problem.tuned)], axis=1)
    near = (unit < BOUND_MARGIN) | (unit > 1 - BOUND_MARGIN)
    on = np.abs(y) >= ON_BOUND_U
    move = near & ~on
    if not move.any():
        return y, aux, 0
    u = np.where(move, np.where(unit < 0.5, -ON_BOUND_U, ON_BOUND_U), y)
    with jax.enable_x64(True):
        loss, new = evaluate(problem, jnp.asarray(u), args)
    new = {kk: np.asarray(v) for kk, v in new.items()}
    new["loss"] = np.asarray(loss)
    obj, obj0 = new["objective"], np.asarray(aux["objective"])
    keep = ((new["status"] == 0) & np.isfinite(obj) & (obj >= obj0 - rtol * np.abs(obj0))
            & move.any(axis=1))
    was = best.feasible(aux)
    keep &= best.feasible(new) | ~was
    for lim in problem.limits:  # a limit met before stays met
        keep &= lim.met(new[f"limit_{lim.metric}"]) | ~lim.met(aux[f"limit_{lim.metric}"])
    y = np.where(keep[:, None], u, y)
    aux = {kk: np.where(keep.reshape((-1,) + (1,) * (v.ndim - 1)), new.get(kk, np.nan), v)
           for kk, v in aux.items()}
    return y, aux, len(y)


def _append(history, aux, loss, problem):
    rows = {"objective": aux["objective"], "loss": loss}
    for j, t in enumerate(problem.tuned):
        rows[t.key] = aux["x"][:, j]
        rows[f"grad_{t.key}"] = aux["grad"][:, j]
    for lim in problem.limits:
        rows[f"limit_{lim.metric}"] = aux[f"limit_{lim.metric}"]
    for kk, v in rows.items():
        history.setdefault(kk, []).append(np.asarray(v, dtype=float))


# ---------------------------------------------------------------- the public entry point


@dataclasses.dataclass
class TuneResult:
    """What :func:`tune` found, per group (one group, or one per value of the ``per`` axis).

    Per-group fields are arrays over the ``per`` values for a schedule, and plain scalars
    (float, bool, int, str) for a point tune (no ``per``); :meth:`grouped` gives either as
    arrays over groups. ``values[key]`` are the tuned values
    [key units], ``objective`` the objective [W] at them (``mean_power`` or ``rms_power``),
    ``mean_power`` and ``power_bound`` [W], ``limit_values[metric]`` the measured window
    extrema, ``limits_met``, ``converged``, ``stop_reason``, ``trustworthy`` (with
    ``reason``), ``iterations``. ``history[name]`` is (iteration, group, start): the tuned
    values, ``objective``, ``grad_<key>`` (d objective / d key) and ``limit_<metric>``.
    ``configs`` holds each group's resolved config with the tuned values in place.
    """

    tuned: tuple[Tuned, ...]
    objective_name: str
    limits: tuple[Limit, ...]
    per: tuple[str, np.ndarray] | None
    values: dict[str, np.ndarray]
    objective: np.ndarray
    mean_power: np.ndarray
    power_bound: np.ndarray
    limit_values: dict[str, np.ndarray]
    limits_met: np.ndarray
    converged: np.ndarray
    stop_reason: list[str]
    trustworthy: np.ndarray
    reason: list[str]
    iterations: np.ndarray
    best_start: np.ndarray
    starts: np.ndarray  # (group, start, key) starting values
    history: dict[str, np.ndarray]
    configs: list[Config]
    settings: TuneSettings
    source: str | None = None
    evaluations: int = 0
    probes: int = 0
    wall_time: float = 0.0
    # with a cube: its best cell per group [W] (with limits: the best feasible one, NaN
    # where none is)
    cube_best: np.ndarray | None = None
    # per group: the iteration whose point is the result, where the final iterate missed a
    # limit or had less power than a feasible point seen before (-1: the final iterate)
    best_seen: np.ndarray | None = None
    # per group: True where the result is the cube's best (feasible) cell, which the
    # optimisation did not beat
    from_cube: np.ndarray | None = None
    # how the exprk4 step was chosen when simulation.substeps = 0 (automatic): one line
    step_note: str = ""
    # per group: the result lies outside the model (gyrowave.solvers.solve.outside_model: hull
    # angle above simulation.max_hull_angle, or precession leaving (0, pi)): not a result
    outside_model: np.ndarray | None = None

    @property
    def config(self) -> Config:
        """The resolved config at the result (the first group's, for a schedule)."""
        return self.configs[0]

    def __getitem__(self, key: str):
        """The tuned value of ``key`` (a float without ``per``, else an array)."""
        v = self.grouped().values[key]
        return float(v[0]) if self.per is None else v

    def grouped(self) -> TuneResult:
        """This result with every per-group field an array over groups (the texts a list),
        as a schedule holds them: a point tune's scalars become groups of one."""
        if np.ndim(self.objective) > 0:
            return self

        def one(v):
            return None if v is None else np.atleast_1d(np.asarray(v))
        return dataclasses.replace(
            self, values={k: one(v) for k, v in self.values.items()},
            limit_values={k: one(v) for k, v in self.limit_values.items()},
            stop_reason=[self.stop_reason], reason=[self.reason],
            **{f: one(getattr(self, f)) for f in _GROUPED})

    def _as_point(self) -> TuneResult:
        """A point tune's result with its groups of one as scalars."""
        def first(v, kind):
            return None if v is None else kind(np.asarray(v).ravel()[0])
        kinds = {"limits_met": bool, "converged": bool, "trustworthy": bool,
                 "iterations": int, "best_start": int, "from_cube": bool, "best_seen": int,
                 "outside_model": bool}
        return dataclasses.replace(
            self, values={k: first(v, float) for k, v in self.values.items()},
            limit_values={k: first(v, float) for k, v in self.limit_values.items()},
            stop_reason=str(self.stop_reason[0]), reason=str(self.reason[0]),
            **{f: first(getattr(self, f), kinds.get(f, float)) for f in _GROUPED})

    def __repr__(self) -> str:
        return f"<TuneResult: {self.summary_line()}>"

    def _repr_html_(self) -> str:
        from .report import summary

        return summary(self)._repr_html_()

    def wave_text(self, g: int = 0) -> str:
        """The wave of group ``g`` as it was stated, beside what the model reads:
        'omega 3.142 rad/s (T = 2 s), H = 0.3 m' or 'omega 4.76 rad/s, a = 0.1 m'; for a
        schedule the ``per`` key itself left out (its line starts with it)
        (:func:`gyrowave.config.wave_text`)."""
        from .config import wave_text

        return wave_text(self.configs[g].wave, self.per[0] if self.per is not None else None)

    def values_text(self, g: int = 0) -> str:
        """The tuned values of group ``g``, a key on a bound named so: 'pto.damping 10 (at
        its upper bound 10), flywheel.spin_rpm 25000', in the bounds' style (:func:`value_text`)."""
        self = self.grouped()
        out = []
        for t in self.tuned:
            x = float(self.values[t.key][g])
            where = t.describe_bound(x)
            out.append(f"{t.key} {value_text(x, t)}" + (f" ({where})" if where else ""))
        return ", ".join(out)

    def limits_text(self, g: int = 0) -> str:
        """The limits at group ``g``'s result as measured: 'peak_power 11.03 W misses <= 10
        W' for one that failed, 'peak_power 9.99 W (<= 10 W met)' else; '' without limits."""
        self = self.grouped()
        from .solvers.solve import METRIC_UNITS

        out = []
        for lim in self.limits:
            v = float(self.limit_values[lim.metric][g])
            unit = METRIC_UNITS.get(lim.metric, "")
            op = "<=" if lim.upper else ">="
            met = bool(lim.met(v))
            how = " to 1 %" if met and lim.violation(v) > 0 else ""
            value = _exact(lim.value)
            out.append(f"{lim.metric} {v:.4g} {unit} " + (f"({op} {value} met{how})" if met
                                                            else f"misses {op} {value}"))
        return ", ".join(out)

    def group_line(self, g: int) -> str:
        """One line for group ``g`` of a schedule (or the point): the per value and wave as
        stated, the tuned values (bounds named), the objective, the limits, the stop."""
        self = self.grouped()
        head = ""
        if self.per is not None:
            key, vals = self.per
            from .config import key_info

            unit = key_info(key)["unit"]
            head = f"{key} = {vals[g]:g}{' ' + unit if unit else ''} ({self.wave_text(g)}): "
        lim = self.limits_text(g)
        # the stop reason is the returned point's: the best feasible point seen, or the
        # cube's best feasible cell, says so (and what the final iterate was)
        flag = "" if self.limits_met[g] else " [LIMIT NOT MET]"
        return (f"{head}{self.values_text(g)}: {self.objective_name} {self.objective[g]:.5g} W"
                + (f", {lim}" if lim else "") + f", {self.stop_reason[g]}{flag}")

    def lines(self) -> list[str]:
        """The summary line, and for a schedule one :meth:`group_line` per value (what
        ``gyrowave tune`` prints)."""
        self = self.grouped()
        out = [self.summary_line()]
        if self.per is not None:
            out += ["  " + self.group_line(g) for g in range(len(self.per[1]))]
        if self.step_note:
            out.append(self.step_note)
        return out

    def summary_line(self) -> str:
        self = self.grouped()
        keys = ", ".join(t.key for t in self.tuned)
        bad = [] if all(self.limits_met) else ["LIMITS NOT MET"]
        if not all(self.trustworthy):
            bad.append("UNTRUSTWORTHY")
        if self.outside_model is not None and np.any(self.outside_model):
            n = int(np.sum(self.outside_model))
            bad.append("OUTSIDE THE MODEL" + (f" ({n} of {len(self.outside_model)})"
                                              if self.per is not None else ""))
        flag = f" [{'; '.join(bad)}]" if bad else ""
        if self.per is None:
            # the absorption limit bounds the mean power, not the rms: the share is the mean's
            mean = (f"mean_power {self.mean_power[0]:.5g} W: "
                    if self.objective_name != "mean_power" else "")
            lim = self.limits_text(0)
            return (f"tuned {self.values_text(0)} at {self.wave_text(0)}: "
                    f"{self.objective_name} {self.objective[0]:.5g} W "
                    f"({mean}{self.mean_power[0] / self.power_bound[0]:.1%} of the absorption "
                    f"limit)" + (f", {lim}" if lim else "") + ", "
                    f"{self.stop_reason[0]} after {int(self.iterations[0])} iterations, "
                    f"{self.wall_time:.1f} s{flag}")
        kinds = [stop_kind(r) for r in self.stop_reason]
        reasons = {r: kinds.count(r) for r in dict.fromkeys(kinds)}
        missed = ""
        if not all(self.limits_met):
            key, vals = self.per
            missed = "; limits missed at " + ", ".join(
                f"{key} = {vals[g]:g} ({self.limits_text(g)})"
                for g in np.flatnonzero(~np.asarray(self.limits_met, bool)))
        return (f"schedule over {self.per[0]} ({len(self.per[1])} values), tuned {keys}: "
                f"{self.objective_name} {np.nanmin(self.objective):.4g} to "
                f"{np.nanmax(self.objective):.4g} W, "
                + ", ".join(f"{v} {r}" for r, v in reasons.items())
                + f", {self.wall_time:.1f} s{missed}{flag}")

    def to_hdf5(self, path: str | Path) -> None:
        """Write TUNE.h5 (:mod:`gyrowave.tuner_record`)."""
        from .tuner_record import write

        write(self, path)


# TuneResult's per-group fields besides values, limit_values, stop_reason and reason
_GROUPED = ("objective", "mean_power", "power_bound", "limits_met", "converged",
            "trustworthy", "iterations", "best_start", "cube_best", "from_cube", "best_seen",
            "outside_model")


def _split_overrides(overrides) -> tuple[list[str], dict[str, Any]]:
    if isinstance(overrides, Mapping):
        overrides = [f"{k}={v!r}" if isinstance(v, str) else f"{k}={v}"
                     for k, v in overrides.items()]
    plain, tune_set = [], {}
    for item in overrides or []:
        key, value = parse_set(item)
        if key.startswith("tune."):
            tune_set[key[5:]] = value
        else:
            plain.append(item)
    return plain, tune_set


def _power_scale(sp: SystemParams, table) -> np.ndarray:
    with jax.enable_x64(True):
        return np.asarray(_power_scale_batch(sp, table))


@eqx.filter_jit
def _power_scale_batch(sp: SystemParams, table):
    mp = jax.vmap(lambda p: resolve(p, table))(sp)
    return power_bound(mp)


@python_names  # a Python caller's error names tune=, limits=, per=, not the CLI's flags
def tune(config: Config | str | Path | None = None,
         overrides: Mapping[str, Any] | Sequence[str] | None = None, *,
         tune: Mapping[str, tuple[float, float]] | Sequence[str],
         source: str | Path | None = None, per: str | None = None,
         limits: Sequence[str | Limit] = (), objective: str = "mean_power",
         settings: TuneSettings | Mapping[str, Any] | None = None, table=None,
         progress=None) -> TuneResult:
    """Tune ``tune``'s keys within their bounds to maximise ``objective``.

    Parameters
    ----------
    config : a :class:`Config`, a TOML path (its ``[tune]`` section read as settings) or None.
    overrides : ``{"wave.omega": 4.76}`` or ``["wave.omega=4.76", "tune.iterations=80"]``.
    tune : ``{"pto.damping": (0.1, 10.0), ...}`` or ``["pto.damping=0.1:10", ...]``.
    source : a sweep cube (HDF5): its config is the base, its best distinct local maxima
        the starts (see :mod:`gyrowave.tuner_source`).
    per : a cube axis: one optimisation per value, all in one vmapped batch (a schedule).
    limits : ``["peak_power<=200", "precession_min>=0.6"]``: ``METRIC<=VALUE`` or
        ``METRIC>=VALUE`` on a window extremum (SI units): ``peak_power`` [W] (the
        generator's rating, ``<=``), ``pitch_amplitude`` [rad], ``precession_min`` and
        ``precession_max`` [rad], the gimbal's end stops about upright (pi/2):
        ``precession_min>=pi/2 - X`` below, ``precession_max<=pi/2 + X`` above. Met
        "to 1 %": of VALUE, or for the precession of its distance from pi/2.
    objective : ``"mean_power"`` (the window mean of P = B_g beta_dot^2, what a battery
        receives) or ``"rms_power"`` (sqrt of the window mean of P^2, the paper's "rms
        power"; sqrt(3/2) times the mean where beta_dot is a sinusoid, so the two share
        their optimum in linear theory and part where the precession is nonlinear) [W].
    settings : :class:`TuneSettings` or a mapping of its fields (over the ``[tune]`` section).
    progress : None (a bar of iterations in a notebook or on a terminal, none in a pipe:
        :mod:`gyrowave.progress`), True / False (always / never), or a callable called every
        iteration as ``progress(iteration, lanes_active, aux)``.

    Float64 throughout (enabled for the call). Raises :class:`ConfigError` on bad input.
    """
    from .compile_cache import enable_compile_cache
    from .edge import check_cells, choose_step
    from .hydro.table import load_table

    enable_compile_cache()  # as the CLI (gyrowave.compile_cache)
    t_start = time.perf_counter()
    plain, tune_set = _split_overrides(overrides)
    section: dict[str, Any] = {}
    if isinstance(config, Config):
        cfg = config.replace(**dict(parse_set(o) for o in plain))
        origin = "config"
    else:
        doc = read_toml(config) if config is not None else None
        if doc is not None:
            body = doc.get("tune", {})
            if not isinstance(body, dict):
                raise ConfigError(f"{config}: 'tune' must be a [tune] table")
            section.update(body)
        origin = str(config)
        cfg = None
        if source is None:
            cfg = load_config(config, plain, doc=doc)
    section.update(tune_set)
    if isinstance(settings, TuneSettings):
        checked = TuneSettings.from_mapping(section)  # validates the [tune] section
        ts = dataclasses.replace(settings, **{k: getattr(checked, k) for k in section})
    else:
        section.update(settings or {})
        ts = TuneSettings.from_mapping(section)
    if objective not in OBJECTIVES:
        raise ConfigError(f"--objective {objective!r}: accepted: {', '.join(OBJECTIVES)}")
    lims = tuple(lim if isinstance(lim, Limit) else parse_limit(lim) for lim in limits)
    metrics = [lim.metric for lim in lims]
    twice = sorted({m for m in metrics if metrics.count(m) > 1})
    if twice:  # its measured and smooth values are recorded once per metric
        raise ConfigError(f"--limit {twice[0]}: given {metrics.count(twice[0])} times; give "
                          "one limit per metric")

    if source is not None:
        from .tuner_source import plan_from_cube

        plan = plan_from_cube(source, config if not isinstance(config, Config) else None,
                              plain, tune, per, objective, ts, base=config
                              if isinstance(config, Config) else None, limits=lims)
        cfg, tuned, per_axis, starts, per_values = (plan.cfg, plan.tuned, plan.per,
                                                    plan.starts, plan.per_values)
        cube_best = plan.cube_best
        per_field = (CONFIG_FIELDS[RESOLVED_KEY.get(per_axis, per_axis)]
                     if per_axis is not None else None)
    else:
        if per is not None:
            raise ConfigError(f"--per {per}: needs --from CUBE.h5 (the axis comes from a cube)")
        tuned = parse_tune(tune, cfg)
        start = []
        for t in tuned:
            v = float(getattr(getattr(cfg, t.key.split(".")[0]), t.key.split(".")[1]))
            if not t.lo <= v <= t.hi:
                raise ConfigError(f"{t.key} = {v:g} (the start) lies outside --tune "
                                  f"{t.key}={t.lo:g}:{t.hi:g}; set a start inside with "
                                  f"--set {t.key}=VALUE")
            start.append(v)
        per_axis, per_values, cube_best, plan = None, None, None, None
        per_field = None
        starts = np.asarray(start, dtype=float)[None, None, :]  # (group, start, key)
    del origin

    table = load_table(cfg) if table is None else table
    solver_settings = edge.solver_settings(cfg)
    n_groups, n_starts, k = starts.shape
    base = system_params(cfg)
    # the configuration edge (gyrowave.edge: omega in the table, M, J > 0, the exprk4 step)
    # at every corner of the tuned box, for every per value
    corners = np.array(np.meshgrid(*[[t.lo, t.hi] for t in tuned], indexing="ij")
                       ).reshape(k, -1)
    from .solvers.batch import broadcast_params

    edge_values = {t.field: np.tile(corners[j], n_groups) for j, t in enumerate(tuned)}
    if per_axis is not None:
        edge_values[per_field] = np.repeat(plan.per_resolved, corners.shape[1])
    corner_cells = broadcast_params(base, edge_values)
    # automatic substeps (simulation.substeps = 0): those the box's fastest corner needs,
    # and no fewer than the cube was computed with (its cells are then the tuner's lanes)
    solver_settings, step_note = choose_step(
        corner_cells, table, solver_settings, cfg,
        at_least=plan.cube_substeps if plan is not None else 0)
    check_cells(corner_cells, table, solver_settings, cfg.simulation.coupling)

    lane_values = {t.field: starts[:, :, j].reshape(-1) for j, t in enumerate(tuned)}
    if per_axis is not None:
        lane_values[per_field] = np.repeat(plan.per_resolved, n_starts)
    sps = broadcast_params(base, lane_values)
    scale = _power_scale(sps, table)
    y0 = np.stack([t.to_internal(starts[:, :, j].reshape(-1)) for j, t in enumerate(tuned)],
                  axis=1)
    problem = Problem(tuned=tuned, settings=_unchecked(solver_settings), objective=objective,
                      limits=lims, smoothing=ts.smoothing)
    with jax.enable_x64(True):
        args = (jax.tree.map(jnp.asarray, sps), table, jnp.asarray(scale), None, None)
        from .progress import tuning_progress  # a bar of iterations (or the caller's hook)

        hook, close = tuning_progress(progress, (ts.limit_rounds if lims else 1)
                                      * ts.iterations, len(y0))
        try:
            run = _optimise(problem, y0, args, ts, hook)
        finally:
            close()
    result = _collect(run, problem, cfg, tuned, lims, objective, per_axis, per_values, starts,
                      ts, str(source) if source is not None else None,
                      time.perf_counter() - t_start)
    result.cube_best = cube_best
    result.step_note = step_note
    if plan is not None:
        _keep_best_cell(result, plan)
    return result if per_axis is not None else result._as_point()


def _unchecked(settings):
    """The tuner's lanes: the settings without the model's validity status (an iteration
    may pass outside the model on its way; the result is checked, ``outside_model``)."""
    return dataclasses.replace(settings, check_model=False)


def warm_up(config: Config | None, tune: Mapping[str, tuple[float, float]] | Sequence[str], *,
            lanes: int, objective: str = "mean_power") -> None:
    """Compile, ahead of :func:`tune`, the forward-mode evaluation that a tune of ``config``
    (no limits, default settings) over ``lanes`` lanes (per values x starts) calls: e.g.
    while the cube it will start from is being swept. One evaluation at the middle of the
    box; :func:`tune` then finds the program compiled (where its lanes give the same
    calls, :func:`evaluate`)."""
    from .hydro.table import load_table
    from .solvers.batch import broadcast_params

    cfg = config if isinstance(config, Config) else load_config(config)
    tuned = parse_tune(tune, cfg)
    problem = Problem(tuned=tuned, settings=_unchecked(edge.solver_settings(cfg)),
                      objective=objective, limits=(), smoothing=TuneSettings().smoothing)
    sps = broadcast_params(system_params(cfg), {}, n=lanes)
    with jax.enable_x64(True):  # as _optimise's first round passes them
        args = (jax.tree.map(jnp.asarray, sps), load_table(cfg), jnp.ones(lanes),
                jnp.asarray(np.zeros((lanes, 1))), jnp.asarray(MU_START))
        evaluate(problem, np.zeros((lanes, len(tuned))), args)


def _keep_best_cell(result: TuneResult, plan) -> None:
    """Where the cube's best feasible cell beats what the optimisation reached (a start on
    a bound sits START_MARGIN inside it; with limits, a result that misses one), the cell is
    the answer: it lies inside the bounds, meets the limits as the cube measured them, and
    its metrics are the lane's, as the cube and gyrowave simulate compute them. ``plan``:
    the :class:`gyrowave.tuner_source.Plan` of the run."""
    cube_best, best_cell = plan.cube_best, plan.best_cell
    feasible = np.isfinite(cube_best) & np.asarray(plan.best_feasible, bool)
    met = np.asarray(result.limits_met, bool)
    worse = feasible & (~met | ~(result.objective >= cube_best))
    result.from_cube = worse
    for g in np.flatnonzero(worse):
        for j, t in enumerate(result.tuned):
            result.values[t.key][g] = best_cell[g, j]
        result.objective[g] = cube_best[g]
        if result.outside_model is not None:  # a cube's best cell is a result (status ok)
            result.outside_model[g] = False
        result.configs[g] = result.configs[g].replace(
            **{t.key: float(best_cell[g, j]) for j, t in enumerate(result.tuned)})
        for m in result.limit_values:
            result.limit_values[m][g] = plan.best_limits[m][g]
        result.limits_met[g] = True
        result.best_seen[g] = -1
        # the reason is the returned cell's; the optimisation's own result in brackets
        result.stop_reason[g] = (f"{BEST_CELL} (the optimisation did not beat it: "
                                 f"{result.stop_reason[g]})")
    if worse.any():
        result.mean_power = np.where(worse, plan.best_mean_power, result.mean_power)


def _collect(run: _Run, problem, cfg, tuned, lims, objective, per_axis, per_values, starts,
             ts, source, wall) -> TuneResult:
    n_groups, n_starts, _ = starts.shape
    aux = run.aux
    obj = aux["objective"].reshape(n_groups, n_starts)
    met = np.ones(obj.shape, bool)
    for lim in lims:
        v = aux[f"limit_{lim.metric}"].reshape(n_groups, n_starts)
        met &= lim.met(v)  # "as gyrowave simulate measures it, to 1 %"
    stop = np.asarray(run.stop, dtype=object).reshape(n_groups, n_starts)
    trust = run.trustworthy.reshape(n_groups, n_starts)
    # the best start per group: ok first, then limits met, then inside the model, then
    # trustworthy, then power
    rank = np.where(np.isfinite(obj) & (stop != "failed"), obj, -np.inf)
    outside = aux["outside_model"].reshape(n_groups, n_starts) > 0
    key = rank + np.where(met, 0, -1e30) + np.where(outside, -1e25, 0) + np.where(trust, 0, -1e20)
    best = np.argmax(np.where(np.isfinite(key), key, -np.inf), axis=1)
    g = np.arange(n_groups)
    lane = g * n_starts + best
    values = {t.key: aux["x"][lane, j] for j, t in enumerate(tuned)}
    configs = []
    for i in range(n_groups):
        upd = {t.key: float(values[t.key][i]) for t in tuned}
        if per_axis is not None:
            upd[per_axis] = float(per_values[i])
        configs.append(cfg.replace(**upd))
    mean_power = aux["objective"][lane] if objective == "mean_power" else None
    if mean_power is None:  # rms objective: the mean power at the result, one plain solve
        mean_power = _mean_power_at(configs)
    history = {k: v.reshape(v.shape[0], n_groups, n_starts) for k, v in run.history.items()}
    stop_best = [str(s) for s in stop[g, best]]
    final = np.asarray(run.final_stop if run.final_stop is not None else run.stop,
                       dtype=object).reshape(n_groups, n_starts)[g, best]
    return TuneResult(
        tuned=tuned, objective_name=objective, limits=lims,
        per=None if per_axis is None else (per_axis, np.asarray(per_values)),
        values=values, objective=aux["objective"][lane], mean_power=np.asarray(mean_power),
        power_bound=aux["power_bound"][lane],
        limit_values={lim.metric: aux[f"limit_{lim.metric}"][lane] for lim in lims},
        limits_met=met[g, best], converged=np.array([s in ("converged", "bound")
                                                     for s in final]),
        stop_reason=stop_best, trustworthy=trust[g, best],
        reason=[run.reasons[i] for i in lane], iterations=run.iterations[lane],
        best_seen=run.best_seen[lane] if run.best_seen is not None else np.full(n_groups, -1),
        best_start=best, starts=starts, history=history, configs=configs, settings=ts,
        source=source, evaluations=run.evaluations, probes=run.probes, wall_time=wall,
        outside_model=outside[g, best])


def _mean_power_at(configs: list[Config]) -> np.ndarray:
    from .run import simulate

    return np.array([simulate(c).summary["mean_power"] for c in configs])
