"""The hydrodynamic table: A55(omega), B55(omega) and the pitch excitation per metre of wave.

Columns (the CSV layout of ``gyrowave hydro export``)::

    omega                 [rad/s]   wave frequency, strictly increasing
    added_mass            [kg m^2]  pitch added mass A55
    radiation_damping     [N m s]   pitch radiation damping B55 (>= 0)
    excitation_amplitude  [N m/m]   pitch excitation moment per metre of wave amplitude
    excitation_phase      [rad]     so that M(t) = a * excitation_amplitude * cos(omega t + phase)

and, optionally (both or neither; a 5-column table has no roll data)::

    roll_added_mass        [kg m^2]  roll added mass A44 about the CoG
    roll_radiation_damping [N m s]   roll radiation damping B44 about the CoG (>= 0)

Lines starting with '#' are comments (the export writes units and provenance there). One
comment is read: ``# a_inf_kg_m2 = <value>``, the pitch infinite-frequency added mass A_inf
[kg m^2] the radiation state-space model needs (:func:`read_csv_a_inf`, :func:`load_a_inf`);
``gyrowave hydro export`` writes it.

The table is interpolated by a not-a-knot cubic spline (:data:`INTERPOLATION`), inside its
range only: a frequency outside it is an error at the configuration edge and NaN (a failed
cell) inside jitted code, never an extrapolation. A55 and A44 are interpolated as they are;
the radiation dampings B55 and B44 as ``log(B + LOG_FLOOR * max B)`` against
``log(omega)`` (they fall like powers of omega, about omega^8 for B55 below 2 rad/s, which
no polynomial in omega follows between nodes and which are straight lines there; the
floor keeps a zero row finite); the excitation as the complex value
X5 = excitation_amplitude * exp(i excitation_phase) (real and imaginary parts, as BEM users
do), the amplitude and phase at ``omega`` being those of the interpolated X5.
Interpolating amplitude and phase separately is wrong where |X5| passes through zero (near
0.31 rad/s for the default hull, where X5 is almost imaginary and changes sign): the phase
jumps by pi between two nodes and a blend of the phases gives 0 at 0.348 rad/s instead of
+pi/2.

Why a spline: against Capytaine at the 79 midpoints between the shipped table's nodes
(the provenance's ``interpolation`` records the measurement), linear interpolation was off
by up to 22 % in B55 (at 0.84 rad/s; 13 % at 1.04, where B55 ~ omega^8), 43 % in B44 and
3.1 % in X5; the spline leaves A55 0.003 %, B55 0.017 % (both dampings quoted where they
exceed 1e-8 of their peaks), X5 0.010 %, A44 0.013 %, B44 0.063 %. On the 1080-panel
mesh's own nodes and midpoints, B55 above 1e-7 of its peak: PCHIP 0.74 %, Akima 2.2 %, a
spline of B55 itself 0.17 %; of log B55, PCHIP 0.065 %, the spline 0.018 %.
"""

from __future__ import annotations

import csv
import dataclasses
import json
from importlib import resources
from pathlib import Path

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ..config import ConfigError, omega_of_period
from .spline import per_distinct, spline

COLUMNS = ("omega", "added_mass", "radiation_damping", "excitation_amplitude",
           "excitation_phase")
ROLL_COLUMNS = ("roll_added_mass", "roll_radiation_damping")
UNITS = {"omega": "rad/s", "added_mass": "kg m^2", "radiation_damping": "N m s",
         "excitation_amplitude": "N m/m", "excitation_phase": "rad",
         "roll_added_mass": "kg m^2", "roll_radiation_damping": "N m s"}
#: How the table is interpolated between nodes (module docstring); part of
#: :func:`gyrowave.study.plan.table_digest`, so a cube computed with another interpolant is
#: not resumed with this one.
INTERPOLATION = ("not-a-knot cubic spline; B55, B44 as log(B + 1e-12 max B) against "
                 "log(omega); X5 complex")
#: Floor of the damping columns' log transform, relative to the column's largest value: a
#: row at 0 (read from round-off, :data:`DAMPING_ROUNDOFF`) stays finite. The shipped
#: table's smallest B55 is 1.1e-14 of its peak, so the floor (1e-12) is felt below about
#: 0.45 rad/s only, where B55 < 1e-12 of its peak is round-off (measured on the
#: 1080-panel mesh: with 1e-9 instead, B44's worst midpoint error is 0.11 %, at 0.45 rad/s,
#: against 0.063 %).
LOG_FLOOR = 1e-12
_LOG_COLUMNS = ("radiation_damping", "roll_radiation_damping")


