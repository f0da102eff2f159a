"""The device's ceiling: how much of the absorption limit the tuned gyroscope can take.

Linear theory (docs/theory.md section 5) lets a gyroscopic absorber take the single-mode
absorption limit |F5|^2 / (8 B55) at any frequency, by an impedance match of the spin and
the PTO (:func:`gyrowave.physics.analytic.impedance_match`). :func:`ceiling` measures what
the nonlinear model keeps of it: at every (frequency, wave amplitude) of a grid it tunes
B_g, the spin and the PTO restoring coefficient together (the tuner's lanes: every point
and start in one vmapped optimisation, :func:`gyrowave.tuning.optimise.optimise`), inside
the model's validity (the precession within ``gimbal_range`` of upright, below (0, pi);
the pitch below ``simulation.max_hull_angle``, both as the tuner's limits), and reports
per point the share of the limit, the tuned keys, and what saturates it
(:func:`saturation`): the spin bound, the gimbal's range, the hull angle, or where none is
active, the precession's own amplitude (sin beta falls away from 1).

Starts, per point: linear theory's best (B_g, spin) under the same range and hull limits
at a few PTO springs (:data:`START_SPRINGS`, a grid over the box, :func:`linear_ceiling`);
its best over all three keys is recorded as ``linear_share``, the ceiling linear theory
predicts with the constraints.

CEILING.h5 (h5py; ``xarray.open_dataset(path, engine="h5netcdf")`` opens it): dimension
scales ``wave.omega`` [rad/s] and ``wave.amplitude`` [m]; over them ``share`` [-],
``mean_power``, ``power_bound`` [W], the tuned keys (named by their config keys, units in
``units``), ``precession_excursion`` (the largest |beta - pi/2| of the window) [rad],
``pitch_amplitude`` [rad], ``linear_share`` [-], ``spin_at_bound`` (upper),
``damping_at_bound``, ``spring_at_bound`` (either bound), ``range_active``,
``hull_active``, ``trustworthy``, ``outside_model`` (0/1), ``saturated_by`` and
``stop_reason`` (text); attributes ``config`` (TOML), ``tuned`` (JSON bounds),
``gimbal_range`` [rad], ``max_hull_angle`` [deg], ``wall_time`` [s], ``gyrowave_version``,
``status`` ("complete", written last).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Config, ConfigError, assemble, config_from_toml

# Three frequencies of the paper's grid: its headline 4.76 rad/s, its highest 5.7 rad/s
# (the least precession at the match), and 4.0 rad/s below the tuned schedule's peak
DEFAULT_OMEGAS = (4.0, 4.76, 5.7)
# 0.1 mm to 0.15 m [m] (wave.amplitude < 0.1785 m at the default submergence): issue 19's
# 1 mm to 0.15 m, and below it where the precession at 4 rad/s is still small
DEFAULT_AMPLITUDES = (0.0001, 0.0003, 0.001, 0.002, 0.004, 0.007, 0.01, 0.02, 0.04, 0.07,
                      0.1, 0.15)
DEFAULT_BOUNDS = {"pto.damping": (1e-4, 10.0), "flywheel.spin_rpm": (1000.0, 40000.0),
                  "pto.restoring_coefficient": (0.0, 10.0)}
# the precession's largest excursion from upright [rad]: inside (0, pi), the model's
GIMBAL_RANGE = 1.5
# the pitch limit is this share of simulation.max_hull_angle (the tuner meets a limit to
# 1 %; a result must stay inside the model)
HULL_MARGIN = 0.99
# "reaches the limit": the linear regime (issue 19's proof)
LINEAR_SHARE = 0.98
# a constraint is active where its metric is within 2 % of its limit
ACTIVE = 0.98
SPIN, DAMPING, SPRING = "flywheel.spin_rpm", "pto.damping", "pto.restoring_coefficient"
RPM = 2.0 * math.pi / 60.0  # [rad/s per rpm]


@dataclasses.dataclass
class CeilingResult:
    """The ceiling over ``omegas`` [rad/s] x ``amplitudes`` [m]: ``data[name]`` arrays of
    shape (omegas, amplitudes) (module docstring), ``config`` the base config."""

    omegas: np.ndarray
    amplitudes: np.ndarray
    data: dict[str, np.ndarray]
    config: Config
    tuned: dict[str, tuple[float, float]]
    gimbal_range: float
    wall_time: float = 0.0

    def lines(self) -> list[str]:
        """One line per frequency: the share at each amplitude and what saturates it."""
        out = []
        for i, w in enumerate(self.omegas):
            cells = [f"{a * 1e3:g} mm {100 * self.data['share'][i, j]:.1f} %"
                     + ("" if self.data["saturated_by"][i, j] == "none" else
                        f" ({self.data['saturated_by'][i, j]})")
                     for j, a in enumerate(self.amplitudes)]
            out.append(f"omega {w:g} rad/s: " + ", ".join(cells))
        return out

    def to_hdf5(self, path: str | Path) -> None:
        write(self, path)


def saturation(share, spin, spin_hi, excursion, gimbal_range, pitch, hull_limit) -> str:
    """What holds one point below the limit, in words: '' terms joined by ', ' of 'spin
    bound' (the spin on its upper bound), 'gimbal range' (the precession's excursion
    within 2 % of ``gimbal_range``), 'hull angle' (the pitch within 2 % of
    ``hull_limit``); 'precession amplitude' where none is active but the share is below
    :data:`LINEAR_SHARE` (the precession's own nonlinearity); 'none' at or above it."""
    if share >= LINEAR_SHARE:
        return "none"
    active = [name for name, on in (("spin bound", spin >= spin_hi),
                                    ("gimbal range", excursion >= ACTIVE * gimbal_range),
                                    ("hull angle", pitch >= ACTIVE * hull_limit)) if on]
    return ", ".join(active) or "precession amplitude"


def _linear_case(cfg: Config, table, omega):
    """The linear absorber's coefficients at ``omega`` (arrays): M, C55, B55, F5 per metre
    of amplitude, J, I_yy (:func:`gyrowave.physics.analytic.gyro_linear_response`)."""
    a55, b55, f5, _ = (np.asarray(v, dtype=float) for v in table.at(np.asarray(omega), np))
    return dict(m=cfg.auv.pitch_inertia + a55, c55=cfg.auv.pitch_restoring, b55=b55,
                f5=f5, j=cfg.flywheel.transverse_inertia + cfg.pto.inertia)


def linear_ceiling(cfg: Config, table, omegas, amplitudes, bounds, gimbal_range: float,
                   hull_limit: float, springs=None, num: int = 48):
    """Linear theory's best point per (omega, amplitude) (1-D arrays of one length) under
    the precession and pitch limits, on a grid of ``num`` values of B_g (log-spaced) and of
    the spin inside ``bounds``, and of the spring: ``springs`` (points, n) [N m] per point,
    or ``num // 2`` values in its bounds. Returns (share [-], B_g [N m s], spin [rpm], K
    [N m]), each of the points' shape."""
    from ..physics.analytic import gyro_linear_response

    case = _linear_case(cfg, table, omegas)
    n = len(np.atleast_1d(omegas))
    if springs is None:
        springs = np.broadcast_to(np.linspace(*bounds[SPRING], num // 2), (n, num // 2))
    if cfg.pto.restoring_law == "none":
        springs = np.zeros((n, 1))
    nb = num * num
    bg, rpm = (x.ravel() for x in np.meshgrid(np.geomspace(*bounds[DAMPING], num),
                                               np.linspace(*bounds[SPIN], num), indexing="ij"))
    B = np.tile(bg, springs.shape[1])[None, :]
    S = np.tile(rpm, springs.shape[1])[None, :]
    K = np.repeat(springs, nb, axis=1)
    col = {name: np.asarray(v, dtype=float).reshape(-1, 1) for name, v in case.items()}
    amp = np.asarray(amplitudes, dtype=float).reshape(-1, 1)
    r = gyro_linear_response(np.reshape(omegas, (-1, 1)), col["m"], col["c55"], col["b55"],
                             amp * col["f5"], col["j"], K, cfg.flywheel.spin_inertia * S * RPM,
                             B)
    ok = (r["precession"] <= gimbal_range) & (r["pitch"] <= hull_limit)
    p = np.where(ok, r["power"], -np.inf)
    best = np.argmax(p, axis=1)
    rows = np.arange(len(best))
    return (p[rows, best] / r["limit"][:, 0], B[0, best], S[0, best], K[rows, best])


# the starts' PTO springs, as shares of omega^2 J (where a spin matches: below it; a spring
# keeps the gimbal centred on upright, which the gyroscopic stiffness alone does not)
START_SPRINGS = (0.0, 0.3, 0.6, 0.85)


def _starts(cfg: Config, table, omegas, amplitudes, tuned, gimbal_range, hull_limit):
    """(starts (points, len(START_SPRINGS), k) in --tune order, linear_share (points,)):
    per point linear theory's best (B_g, spin) under the limits at each of the springs
    START_SPRINGS x omega^2 J (inside the spring's bounds), and the best over a grid of
    all three keys (its share)."""
    b = {t.key: (t.lo, t.hi) for t in tuned}
    share = linear_ceiling(cfg, table, omegas, amplitudes, b, gimbal_range, hull_limit)[0]
    j = cfg.flywheel.transverse_inertia + cfg.pto.inertia
    starts = np.zeros((len(omegas), len(START_SPRINGS), len(tuned)))
    for i, f in enumerate(START_SPRINGS):
        k = np.clip(f * np.asarray(omegas) ** 2 * j, *b[SPRING])[:, None]
        _, lbg, lrpm, lk = linear_ceiling(cfg, table, omegas, amplitudes, b, gimbal_range,
                                          hull_limit, springs=k)
        lin = {DAMPING: lbg, SPIN: lrpm, SPRING: lk}
        for col, t in enumerate(tuned):
            starts[:, i, col] = np.clip(lin[t.key], t.lo, t.hi)
    return starts, share


def _check(cfg: Config, omegas, amplitudes, bounds, gimbal_range) -> None:
    """Refuse (ConfigError) what the ceiling cannot measure."""
    from ..sea import is_irregular

    if cfg.simulation.coupling != "conservative":
        raise ConfigError(f"simulation.coupling = {cfg.simulation.coupling!r}: the ceiling "
                          "is that of the energy-consistent equations; accepted: "
                          "'conservative' (the published reading creates energy and has none)")
    if is_irregular(cfg.wave):
        raise ConfigError(f"wave.spectrum = {cfg.wave.spectrum!r}: the absorption limit is "
                          "a regular wave's; accepted: 'regular'")
    if set(bounds) != {DAMPING, SPIN, SPRING}:
        raise ConfigError(f"tune = {sorted(bounds)}: the ceiling tunes exactly "
                          f"{DAMPING}, {SPIN} and {SPRING}")
    if not 0.0 < gimbal_range < math.pi / 2:
        raise ConfigError(f"gimbal_range = {gimbal_range!r}: the precession's excursion from "
                          "upright [rad]; accepted: 0 < gimbal_range < pi/2 (the model's "
                          "gimbal works in (0, pi))")
    if not len(omegas) or not len(amplitudes):
        raise ConfigError("omegas and amplitudes: give at least one of each")
    for a in amplitudes:
        cfg.replace(**{"wave.amplitude": float(a)})  # the key's own range check
    for w in omegas:
        cfg.replace(**{"wave.omega": float(w)})


def ceiling(config: Config | str | Path | None = None,
            overrides: Mapping[str, Any] | Sequence[str] | None = None, *,
            omegas: Sequence[float] = DEFAULT_OMEGAS,
            amplitudes: Sequence[float] = DEFAULT_AMPLITUDES,
            bounds: Mapping[str, tuple[float, float]] | None = None,
            gimbal_range: float = GIMBAL_RANGE, settings=None, table=None,
            progress=False) -> CeilingResult:
    """The share of the absorption limit the tuned device reaches at every ``omegas``
    [rad/s] x ``amplitudes`` [m] (module docstring). ``config``/``overrides`` as
    :func:`gyrowave.tune` (a ``[tune]`` section and ``tune.*`` give the settings);
    ``bounds``: the three tuned keys' (LOW, HIGH) (default :data:`DEFAULT_BOUNDS`);
    ``gimbal_range`` [rad]. Raises :class:`ConfigError` on bad input."""
    import jax
    import jax.numpy as jnp

    from ..compile_cache import enable_compile_cache
    from ..edge import CONFIG_FIELDS, check_cells, choose_step, solver_settings, system_params
    from ..hydro.table import for_radiation, load_table
    from ..progress import tuning_progress
    from ..solvers.batch import broadcast_params
    from ..tuning.lane import Problem, lane_pool, power_scale, unchecked
    from ..tuning.optimise import optimise
    from ..tuning.spec import parse_limits, parse_tune, settings_from

    enable_compile_cache()
    t0 = time.perf_counter()
    inputs = assemble(config, overrides, ("tune",))
    cfg = inputs.config
    ts = settings_from(inputs.section("tune"), settings)
    bounds = dict(DEFAULT_BOUNDS if bounds is None else bounds)
    omegas, amplitudes = (np.asarray(v, dtype=float) for v in (omegas, amplitudes))
    _check(cfg, omegas, amplitudes, bounds, gimbal_range)
    tuned = parse_tune(bounds, cfg)
    table = load_table(cfg) if table is None else for_radiation(table, cfg)
    hull = HULL_MARGIN * math.radians(cfg.simulation.max_hull_angle)
    lims = parse_limits([f"precession_max<={math.pi / 2 + gimbal_range!r}",
                         f"precession_min>={math.pi / 2 - gimbal_range!r}",
                         f"pitch_amplitude<={hull!r}"])
    w_pt, a_pt = (g.ravel() for g in np.meshgrid(omegas, amplitudes, indexing="ij"))
    starts, linear_share = _starts(cfg, table, w_pt, a_pt, tuned, gimbal_range, hull)
    n_pt, n_st, k = starts.shape
    wave = {CONFIG_FIELDS["wave.omega"]: w_pt, CONFIG_FIELDS["wave.amplitude"]: a_pt}
    base = system_params(cfg)
    corners = np.array(np.meshgrid(*[[t.lo, t.hi] for t in tuned], indexing="ij")).reshape(k, -1)
    edge_cells = broadcast_params(base, {
        **{f: np.repeat(v, corners.shape[1]) for f, v in wave.items()},
        **{t.field: np.tile(corners[j], n_pt) for j, t in enumerate(tuned)}})
    solver, _ = choose_step(edge_cells, table, solver_settings(cfg), cfg)
    check_cells(edge_cells, table, solver, cfg.simulation.coupling)
    sps = broadcast_params(base, {**{f: np.repeat(v, n_st) for f, v in wave.items()},
                                  **{t.field: starts[:, :, j].ravel()
                                     for j, t in enumerate(tuned)}})
    scale = power_scale(sps, table)
    y0 = np.stack([t.to_internal(starts[:, :, j].ravel()) for j, t in enumerate(tuned)], axis=1)
    problem = Problem(tuned=tuned, settings=unchecked(solver), objective="mean_power",
                      limits=lims, smoothing=ts.smoothing)
    with jax.enable_x64(True):
        args = (jax.tree.map(jnp.asarray, sps), table, jnp.asarray(scale), None, None)
        hook, close = tuning_progress(progress, ts.limit_rounds * ts.iterations, len(y0))
        try:
            with lane_pool(len(y0)) as pool:
                run = optimise(problem, y0, args, ts, hook, pool)
        finally:
            close()
    data = _tabulate(run, tuned, lims, (n_pt, n_st), linear_share, gimbal_range, hull)
    data = {name: v.reshape(len(omegas), len(amplitudes)) for name, v in data.items()}
    return CeilingResult(omegas=omegas, amplitudes=amplitudes, data=data, config=cfg,
                         tuned={t.key: (t.lo, t.hi) for t in tuned}, gimbal_range=gimbal_range,
                         wall_time=time.perf_counter() - t0)


def best_lanes(run, lims, shape) -> np.ndarray:
    """Per point (``shape`` = (points, starts)) the lane whose result is the ceiling there:
    the most power among the lanes whose trajectory is ok, inside the model and meeting
    every limit (as gyrowave simulate measures them, to 1 %); where none is, the most
    power. A rough gradient (``trustworthy`` False) does not rank: the power at the point
    is a plain solve's whatever the gradient's quality."""
    from ..solvers.status import STATUS_OK

    aux = run.aux
    obj = np.where(np.asarray(aux["status"]) == STATUS_OK, np.asarray(aux["objective"]), np.nan)
    good = np.isfinite(obj) & (np.asarray(aux["outside_model"]) == 0)
    for lim in lims:
        good &= lim.met(aux[f"limit_{lim.metric}"])
    key = np.where(np.isfinite(obj), obj, -np.inf) + np.where(good, 0.0, -1e30)
    best = np.argmax(key.reshape(shape), axis=1)
    return np.arange(shape[0]) * shape[1] + best


def _on_bound(t, x) -> np.ndarray:
    """Where the tuned values ``x`` of ``t`` lie on (within BOUND_MARGIN of) a bound."""
    from ..tuning.spec import BOUND_MARGIN

    u = t.unit_coordinate(x)
    return (u <= BOUND_MARGIN) | (u >= 1 - BOUND_MARGIN)


def _tabulate(run, tuned, lims, shape, linear_share, gimbal_range, hull) -> dict:
    """The per-point arrays of a ceiling (points,) from the tuner's run over its lanes."""
    lane = best_lanes(run, lims, shape)
    aux = run.aux
    x = np.asarray(aux["x"])[lane]
    lv = {m: np.asarray(aux[f"limit_{m}"])[lane]
          for m in ("precession_max", "precession_min", "pitch_amplitude")}
    mean, bound = np.asarray(aux["objective"])[lane], np.asarray(aux["power_bound"])[lane]
    share = mean / bound
    excursion = np.maximum(lv["precession_max"] - math.pi / 2, math.pi / 2 - lv["precession_min"])
    spin_hi = next(t.hi for t in tuned if t.key == SPIN)
    met = np.ones(len(lane), bool)
    for lim in lims:
        met &= lim.met(aux[f"limit_{lim.metric}"][lane])
    data = {"share": share, "mean_power": mean, "power_bound": bound,
            **{t.key: x[:, j] for j, t in enumerate(tuned)},
            "precession_excursion": excursion, "pitch_amplitude": lv["pitch_amplitude"],
            "linear_share": linear_share,
            "spin_at_bound": x[:, [t.key for t in tuned].index(SPIN)] >= spin_hi,
            **{f"{name}_at_bound": _on_bound(t, x[:, j]) for j, t in enumerate(tuned)
               for name in [{DAMPING: "damping", SPRING: "spring"}.get(t.key)] if name},
            "range_active": excursion >= ACTIVE * gimbal_range,
            "hull_active": lv["pitch_amplitude"] >= ACTIVE * hull,
            "trustworthy": np.asarray(run.trustworthy)[lane],
            "outside_model": np.asarray(aux["outside_model"])[lane] > 0,
            "limits_met": met}
    data["saturated_by"] = np.array([saturation(s, sp, spin_hi, e, gimbal_range, p, hull)
                                     for s, sp, e, p in zip(share, data[SPIN], excursion,
                                                            data["pitch_amplitude"])],
                                    dtype=object)
    data["stop_reason"] = np.array([str(run.stop[i]) for i in lane], dtype=object)
    data["start"] = lane % shape[1]
    return data


TEXT = ("saturated_by", "stop_reason")
FLAGS = ("spin_at_bound", "damping_at_bound", "spring_at_bound", "range_active",
         "hull_active", "trustworthy", "outside_model", "limits_met")
UNITS = {"share": "1", "mean_power": "W", "power_bound": "W", DAMPING: "N m s",
         SPIN: "rpm", SPRING: "N m", "precession_excursion": "rad", "pitch_amplitude": "rad",
         "linear_share": "1", "start": "1"}


def write(result: CeilingResult, path: str | Path) -> None:
    """CEILING.h5 of ``result`` (module docstring); ``status`` written last."""
    import h5py

    from .. import __version__

    with h5py.File(Path(path), "w") as f:
        f.attrs["status"] = "incomplete"
        scales = []
        for name, values, unit in (("wave.omega", result.omegas, "rad/s"),
                                   ("wave.amplitude", result.amplitudes, "m")):
            d = f.create_dataset(name, data=values)
            d.make_scale(name)
            d.attrs["units"] = unit
            scales.append(d)
        text = h5py.string_dtype()
        for name, v in result.data.items():
            if name in TEXT:
                d = f.create_dataset(name, data=v.astype(str).astype(object), dtype=text)
            else:
                d = f.create_dataset(name, data=v.astype(np.int8) if name in FLAGS else v)
                d.attrs["units"] = UNITS.get(name, "1")
            for axis, s in enumerate(scales):
                d.dims[axis].attach_scale(s)
        f.attrs.update(config=result.config.to_toml(), tuned=json.dumps(result.tuned),
                       gimbal_range=result.gimbal_range,
                       max_hull_angle=result.config.simulation.max_hull_angle,
                       wall_time=result.wall_time, gyrowave_version=__version__)
        f.attrs["status"] = "complete"


def read(path: str | Path) -> CeilingResult:
    """A CEILING.h5 written by :func:`write` (raises :class:`ConfigError` on another file)."""
    import h5py

    with h5py.File(Path(path), "r") as f:
        if f.attrs.get("status") != "complete" or "share" not in f:
            raise ConfigError(f"{path}: not a complete ceiling record (CEILING.h5 of "
                              "`gyrowave ceiling`)")
        data = {}
        for name in f:
            if name in ("wave.omega", "wave.amplitude"):
                continue
            v = f[name][()]
            data[name] = (np.vectorize(lambda s: s.decode() if isinstance(s, bytes) else s,
                                       otypes=[object])(v) if name in TEXT
                          else v.astype(bool) if name in FLAGS else v)
        return CeilingResult(omegas=f["wave.omega"][()], amplitudes=f["wave.amplitude"][()],
                             data=data, config=config_from_toml(f.attrs["config"]),
                             tuned={k: tuple(v) for k, v in json.loads(f.attrs["tuned"]).items()},
                             gimbal_range=float(f.attrs["gimbal_range"]),
                             wall_time=float(f.attrs["wall_time"]))
