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
* for the fixed-step ``exprk4``, a step h = dt / substeps inside the step policy's validated
  range (:func:`gyrowave.solvers.resolution.check_step`: the wave, the coupled
  precession-pitch oscillation or the first-order rate, the free-roll model, the published
  coupling's cap; docs/theory.md section 7). With ``simulation.substeps = 0`` (automatic)
  :func:`choose_step` first picks the substeps that the fastest cell of the run, sweep or
  tuned box needs (never fewer than the config's default, at most
  :data:`gyrowave.solvers.resolution.MAX_AUTO_SUBSTEPS`) and says so in one line; an
  explicit value too small for a cell is refused.

A refusal is a :class:`~gyrowave.config.ConfigError` that names the key, the accepted
range and, for a cell of a sweep, the cell (its ``key = value`` pairs).

The derived quantities (M, J, h = I_yy psi_dot, B_g / J, the edge frequencies) are those
of :func:`gyrowave.physics.model.resolve` itself, run over numpy (:func:`derived`: the same
code, the same coefficients the integrator sees, nothing compiled), and the functions of
:mod:`gyrowave.physics.derived`. The step limits, the automatic choice and the step checks
are the step policy's (:mod:`gyrowave.solvers.resolution`); this module gives it the cells'
frequencies and names the cells. The config's keys meet the physics here: the key of each
:class:`~gyrowave.physics.model.SystemParams` field (:data:`CONFIG_FIELDS`),
:func:`system_params`, and the structure rules (:func:`check_structure`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from . import sea
from .config import Config, ConfigError, stated_value
from .hydro.table import HydroTable, for_radiation, load_table
from .physics import derived as quantities
from .physics.model import (
    COUPLING_SIGN,
    TRANSVERSE_SIGN,
    ModelParams,
    SystemParams,
    resolve,
)
from .physics.steady import steady_radiation
from .solvers import resolution
from .solvers.solve import SolverSettings

# config key -> SystemParams field: the keys a sweep may vary without touching the table.
CONFIG_FIELDS = {
    "auv.pitch_inertia": "pitch_inertia",
    "auv.pitch_restoring": "pitch_restoring",
    "flywheel.spin_rpm": "spin_rpm",
    "flywheel.spin_inertia": "spin_inertia",
    "flywheel.transverse_inertia": "transverse_inertia",
    "pto.damping": "pto_damping",
    "pto.inertia": "pto_inertia",
    "pto.restoring_coefficient": "restoring_coefficient",
    "wave.omega": "omega",
    "wave.amplitude": "amplitude",
    "simulation.ramp": "ramp",
    "auv.roll_inertia": "roll_inertia",
    "auv.roll_restoring": "roll_restoring",
    "auv.roll_damping_ratio": "roll_damping_ratio",
    # losses (docs/theory.md, "Losses and net power")
    "pto.friction_viscous": "friction_viscous",
    "pto.friction_coulomb": "friction_coulomb",
    "pto.friction_width": "friction_width",
    "pto.efficiency": "pto_efficiency",
    "pto.gear_ratio": "gear_ratio",
    "pto.torque_constant": "torque_constant",
    "pto.winding_resistance": "winding_resistance",
    "flywheel.bearing_torque": "bearing_torque",
    "flywheel.bearing_viscous": "bearing_viscous",
    "flywheel.windage": "windage",
    "flywheel.motor_efficiency": "motor_efficiency",
    # an irregular sea (wave.spectrum not 'regular'; docs/theory.md section 11)
    "wave.significant_height": "significant_height",
    "wave.peak_period": "peak_period",
    "wave.energy_period": "energy_period",
    "wave.gamma": "gamma",
    "wave.seed": "seed",
}
# the sea's keys of CONFIG_FIELDS: read only for an irregular sea
SEA_FIELDS = ("wave.significant_height", "wave.peak_period", "wave.energy_period",
              "wave.gamma", "wave.seed")


def system_params(cfg, axes: tuple[str, ...] = ()) -> SystemParams:
    """The :class:`SystemParams` of a :class:`gyrowave.config.Config`, its structure
    checked by :func:`check_structure` (raises :class:`ConfigError`); ``axes``: the keys a
    sweep varies (a ``wave.energy_period`` axis makes the sea read Te, :func:`sea_structure`)."""
    values = {}
    for dotted, name in CONFIG_FIELDS.items():
        section, key = dotted.split(".")
        v = getattr(getattr(cfg, section), key)
        if v is not None:  # a sea key not given keeps its field's default
            values[name] = float(v)
    coupling = cfg.simulation.coupling
    if cfg.auv.roll and coupling != "conservative":
        raise ConfigError(f"auv.roll = true needs simulation.coupling = 'conservative' (got "
                          f"{coupling!r}): only the energy-consistent reading has a roll "
                          "coupling")
    sp = SystemParams(**values, coupling_sign=COUPLING_SIGN[coupling],
                      transverse_sign=TRANSVERSE_SIGN[coupling],
                      restoring_law=cfg.pto.restoring_law,
                      first_order=bool(coupling == "literal" and
                                       values["pto_inertia"] == values["transverse_inertia"]),
                      roll=bool(cfg.auv.roll), radiation=cfg.simulation.radiation,
                      friction=has_friction(cfg),
                      reactive_loss=bool(cfg.flywheel.motor_efficiency < 1.0),
                      **sea_structure(cfg, tuple(axes)))
    check_structure(sp)
    return sp


FRICTION_KEYS = ("pto.friction_viscous", "pto.friction_coulomb")


def has_friction(cfg) -> bool:
    """True when the config has gimbal friction (``pto.friction_viscous`` or
    ``pto.friction_coulomb`` > 0): the model then carries the friction work slot (static
    structure). A sweep's axes: :func:`with_friction`."""
    return any(float(getattr(cfg.pto, k.split(".")[1])) > 0 for k in FRICTION_KEYS)


def with_friction(base: SystemParams, axes: dict) -> SystemParams:
    """``base`` with the static loss structure on where a sweep axis (config key -> values)
    asks for it: ``friction`` where it gives a friction key a value > 0 (a cell at 0 then
    integrates zero friction), ``reactive_loss`` where ``flywheel.motor_efficiency`` < 1."""
    if not base.friction and any(k in axes and np.any(np.asarray(axes[k], float) > 0)
                                 for k in FRICTION_KEYS):
        base = dataclasses.replace(base, friction=True)
    eta = axes.get("flywheel.motor_efficiency")
    if not base.reactive_loss and eta is not None and np.any(np.asarray(eta, float) < 1):
        base = dataclasses.replace(base, reactive_loss=True)
    return base


def sea_structure(cfg: Config, axes: tuple[str, ...] = ()) -> dict:
    """The :class:`SystemParams` static fields (and the clearance) of ``cfg``'s sea: {} for
    a regular wave; else ``sea`` (the spectrum), ``sea_grid`` (T_r [s], k_first, k_last:
    :func:`gyrowave.sea.repeat_period`), ``sea_period`` ('peak' or 'energy': which of Tp,
    Te is stated, or swept in ``axes``), ``sea_density`` (S at the components [m^2 s/rad],
    for the file spectrum) and ``sea_clearance`` = hydro.submergence - auv.diameter / 2
    [m]. The file spectrum's Hm0 target (4 sqrt(m0) of its rows, trapezoidal) goes to
    ``significant_height``. Raises ConfigError (the file's, the grid's)."""
    w = cfg.wave
    if not sea.is_irregular(w):
        return {}
    from .waves import records  # JAX; only for an irregular sea

    t_r = sea.repeat_period(w.components, w.omega_min, w.omega_max, cfg.simulation.dt)
    grid = records.frequency_grid(w.omega_min, w.omega_max, repeat_period=t_r)
    energy = "wave.energy_period" in axes or (w.energy_period is not None
                                              and "wave.peak_period" not in axes)
    out = dict(sea=w.spectrum, sea_grid=(grid.repeat_period, grid.k_first, grid.k_last),
               sea_period="energy" if energy else "peak",
               sea_clearance=hull_clearance(cfg))
    if w.spectrum == "file" and sea.file_kind(w.spectrum_file) == "elevation":
        out.update(elevation_structure(cfg))
    elif w.spectrum == "file":
        w_file, s_file = records.read_spectrum_csv(w.spectrum_file)
        s = records.file_spectrum(w_file, s_file, grid.omega, source=str(w.spectrum_file))
        out["sea_density"] = tuple(float(x) for x in np.asarray(s))
        out["significant_height"] = 4 * float(np.sqrt(np.trapezoid(s_file, w_file)))
    return out


def elevation_structure(cfg: Config) -> dict:
    """:func:`sea_structure`'s fields of a measured elevation (wave.spectrum_file of header
    't [s],eta [m]', :mod:`gyrowave.waves.elevation`): the grid of the file's length, the
    densities S_k = a_k^2 / (2 d_omega) and the phases of its FFT's components in
    wave.omega_min..wave.omega_max, and its 4 sqrt(m0) as the Hm0 target. ConfigError where
    the run cannot hold simulation.average_from plus one repeat period."""
    from .waves import elevation  # JAX; only for an irregular sea

    w, s = cfg.wave, cfg.simulation
    t, eta = elevation.read_elevation_csv(w.spectrum_file)
    rec = elevation.elevation_record(t, eta, w.omega_min, w.omega_max, s.dt,
                                     source=str(w.spectrum_file))
    t_r = rec.grid.repeat_period
    if sea.window_periods(t_r, s.duration, s.average_from) < 1:
        raise ConfigError(f"simulation.duration = {s.duration:g} s cannot hold the statistics "
                          f"window of one repeat period T_r = {t_r:g} s (the length of "
                          f"{w.spectrum_file}) after simulation.average_from = "
                          f"{s.average_from:g} s; accepted: simulation.duration >= "
                          f"{s.average_from + t_r:g} s, or a shorter record")
    return dict(sea_grid=(t_r, rec.grid.k_first, rec.grid.k_last),
                sea_density=tuple(float(x) for x in rec.density),
                sea_phases=tuple(float(x) for x in rec.phase),
                significant_height=rec.file_significant_height)


def check_structure(cells: SystemParams) -> None:
    """Refuse cells whose values contradict their static structure (raises ConfigError).

    ``cells``: a :class:`SystemParams` with concrete leaves of any shape (one run or every
    cell of a sweep). The precession inertia J
    (:func:`gyrowave.physics.derived.precession_inertia`) must be > 0, or for the literal
    reading = 0 in every cell (the first-order form, which needs
    B_g > 0); a negative J is refused with both keys named.
    """
    j = np.asarray(quantities.precession_inertia(cells), dtype=float)
    literal = bool(np.all(np.asarray(cells.transverse_sign) < 0))
    if literal and np.any(j < 0):
        i = int(np.argmin(j))
        raise ConfigError(
            f"simulation.coupling = 'literal': the precession inertia pto.inertia - "
            f"flywheel.transverse_inertia = {j.flat[i]:g} kg m^2 is negative; accepted: "
            "pto.inertia >= flywheel.transverse_inertia")
    if np.any((np.asarray(cells.pto_efficiency) != 1.0)
              & (np.asarray(cells.winding_resistance) > 0)):  # theory.md section 14
        raise ConfigError("pto.efficiency != 1 and pto.winding_resistance > 0: the generator is "
                          "a plain efficiency or a two-port (gear ratio, torque constant, "
                          "resistance), not both; accepted: one of them at its default")
    if cells.first_order and cells.friction:
        raise ConfigError(
            "pto.friction_viscous / pto.friction_coulomb > 0 with the first-order literal "
            "precession (simulation.coupling = 'literal', J = 0): gimbal friction needs a "
            "second-order precession; accepted: both 0 there")
    if cells.first_order:
        if np.any(j != 0):
            raise ConfigError(
                "simulation.coupling = 'literal': pto.inertia - flywheel.transverse_inertia "
                "must be 0 in every cell or > 0 in every cell (first- or second-order "
                "precession), not both")
        bg = np.asarray(cells.pto_damping, dtype=float)
        if np.any(bg <= 0):
            raise ConfigError(
                "pto.damping = 0 N m s with simulation.coupling = 'literal' and pto.inertia = "
                "flywheel.transverse_inertia: the first-order precession equation needs "
                "B_g > 0; accepted: pto.damping > 0")
    # J > 0 of a second-order structure is checked per cell, naming it, by check_cells


# SystemParams field -> the config key it comes from (names cells in messages)
FIELD_KEYS = {field: key for key, field in CONFIG_FIELDS.items()}


def solver_settings(cfg: Config) -> SolverSettings:
    """The solver settings of ``cfg`` (:meth:`SolverSettings.from_config`), with the
    free-roll model's step when ``simulation.substeps = 0`` (automatic) and ``auv.roll``:
    the substeps that resolve its fastest oscillation bounded from the config alone
    (:func:`gyrowave.physics.derived.roll_frequencies` without the added masses;
    :func:`gyrowave.solvers.resolution.roll_substeps`): 25 at 40 000 rpm, dt 0.05 s."""
    settings = SolverSettings.from_config(cfg)
    if settings.lyapunov:  # the chaos indicator (gyrowave.solvers.chaos)
        if settings.solver != "exprk4":
            raise ConfigError(
                f"simulation.lyapunov = true with simulation.solver = '{settings.solver}': the "
                "tangent is carried by the exprk4 solve only; accepted: simulation.solver = "
                "'exprk4', or simulation.lyapunov = false")
        if cfg.wave.spectrum != "regular":
            raise ConfigError(
                f"simulation.lyapunov = true with wave.spectrum = '{cfg.wave.spectrum}': the "
                "regime's criteria are on the regular wave's harmonics; accepted: "
                "wave.spectrum = 'regular', or simulation.lyapunov = false")
    if cfg.auv.roll and not cfg.simulation.substeps:
        bound = quantities.roll_frequencies(resolve(system_params(cfg), None, np), np)
        settings = dataclasses.replace(settings, substeps=max(
            settings.substeps, resolution.roll_substeps(bound, cfg.simulation.dt)))
    return settings


def resolved(cells: SystemParams, table: HydroTable) -> ModelParams:
    """:func:`gyrowave.physics.model.resolve` of ``cells`` over numpy: the coefficients the
    integrator sees (NaN where omega is outside the table), with nothing compiled."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return resolve(cells, table, np)


def derived(cells: SystemParams, table: HydroTable, mp: ModelParams | None = None
            ) -> dict[str, np.ndarray]:
    """The derived quantities of ``cells`` (numpy arrays, broadcast to the cells' shape),
    from their :func:`resolved` coefficients ``mp`` (computed when not given).

    ``inertia``: M = I55 + A55(omega) [kg m^2] (NaN where omega is outside the table);
    ``gimbal_inertia``: J = I_g + I_zz (I_g - I_zz for the literal reading) [kg m^2];
    ``momentum``: h = I_yy psi_dot [N m s];
    ``damping_rate``: B_g / J [1/s] (inf where J = 0); ``wave``: |omega| [rad/s];
    ``coupled``: :func:`gyrowave.physics.derived.coupled_frequency` [rad/s].
    """
    mp = resolved(cells, table) if mp is None else mp
    shape = _shape(cells)
    wave = np.abs(mp.omega)
    if cells.sea != "regular":  # the sea's fastest component
        t_r, _, k_last = cells.sea_grid
        wave = np.full(shape, k_last * 2 * np.pi / t_r)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = {"inertia": mp.inertia, "gimbal_inertia": mp.gimbal_inertia,
               "momentum": mp.momentum, "damping_rate": mp.pto_damping / mp.gimbal_inertia,
               "wave": wave, "coupled": quantities.coupled_frequency(mp, np)}
    return {k: np.broadcast_to(v, shape) for k, v in out.items()}


def step_frequencies(cells: SystemParams, table: HydroTable | None,
                     mp: ModelParams | None = None) -> dict[str, np.ndarray]:
    """What the step policy (:func:`gyrowave.solvers.resolution.check_step`) needs of
    ``cells``, broadcast to their shape: ``wave``, ``coupled`` [rad/s], the
    ``first_order_rate`` [1/s] of a first-order structure, ``roll`` and ``roll_coupled``
    [rad/s] with free roll, ``radiation`` [rad/s] with radiation with memory (the largest
    pole modulus of the memory states, :func:`memory_frequency`)."""
    mp = resolved(cells, table) if mp is None else mp
    d = derived(cells, table, mp)
    out = {"wave": d["wave"], "coupled": d["coupled"]}
    if mp.radiation_order:
        out["radiation"] = memory_frequency(mp)
    with np.errstate(divide="ignore", invalid="ignore"):
        if cells.first_order:  # no precession oscillation: the explicit rate sets the step
            out["first_order_rate"] = quantities.first_order_rate(mp, np)
        if cells.roll:
            out.update(quantities.roll_frequencies(mp, np))
    shape = _shape(cells)
    return {k: np.broadcast_to(np.asarray(v, dtype=float), shape) for k, v in out.items()}


def memory_frequency(mp: ModelParams) -> float:
    """The largest pole modulus |p| [rad/s] of the memory states' matrix A
    (``mp.radiation_order`` > 0): what the exprk4 step must resolve of them (8.35 rad/s for
    the shipped table's order-4 fit; omega h = 0.14 at h = 1/60 s)."""
    return float(np.max(np.abs(np.linalg.eigvals(np.asarray(mp.radiation_a, dtype=float)))))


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


def check_cells(cells: SystemParams, table: HydroTable, settings: SolverSettings,
                coupling: str) -> dict[str, np.ndarray]:
    """The configuration edge for one run or a block of a sweep's cells (raises
    ConfigError naming the first bad cell): omega inside the table, M > 0, J > 0, and for
    exprk4 a step inside the validated range. Returns the cells' :func:`derived`
    quantities (``wave`` and ``coupled`` among them)."""
    mp = resolved(cells, table)
    d = derived(cells, table, mp)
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
    if cells.sea != "regular":  # the record's components inside the table
        from .waves import records  # JAX; only for an irregular sea

        records.excitation_coefficients(table, records.FrequencyGrid(*cells.sea_grid))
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
        check_steady_start(cells, mp)
    if settings.fixed_step:
        resolution.check_step(step_frequencies(cells, table, mp), settings.dt,
                              settings.substeps, coupling, describe=_describer(cells))
    return d


def check_steady_start(cells: SystemParams, mp: ModelParams) -> None:
    """Refuse ``simulation.start = 'steady'`` where the linear steady state of pitch and
    precession (:func:`gyrowave.physics.steady.linear_steady_amplitudes`) does not exist:
    the 2x2 system is singular (undamped, at a resonance of the coupled pair). ``mp``: the
    cells' :func:`resolved` coefficients."""
    shape = _shape(cells)
    w = np.broadcast_to(mp.omega, shape)
    c = quantities.pto_spring(mp, np)
    inertia, damping = steady_radiation(mp, np)  # the fit's at omega, with memory
    a11 = mp.restoring - w**2 * inertia + 1j * w * damping
    a22 = c - w**2 * mp.gimbal_inertia + 1j * w * mp.pto_damping
    det = a11 * a22 + mp.coupling_sign * w**2 * mp.momentum ** 2
    scale = np.abs(a11 * a22) + w**2 * mp.momentum ** 2
    _refuse(cells, ~(np.abs(det) > 1e-12 * scale), ("simulation.start", "wave.omega"),
            lambda i: ("simulation.start = 'steady': the linearised pitch-precession system "
                       "has no steady state at this wave frequency (undamped resonance: its "
                       "2x2 determinant vanishes); accepted here: simulation.start = 'rest', "
                       "or pto.damping > 0"))


def _describer(cells: SystemParams):
    # names the cell at a flat index, for a sweep's many cells; None for one cell
    if int(np.prod(_shape(cells), dtype=object)) > 1:
        return lambda i: describe_cell(cells, i)
    return None


def choose_step(cells: SystemParams, table: HydroTable, settings: SolverSettings,
                cfg: Config, at_least: int = 0) -> tuple[SolverSettings, str]:
    """The solver settings for ``cells`` (a run, a sweep's cells or the corners of a tuned
    box), and a one-line note of what automatic substeps picked ('' when nothing to say).

    With ``simulation.substeps = 0`` (automatic) and exprk4: the step policy's choice
    (:func:`gyrowave.solvers.resolution.choose_substeps`) for the cells'
    :func:`step_frequencies`, never fewer than ``settings.substeps`` (the config's default,
    :func:`solver_settings`) nor ``at_least``. An explicit ``simulation.substeps``, or an
    adaptive solver, is returned unchanged: :func:`check_cells` refuses a step too coarse
    for a cell."""
    if cfg.simulation.substeps or not settings.fixed_step:
        return settings, ""
    chosen, note = resolution.choose_substeps(
        step_frequencies(cells, table), settings.dt, cfg.simulation.coupling,
        settings.substeps, at_least, describe=_describer(cells))
    if not note:
        return settings, ""
    return dataclasses.replace(settings, substeps=chosen), note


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
    ``table`` is given (then given the radiation model ``cfg`` asks for,
    :func:`gyrowave.hydro.table.for_radiation`), and apply every check of this module
    (raises ConfigError)."""
    table = load_table(cfg) if table is None else for_radiation(table, cfg)
    check_wave(cfg, table)
    params = system_params(cfg)
    settings, note = choose_step(params, table, solver_settings(cfg), cfg)
    checked = check_cells(params, table, settings, cfg.simulation.coupling)
    # an irregular sea whose record's deepest trough uncovers the hull is computed and
    # marked outside the model by the solve (status 5, like a sweep's cell; the run's
    # summary and file give the trough's depth and the hull's clearance, hull_clearance)
    return Prepared(cfg, table, settings, params, checked, note)


def hull_clearance(cfg: Config) -> float:
    """The depth of the hull's top below the mean surface, hydro.submergence -
    auv.diameter / 2 [m]: a wave trough (a regular wave's amplitude, an irregular record's
    deepest trough) must stay above it."""
    return float(cfg.hydro.submergence - cfg.auv.diameter / 2)