# Hull keys a table was computed for; a config that differs from a table's provenance is refused.
GEOMETRY_KEYS = {"length": "auv.length", "diameter": "auv.diameter",
                 "submergence": "hydro.submergence", "vcg_from_top": "auv.vcg_from_top",
                 "lcg_from_bow": "auv.lcg_from_bow"}


class RadiationMemory(eqx.Module):
    """The fluid's memory in pitch: the state-space realisation of the table's radiation
    kernel (:class:`gyrowave.hydro.radiation.RadiationFit`, real modal form), as the solve
    integrates it. Memory states ``x`` (n,): ``x' = a x + b phi'``, radiation moment
    ``c . x`` [N m]; ``K(jw) = c (jw I - a)^-1 b`` [N m s]. The order n is the shape of
    ``a`` (static under jit).

    Attributes
    ----------
    a : (n, n) [1/s];  b : (n,) [units of x per rad/s of pitch rate];
    c : (n,) [N m per unit of x];  a_inf : A_inf [kg m^2], the infinite-frequency pitch
    added mass the fit used (:func:`radiation_a_inf`);  blocks : ``a``'s diagonal blocks
    """

    a: jnp.ndarray
    b: jnp.ndarray
    c: jnp.ndarray
    a_inf: jnp.ndarray
    blocks: tuple = eqx.field(static=True, default=())  # a's diagonal blocks; (): dense

    @property
    def order(self) -> int:
        """The number of memory states n."""
        return int(np.shape(self.a)[0])


