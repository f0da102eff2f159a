"""The sweep grid: the ``[sweep]`` section of a config turned into a typed, validated spec.

    [sweep]
    chunk_size = 0          # cells per compiled call; 0: 1024 (exprk4) or 128 (adaptive)
    memory_mb = 1024        # memory budget of one chunk [MiB]
    series_every = 0        # also store time histories every N output steps (0: none)

    [sweep.axes]            # in order: the cube's dimensions follow this order
    "wave.omega" = { start = 0.88, stop = 5.7, num = 50 }
    "pto.damping" = { start = 0.1, stop = 10.0, num = 20, spacing = "log" }
    "flywheel.spin_rpm" = [5000.0, 20000.0, 40000.0]

An axis is any numeric key that leaves the hydrodynamic table unchanged (the keys of
:data:`gyrowave.physics.model.CONFIG_FIELDS`), or a stated key (:data:`gyrowave.config.STATED`):
``"wave.period"`` [s] (the cube's coordinate is the period; each cell is solved with
omega = 2 pi / T) or ``"wave.height"`` [m] (a = H / 2), not both of a pair. Each value is
validated like a config value.
``--set sweep.chunk_size=64`` and ``--set 'sweep.axes.wave.omega=[1.0, 2.0]'`` override;
a ``--set`` of a key that is also an axis, or the other key of its pair (``wave.omega`` with
a ``wave.period`` axis), is refused (the axis would override it).

The cell count is a Python integer (no fixed-width overflow); a grid of more than
:data:`MAX_CELLS` cells is refused, naming its size. Every malformed ``[sweep]`` value
(of any TOML type) is one :class:`ConfigError` naming the key and what is accepted.
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..config import (
    RESOLVED,
    STATED,
    Config,
    ConfigError,
    Overrides,
    all_keys,
    assemble,
)
from ..edge import CONFIG_FIELDS

SWEEP_KEYS = {"axes", "chunk_size", "memory_mb", "series_every"}
DEFAULT_CHUNK_SIZE = 0  # automatic: see gyrowave.study.sweeper.AUTO_CHUNK_SIZE
DEFAULT_MEMORY_MB = 1024
# int64 cell indices with room to spare; a grid this large also cannot be stored (the cube
# holds about 100 bytes a cell)
MAX_CELLS = 2**48
MAX_AXIS_VALUES = 10**6  # values of one axis (kept in memory and in the cube's attributes)
TABLE_KEYS = ("hydro.", "auv.length", "auv.diameter", "auv.vcg_from_top", "auv.lcg_from_bow")


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """Ordered axes (config key, values) and the execution settings of a sweep."""

    axes: tuple[tuple[str, tuple[float, ...]], ...]
    chunk_size: int = DEFAULT_CHUNK_SIZE
    memory_mb: float = DEFAULT_MEMORY_MB
    series_every: int = 0

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(k for k, _ in self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v) for _, v in self.axes)

    @property
    def n_cells(self) -> int:
        """Number of cells, a Python int (exact at any size)."""
        return math.prod(self.shape)

    def values(self, key: str) -> np.ndarray:
        return np.asarray(dict(self.axes)[key], dtype=float)

    def cell_values(self, flat_index: np.ndarray) -> dict[str, np.ndarray]:
        """Axis values of the cells with the given C-order flat indices."""
        idx = np.unravel_index(np.asarray(flat_index, dtype=np.int64), self.shape)
        return {k: np.asarray(v, dtype=float)[i] for (k, v), i in zip(self.axes, idx)}

    def cell_fields(self, flat_index: np.ndarray) -> dict[str, np.ndarray]:
        """:class:`~gyrowave.physics.model.SystemParams` field values of the cells with the given
        flat indices: a stated axis gives its resolved field (``wave.period`` T [s] the
        ``omega`` 2 pi / T [rad/s], ``wave.height`` H [m] the ``amplitude`` H / 2 [m])."""
        out = {}
        for key, v in self.cell_values(flat_index).items():
            if key in STATED:
                resolved, derive, _ = STATED[key]
                out[CONFIG_FIELDS[resolved]] = derive(v)
            else:
                out[CONFIG_FIELDS[key]] = v
        return out

    def to_json(self) -> str:
        """Canonical text (stored in the cube; a resume must match it). Every field that
        shapes the chunks is in it: memory_mb can cap the chunk size."""
        return json.dumps({"axes": [[k, list(v)] for k, v in self.axes],
                           "chunk_size": self.chunk_size, "memory_mb": self.memory_mb,
                           "series_every": self.series_every}, sort_keys=True)


def _finite(v: Any) -> bool:
    """A TOML number (not a bool) that is finite as a float64."""
    if isinstance(v, bool) or not isinstance(v, int | float):
        return False
    try:
        return math.isfinite(float(v))
    except OverflowError:  # an integer beyond float64
        return False


def _axis_values(key: str, spec: Any) -> np.ndarray:
    where = f"sweep.axes.\"{key}\""
    if isinstance(spec, dict):
        if any(not isinstance(k, str) for k in spec):
            raise ConfigError(f"{where}: field names must be text; accepted: start, stop, "
                              "num, spacing")
        unknown = set(spec) - {"start", "stop", "num", "spacing"}
        if unknown:
            raise ConfigError(f"{where}: unknown field(s) {', '.join(sorted(unknown))}; "
                              "accepted: start, stop, num, spacing")
        missing = {"start", "stop", "num"} - set(spec)
        if missing:
            raise ConfigError(f"{where}: missing {', '.join(sorted(missing))}; expected {{ start "
                              "= ..., stop = ..., num = ..., spacing = \"linear\" | \"log\" }")
        num = spec["num"]
        if isinstance(num, bool) or not isinstance(num, int) or not 1 <= num <= MAX_AXIS_VALUES:
            raise ConfigError(f"{where}.num = {num!r}: expected an integer >= 1 "
                              f"(at most {MAX_AXIS_VALUES})")
        start, stop = spec["start"], spec["stop"]
        for name, v in (("start", start), ("stop", stop)):
            if not _finite(v):
                raise ConfigError(f"{where}.{name} = {v!r}: expected a finite number")
        spacing = spec.get("spacing", "linear")
        if not isinstance(spacing, str) or spacing not in ("linear", "log"):
            raise ConfigError(f"{where}.spacing = {spacing!r}: accepted: 'linear', 'log'")
        if spacing == "linear":
            return np.linspace(float(start), float(stop), num)
        if spacing == "log":
            if not (start > 0 and stop > 0):
                raise ConfigError(f"{where}: spacing = \"log\" needs start > 0 and stop > 0, "
                                  f"got start = {start!r}, stop = {stop!r}")
            return np.geomspace(float(start), float(stop), num)
        raise ConfigError(f"{where}.spacing = {spacing!r}: accepted: 'linear', 'log'")
    if isinstance(spec, list):
        if not spec:
            raise ConfigError(f"{where} = []: an axis needs at least one value")
        if len(spec) > MAX_AXIS_VALUES:
            raise ConfigError(f"{where}: {len(spec)} values; at most {MAX_AXIS_VALUES}")
        for v in spec:
            if not _finite(v):
                raise ConfigError(f"{where}: value {v!r} is not a finite number")
        return np.asarray(spec, dtype=float)
    raise ConfigError(f"{where} = {spec!r}: expected a list of numbers or "
                      "{ start, stop, num, spacing = \"linear\" | \"log\" }")


def partner(key: str) -> str | None:
    """The other key of a stated pair (wave.period <-> wave.omega, wave.height <->
    wave.amplitude), None for any other key."""
    return STATED[key][0] if key in STATED else RESOLVED.get(key)


def _check_axis_key(key: str) -> None:
    if key in CONFIG_FIELDS or key in STATED:
        return
    sweepable = ", ".join([*CONFIG_FIELDS, *STATED])
    if key.startswith(TABLE_KEYS) and key in all_keys():
        raise ConfigError(f"sweep axis '{key}' would change the hydrodynamic table, which a "
                          "sweep holds fixed; run one sweep per table (gyrowave hydro compute)"
                          f". Sweepable keys: {sweepable}")
    if key in all_keys():
        raise ConfigError(f"sweep axis '{key}' is not a sweepable numeric key; "
                          f"sweepable keys: {sweepable}")
    near = difflib.get_close_matches(key, list(CONFIG_FIELDS), n=1, cutoff=0.5)
    hint = f"did you mean '{near[0]}'? " if near else ""
    raise ConfigError(f"sweep axis '{key}' is not a configuration key; {hint}"
                      f"sweepable keys: {sweepable}")


def _check_size(shape: list[int], keys: list[str]) -> None:
    n = math.prod(shape)
    if n > MAX_CELLS:
        dims = " x ".join(f"{m} ({k})" for k, m in zip(keys, shape))
        raise ConfigError(f"the sweep grid has {n:.3e} cells ({dims}); at most {MAX_CELLS:.3e} "
                          "(2^48) are accepted: split it into several sweeps")


def sweep_spec(section: dict[str, Any], cfg: Config) -> SweepSpec:
    """Validate a ``[sweep]`` table against ``cfg`` and build the :class:`SweepSpec`."""
    if not isinstance(section, dict):
        raise ConfigError(f"sweep = {section!r}: expected a [sweep] table with a [sweep.axes] "
                          "table, e.g. [sweep.axes] \"wave.omega\" = [1.0, 2.0]")
    unknown = {str(k) for k in section} - SWEEP_KEYS
    if unknown:
        name = sorted(unknown)[0]
        near = difflib.get_close_matches(name, sorted(SWEEP_KEYS), n=1)
        hint = f"; did you mean 'sweep.{near[0]}'?" if near else ""
        raise ConfigError(f"unknown key 'sweep.{name}'{hint} accepted: "
                          f"{', '.join('sweep.' + k for k in sorted(SWEEP_KEYS))}")
    axes_in = section.get("axes")
    if "axes" in section and not isinstance(axes_in, dict):
        raise ConfigError(f"sweep.axes = {axes_in!r}: expected a table of axes, "
                          "[sweep.axes] \"KEY\" = [values] or { start, stop, num, spacing }")
    if not isinstance(axes_in, dict) or not axes_in:
        raise ConfigError("a sweep needs a [sweep.axes] table with at least one axis, e.g. "
                          "\"wave.omega\" = { start = 0.88, stop = 5.7, num = 50 }")
    axes = []
    for key, spec in axes_in.items():
        if not isinstance(key, str):
            raise ConfigError(f"sweep.axes: axis name {key!r} is not a configuration key")
        _check_axis_key(key)
        with np.errstate(over="ignore", invalid="ignore"):
            values = _axis_values(key, spec)
        if not np.all(np.isfinite(values)):
            raise ConfigError(f"sweep.axes.\"{key}\": the range overflows float64")
        if len(np.unique(values)) != len(values):
            raise ConfigError(f"sweep.axes.\"{key}\": values must be distinct")
        if key == "wave.seed" and not np.all(values == np.round(values)):
            raise ConfigError(f"sweep.axes.\"{key}\": seeds are whole numbers; got "
                              f"{values[values != np.round(values)][0]:g}")
        for v in (values.min(), values.max()):
            cfg.replace(**{key: float(v)})  # the key's own range and the consistency rules
        pair = {"wave.peak_period", "wave.energy_period"}
        if key in pair and pair - {key} <= {k for k, _ in axes}:
            raise ConfigError("sweep axes \"wave.energy_period\" and \"wave.peak_period\" are "
                              "both given; sweep one of them (wave.energy_period replaces "
                              "wave.peak_period)")
        if partner(key) in {k for k, _ in axes}:
            stated, resolved = (key, partner(key)) if key in STATED else (partner(key), key)
            raise ConfigError(f"sweep axes \"{stated}\" and \"{resolved}\" are both given; "
                              f"sweep one of them ({stated} replaces {resolved}: "
                              f"{STATED[stated][2]})")
        axes.append((key, tuple(float(v) for v in values)))
        _check_size([len(v) for _, v in axes], [k for k, _ in axes])

    def integer(name, default, lo):
        v = section.get(name, default)
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= MAX_CELLS:
            raise ConfigError(f"sweep.{name} = {v!r}: expected an integer >= {lo} "
                              f"(at most {MAX_CELLS})")
        return v

    memory = section.get("memory_mb", DEFAULT_MEMORY_MB)
    if not _finite(memory) or not memory > 0:
        raise ConfigError(f"sweep.memory_mb = {memory!r}: expected a number > 0 (MiB)")
    return SweepSpec(axes=tuple(axes), chunk_size=integer("chunk_size", DEFAULT_CHUNK_SIZE, 0),
                     memory_mb=float(memory), series_every=integer("series_every", 0, 0))


def load_sweep(path: str | Path | None, overrides: Overrides = None
               ) -> tuple[Config, SweepSpec]:
    """The config and the sweep spec of a TOML file plus ``--set`` overrides (the
    ``sweep.*`` ones set in its ``[sweep]``; :func:`gyrowave.config.assemble`)."""
    inputs = assemble(path, overrides, ("sweep",))
    cfg, table = inputs.config, inputs.tables["sweep"]
    if table is not None and not isinstance(table, dict):
        sweep_spec(table, cfg)  # raises: names the bad [sweep] value
    spec = sweep_spec(inputs.section("sweep"), cfg)
    refuse_axis_overrides(list(inputs.config_overrides), spec)
    return cfg, spec


def refuse_axis_overrides(keys, spec: SweepSpec, python: bool = False) -> None:
    """Refuse an override of a config key that a sweep axis sets in every cell (itself, or
    the other statement of the same quantity: wave.period for wave.omega, ...): the
    override would be silently lost. ``python``: name the override as
    :func:`gyrowave.sweep`'s ``overrides`` and ``axes`` instead of ``--set``."""
    for k in keys:
        axis = k if k in spec.keys else partner(k) if partner(k) in spec.keys else None
        if axis is None:
            continue
        given = f"overrides[{k!r}]" if python else f"--set {k}=..."
        fix = (f"drop the override, or change axes[{axis!r}]" if python
               else f"drop the --set, or change the axis with --set 'sweep.axes.{axis}=[...]'")
        if axis == k:
            raise ConfigError(f"{given}: '{k}' is also a sweep axis, which would override it "
                              f"in every cell; {fix}")
        raise ConfigError(f"{given}: the sweep axis '{axis}' replaces it in every cell ({k} "
                          f"and {axis} state one quantity); {fix}")
