"""The mission budget: what a harvested power is worth to the vehicle's battery.

    gyrowave.mission(config=None, overrides=None, source=None) -> Mission
    gyrowave mission [CONFIG] [--set ...] [--from FILE.h5] [--out MISSION.json]

(The module is ``gyrowave.budget``; ``gyrowave.mission`` is the function, never shadowed by a
submodule of the same name.) Pure arithmetic on the ``[mission]`` keys
(:class:`gyrowave.config.MissionConfig`, defaults: the paper's Delphin2 example) and one
harvested power P [W]; JAX is imported only to simulate, when no power is given.

Formulas (docs/theory.md, "The mission budget"), with E_b the battery energy [Wh] (the
capacity, or Ah x V), E = usable_fraction E_b the usable energy [Wh], t_op the operation
time [h], h the hotel load [W], d the duty cycle [-]:

    operating_power        P_op = E / t_op                           [W]
    vehicle_specific_power P_op / battery_mass                        [W/kg]
    specific_power         P / harvester_mass                         [W/kg]
    charging_power         P - h                                      [W]
    recharge_time          E / (P - h)        (none when P <= h)       [h]
    recharge_ratio         recharge_time / t_op = P_op / (P - h)      [-]
    flywheel_energy        1/2 I_yy (2 pi spin_rpm / 60)^2            [J]
    harvest_share_needed   P_op / (P_op + P - h): the duty cycle at which the battery
                           never runs down (none when P <= h)         [-]
    mission_extension      (1 - d) P_op / ((1 - d) P_op - d (P - h)): the submerged work
                           the battery gives in a cycle of harvesting (share d of the
                           time) and work, over t_op (none: unlimited) [-]
    continuous_extension   P_op / (P_op - P): harvesting during the work itself (none:
                           unlimited)                                 [-]

The power used (``power_kind``) is the net power (``net_power``: the generator's electrical
power less the spin motor's; docs/theory.md, "Losses and net power") where the source has
it: a run file or a cube from a gyrowave with losses, a simulated case, a tune record whose
objective was ``net_power``. Otherwise (an older file, a record tuned for the gross power)
it is the gross mean PTO power, and ``power_kind`` says so. With every loss off (the
defaults) the two are equal.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

from .config import Config, ConfigError, MissionConfig, load_mission

NET_KIND = "net power (electrical less the spin motor's; losses as configured)"
# the net power where the source's losses are all off: the gross power, exactly
LOSSLESS_KIND = "net power = gross PTO mean power (every loss off in the source)"
GROSS_KIND = "gross PTO mean power (the source holds no net power)"
POWER_KIND = "harvested power as given (mission.harvested_power)"  # a given power
RPM = 2 * math.pi / 60  # rad/s per rpm

# every reported value and its unit ("1": a ratio)
UNITS = {
    "harvested_power": "W", "hotel_load": "W", "battery_energy": "Wh", "usable_energy": "Wh",
    "battery_specific_energy": "Wh/kg", "operating_power": "W", "operation_time": "h",
    "vehicle_specific_power": "W/kg", "specific_power": "W/kg", "charging_power": "W",
    "recharge_time": "h", "recharge_ratio": "1", "flywheel_energy": "J",
    "flywheel_share": "1", "spin_rpm": "rpm", "spin_inertia": "kg m^2",
    "harvest_share_needed": "1", "duty_cycle": "1", "endurance": "h", "work_time": "h",
    "mission_extension": "1", "continuous_extension": "1", "battery_mass": "kg",
    "harvester_mass": "kg", "usable_fraction": "1",
}
# what the human table shows, in order, with a label
TABLE = (
    ("harvested_power", "harvested power"), ("operating_power", "operating power"),
    ("usable_energy", "usable battery energy"), ("recharge_time", "time to recharge"),
    ("recharge_ratio", "recharge / operation time"),
    ("specific_power", "specific power (harvester)"),
    ("vehicle_specific_power", "specific power (vehicle, battery)"),
    ("flywheel_energy", "flywheel energy"), ("flywheel_share", "flywheel / usable energy"),
    ("harvest_share_needed", "harvest share for no run-down"),
    ("mission_extension", "mission extension at duty cycle"),
    ("continuous_extension", "extension harvesting while working"),
)


# how an infinite value reads (others: "unlimited")
NEVER = {"recharge_time": "never", "recharge_ratio": "never",
         "harvest_share_needed": "none suffices"}


def _ratio(num: float, den: float) -> float:
    """num / den, infinite where den <= 0 (a battery that never runs down / recharges)."""
    return num / den if den > 0 else math.inf


def budget(m: MissionConfig, power: float, spin_rpm: float, spin_inertia: float
           ) -> dict[str, float]:
    """The budget of one harvested ``power`` [W] with the flywheel at ``spin_rpm`` [rpm] and
    ``spin_inertia`` [kg m^2]: every quantity of :data:`UNITS` (the module docstring gives
    the formulas); ``inf`` where a time or an extension is unlimited."""
    e_b = m.battery_capacity if m.battery_capacity is not None else (
        m.battery_ah * m.battery_voltage)
    e = m.usable_fraction * e_b
    p_op = e / m.operation_time
    charge = power - m.hotel_load
    d = m.duty_cycle
    drain = (1 - d) * p_op - d * charge  # the mean draw over a cycle [W]
    endurance = _ratio(e, drain)
    recharge = _ratio(e, charge)
    flywheel = 0.5 * spin_inertia * (spin_rpm * RPM) ** 2
    return dict(
        harvested_power=power, hotel_load=m.hotel_load, battery_energy=e_b, usable_energy=e,
        battery_specific_energy=e_b / m.battery_mass, operating_power=p_op,
        operation_time=m.operation_time, vehicle_specific_power=p_op / m.battery_mass,
        specific_power=power / m.harvester_mass, charging_power=charge,
        recharge_time=recharge, recharge_ratio=recharge / m.operation_time,
        flywheel_energy=flywheel, flywheel_share=flywheel / (e * 3600.0),
        spin_rpm=spin_rpm, spin_inertia=spin_inertia,
        harvest_share_needed=p_op / (p_op + charge) if charge > 0 else math.inf,
        duty_cycle=d, endurance=endurance, work_time=(1 - d) * endurance,
        mission_extension=(1 - d) * endurance / m.operation_time,
        continuous_extension=_ratio(p_op, p_op - power),
        battery_mass=m.battery_mass, harvester_mass=m.harvester_mass,
        usable_fraction=m.usable_fraction)


@dataclasses.dataclass
class Mission:
    """A mission budget: the values (:data:`UNITS`), where the power came from, and for a
    schedule record one budget per value of its axis."""

    values: dict[str, float]
    source: dict[str, Any]
    mission: MissionConfig
    schedule: list[dict[str, float]] | None = None
    power_kind: str = POWER_KIND

    def __getattr__(self, name):
        values = self.__dict__.get("values", {})
        if name in values:
            return values[name]
        raise AttributeError(name)

    def to_dict(self) -> dict[str, Any]:
        """What MISSION.json holds: infinite values (unlimited) and NaN (a schedule value
        without a finite power) as null."""
        def clean(d):
            return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                    for k, v in d.items()}
        out = {"power_kind": self.power_kind, **clean(self.values),
               "units": {k: UNITS[k] for k in self.values},
               "source": self.source,
               "mission": dataclasses.asdict(self.mission),
               "mission_units": {f.name: f.metadata["unit"] or "1"
                                 for f in dataclasses.fields(self.mission)},
               "null_means": "unlimited (the battery never runs down, or never recharges "
                             "when charging_power <= 0); in a schedule also: no finite "
                             "power at that value"}
        if self.schedule is not None:
            out["schedule"] = [clean(r) for r in self.schedule]
            out["schedule_units"] = {**self.source.get("units", {}), **UNITS,
                                     "trustworthy": "1"}
        return out

    def to_json(self, path: str | Path) -> None:
        """Write :meth:`to_dict` to ``path`` as JSON (infinite and NaN values as null)."""
        Path(path).write_text(json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n")

    def table(self) -> str:
        """A short human table: label, value, unit."""
        v = self.values
        lines = [f"power: {self.source['description']}", f"  ({self.power_kind})"]
        for key, label in TABLE:
            x = v[key]
            unit = {"1": "-", "h": "h"}.get(UNITS[key], UNITS[key])
            if key == "mission_extension":
                label = f"{label} {v['duty_cycle']:g}"
            if key == "recharge_ratio":
                unit = "x"
            if math.isinf(x):
                shown, unit = NEVER.get(key, "unlimited"), ""
            else:
                shown = f"{x:.0f}" if key == "flywheel_energy" else f"{x:.4g}"
            lines.append(f"  {label:<38} {shown:>12} {unit}".rstrip())
        if self.schedule:
            r = [row["recharge_ratio"] for row in self.schedule
                 if not math.isnan(row["recharge_ratio"])] or [math.nan]
            lines.append(f"  schedule: {len(r)} values of {self.source['per']}, recharge / "
                         f"operation time {min(r):.4g} to {max(r):.4g} x")
        return "\n".join(lines)


def has_losses(cfg: Config) -> bool:
    """True when ``cfg`` configures any loss (docs/theory.md, "Losses and net power"):
    gimbal friction, a generator efficiency < 1 or winding resistance, a spin motor's
    bearing or windage loss or efficiency < 1. False: net power = gross, exactly."""
    p, f = cfg.pto, cfg.flywheel
    return bool(p.friction_viscous > 0 or p.friction_coulomb > 0 or p.efficiency < 1
                or p.winding_resistance > 0 or f.bearing_torque > 0 or f.bearing_viscous > 0
                or f.windage > 0 or f.motor_efficiency < 1)


def _power_kind(metric: str, lossy: bool) -> str:
    """What a budget on ``metric`` is, in words (:data:`NET_KIND`, :data:`LOSSLESS_KIND`,
    :data:`GROSS_KIND`); ``lossy``: the source's case has losses."""
    if not lossy:
        return LOSSLESS_KIND
    return NET_KIND if metric == "net_power" else GROSS_KIND