class HydroTable(eqx.Module):
    """Pitch hydrodynamic coefficients over frequency (a pytree of 1-D float64 arrays)."""

    omega: jnp.ndarray
    added_mass: jnp.ndarray
    radiation_damping: jnp.ndarray
    excitation_amplitude: jnp.ndarray
    excitation_phase: jnp.ndarray
    roll_added_mass: jnp.ndarray | None = None        # A44(omega) [kg m^2] about the CoG
    roll_radiation_damping: jnp.ndarray | None = None # B44(omega) [N m s]
    # the pitch radiation's state-space model (simulation.radiation = 'state-space'), fitted
    # to this table's A55 and B55 by with_radiation_memory; None for the constant model
    memory: RadiationMemory | None = None
    source: str = eqx.field(static=True, default="arrays")

    @property
    def omega_range(self) -> tuple[float, float]:
        """(lowest, highest) tabulated frequency [rad/s]."""
        w = np.asarray(self.omega)
        return float(w[0]), float(w[-1])

    def interp(self, column: str, omega, xp=jnp):
        """Column ``column`` (a name of :attr:`columns`, not the excitation's) at ``omega``
        [rad/s], by :data:`INTERPOLATION`; NaN outside the table's range (never
        extrapolated). ``xp``: jax.numpy (traceable, differentiable in ``omega``) or numpy
        (the configuration edge's image of the same numbers)."""
        if xp is np and np.ndim(omega):
            return per_distinct(lambda w: self._interp(column, w, np), omega)
        return self._interp(column, omega, xp)

    def _interp(self, column: str, omega, xp):
        x = xp.asarray(self.omega)
        omega = xp.asarray(omega, dtype=x.dtype)
        inside = (omega >= x[0]) & (omega <= x[-1])
        w = xp.clip(omega, x[0], x[-1])
        y = xp.asarray(getattr(self, column))
        if column in _LOG_COLUMNS:
            floor = LOG_FLOOR * xp.max(y)
            v = xp.exp(spline(xp.log(x), xp.log(y + floor), xp.log(w), xp)) - floor
            v = xp.maximum(v, 0.0)
        else:
            v = spline(x, y, w, xp)
        return xp.where(inside, v, xp.nan)

    def at(self, omega, xp=jnp):
        """(A55 [kg m^2], B55 [N m s], amplitude [N m/m], phase [rad]) at ``omega`` [rad/s].

        Interpolated by :data:`INTERPOLATION` (module docstring): amplitude and phase (in
        (-pi, pi]) are those of the interpolated complex excitation X5. Traceable and
        differentiable in ``omega`` (``xp`` = jax.numpy, the default; numpy gives the same
        numbers): NaN outside the table range, so a jitted sweep marks the cell failed.
        """
        if xp is np and np.ndim(omega):
            return per_distinct(lambda w: self._at(w, np), omega)
        return self._at(omega, xp)

    def _at(self, omega, xp):
        x = xp.asarray(self.omega)
        omega = xp.asarray(omega, dtype=x.dtype)
        inside = (omega >= x[0]) & (omega <= x[-1])
        w = xp.clip(omega, x[0], x[-1])
        amp, ph = xp.asarray(self.excitation_amplitude), xp.asarray(self.excitation_phase)
        re = xp.where(inside, spline(x, amp * xp.cos(ph), w, xp), xp.nan)
        im = xp.where(inside, spline(x, amp * xp.sin(ph), w, xp), xp.nan)
        return (self.interp("added_mass", omega, xp), self.interp("radiation_damping", omega, xp),
                xp.hypot(re, im), xp.arctan2(im, re))

    @property
    def has_roll(self) -> bool:
        """Whether the table carries the roll coefficients A44 and B44."""
        return self.roll_added_mass is not None and self.roll_radiation_damping is not None

    def roll_at(self, omega, xp=jnp):
        """(A44 [kg m^2], B44 [N m s]) at ``omega`` [rad/s], about the centre of gravity.

        Interpolated and traceable like :meth:`at`: NaN outside the table range. Raises
        :class:`ConfigError` if the table carries no roll coefficients.
        """
        if not self.has_roll:
            raise ConfigError(f"the hydrodynamic table ({self.source}) has no roll "
                              f"coefficients (columns {','.join(ROLL_COLUMNS)}), which "
                              "auv.roll = true needs")
        return (self.interp("roll_added_mass", omega, xp),
                self.interp("roll_radiation_damping", omega, xp))

    def radiation_memory(self) -> RadiationMemory:
        """The table's state-space radiation model (:func:`with_radiation_memory`); raises
        :class:`ConfigError` if it carries none."""
        if self.memory is None:
            raise ConfigError(f"simulation.radiation = 'state-space': the hydrodynamic table "
                              f"({self.source}) carries no radiation state-space model; load "
                              "it with gyrowave.hydro.table.load_table, or give it one with "
                              "gyrowave.hydro.table.with_radiation_memory")
        return self.memory

    def check_omega(self, omega: float, key: str = "wave.omega") -> None:
        """Raise :class:`ConfigError` if ``omega`` is outside the table."""
        lo, hi = self.omega_range
        if not (lo <= omega <= hi):
            raise ConfigError(f"{key} = {omega:g} rad/s is outside the hydrodynamic table "
                              f"({self.source}); accepted: {lo:g} to {hi:g} rad/s "
                              "(no extrapolation)")

    def check_period(self, period: float, key: str = "wave.period") -> None:
        """Raise :class:`ConfigError` if the wave of period ``period`` [s] (omega = 2 pi / T)
        is outside the table; the message gives the accepted range in s."""
        lo, hi = self.omega_range
        if not (lo <= omega_of_period(period) <= hi):
            longest = omega_of_period(lo) if lo > 0 else float("inf")
            raise ConfigError(f"{key} = {period:g} s is outside the hydrodynamic table "
                              f"({self.source}); accepted: {omega_of_period(hi):g} to "
                              f"{longest:g} s (wave.omega = 2 pi / T from {lo:g} to "
                              f"{hi:g} rad/s; no extrapolation)")

    @property
    def columns(self) -> tuple[str, ...]:
        """The table's column names (:data:`COLUMNS`, plus :data:`ROLL_COLUMNS` if any)."""
        return COLUMNS + ROLL_COLUMNS if self.has_roll else COLUMNS

    def to_columns(self) -> dict[str, np.ndarray]:
        """The columns as numpy arrays (phase wrapped to (-pi, pi])."""
        cols = {c: np.asarray(getattr(self, c), dtype=float) for c in self.columns}
        cols["excitation_phase"] = np.angle(np.exp(1j * cols["excitation_phase"]))
        return cols


