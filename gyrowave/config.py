"""Configuration: TOML files and ``--set`` overrides turned into typed, validated objects.

Every key has a default from Table I of the source paper (``configs/paper.toml`` lists them
with units). A file may set any subset of keys. Validation happens once, here, at the edge:
an unknown key (with the nearest known one suggested), a wrong type, a non-finite number or
a value outside its accepted range raises :class:`ConfigError` whose message names the key
and what it accepts. Nothing is clamped.

The schema is the dataclasses of :mod:`gyrowave.config_keys` (re-exported here); each
field's metadata carries its unit, its meaning and its accepted range, and is the single
source for validation and documentation.

A regular wave may be stated as ``wave.height`` [m] and ``wave.period`` [s] in place of
``wave.amplitude`` and ``wave.omega`` (:data:`STATED`): one key of each pair per layer (a
file, a set of overrides; a later layer replaces an earlier one's pair), resolved here: the
model reads only the resolved keys; the stated ones name the wave in messages and files.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

from . import sea
from .config_keys import (  # the schema: one dataclass per section
    AUVConfig,
    FlywheelConfig,
    HydroConfig,
    MissionConfig,
    PTOConfig,
    SimulationConfig,
    WaveConfig,
)


class ConfigError(ValueError):
    """A configuration value is unknown, of the wrong type, or out of its accepted range."""


def amplitude_of_height(height):
    """Wave amplitude a = H / 2 [m] of the crest-to-trough height H [m] (floats or arrays)."""
    return height / 2


def omega_of_period(period):
    """Wave frequency omega = 2 pi / T [rad/s] of the period T [s] (floats or arrays)."""
    return 2 * math.pi / period


# A regular wave may be stated the way people state it: a stated key [its unit] replaces the
# resolved key that the model reads, derived by the function. The stated value is kept beside
# the resolved one (so a result file says how the wave was given); a key not stated is None.
STATED = {"wave.height": ("wave.amplitude", amplitude_of_height, "a = H / 2"),
          "wave.period": ("wave.omega", omega_of_period, "omega = 2 pi / T")}
RESOLVED = {resolved: stated for stated, (resolved, _, _) in STATED.items()}
# the inverse of each: the stated value of a resolved one (T = 2 pi / omega, H = 2 a)
_STATED_OF = {"wave.height": lambda a: 2 * a,
              "wave.period": lambda w: omega_of_period(w) if w else math.inf}


def stated_value(resolved: str, value: float) -> tuple[str, float] | None:
    """(stated key, value) that states the resolved ``value`` of ``resolved`` the other way
    (wave.omega 5.236 rad/s -> wave.period 1.2 s), or None for a key with no other form."""
    stated = RESOLVED.get(resolved)
    if stated is None:
        return None
    return stated, _STATED_OF[stated](value)


def wave_text(wave, leave_out: str | tuple[str, ...] | None = None, fmt: str = ".4g") -> str:
    """A wave as it was stated, beside what the model reads: 'omega 3.142 rad/s (T = 2 s),
    H = 0.3 m' or 'omega 4.76 rad/s, a = 0.1 m' (``wave``: a :class:`WaveConfig`; omega
    in ``fmt``). ``leave_out``: keys a line already states (a schedule's per key, a
    cube's axes): a stated one's pair is given by its resolved value alone
    (``wave.period`` -> 'omega 3.142 rad/s'), a resolved one's pair is left out; '' where
    nothing is left to say."""
    out = {leave_out} if isinstance(leave_out, str) else set(leave_out or ())
    if sea.is_irregular(wave):
        return sea.sea_text(wave, out)
    parts = []
    if not out & {"wave.omega", "wave.period"}:
        parts.append(f"omega {wave.omega:{fmt}} rad/s" + (f" (T = {wave.period:g} s)"
                                                        if wave.period is not None else ""))
    elif "wave.period" in out and "wave.omega" not in out:
        parts.append(f"omega {wave.omega:{fmt}} rad/s")
    if not out & {"wave.amplitude", "wave.height"}:
        parts.append(f"H = {wave.height:g} m" if wave.height is not None
                     else f"a = {wave.amplitude:g} m")
    elif "wave.height" in out and "wave.amplitude" not in out:
        parts.append(f"a = {wave.amplitude:g} m")
    return ", ".join(parts)


@dataclass(frozen=True)
class Config:
    """The whole configuration: one typed object per TOML section."""

    auv: AUVConfig = field(default_factory=AUVConfig)
    flywheel: FlywheelConfig = field(default_factory=FlywheelConfig)
    pto: PTOConfig = field(default_factory=PTOConfig)
    wave: WaveConfig = field(default_factory=WaveConfig)
    hydro: HydroConfig = field(default_factory=HydroConfig)
    simulation: SimulationConfig = field(default_factory=SimulationConfig)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Every key as a TOML file holds it: ``{section: {key: value}}``, the stated keys
        not given (``wave.height``, ``wave.period`` when None) left out, and for a regular
        wave the sea keys (:data:`gyrowave.sea.SEA_KEYS`: read by nothing then, and at
        their defaults)."""
        out = {s: {k: v for k, v in body.items() if v is not None}
               for s, body in dataclasses.asdict(self).items()}
        if not sea.is_irregular(self.wave):
            out["wave"] = {k: v for k, v in out["wave"].items() if k not in sea.SEA_KEYS}
        return out

    def to_toml(self) -> str:
        """The fully resolved configuration as TOML text (every key, defaults included)."""
        return tomli_w.dumps(self.to_dict())

    def replace(self, **dotted: Any) -> Config:
        """A copy with ``{"section.key": value}`` overrides, validated like a file."""
        return _build(self.to_dict(), dotted, origin="override")


SECTIONS: dict[str, type] = {
    "auv": AUVConfig,
    "flywheel": FlywheelConfig,
    "pto": PTOConfig,
    "wave": WaveConfig,
    "hydro": HydroConfig,
    "simulation": SimulationConfig,
}


def all_keys() -> list[str]:
    """Every ``section.key`` name the configuration accepts."""
    return [f"{s}.{f.name}" for s, cls in SECTIONS.items() for f in dataclasses.fields(cls)]


def key_info(dotted: str) -> dict[str, Any]:
    """Unit, meaning, default and accepted range of one ``section.key``."""
    section, name = _split(dotted)
    for f in dataclasses.fields(SECTIONS[section]):
        if f.name == name:
            return dict(f.metadata, default=f.default, type=_type_of(f))
    raise ConfigError(_unknown_message(dotted))


def _type_of(f: dataclasses.Field) -> type:
    t = f.type
    if isinstance(t, str):
        t = {"float": float, "int": int, "str": str, "bool": bool, "float | None": float,
             "str | None": str}[t]
    return t


def _split(dotted: str) -> tuple[str, str]:
    if "." not in dotted:
        raise ConfigError(f"'{dotted}': expected SECTION.KEY, e.g. wave.omega; "
                          f"sections: {', '.join(SECTIONS)}")
    section, name = dotted.split(".", 1)
    if section not in SECTIONS:
        raise ConfigError(_unknown_message(dotted))
    return section, name


def _unknown_message(dotted: str) -> str:
    near = difflib.get_close_matches(dotted, all_keys(), n=1, cutoff=0.5)
    hint = f"; did you mean '{near[0]}'?" if near else f"; known keys: {', '.join(all_keys())}"
    return f"unknown configuration key '{dotted}'{hint}"


def _range_text(meta: dict[str, Any]) -> str:
    if meta.get("choices"):
        return "one of " + ", ".join(repr(c) for c in meta["choices"])
    lo, hi = meta.get("lo"), meta.get("hi")
    parts = []
    if lo is not None:
        parts.append(("> " if meta.get("lo_open") else ">= ") + f"{lo:g}")
    if hi is not None:
        parts.append(("< " if meta.get("hi_open") else "<= ") + f"{hi:g}")
    unit = f" {meta['unit']}" if meta.get("unit") else ""
    return (" and ".join(parts) + unit) if parts else "any finite value"


def _coerce(dotted: str, f: dataclasses.Field, value: Any) -> Any:
    t, meta = _type_of(f), f.metadata
    accepted = _range_text(meta)
    if t is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{dotted} = {value!r}: expected true or false")
        return value
    if t is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{dotted} = {value!r}: expected a number ({accepted})")
        try:
            value = float(value)
        except OverflowError:  # an integer beyond float range
            raise ConfigError(f"{dotted} = {value!r}: not a finite number; accepted: "
                              f"{accepted}") from None
    elif t is int:
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{dotted} = {value!r}: expected an integer ({accepted})")
    elif t is str:
        if not isinstance(value, str):
            raise ConfigError(f"{dotted} = {value!r}: expected a string ({accepted})")
    if t in (float, int):
        if isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(f"{dotted} = {value!r}: not a finite number; accepted: {accepted}")
        lo, hi = meta.get("lo"), meta.get("hi")
        bad = (lo is not None and (value <= lo if meta.get("lo_open") else value < lo)) or (
            hi is not None and (value >= hi if meta.get("hi_open") else value > hi))
        if bad:
            raise ConfigError(f"{dotted} = {value!r} is out of range; accepted: {accepted}")
    if meta.get("choices") and value not in meta["choices"]:
        raise ConfigError(f"{dotted} = {value!r}: accepted: {accepted}")
    return value


def _build(base: dict[str, dict[str, Any]], updates: dict[str, Any], origin: str,
           later: dict[str, Any] | None = None) -> Config:
    """``base`` with the layer ``updates`` (and then the layer ``later``: the overrides
    over a file) applied, each value validated; the rules tying keys together are checked
    once, on the result."""
    data = {s: dict(v) for s, v in base.items()}
    for layer in (updates, later or {}):
        for dotted, value in layer.items():
            if not isinstance(dotted, str):
                raise ConfigError(f"{origin}: configuration key {dotted!r} is not a string; "
                                  "expected SECTION.KEY, e.g. wave.omega")
            section, name = _split(dotted)
            fields = {f.name: f for f in dataclasses.fields(SECTIONS[section])}
            if name not in fields:
                raise ConfigError(_unknown_message(dotted))
            data[section][name] = _coerce(dotted, fields[name], value)
        _resolve_stated(data, {k: v for k, v in layer.items() if k in STATED or k in RESOLVED})
        _resolve_alternative(data, layer)
    cfg = Config(**{s: SECTIONS[s](**data[s]) for s in SECTIONS})
    _check_consistency(cfg)
    return cfg


def _unit(dotted: str) -> str:
    return key_info(dotted)["unit"]


def _resolve_stated(data: dict[str, dict[str, Any]], given: dict[str, Any]) -> None:
    """Apply the stated keys of one layer (a file, a set of overrides): a stated key sets
    its resolved key; a resolved key given alone drops the stated one of an earlier layer.

    Both keys of a pair in one layer are refused, unless the resolved value is exactly the
    one derived from the stated value: the form gyrowave writes into result files (and
    ``rerun_command`` repeats), read back as it was written.
    """
    for stated, (resolved, derive, formula) in STATED.items():
        ss, sn = stated.split(".")
        rs, rn = resolved.split(".")
        if stated not in given:
            if resolved in given:
                data[ss][sn] = None
            continue
        value = data[ss][sn]
        derived = derive(value)
        if resolved in given and data[rs][rn] != derived:
            raise ConfigError(
                f"{stated} = {value:g} {_unit(stated)} and {resolved} = {data[rs][rn]:g} "
                f"{_unit(resolved)} are both given; give one of them ({stated} replaces "
                f"{resolved}: {formula} = {derived:g} {_unit(resolved)})")
        try:
            data[rs][rn] = _coerce(resolved, _field(resolved), derived)
        except ConfigError:
            raise ConfigError(
                f"{stated} = {value!r} {_unit(stated)} gives {resolved} = "
                f"{formula.split(' = ')[1]} = "
                f"{derived!r} {_unit(resolved)}; accepted {resolved}: "
                f"{_range_text(_field(resolved).metadata)}") from None


# One key of each pair per layer: a later layer's key replaces an earlier one's partner.
ALTERNATIVES = {"wave.energy_period": "wave.peak_period"}


def _resolve_alternative(data: dict[str, dict[str, Any]], layer: dict[str, Any]) -> None:
    for one, other in ALTERNATIVES.items():
        if one in layer and other in layer and None not in (layer[one], layer[other]):
            raise ConfigError(f"{one} and {other} are both given; give one of them ({one} "
                              f"replaces {other})")
        for given, dropped in ((one, other), (other, one)):
            if given in layer and layer[given] is not None:
                data["wave"][dropped.split(".")[1]] = None


def _field(dotted: str) -> dataclasses.Field:
    section, name = dotted.split(".")
    return next(f for f in dataclasses.fields(SECTIONS[section]) if f.name == name)


def _check_consistency(cfg: Config) -> None:
    """Rules that tie several keys together."""
    s, a = cfg.simulation, cfg.auv
    if s.dt > s.duration:
        raise ConfigError(f"simulation.dt = {s.dt:g} s must be <= simulation.duration "
                          f"= {s.duration:g} s")
    if s.average_from >= s.duration:
        raise ConfigError(f"simulation.average_from = {s.average_from:g} s must be < "
                          f"simulation.duration = {s.duration:g} s")
    n = s.duration / s.dt
    if not math.isfinite(n) or n > 1e12:
        raise ConfigError(f"simulation.duration / simulation.dt = {s.duration:g} / {s.dt:g} "
                          "s: too many output steps; accepted: at most 1e12")
    if abs(n - round(n)) > 1e-9 * max(n, 1.0):
        raise ConfigError(f"simulation.duration = {s.duration:g} s must be a whole number of "
                          f"output steps simulation.dt = {s.dt:g} s")
    if s.ramp > s.duration:
        raise ConfigError(f"simulation.ramp = {s.ramp:g} s must be <= simulation.duration "
                          f"= {s.duration:g} s")
    if cfg.hydro.submergence <= a.diameter / 2:
        raise ConfigError(f"hydro.submergence = {cfg.hydro.submergence:g} m: the hull must be "
                          f"fully submerged; accepted: > auv.diameter/2 = {a.diameter / 2:g} m")
    if a.diameter >= a.length:
        raise ConfigError(f"auv.diameter = {a.diameter:g} m must be < auv.length "
                          f"= {a.length:g} m (capsule hull)")
    # The model (and its hydrodynamic table) is for a fully submerged hull: the wave
    # trough, a below the mean surface, must stay above the hull top, submergence - D/2
    # below it (0.1785 m for the defaults). Linear wave theory needs far less than that.
    clearance = cfg.hydro.submergence - a.diameter / 2
    if cfg.wave.amplitude >= clearance:
        if cfg.wave.height is not None:
            raise ConfigError(f"wave.height = {cfg.wave.height:g} m: the wave trough, H/2 below "
                              f"the mean surface, would uncover the hull (its top is "
                              f"hydro.submergence - auv.diameter/2 = {clearance:g} m deep); "
                              f"accepted: < {2 * clearance:g} m")
        raise ConfigError(f"wave.amplitude = {cfg.wave.amplitude:g} m: the wave trough would "
                          f"uncover the hull (its top is hydro.submergence - auv.diameter/2 = "
                          f"{clearance:g} m deep); accepted: < {clearance:g} m")
    message = sea.check_sea_keys(cfg.wave, s, WaveConfig())
    if message:
        raise ConfigError(message)
    # J = I_zz + I_g > 0 and M = I55 + A55 > 0 are checked per cell by gyrowave.edge.


def parse_set(item: str) -> tuple[str, Any]:
    """Parse one ``SECTION.KEY=VALUE``; VALUE is read as TOML, else taken as a string."""
    if not isinstance(item, str):
        raise ConfigError(f"override {item!r}: expected a string SECTION.KEY=VALUE, e.g. "
                          "wave.omega=4.76")
    if "=" not in item:
        raise ConfigError(f"--set {item!r}: expected SECTION.KEY=VALUE, e.g. wave.omega=4.76")
    dotted, raw = item.split("=", 1)
    dotted, raw = dotted.strip(), raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        lowered = raw.lower()
        if lowered in ("nan", "+nan", "-nan", "inf", "+inf", "-inf"):
            value = float(lowered)
        else:
            value = raw
    return dotted, value


Overrides = Mapping[str, Any] | list[str] | tuple[str, ...] | None
# the sections a config file may hold beside the Config's: read by the sweep engine, the
# tuner and the mission budget (each through assemble(..., sections=...))
OTHER_SECTIONS = ("sweep", "tune", "mission")
# a section's sub-tables whose keys are config keys: --set sweep.axes.wave.omega=[...] sets
# the key "wave.omega" of [sweep.axes]
SUBTABLES = {"sweep": ("axes",)}


def override_pairs(overrides: Overrides) -> list[tuple[str, Any]]:
    """Overrides as ``(section.key, value)`` pairs in the order given, from either accepted
    form: a mapping of values (taken as they are) or a list of ``"SECTION.KEY=VALUE"``
    strings (VALUE read as TOML, see :func:`parse_set`). Raises :class:`ConfigError` for
    anything else (a lone string included)."""
    if overrides is None:
        return []
    if isinstance(overrides, Mapping):
        return list(overrides.items())
    if isinstance(overrides, Iterable) and not isinstance(overrides, str | bytes):
        return [parse_set(item) for item in overrides]
    raise ConfigError(f"overrides = {overrides!r}: expected a dict {{'wave.omega': 4.76}} or "
                      "a list ['wave.omega=4.76']")


def parse_overrides(overrides: Overrides) -> dict[str, Any]:
    """:func:`override_pairs` as ``{"section.key": value}`` (a later pair of the same key
    wins)."""
    return dict(override_pairs(overrides))


def flatten_doc(doc: dict[str, Any], origin: str) -> dict[str, Any]:
    """The config keys of a parsed TOML document as ``{"section.key": value}`` (the
    :data:`OTHER_SECTIONS` left out); an unknown section or one that is not a table raises
    :class:`ConfigError` naming ``origin``."""
    flat: dict[str, Any] = {}
    for section, body in doc.items():
        if section in OTHER_SECTIONS:
            continue
        if not isinstance(body, dict):
            raise ConfigError(f"{origin}: '{section}' must be a [section] table; sections: "
                              f"{', '.join(SECTIONS)}")
        if section not in SECTIONS:
            near = difflib.get_close_matches(str(section), list(SECTIONS), n=1)
            hint = f"; did you mean [{near[0]}]?" if near else ""
            raise ConfigError(f"{origin}: unknown section [{section}]{hint}; sections: "
                              f"{', '.join(SECTIONS)}")
        for name, value in body.items():
            flat[f"{section}.{name}"] = value
    return flat


MISSION_BATTERY = ("mission.battery_capacity", "mission.battery_ah", "mission.battery_voltage")


def mission_keys() -> list[str]:
    """Every ``mission.key`` name the ``[mission]`` section accepts."""
    return [f"mission.{f.name}" for f in dataclasses.fields(MissionConfig)]


def load_mission(section: dict[str, Any] | None = None,
                 overrides: dict[str, Any] | None = None) -> MissionConfig:
    """The ``[mission]`` section (``{key: value}``, as in the file) and then the overrides
    (``{"mission.key": value}``) as a validated :class:`MissionConfig`.

    Each value is checked like any config key (type, range: the message names the key and
    what it accepts). The battery, per layer: ``battery_capacity`` replaces an earlier
    layer's ``battery_ah`` and ``battery_voltage`` (and either of those replaces an earlier
    ``battery_capacity``); both ways in one layer are refused, naming the keys.
    """
    fields = {f.name: f for f in dataclasses.fields(MissionConfig)}
    data = {n: f.default for n, f in fields.items()}
    if section is not None and not isinstance(section, dict):
        raise ConfigError("'mission' must be a [mission] table; keys: "
                          + ", ".join(mission_keys()))
    layers = [{f"mission.{k}": v for k, v in (section or {}).items()}, dict(overrides or {})]
    for layer in layers:
        for dotted, value in layer.items():
            name = str(dotted).removeprefix("mission.")
            if not str(dotted).startswith("mission.") or name not in fields:
                near = difflib.get_close_matches(str(dotted), mission_keys(), n=1, cutoff=0.5)
                hint = (f"; did you mean '{near[0]}'?" if near else
                        f"; known keys: {', '.join(mission_keys())}")
                raise ConfigError(f"unknown mission key '{dotted}'{hint}")
            data[name] = _coerce(f"mission.{name}", fields[name], value)
        ways = [k for k in MISSION_BATTERY if k in layer]
        if MISSION_BATTERY[0] in ways and len(ways) > 1:
            raise ConfigError(f"{' and '.join(ways)} are both given; state the battery one "
                              "way: mission.battery_capacity [Wh], or mission.battery_ah "
                              "[Ah] with mission.battery_voltage [V]")
        if MISSION_BATTERY[0] in ways:
            data["battery_ah"] = data["battery_voltage"] = None
        elif ways:
            data["battery_capacity"] = None
    if data["battery_capacity"] is None and (data["battery_ah"] is None
                                             or data["battery_voltage"] is None):
        missing = "mission.battery_voltage" if data["battery_voltage"] is None else \
            "mission.battery_ah"
        raise ConfigError(f"{missing} is not given: mission.battery_ah [Ah] needs "
                          "mission.battery_voltage [V] (or state mission.battery_capacity "
                          "[Wh] alone)")
    return MissionConfig(**data)


HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def read_toml(path: str | Path) -> dict[str, Any]:
    """The parsed TOML document of a config file (raises :class:`ConfigError`)."""
    p = Path(path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"config file not found: {p}") from None
    except OSError as e:
        raise ConfigError(f"cannot read config file {p}: {e.strerror or e}") from None
    if raw.startswith(HDF5_SIGNATURE):
        raise ConfigError(f"{p} is an HDF5 file (a gyrowave run file or sweep cube?); "
                          "expected a TOML configuration file (e.g. configs/paper.toml)")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"{p} is not a text file; expected a TOML configuration file "
                          "(UTF-8, e.g. configs/paper.toml)") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{p}: not valid TOML: {e}") from None