def _kind_of(names, cfg: Config) -> tuple[str, str]:
    """(metric, power kind) a source with the metrics ``names`` and case ``cfg`` is budgeted
    on: net_power where it has it, else mean_power."""
    metric = "net_power" if "net_power" in names else "mean_power"
    return metric, _power_kind(metric, has_losses(cfg))


def _cell_power(path: Path) -> tuple[float, Config, dict[str, Any]]:
    """The best cell of status OK of a cube: (its net power, or mean power where the cube
    has none [W], its config, where)."""
    import numpy as np

    from .config import config_from_toml
    from .solvers.status import STATUS_OK
    from .study import cube

    c = cube.read(path)
    metric = "net_power" if "net_power" in c["data"] else "mean_power"  # best by net power
    power = np.where(c["data"]["status"] == STATUS_OK, c["data"][metric], np.nan)
    if not np.any(np.isfinite(power)):
        raise ConfigError(f"--from {path}: the cube has no cell of status OK; no power to "
                          "budget")
    idx = np.unravel_index(int(np.nanargmax(power)), power.shape)
    at = {k: float(v[i]) for (k, v), i in zip(c["axes"].items(), idx)}
    cfg = config_from_toml(c["attrs"]["config"]).replace(**at)
    return float(power[idx]), cfg, {"cell": at, "power_metric": metric,
                                    "gross_power": float(c["data"]["mean_power"][idx]),
                                    "cell_index": [int(i) for i in idx],
                                    "cells_ok": int(np.sum(np.isfinite(power))),
                                    "cells": int(power.size)}