#: Round-off tolerance for radiation damping, relative to the column's largest value. A BEM
#: solver returns B(omega) at round-off where the true value is tiny (the lowest
#: frequencies: the shipped table has B55(0.2 rad/s) = 4.5e-13 N m s, 1e-14 of its peak; a
#: 280-panel run gave -1.6e-12 N m s, 5e-14 of its peak). A value in [-tol, 0) with
#: tol = DAMPING_ROUNDOFF * max(B) is read as 0 (documented, not silent: the module and
#: README say so); it is at most 4e-8 N m s for the default hull, 1e-8 of the PTO damping.
#: Anything more negative is refused, naming the frequency and the value.
DAMPING_ROUNDOFF = 1e-9


def _check_damping(name: str, values: np.ndarray, omega: np.ndarray, source: str) -> np.ndarray:
    tol = DAMPING_ROUNDOFF * max(float(np.max(values)), 0.0)
    bad = np.flatnonzero(values < -tol)
    if bad.size:
        i = int(bad[np.argmin(values[bad])])
        raise ConfigError(
            f"{source}: {name} must be >= 0 N m s; at omega = {omega[i]:g} rad/s it is "
            f"{values[i]:.3g} N m s ({bad.size} row(s) below zero; only round-off down to "
            f"-{DAMPING_ROUNDOFF:g} x max = {-tol:.3g} N m s is read as 0)")
    return np.where(values < 0, 0.0, values)


def from_columns(cols: dict[str, np.ndarray], source: str) -> HydroTable:
    """Validate columns and build a :class:`HydroTable` (raises :class:`ConfigError`).

    The roll columns (:data:`ROLL_COLUMNS`) are optional, both or neither.
    """
    missing = [c for c in COLUMNS if c not in cols]
    if missing:
        raise ConfigError(f"{source}: hydrodynamic table lacks column(s) {', '.join(missing)}; "
                          f"expected {','.join(COLUMNS)} (optionally "
                          f"{','.join(ROLL_COLUMNS)})")
    roll = [c for c in ROLL_COLUMNS if c in cols and cols[c] is not None]
    if roll and len(roll) != len(ROLL_COLUMNS):
        raise ConfigError(f"{source}: the roll columns come together: {','.join(ROLL_COLUMNS)}"
                          f" (found only {','.join(roll)})")
    names = COLUMNS + tuple(roll)
    arrs = {c: np.asarray(cols[c], dtype=float).ravel() for c in names}
    n = len(arrs["omega"])
    if n < 2 or any(len(a) != n for a in arrs.values()):
        raise ConfigError(f"{source}: hydrodynamic table needs >= 2 rows of equal length")
    for c, a in arrs.items():
        if not np.all(np.isfinite(a)):
            raise ConfigError(f"{source}: column {c} has non-finite values")
    if np.any(np.diff(arrs["omega"]) <= 0) or arrs["omega"][0] <= 0:
        raise ConfigError(f"{source}: omega must be positive and strictly increasing")
    for c in ("radiation_damping", "roll_radiation_damping"):
        if c in arrs:
            arrs[c] = _check_damping(c, arrs[c], arrs["omega"], source)
    if np.any(arrs["excitation_amplitude"] < 0):
        raise ConfigError(f"{source}: excitation_amplitude must be >= 0 N m/m")
    if "roll_added_mass" in arrs and np.any(arrs["roll_added_mass"] < 0):
        raise ConfigError(f"{source}: roll_added_mass must be >= 0 kg m^2")
    arrs["excitation_phase"] = np.unwrap(arrs["excitation_phase"])
    return HydroTable(**arrs, source=source)


def read_csv(path: str | Path) -> HydroTable:
    """Read a table with the columns of :data:`COLUMNS`, optionally followed by
    :data:`ROLL_COLUMNS` (lines starting '#' skipped)."""
    path = Path(path)
    try:
        lines = [ln for ln in path.read_text().splitlines() if ln.strip() and
                 not ln.lstrip().startswith("#")]
    except (FileNotFoundError, IsADirectoryError, UnicodeDecodeError) as e:
        raise ConfigError(f"hydro.source: cannot read {path} as a CSV table: {e}") from None
    reader = csv.reader(lines)
    try:
        header = tuple(h.strip() for h in next(reader))
    except StopIteration:
        raise ConfigError(f"{path}: empty hydrodynamic table") from None
    if header not in (COLUMNS, COLUMNS + ROLL_COLUMNS):
        raise ConfigError(f"{path}: header is {','.join(header)}; expected exactly "
                          f"{','.join(COLUMNS)} (optionally followed by "
                          f"{','.join(ROLL_COLUMNS)})")
    try:
        rows = np.array([[float(x) for x in row] for row in reader], dtype=float)
    except ValueError as e:
        raise ConfigError(f"{path}: not a numeric table: {e}") from None
    if rows.ndim != 2 or rows.shape[1] != len(header):
        raise ConfigError(f"{path}: every row needs {len(header)} values")
    return from_columns({c: rows[:, i] for i, c in enumerate(header)}, str(path))


