"""The configuration edge: one check that turns a config (and cells) into something safe to
integrate.

``gyrowave simulate`` (a one-cell plan, :func:`prepare`) and a sweep (:func:`check_cells`
per block of cells) call the same checks here, after :mod:`gyrowave.config` has validated
each key and the rules tying keys together:

* the wave frequency inside the hydrodynamic table (no extrapolation), named as it was given
  (``wave.omega`` in rad/s, or ``wave.period`` in s);
* M = I55 + A55(omega) > 0 [kg m^2] and J = I_zz + I_g > 0 [kg m^2] for every cell (a
  sweep can combine axis values that are each valid into a cell that is not: J = 0 when
  ``flywheel.transverse_inertia`` and ``pto.inertia`` both reach 0);
* for the fixed-step ``exprk4``, a step h = dt / substeps that resolves the faster of the
  wave and the coupled precession-pitch oscillation (omega h <= MAX_PHASE_PER_STEP), and for
  the published coupling h <= MAX_STEP_PUBLISHED (docs/theory.md section 7). With
  ``simulation.substeps = 0`` (automatic) :func:`choose_step` first picks the substeps that
  the fastest cell of the run, sweep or tuned box needs (never fewer than the config's
  default, at most :data:`MAX_AUTO_SUBSTEPS`) and says so in one line; an explicit value
  too small for a cell is refused.

A refusal is a :class:`~gyrowave.config.ConfigError` that names the key, the accepted
range and, for a cell of a sweep, the cell (its ``key = value`` pairs).

The derived quantities (M, J, h = I_yy psi_dot, B_g / J, the edge frequencies) are formed
once, in :func:`derived`, the numpy image of :func:`gyrowave.physics.model.resolve` (the same
coefficients the integrator sees; a test holds them equal); no other module re-derives them.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .config import Config, ConfigError, stated_value
from .hydro.table import HydroTable, load_table
from .physics.model import (
    CONFIG_FIELDS,
    COUPLING_SIGN,
    RPM_TO_RAD_S,
    SystemParams,
    check_structure,
    first_order_rate,
    precession_inertia,
    roll_frequencies,
    system_params,
)
from .solvers.expint import MAX_FIRST_ORDER_RATE_STEP, MAX_PHASE_PER_STEP, MAX_STEP_PUBLISHED
from .solvers.solve import MAX_PHASE_PER_STEP_ROLL, SolverSettings

# SystemParams field -> the config key it comes from (names cells in messages)
FIELD_KEYS = {field: key for key, field in CONFIG_FIELDS.items()}
# The most exprk4 substeps per output step that simulation.substeps = 0 (automatic) picks:
# h = dt / 64 (0.78 ms at dt = 0.05 s) resolves the coupled oscillation to 1 400 rad/s and
# the free-roll model's to 700 rad/s (the roll model at 100 000 rpm needs 62). The cost of
# a cell grows with the substeps (64 is 21 times the default 3); beyond it give
# simulation.substeps explicitly, or an adaptive simulation.solver.
MAX_AUTO_SUBSTEPS = 64


def derived(cells: SystemParams, table: HydroTable) -> dict[str, np.ndarray]:
    """The derived quantities of ``cells`` (numpy arrays, broadcast to the cells' shape).

    ``inertia``: M = I55 + A55(omega) [kg m^2] (NaN where omega is outside the table);
    ``gimbal_inertia``: J = I_g + I_zz (I_g - I_zz for the literal reading) [kg m^2];
    ``momentum``: h = I_yy psi_dot [N m s];
    ``damping_rate``: B_g / J [1/s] (inf where J = 0); ``wave``: |omega| [rad/s];
    ``coupled``: the precession-pitch oscillation sqrt((c + h^2/M) / J) [rad/s], the PTO
    spring c (0 for law 'none') and the gyroscopic stiffness h^2/M acting together on the
    gimbal (docs/theory.md section 7; 41 rad/s at 40 000 rpm).

    The numpy image of :func:`gyrowave.physics.model.resolve` (the coefficients the integrator
    sees; tests/test_edge.py holds the two equal), so that checking a block of cells
    compiles nothing: JAX's eager ops would compile per block shape (0.6 s measured).
    """
    f = {name: np.asarray(getattr(cells, name), dtype=float) for name in FIELD_KEYS}
    w = f["omega"]
    a55 = table.interp("added_mass", w, np)  # NaN outside the table, as in resolve
    m = f["pitch_inertia"] + a55
    j = np.asarray(precession_inertia(cells), dtype=float)
    h = f["spin_inertia"] * f["spin_rpm"] * float(RPM_TO_RAD_S)
    c = np.abs(f["restoring_coefficient"]) if cells.restoring_law != "none" else 0.0
    shape = np.broadcast_shapes(*(v.shape for v in f.values()))
    with np.errstate(divide="ignore", invalid="ignore"):
        out = {"inertia": m, "gimbal_inertia": j, "momentum": h,
               "damping_rate": f["pto_damping"] / j, "wave": np.abs(w),
               "coupled": np.sqrt((c + h**2 / m) / j)}
    return {k: np.broadcast_to(v, shape) for k, v in out.items()}


def describe_cell(cells: SystemParams, index: int, keys: tuple[str, ...] = ()) -> str:
    """``key = value`` pairs of the cell at flat ``index``: the fields that vary over
    ``cells`` and the config ``keys`` named; '' for one cell with nothing to add. The wave
    is also given as it may have been stated (a ``wave.period`` or ``wave.height`` axis
    sweeps ``wave.omega`` or ``wave.amplitude``): ``wave.omega = 5.236 (wave.period =
    1.2)``."""
    shown = []
    for field, key in FIELD_KEYS.items():
        v = np.asarray(getattr(cells, field))
        varies = v.size > 1 and not np.all(v == v.flat[0])
        if varies or key in keys:
            x = float(np.broadcast_to(v, _shape(cells)).flat[index])
            stated = stated_value(key, x)
            shown.append(f"{key} = {x:g}" + (f" ({stated[0]} = {stated[1]:g})" if stated
                                             else ""))
    return ", ".join(shown)


def _shape(cells: SystemParams) -> tuple[int, ...]:
    return np.broadcast_shapes(*(np.shape(getattr(cells, f)) for f in FIELD_KEYS))


def _refuse(cells: SystemParams, bad: np.ndarray, keys: tuple[str, ...], message) -> None:
    """Raise for the first cell where ``bad``; ``message(i)`` says what is wrong there."""
    if not np.any(bad):
        return
    i = int(np.flatnonzero(np.ravel(bad))[0])
    n = int(np.sum(bad))
    if int(np.prod(_shape(cells), dtype=object)) > 1:
        more = f" ({n - 1} more cell{'s' if n > 2 else ''} likewise)" if n > 1 else ""
        raise ConfigError(f"cell ({describe_cell(cells, i, keys)}){more}: {message(i)}")
    raise ConfigError(message(i))


def check_resolution(frequencies: dict, dt: float, substeps: int, coupling: str, *,
                     cells: SystemParams | None = None) -> None:
    """Refuse an exprk4 step outside the validated range (raises ConfigError).

    ``frequencies``: the ``wave`` and ``coupled`` arrays of :func:`derived` [rad/s]. The
    fixed step h = dt / substeps [s] must keep omega h <= MAX_PHASE_PER_STEP for both, and
    for ``coupling = 'published'`` h <= MAX_STEP_PUBLISHED. ``coupling`` has no default: a
    caller that forgot it would silently skip the published cap. ``cells``, when given,
    names the worst cell in the message.
    """
    if coupling not in COUPLING_SIGN:
        raise ConfigError(f"simulation.coupling = {coupling!r}: accepted: "
                          + ", ".join(repr(c) for c in COUPLING_SIGN))
    h = dt / substeps
    if coupling == "published" and h > MAX_STEP_PUBLISHED * (1 + 1e-12):
        raise ConfigError(
            f"simulation.substeps = {substeps}: with simulation.coupling = 'published' the "
            f"exprk4 step dt / substeps = {h:.3g} s exceeds the validated "
            f"{MAX_STEP_PUBLISHED:.3g} s; set simulation.substeps >= "
            f"{math.ceil(dt / MAX_STEP_PUBLISHED - 1e-9)} (0 chooses it), or "
            f"simulation.solver = 'tsit5' (adaptive)")
    worst = {k: np.asarray(frequencies[k], dtype=float) for k in ("wave", "coupled")}
    name, freq = max(((k, float(np.max(v))) for k, v in worst.items()), key=lambda kv: kv[1])
    if freq * h > MAX_PHASE_PER_STEP:
        where = ""
        if cells is not None and int(np.prod(_shape(cells), dtype=object)) > 1:
            i = int(np.argmax(np.broadcast_to(worst[name], _shape(cells))))
            where = f" at cell ({describe_cell(cells, i)})"
        label = {"coupled": "coupled precession-pitch"}.get(name, name)
        need = math.ceil(freq * dt / MAX_PHASE_PER_STEP)
        raise ConfigError(
            f"simulation.substeps = {substeps}: the {label} frequency reaches {freq:.3g} "
            f"rad/s{where}, and the exprk4 step dt / substeps = {h:.3g} s resolves up to "
            f"{MAX_PHASE_PER_STEP / h:.3g} rad/s (validated range); set simulation.substeps "
            f">= {need} (0 chooses it), or simulation.solver = 'tsit5' (adaptive)")


def check_cells(cells: SystemParams, table: HydroTable, settings: SolverSettings,
                coupling: str) -> dict[str, np.ndarray]:
    """The configuration edge for one run or a block of a sweep's cells (raises
    ConfigError naming the first bad cell): omega inside the table, M > 0, J > 0, and for
    exprk4 a step inside the validated range. Returns the cells' :func:`derived`
    quantities (``wave`` and ``coupled`` among them)."""
    d = derived(cells, table)
    shape = d["wave"].shape
    omega = np.broadcast_to(np.asarray(cells.omega, dtype=float), shape)
    lo, hi = table.omega_range
    _refuse(cells, ~((omega >= lo) & (omega <= hi)), ("wave.omega",), lambda i: (
        f"wave.omega = {omega.flat[i]:g} rad/s is outside the hydrodynamic table "
        f"({table.source}); accepted: {lo:g} to {hi:g} rad/s (no extrapolation)"))
    i55 = np.broadcast_to(np.asarray(cells.pitch_inertia, dtype=float), shape)
    m = d["inertia"]
    _refuse(cells, ~(m > 0), ("auv.pitch_inertia", "wave.omega"), lambda i: (
        f"auv.pitch_inertia = {i55.flat[i]:g} kg m^2 plus the added mass A55 = "
        f"{m.flat[i] - i55.flat[i]:g} kg m^2 must be > 0"))
    check_structure(cells)  # the literal reading's J = I_g - I_zz rules (and B_g > 0)
    izz = np.broadcast_to(np.asarray(cells.transverse_inertia, dtype=float), shape)
    ig = np.broadcast_to(np.asarray(cells.pto_inertia, dtype=float), shape)
    literal = bool(np.all(np.asarray(cells.transverse_sign) < 0))
    if not cells.first_order:
        _refuse(cells, ~(d["gimbal_inertia"] > 0),
                ("flywheel.transverse_inertia", "pto.inertia"),
                lambda i: (f"pto.inertia - flywheel.transverse_inertia = {ig.flat[i]:g} - "
                           f"{izz.flat[i]:g} kg m^2 must be > 0 (simulation.coupling = "
                           "'literal', second order)" if literal else
                           f"flywheel.transverse_inertia + pto.inertia = {izz.flat[i]:g} + "
                           f"{ig.flat[i]:g} kg m^2 must be > 0 (the precession axis needs "
                           "inertia)"))
    if settings.start == "steady":
        check_steady_start(cells, table, d)
    if settings.fixed_step:
        if cells.first_order:  # no precession oscillation: the explicit rate sets the step
            check_first_order(first_order_rate(cells, table), settings.dt, settings.substeps)
            freqs = dict(d, coupled=np.zeros_like(d["coupled"]))
        else:
            freqs = d
        check_resolution(freqs, settings.dt, settings.substeps, coupling, cells=cells)
        if cells.roll:
            check_roll(roll_frequencies(cells, table), settings.dt, settings.substeps)
    return d


def check_steady_start(cells: SystemParams, table: HydroTable, d: dict) -> None:
    """Refuse ``simulation.start = 'steady'`` where the linear steady state of pitch and
    precession (:func:`gyrowave.physics.model.linear_steady_amplitudes`) does not exist: the 2x2
    system is singular (undamped, at a resonance of the coupled pair). ``d``: the cells'
    :func:`derived` quantities."""
    f = {name: np.broadcast_to(np.asarray(getattr(cells, name), dtype=float),
                               d["inertia"].shape) for name in FIELD_KEYS}
    w = f["omega"]
    b55 = np.interp(w, np.asarray(table.omega), np.asarray(table.radiation_damping))
    c = f["restoring_coefficient"] if cells.restoring_law != "none" else 0.0
    a11 = f["pitch_restoring"] - w**2 * d["inertia"] + 1j * w * b55
    a22 = c - w**2 * d["gimbal_inertia"] + 1j * w * f["pto_damping"]
    sign = np.asarray(cells.coupling_sign, dtype=float)
    det = a11 * a22 + sign * w**2 * d["momentum"] ** 2
    scale = np.abs(a11 * a22) + w**2 * d["momentum"] ** 2
    _refuse(cells, ~(np.abs(det) > 1e-12 * scale), ("simulation.start", "wave.omega"),
            lambda i: ("simulation.start = 'steady': the linearised pitch-precession system "
                       "has no steady state at this wave frequency (undamped resonance: its "
                       "2x2 determinant vanishes); accepted here: simulation.start = 'rest', "
                       "or pto.damping > 0"))


def needed_substeps(cells: SystemParams, table: HydroTable, dt: float,
                    coupling: str) -> tuple[int, str, int]:
    """The fewest exprk4 substeps per output step ``dt`` [s] that pass every step check of
    :func:`check_cells` for all of ``cells``: (substeps, what sets them, the flat index of
    the cell that does). The checks: omega h <= MAX_PHASE_PER_STEP for the wave and the
    coupled oscillation (the first-order literal form: its rate, h lambda <=
    MAX_FIRST_ORDER_RATE_STEP), omega h <= MAX_PHASE_PER_STEP_ROLL for the free-roll
    model, and h <= MAX_STEP_PUBLISHED for the published coupling."""
    d = derived(cells, table)
    shape = d["wave"].shape
    need = [(1, "", 0)]

    def add(values, limit: float, what: str) -> None:
        v = np.broadcast_to(np.asarray(values, dtype=float), shape)
        # a cell with no finite frequency (J = 0, omega outside the table) sets nothing:
        # check_cells refuses it with its own message
        v = np.where(np.isfinite(v), v, 0.0)
        i = int(np.argmax(v)) if v.size else 0
        fastest = float(v.flat[i]) if v.size else 0.0
        need.append((max(1, math.ceil(fastest * dt / limit)),
                     f"{what} {fastest:.3g} {'1/s' if 'rate' in what else 'rad/s'}", i))

    if coupling == "published":
        need.append((math.ceil(dt / MAX_STEP_PUBLISHED - 1e-9),
                     f"the published coupling's step {MAX_STEP_PUBLISHED:.3g} s", 0))
    add(d["wave"], MAX_PHASE_PER_STEP, "the wave")
    if cells.first_order:
        add(first_order_rate(cells, table), MAX_FIRST_ORDER_RATE_STEP,
            "the first-order precession rate")
    else:
        add(d["coupled"], MAX_PHASE_PER_STEP, "the coupled precession-pitch oscillation")
    if cells.roll:
        f = roll_frequencies(cells, table)
        add(np.maximum(*np.broadcast_arrays(*(np.asarray(v, dtype=float)
                                             for v in f.values()))),
            MAX_PHASE_PER_STEP_ROLL, "the roll-precession oscillation")
    return max(need, key=lambda n: n[0])


def choose_step(cells: SystemParams, table: HydroTable, settings: SolverSettings,
                cfg: Config, at_least: int = 0) -> tuple[SolverSettings, str]:
    """The solver settings for ``cells`` (a run, a sweep's cells or the corners of a tuned
    box), and a one-line note of what automatic substeps picked ('' when nothing to say).

    With ``simulation.substeps = 0`` (automatic) and exprk4: the substeps the fastest cell
    needs (:func:`needed_substeps`), never fewer than ``settings.substeps`` (the config's
    default, :meth:`SolverSettings.from_config`) nor ``at_least``, at most
    :data:`MAX_AUTO_SUBSTEPS` (beyond it a ConfigError says what to set). An explicit
    ``simulation.substeps``, or an adaptive solver, is returned unchanged: :func:`check_cells`
    refuses a step too coarse for a cell."""
    if cfg.simulation.substeps or not settings.fixed_step:
        return settings, ""
    need, what, i = needed_substeps(cells, table, settings.dt, cfg.simulation.coupling)
    n_cells = int(np.prod(_shape(cells), dtype=object))
    where = describe_cell(cells, i) if n_cells > 1 else ""
    where = f" at ({where})" if where else ""
    if need > MAX_AUTO_SUBSTEPS:
        raise ConfigError(
            f"simulation.substeps = 0 (automatic): {what}{where} needs {need} exprk4 "
            f"substeps per output step, more than the automatic cap {MAX_AUTO_SUBSTEPS}; "
            f"set simulation.substeps >= {need} explicitly, or simulation.solver = 'tsit5' "
            "(adaptive)")
    chosen = max(need, settings.substeps, at_least)
    if chosen == settings.substeps:
        return settings, ""
    why = (f"for {what}{where}" if chosen == need else "as the cube it starts from was computed")
    note = (f"simulation.substeps = 0 (automatic): {chosen} exprk4 substeps per output step "
            f"(h = {settings.dt / chosen * 1e3:.3g} ms) {why}; default "
            f"{settings.substeps}, cap {MAX_AUTO_SUBSTEPS}")
    return dataclasses.replace(settings, substeps=chosen), note


def check_first_order(rates, dt: float, substeps: int) -> None:
    """Refuse a step outside the validated range of the first-order literal form (raises
    ConfigError). ``rates``: :func:`gyrowave.physics.model.first_order_rate` of the cells [1/s]."""
    h = dt / substeps
    rate = float(np.max(rates)) if np.size(rates) else 0.0
    if rate * h > MAX_FIRST_ORDER_RATE_STEP:
        need = math.ceil(rate * dt / MAX_FIRST_ORDER_RATE_STEP)
        raise ConfigError(
            f"simulation.substeps = {substeps}: with simulation.coupling = 'literal' the "
            f"first-order precession has the rate (c + h^2/M)/B_g = {rate:.3g} 1/s, and the "
            f"exprk4 step dt / substeps = {h:.3g} s is validated up to "
            f"{MAX_FIRST_ORDER_RATE_STEP / h:.3g} 1/s; set simulation.substeps >= {need}, "
            "raise pto.damping, or simulation.solver = 'tsit5' (adaptive)")


def check_roll(frequencies: dict, dt: float, substeps: int) -> None:
    """Refuse an exprk4 step that does not resolve the free-roll model (raises ConfigError):
    the faster of its ``roll`` and ``roll_coupled`` frequencies
    (:func:`gyrowave.physics.model.roll_frequencies`) [rad/s] must keep omega h <=
    MAX_PHASE_PER_STEP_ROLL."""
    h = dt / substeps
    freq = float(max(np.max(v) for v in frequencies.values()))
    if freq * h > MAX_PHASE_PER_STEP_ROLL:
        need = math.ceil(freq * dt / MAX_PHASE_PER_STEP_ROLL - 1e-9)
        raise ConfigError(
            f"simulation.substeps = {substeps}: with auv.roll = true the roll-precession "
            f"oscillation reaches {freq:.3g} rad/s, and the exprk4 step dt / substeps = "
            f"{h:.3g} s resolves up to {MAX_PHASE_PER_STEP_ROLL / h:.3g} rad/s (validated "
            f"range); set simulation.substeps >= {need} (0 chooses it), "
            "or simulation.solver = 'tsit5' (adaptive)")


@dataclasses.dataclass(frozen=True)
class Prepared:
    """A config made safe to integrate: its table, solver settings, parameters (one cell)
    and their :func:`derived` quantities."""

    config: Config
    table: HydroTable
    settings: SolverSettings
    params: SystemParams
    derived: dict
    step_note: str = ""  # what automatic substeps picked, when more than the default


def check_wave(cfg: Config, table: HydroTable, axes: dict | None = None) -> None:
    """Refuse a wave frequency outside the table (raises ConfigError), named as it was
    given: the extremes of a swept ``wave.omega`` [rad/s] or ``wave.period`` [s] axis
    (``axes``: key -> values), else the config's ``wave.period`` [s] when stated, else its
    ``wave.omega`` [rad/s]."""
    axes = axes or {}
    for key, check in (("wave.omega", table.check_omega), ("wave.period", table.check_period)):
        if key in axes:
            values = np.asarray(axes[key], dtype=float)
            for v in (values.min(), values.max()):
                check(float(v), key=f'sweep.axes."{key}"')
            return
    if cfg.wave.period is not None:
        table.check_period(cfg.wave.period)
    else:
        table.check_omega(cfg.wave.omega)


def prepare(cfg: Config, table: HydroTable | None = None) -> Prepared:
    """The one-cell plan of ``cfg`` (``gyrowave simulate``): load ``hydro.source`` unless
    ``table`` is given, and apply every check of this module (raises ConfigError)."""
    table = load_table(cfg) if table is None else table
    check_wave(cfg, table)
    params = system_params(cfg)
    settings, note = choose_step(params, table, SolverSettings.from_config(cfg), cfg)
    return Prepared(cfg, table, settings, params,
                    check_cells(params, table, settings, cfg.simulation.coupling), note)