def load_config(path: str | Path | None = None, overrides: Overrides = None, *,
                doc: dict[str, Any] | None = None) -> Config:
    """Read a TOML file (optional) and overrides into a :class:`Config`.

    ``overrides``: ``{"wave.omega": 4.76, ...}`` or ``["wave.omega=4.76", ...]`` (as
    ``--set``); they win over the file. Keys not given take their defaults (Table I).
    ``doc`` is the file already parsed by :func:`read_toml` (``path`` then only names it
    in messages; with ``path`` None, ``doc`` alone is the file). Raises
    :class:`ConfigError` on bad input.
    """
    updates: dict[str, Any] = {}
    if doc is not None:
        if not isinstance(doc, dict):
            raise ConfigError(f"{path}: expected a TOML document (a table of sections)")
        updates.update(flatten_doc(doc, str(path if path is not None else "config")))
    elif path is not None:
        updates.update(flatten_doc(read_toml(path), str(path)))
    # two layers: a stated key on the command line replaces the file's pair (wave.period
    # over the file's wave.omega), where both in one layer are refused
    return _build(Config().to_dict(), updates, origin=str(path),
                  later=parse_overrides(overrides))


def config_from_toml(text: str) -> Config:
    """Rebuild a :class:`Config` from the TOML text stored in a result file."""
    return _build(Config().to_dict(), flatten_doc(tomllib.loads(text), "stored config"), "stored")