def _spin(cfg: Config, values: dict[str, float] | None = None) -> tuple[float, float]:
    """(spin [rpm], I_yy [kg m^2]) of ``cfg``, or of tuned ``values`` where they hold them."""
    values = values or {}
    return (float(values.get("flywheel.spin_rpm", cfg.flywheel.spin_rpm)),
            float(values.get("flywheel.spin_inertia", cfg.flywheel.spin_inertia)))


def _key_units(keys) -> dict[str, str]:
    """The unit of each config key ("1" for none)."""
    from .config import key_info

    return {k: key_info(k)["unit"] or "1" for k in keys}


def _from_file(m: MissionConfig, path: Path) -> Mission:
    import numpy as np

    from .config import config_from_toml
    from .study.files import InputFileError, file_kind
    from .tuning import record as tuner_record

    kind = file_kind(path)
    if kind == "run":
        from .solvers.status import STATUS_OK
        from .study.cube import open_h5

        with open_h5(path) as f:
            a = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
        if int(a.get("status", -1)) != STATUS_OK:
            raise ConfigError(f"--from {path}: the run's status is {a.get('status')} (not "
                              "OK): its mean power is not a result")
        cfg = config_from_toml(a["config"])
        metric, pk = _kind_of(a, cfg)
        p = float(a[metric])
        src = dict(kind="run", file=str(path), power_metric=metric,
                   description=f"run file {path}: {metric.replace('_', ' ')} {p:.4g} W"
                   + _gross_text(metric, a.get("mean_power"), p))
        return Mission(budget(m, p, *_spin(cfg)), {**src, "config": cfg.to_toml()}, m,
                       power_kind=pk)
    if kind == "cube":
        p, cfg, where = _cell_power(path)
        metric = where["power_metric"]
        pk = _power_kind(metric, has_losses(cfg))
        cell = ", ".join(f"{k} = {v:g}" for k, v in where["cell"].items())
        src = dict(kind="cube", file=str(path), **where, units=_key_units(where["cell"]),
                   description=f"cube {path}: best cell of status OK by "
                   f"{metric.replace('_', ' ')} ({cell}): {metric.replace('_', ' ')} "
                   f"{p:.4g} W" + _gross_text(metric, where.get("gross_power"), p))
        return Mission(budget(m, p, *_spin(cfg)), {**src, "config": cfg.to_toml()}, m,
                       power_kind=pk)
    if kind == "tune":
        try:
            rec = tuner_record.read(path)
        except ValueError as e:
            raise InputFileError(f"--from {e}") from None
        attrs, data, cfg = rec["attrs"], rec["data"], rec["attrs"]["config"]
        tuned = [t[0] for t in json.loads(attrs["tuned"])]
        per = attrs.get("per") or None
        net = attrs.get("objective") == "net_power"  # the tuned value is the net power
        pk = _power_kind("net_power" if net else "mean_power", has_losses(cfg))
        what = "net power" if net else "mean power"
        if per is None:
            p = float(attrs["objective_value"] if net else attrs["mean_power"])
            vals = {k: float(attrs[k]) for k in tuned}
            src = dict(kind="tune", file=str(path), tuned=vals, units=_key_units(vals),
                       trustworthy=bool(attrs["trustworthy"]),
                       description=f"tune record {path}: tuned {what} {p:.4g} W ("
                       + ", ".join(f"{k} = {v:.6g}" for k, v in vals.items()) + ")")
            return Mission(budget(m, p, *_spin(cfg, vals)), {**src, "config": cfg.to_toml()}, m,
                           power_kind=pk)
        axis = np.asarray(data[per], dtype=float)
        powers = np.asarray(data["objective" if net else "mean_power"], dtype=float)
        rows = []
        for i, x in enumerate(axis):
            vals = {k: float(data[k][i]) for k in tuned}
            rows.append({per: float(x), **{k: v for k, v in vals.items()},
                         **budget(m, float(powers[i]), *_spin(cfg, vals)),
                         "trustworthy": bool(data["trustworthy"][i])})
        if not np.any(np.isfinite(powers)):
            raise ConfigError(f"--from {path}: the schedule has no finite mean power")
        best = int(np.nanargmax(powers))
        vals = {k: float(data[k][best]) for k in tuned}
        src = dict(kind="schedule", file=str(path), per=per, best_index=best,
                   at={per: float(axis[best]), **vals}, units=_key_units([per, *vals]),
                   trustworthy=bool(data["trustworthy"][best]),
                   description=f"schedule {path}: its best value, {per} = {axis[best]:g}: "
                   f"tuned {what} {powers[best]:.4g} W ("
                   + ", ".join(f"{k} = {v:.6g}" for k, v in vals.items()) + ")")
        return Mission(budget(m, float(powers[best]), *_spin(cfg, vals)),
                       {**src, "config": cfg.to_toml()}, m, schedule=rows, power_kind=pk)
    if kind == "hdf5" and _is_power_matrix(path):
        return _from_power_matrix(m, path)
    raise InputFileError(f"--from {path}: is an HDF5 file of another kind; expected a run "
                         "file, a sweep cube, a tune record or a power matrix written by "
                         "gyrowave")