#: The comment of a CSV table that carries its A_inf [kg m^2]: ``# a_inf_kg_m2 = 20.41``.
A_INF_COMMENT = "a_inf_kg_m2"


def read_csv_a_inf(path: str | Path) -> float | None:
    """A CSV table's A_inf [kg m^2] from its comment ``# a_inf_kg_m2 = <value>``; None if
    it has no such comment. A malformed or non-finite value is a :class:`ConfigError`."""
    path = Path(path)
    found = None
    for ln in path.read_text().splitlines():
        key, _, value = ln.strip().lstrip("#").strip().partition("=")
        if not ln.lstrip().startswith("#") or key.strip() != A_INF_COMMENT:
            continue
        try:
            found = float(value)
        except ValueError:
            found = float("nan")
        if not np.isfinite(found) or found < 0:
            raise ConfigError(f"{path}: '# {A_INF_COMMENT} = {value.strip()}' is not an "
                              "added mass; accepted: a finite value >= 0 [kg m^2]")
    return found


def write_csv(table: HydroTable, path: str | Path, comments: list[str] | None = None) -> None:
    """Write the table's columns (with roll ones if any), full precision.

    ``comments``: lines written first, each prefixed with '# ' (units, provenance);
    :func:`read_csv` skips them.
    """
    cols = table.to_columns()
    names = table.columns
    with open(path, "w", newline="") as fh:
        for line in comments or []:
            fh.write(f"# {line}\n")
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(names)
        for i in range(len(cols["omega"])):
            w.writerow([repr(float(cols[c][i])) for c in names])


def read_netcdf(path: str | Path) -> tuple[HydroTable, dict]:
    """Read a Capytaine NetCDF dataset; returns the table and its provenance attributes."""
    from . import dataset

    try:
        ds = dataset.read_netcdf(path)
    except (FileNotFoundError, OSError, ValueError) as e:  # ValueError: xarray, not NetCDF
        first = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise ConfigError(f"hydro.source: cannot read {path} as NetCDF: {first}") from None
    try:
        cols = dataset.table_from_dataset(ds)
    except (ValueError, KeyError) as e:
        raise ConfigError(f"{path}: {e}") from None
    return from_columns(cols, str(path)), dict(ds.attrs)


def default_provenance() -> dict:
    """Provenance of the shipped table (how it was computed)."""
    ref = resources.files("gyrowave").joinpath("data/hydro_default.json")
    return json.loads(ref.read_text())


def default_table() -> HydroTable:
    """The table shipped inside the package (Table I hull, computed with Capytaine)."""
    ref = resources.files("gyrowave").joinpath("data/hydro_default.csv")
    with resources.as_file(ref) as p:
        table = read_csv(p)
    return HydroTable(**{c: getattr(table, c) for c in table.columns}, source="default")


#: The NetCDF attribute of ``gyrowave hydro compute`` holding A_inf [kg m^2] (pitch, about the
#: CoG); its roll counterpart is ``gyrowave_roll_a_inf_kg_m2``.
A_INF_ATTR = "gyrowave_a_inf_kg_m2"