@dataclass(frozen=True)
class Inputs:
    """A config and its overrides, assembled once (:func:`assemble`).

    ``config``: the validated :class:`Config` (None when not built, ``build=False``);
    ``tables``: each section asked for, as the file holds it (None: no file, or none in
    it); ``section_overrides``: each section's overrides, ``{"sweep.chunk_size": 64}``;
    ``config_overrides``: the overrides applied to the config, in order; ``origin``: the
    file's path, or "config", for messages.
    """

    config: Config | None
    tables: dict[str, Any]
    section_overrides: dict[str, dict[str, Any]]
    config_overrides: dict[str, Any]
    origin: str = "config"

    def section(self, name: str) -> dict[str, Any]:
        """The file's ``[name]`` table (a copy, its sub-tables too) with the section's
        overrides set in it (``sweep.axes.wave.omega`` sets ``["axes"]["wave.omega"]``).
        Raises :class:`ConfigError` where the file's value is not a table."""
        table = self.tables.get(name)
        if table is not None and not isinstance(table, dict):
            raise ConfigError(f"{self.origin}: '{name}' must be a [{name}] table")
        out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in (table or {}).items()}
        for dotted, value in self.section_overrides.get(name, {}).items():
            rest = dotted.removeprefix(f"{name}.")
            sub, _, key = rest.partition(".")
            if key and sub in SUBTABLES.get(name, ()):
                inner = out.setdefault(sub, {})
                if not isinstance(inner, dict):
                    raise ConfigError(f"--set {dotted}: {name}.{sub} = {inner!r} in the file "
                                      f"is not a table of {sub}")
                inner[key.strip('"')] = value
            else:
                out[rest] = value
        return out


