"""The tuning problem as given: the tuned keys and their bounds, the limits, the settings.

Parsers of what a caller or the command line states (``--tune KEY=LOW:HIGH``, ``--limit
METRIC<=VALUE``, the ``[tune]`` section and ``tune.*`` overrides), each refusing bad input
with a :class:`ConfigError` naming the key, and the map of a tuned key between its physical
value [key units] and the optimiser's unconstrained coordinate u [-]
(:meth:`Tuned.to_physical`, :meth:`Tuned.to_internal`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from ..config import STATED, Config, ConfigError
from ..edge import CONFIG_FIELDS
from ..physics.model import WINDOW_EXTREMA

# a stated key (wave.period) -> the key the model reads (wave.omega)
RESOLVED_KEY = {stated: resolved for stated, (resolved, _, _) in STATED.items()}
# the gross PTO power, its rms, and with losses (docs/theory.md, "Losses and net power")
# the generator's electrical power and the net power (electrical less the spin motor's)
OBJECTIVES = ("mean_power", "rms_power", "electrical_power", "net_power")
LIMIT_METRICS = tuple(WINDOW_EXTREMA)  # peak_power, precession_min/max, pitch_amplitude
# A start value on a bound is moved this far inside it (in the [0, 1] coordinate of the
# bounds): the sigmoid map never reaches a bound. 1e-4 cost up to 2e-4 of a bound cell's
# power on the paper cube (spin at 40 000 rpm); 1e-6 keeps it within ~2e-6.
START_MARGIN = 1e-6
# Within this of a bound (same coordinate) a converged parameter is reported at the bound.
BOUND_MARGIN = 2e-3
# A limit is met where its relative violation, as gyrowave simulate measures the metric, is
# at most this ("to 1 %"): the result, the best feasible iterate and the cube's feasible
# cells are all judged by it.
LIMIT_MET = 0.01
# u of a key reported on a bound: sigmoid(+-1000) is exactly 1 or 0 in float64, so the key
# is exactly the bound (a start or an iterate only ever comes START_MARGIN near it)
ON_BOUND_U = 1000.0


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


def settings_from(section: Mapping[str, Any],
                  settings: TuneSettings | Mapping[str, Any] | None) -> TuneSettings:
    """The run's settings: ``section`` (the ``[tune]`` table and ``tune.*`` overrides)
    validated, over ``settings`` where it is a :class:`TuneSettings`, under it where it is a
    mapping of fields (raises :class:`ConfigError`)."""
    section = dict(section)
    if isinstance(settings, TuneSettings):
        checked = TuneSettings.from_mapping(section)  # validates the [tune] section
        return dataclasses.replace(settings, **{k: getattr(checked, k) for k in section})
    section.update(settings or {})
    return TuneSettings.from_mapping(section)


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
            return f"at its upper bound {exact_text(self.hi)}"
        if x == self.lo:
            return f"at its lower bound {exact_text(self.lo)}"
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


def exact_text(v: float) -> str:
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
        if all(text != exact_text(b) for b in bounds):
            return text
    return exact_text(x)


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
        return f"{self.metric}{'<=' if self.upper else '>='}{exact_text(self.value)}"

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


def parse_limits(limits: Sequence[str | Limit]) -> tuple[Limit, ...]:
    """Every limit parsed (:func:`parse_limit`), one per metric (raises :class:`ConfigError`)."""
    lims = tuple(lim if isinstance(lim, Limit) else parse_limit(lim) for lim in limits)
    metrics = [lim.metric for lim in lims]
    twice = sorted({m for m in metrics if metrics.count(m) > 1})
    if twice:  # its measured and smooth values are recorded once per metric
        raise ConfigError(f"--limit {twice[0]}: given {metrics.count(twice[0])} times; give "
                          "one limit per metric")
    return lims


def check_objective(objective: str) -> str:
    """``objective`` where it is one of :data:`OBJECTIVES` (raises :class:`ConfigError`)."""
    if objective not in OBJECTIVES:
        raise ConfigError(f"--objective {objective!r}: accepted: {', '.join(OBJECTIVES)}")
    return objective