def load_a_inf(cfg) -> dict:
    """A_inf of ``hydro.source`` (``cfg`` as :func:`load_table`): ``{"a_inf_kg_m2": [kg m^2],
    "source": str}``, as :func:`radiation_a_inf` reads it (default, NetCDF attribute, CSV
    comment); a source without one is a :class:`ConfigError` naming the ways to get it."""
    from .radiation import default_a_inf

    src = cfg.hydro.source
    if src == "default":
        d = default_a_inf()
        return {"a_inf_kg_m2": d["a_inf_kg_m2"], "source": d["source"]}
    load_table(cfg)  # the same checks (file, type, hull) as the table itself
    path = Path(src)
    if path.suffix.lower() == ".csv":
        value = read_csv_a_inf(path)
        where = f"its comment '# {A_INF_COMMENT} = <value>'"
    else:
        _, attrs = read_netcdf(path)
        value = attrs.get(A_INF_ATTR)
        value = None if value is None else float(np.asarray(value).ravel()[0])
        where = f"its attribute {A_INF_ATTR}"
    if value is None:
        raise ConfigError(
            f"hydro.source = {src!r} has no infinite-frequency added mass A_inf (read from "
            f"{where}), which the radiation state-space model needs; compute the table with "
            "gyrowave hydro compute (it solves omega = inf), or add the comment "
            f"'# {A_INF_COMMENT} = <value>' [kg m^2] to the CSV")
    return {"a_inf_kg_m2": value, "source": f"{src} ({where})"}


def _provenance_geometry(provenance: dict) -> dict[str, float]:
    """Hull inputs of a table's provenance, whatever its spelling.

    The shipped JSON nests them under ``inputs`` as ``length_m``; a NetCDF dataset from
    :func:`gyrowave.hydro.bem.compute_dataset` has ``gyrowave_length_m`` attributes.
    """
    flat = dict(provenance)
    flat.update(provenance.get("inputs", {}) if isinstance(provenance.get("inputs"), dict)
                else {})
    found = {}
    for raw, value in flat.items():
        name = raw.removeprefix("gyrowave_").removesuffix("_m")
        if name in GEOMETRY_KEYS:
            found[name] = float(value)
    return found


def _check_geometry(cfg, provenance: dict, source: str) -> None:
    """Refuse a table computed for another hull or submergence than the configuration's
    (``cfg``: read by attribute, the hull keys of :data:`GEOMETRY_KEYS`)."""
    for k, v in _provenance_geometry(provenance).items():
        section, name = GEOMETRY_KEYS[k].split(".")
        mine = getattr(getattr(cfg, section), name)
        if not np.isclose(v, mine, rtol=1e-9, atol=1e-12):
            key = GEOMETRY_KEYS[k]
            raise ConfigError(
                f"{key} = {mine:g} m but the hydrodynamic table ({source}) was computed for "
                f"{v:g} m; either use the table's hull (--set {key}={v:g}), or compute a "
                f"table for {mine:g} m (gyrowave hydro compute --set {key}={mine:g} --out "
                f"HYDRO.nc) and use it (--set hydro.source=HYDRO.nc)")


def load_table(cfg) -> HydroTable:
    """The table named by ``hydro.source``, checked against the hull in ``cfg`` (a
    :class:`gyrowave.config.Config`, read by attribute: this module imports no config
    class, only its error), with its radiation state-space model when
    ``simulation.radiation = 'state-space'`` (:func:`for_radiation`)."""
    return for_radiation(_load_source(cfg), cfg)


def _load_source(cfg) -> HydroTable:
    # the table of hydro.source, checked against the hull of cfg
    src = cfg.hydro.source
    if src == "default":
        table = default_table()
        _check_geometry(cfg, default_provenance(), "default")
        return table
    path = Path(src)
    if not path.exists():
        raise ConfigError(f"hydro.source = {src!r}: no such file; accepted: 'default', or a "
                          "path to a .csv table or a Capytaine .nc dataset")
    if path.suffix.lower() == ".csv":
        return read_csv(path)  # a bare CSV carries no provenance: the user vouches for it
    if path.suffix.lower() in (".nc", ".netcdf", ".h5"):
        table, attrs = read_netcdf(path)
        _check_geometry(cfg, attrs, src)
        return table
    raise ConfigError(f"hydro.source = {src!r}: unknown file type; accepted: 'default', "
                      ".csv or .nc")


# --- radiation with memory (simulation.radiation = 'state-space'; docs/theory.md section 12)