def _gross_text(metric: str, gross, p: float) -> str:
    """' (gross 5.24 W)' beside a net power that differs from the gross; '' otherwise."""
    if metric != "net_power" or gross is None or float(gross) == p:
        return ""
    return f" (gross {float(gross):.4g} W)"


def _is_power_matrix(path: Path) -> bool:
    from .study.files import open_h5
    from .study.power_matrix import POWER_MATRIX_MARK

    with open_h5(path) as f:
        return POWER_MATRIX_MARK in f.attrs


def _from_power_matrix(m: MissionConfig, path: Path) -> Mission:
    """A sea state's power from PM.h5 (``gyrowave power-matrix --out``): with a site, the
    site's mean power (over its scatter; a lower bound where bins are uncovered), else the
    matrix's largest bin (its mean over the ok seeds); net power where the matrix holds it.
    The flywheel is the cube's config's."""
    import numpy as np

    from .config import config_from_toml
    from .study.power_matrix import HEIGHT_KEY, read_power_matrix

    pm = read_power_matrix(path)
    if pm["kept"]:
        raise ConfigError(f"--from {path}: the power matrix keeps the axes "
                          f"{', '.join(pm['kept'])}; make one with `gyrowave power-matrix "
                          "--select KEY=VALUE` for each, so that it is one sea-state table")
    a, cfg = pm["attrs"], config_from_toml(pm["attrs"]["config"])
    gross = pm["tables"]["mean_power"]
    net = pm["losses"].get("net_power")  # with a site, its site_net_power beside it
    metric = "net_power" if net is not None else "mean_power"
    table = gross if net is None else net
    pk = _power_kind(metric, has_losses(cfg))
    what = metric.replace("_", " ")
    if "site_mean_power" in a:  # the site's mean over its scatter
        g = float(np.ravel(a["site_mean_power"])[0])
        p = float(np.ravel(a["site_net_power"])[0]) if metric == "net_power" else g
        bound = str(a.get("site_kind", "")) == "lower bound"
        src = dict(kind="power-matrix", file=str(path), power_metric=metric, site=True,
                   site_kind=str(a.get("site_kind", "")), cube=str(a.get("cube", "")),
                   description=f"power matrix {path}: the site's {what} "
                   f"{'>= ' if bound else ''}{p:.4g} W over its scatter"
                   + (" (a lower bound: bins without a matrix value)" if bound else "")
                   + _gross_text(metric, g, p))
    else:  # the largest bin
        if not np.any(np.isfinite(table)):
            raise ConfigError(f"--from {path}: the power matrix has no bin with an ok seed")
        i, j = np.unravel_index(int(np.nanargmax(table)), table.shape)
        pk_key = pm["period_key"]
        at = {HEIGHT_KEY: float(pm["axes"][HEIGHT_KEY][i]),
              pk_key: float(pm["axes"][pk_key][j])}
        p = float(table[i, j])
        cfg = cfg.replace(**at)
        where = ", ".join(f"{k} = {v:g}" for k, v in at.items())
        src = dict(kind="power-matrix", file=str(path), power_metric=metric, site=False,
                   sea_state=at, units=_key_units(at), seeds=int(pm["tables"]["count"][i, j]),
                   description=f"power matrix {path}: its largest bin ({where}): {what} "
                   f"{p:.4g} W, the mean over {int(pm['tables']['count'][i, j])} seed(s)"
                   + _gross_text(metric, gross[i, j], p))
    return Mission(budget(m, p, *_spin(cfg)), {**src, "config": cfg.to_toml()}, m,
                   power_kind=pk)