def assemble(config: Config | str | Path | None = None, overrides: Overrides = None,
             sections: tuple[str, ...] = (), *, build: bool = True) -> Inputs:
    """The one way in: a config (a :class:`Config`, a TOML path or None for the defaults)
    plus overrides (``{"section.key": value}`` or ``["section.key=VALUE", ...]`` as
    ``--set``), validated, and the ``sections`` asked for (of :data:`OTHER_SECTIONS`:
    their tables in the file and their overrides, :meth:`Inputs.section`).

    An override of a section not asked for goes to the config (so ``sweep.*`` where no
    sweep is made is an unknown key). A path is read once; its overrides are a later layer
    than the file (a stated key replaces the file's pair, :func:`load_config`). ``build``
    False: the config is not built (``Inputs.config`` None; the overrides are still parsed
    and sorted). Raises :class:`ConfigError` on bad input.
    """
    if config is not None and not isinstance(config, Config | str | Path):
        raise ConfigError(f"config = {config!r}: expected a Config, a path to a TOML file "
                          "or None")
    unknown = [n for n in sections if n not in OTHER_SECTIONS]
    if unknown:
        raise ValueError(f"sections {unknown}: accepted: {', '.join(OTHER_SECTIONS)}")
    mine: dict[str, dict[str, Any]] = {n: {} for n in sections}
    plain: dict[str, Any] = {}
    for k, v in override_pairs(overrides):
        head = k.split(".", 1)[0] if isinstance(k, str) else None
        (mine[head] if head in mine else plain)[k] = v
    doc = read_toml(config) if isinstance(config, str | Path) else None
    cfg = None
    if build:
        if isinstance(config, Config):
            cfg = _build(config.to_dict(), plain, origin="override")
        else:
            cfg = load_config(config, plain, doc=doc)
    tables = {n: (doc.get(n) if isinstance(doc, dict) else None) for n in sections}
    return Inputs(cfg, tables, mine, plain, str(config) if doc is not None else "config")