def radiation_a_inf(table: HydroTable) -> float:
    """The infinite-frequency pitch added mass A_inf [kg m^2] of ``table``: the one place
    the state-space radiation model takes it from. A table that carries its own (an
    ``a_inf`` attribute) gives it; the shipped table ('default') without one takes
    :func:`gyrowave.hydro.radiation.default_a_inf` (Capytaine's omega = inf problem on the
    table's three meshes and check mesh, Richardson-extrapolated); a table read from a file
    takes the file's (a CSV's comment ``# a_inf_kg_m2 = <value>``, a NetCDF's attribute
    :data:`A_INF_ATTR` from ``gyrowave hydro compute``); any other table without one is
    refused (ConfigError naming what is missing)."""
    own = getattr(table, "a_inf", None)
    if own is not None:
        return float(np.asarray(own))
    if table.source == "default":
        from .radiation import default_a_inf

        return float(default_a_inf()["a_inf_kg_m2"])
    path = Path(table.source)
    value = None
    if path.suffix.lower() == ".csv" and path.is_file():
        value = read_csv_a_inf(path)
    elif path.suffix.lower() in (".nc", ".netcdf", ".h5") and path.is_file():
        got = read_netcdf(path)[1].get(A_INF_ATTR)
        value = None if got is None else float(np.asarray(got).ravel()[0])
    if value is not None:
        return value
    raise ConfigError(
        f"simulation.radiation = 'state-space' needs the infinite-frequency pitch added mass "
        f"A_inf [kg m^2] of the hull, which the hydrodynamic table ({table.source}) does not "
        f"carry; accepted: simulation.radiation = 'constant', the shipped table "
        f"(hydro.source = 'default'), a NetCDF from gyrowave hydro compute (attribute "
        f"{A_INF_ATTR}), or a CSV with the comment '# {A_INF_COMMENT} = <value>' [kg m^2]")


_FITS: dict = {}  # radiation_fit's cache (RadiationFit), by table content


def radiation_fit(table: HydroTable):
    """The state-space fit (:func:`gyrowave.hydro.radiation.fit_radiation`, its defaults:
    R^2 >= 0.999 on A55 and B55, stable, passive) of ``table``'s pitch A55 and B55 with
    :func:`radiation_a_inf`, computed once per table content (cached by the SHA-256 of the
    frequencies, both columns and A_inf); the shipped table's is read from
    :data:`gyrowave.hydro.shipped_fit.SHIPPED`, fitted offline. A poor fit is a ConfigError
    that names ``simulation.radiation`` and carries the fit's own account (every order's
    R^2)."""
    from . import radiation  # scipy: imported when a state-space model is asked for
    from .shipped_fit import shipped_fit, table_key

    a_inf = radiation_a_inf(table)
    cols = [np.asarray(getattr(table, c), dtype=np.float64)
            for c in ("omega", "added_mass", "radiation_damping")]
    key = table_key(*cols, a_inf)
    if key not in _FITS:  # the shipped table's fit was done offline (hydro/shipped_fit.py)
        try:
            _FITS[key] = shipped_fit(key, cols[0]) or radiation.fit_radiation(*cols, a_inf)
        except radiation.RadiationFitError as exc:
            raise ConfigError(f"simulation.radiation = 'state-space': the hydrodynamic table "
                              f"({table.source}) admits no acceptable radiation fit; "
                              f"accepted: simulation.radiation = 'constant', or a table "
                              f"whose A55 and B55 the fit follows. {exc}") from None
    return _FITS[key]


def with_radiation_memory(table: HydroTable) -> HydroTable:
    """``table`` carrying its :class:`RadiationMemory` (from :func:`radiation_fit`;
    unchanged if it carries one)."""
    if table.memory is not None:
        return table
    fit = radiation_fit(table)
    memory = RadiationMemory(a=np.asarray(fit.A, dtype=np.float64),
                             b=np.asarray(fit.B, dtype=np.float64)[:, 0],
                             c=np.asarray(fit.C, dtype=np.float64)[0],
                             a_inf=np.asarray(fit.a_inf, dtype=np.float64), blocks=fit.blocks)
    return dataclasses.replace(table, memory=memory)


def for_radiation(table: HydroTable, cfg) -> HydroTable:
    """``table`` as ``cfg``'s ``simulation.radiation`` needs it (read by attribute; absent:
    'constant'): with its state-space model (:func:`with_radiation_memory`) for
    'state-space', without one for 'constant' (so the constant model's compiled programs
    are the same whatever table object they get)."""
    mode = getattr(getattr(cfg, "simulation", None), "radiation", "constant")
    if mode == "state-space":
        return with_radiation_memory(table)
    return table if table.memory is None else dataclasses.replace(table, memory=None)