def mission(config: Config | str | Path | None = None, overrides=None,
            source: str | Path | None = None, *, on_simulate=None) -> Mission:
    """The mission budget (module docstring) of one harvested power.

    The power is, in this order: ``mission.harvested_power`` if given (the flywheel is
    ``config``'s); else ``source``; else ``config`` simulated (:func:`gyrowave.simulate`).

    Parameters
    ----------
    config : Config, str, pathlib.Path or None
        A :class:`Config`, a TOML path (its ``[mission]`` section is read), or None (the
        paper's case).
    overrides : dict or list of str, optional
        ``{"mission.hotel_load": 10.0, "wave.omega": 4.2}`` or
        ``["mission.hotel_load=10", ...]``: ``mission.*`` keys set the budget, the others
        the simulated case.
    source : str or pathlib.Path, optional
        A run file (its mean power), a sweep cube (its best cell of status OK), a tune
        record (its tuned mean power) or a schedule record (its best value; every value's
        budget in ``schedule``). The flywheel is the file's case.
    on_simulate : callable, optional
        Called (no arguments) just before a simulation, if one is needed (the command line
        enables JAX's compilation cache there).

    Returns
    -------
    Mission
        The budget.

    Raises
    ------
    ConfigError
        On bad input (a key and its accepted range named).
    """
    from .config import assemble

    # the case's config is built only where it is simulated or read (not with --from)
    inputs = assemble(config, overrides, ("mission",), build=source is None)
    rest = inputs.config_overrides
    m = load_mission(inputs.tables["mission"], inputs.section_overrides["mission"])
    if m.harvested_power is not None and source is not None:
        raise ConfigError("mission.harvested_power and --from are both given: the power is "
                          "either given or read from the file; drop one")
    if source is not None:
        if rest:
            raise ConfigError(f"--set {next(iter(rest))}: with --from the case is the file's "
                              "(its stored config); only mission.* keys can be set")
        return _from_file(m, Path(source))
    cfg = inputs.config
    where = "the defaults (Table I)" if config is None else (
        str(config) if not isinstance(config, Config) else "the Config given")
    given = m.harvested_power is not None
    if given:
        p = m.harvested_power
        src = dict(kind="given", description=f"mission.harvested_power = {p:g} W (given); "
                   f"flywheel from {where}")
    else:
        from .study.run import simulate

        if on_simulate is not None:
            on_simulate()
        r = simulate(cfg)
        if not r.ok:
            raise ConfigError(f"the simulated case failed ({r.summary_line()}): no power to "
                              "budget")
        p, given = float(r.summary["net_power"]), False
        src = dict(kind="simulated", summary_line=r.summary_line(),
                   description=f"simulated, {where}: net power {p:.4g} W (gross "
                   f"{float(r.summary['mean_power']):.4g} W)")
    return Mission(budget(m, p, *_spin(cfg)), {**src, "config": cfg.to_toml()}, m,
                   power_kind=POWER_KIND if given else _power_kind("net_power",
                                                                   has_losses(cfg)))
