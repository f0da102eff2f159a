"""What a tune run found: :class:`TuneResult`, per group (a point, or each ``per`` value)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..config import Config
from .spec import Limit, Tuned, TuneSettings, exact_text, value_text
from .stops import stop_kind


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
    # the wave.seed values the objective is the mean over (a cube's seed axis), or None
    seeds: np.ndarray | None = None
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
    # per group: its result's start or the result lies in a cell the chaos indicator marks
    # chaotic (simulation.lyapunov; gyrowave.tuning.chaos_check); None without the indicator
    chaotic: np.ndarray | None = None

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
            **{f: one(getattr(self, f)) for f in GROUPED})

    def as_point(self) -> TuneResult:
        """A point tune's result with its groups of one as scalars."""
        def first(v, kind):
            return None if v is None else kind(np.asarray(v).ravel()[0])
        kinds = {"limits_met": bool, "converged": bool, "trustworthy": bool,
                 "iterations": int, "best_start": int, "from_cube": bool, "best_seen": int,
                 "outside_model": bool, "chaotic": bool}
        return dataclasses.replace(
            self, values={k: first(v, float) for k, v in self.values.items()},
            limit_values={k: first(v, float) for k, v in self.limit_values.items()},
            stop_reason=str(self.stop_reason[0]), reason=str(self.reason[0]),
            **{f: first(getattr(self, f), kinds.get(f, float)) for f in GROUPED})

    def __repr__(self) -> str:
        return f"<TuneResult: {self.summary_line()}>"

    def _repr_html_(self) -> str:
        from ..report import summary

        return summary(self)._repr_html_()

    def wave_text(self, g: int = 0) -> str:
        """The wave of group ``g`` as it was stated, beside what the model reads:
        'omega 3.142 rad/s (T = 2 s), H = 0.3 m' or 'omega 4.76 rad/s, a = 0.1 m'; for a
        schedule the ``per`` key itself left out (its line starts with it)
        (:func:`gyrowave.config.wave_text`)."""
        from ..config import wave_text

        leave = ([self.per[0]] if self.per is not None else []) + (
            ["wave.seed"] if self.seeds is not None else [])
        text = wave_text(self.configs[g].wave, tuple(leave) or None)
        if self.seeds is not None:  # the objective: the mean over the cube's seeds
            text += (", " if text else "") + "mean over wave.seed " + ", ".join(
                f"{s:g}" for s in self.seeds)
        return text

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
        from ..solvers.solve import METRIC_UNITS

        out = []
        for lim in self.limits:
            v = float(self.limit_values[lim.metric][g])
            unit = METRIC_UNITS.get(lim.metric, "")
            op = "<=" if lim.upper else ">="
            met = bool(lim.met(v))
            how = " to 1 %" if met and lim.violation(v) > 0 else ""
            value = exact_text(lim.value)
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
            from ..config import key_info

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
        if self.chaotic is not None and np.any(self.chaotic):
            n = int(np.sum(self.chaotic))
            bad.append("CHAOTIC" + (f" ({n} of {len(self.chaotic)})"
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
        """Write TUNE.h5 (:mod:`gyrowave.tuning.record`)."""
        from .record import write

        write(self, path)


# TuneResult's per-group fields besides values, limit_values, stop_reason and reason
GROUPED = ("objective", "mean_power", "power_bound", "limits_met", "converged",
            "trustworthy", "iterations", "best_start", "cube_best", "from_cube", "best_seen",
            "outside_model", "chaotic")
