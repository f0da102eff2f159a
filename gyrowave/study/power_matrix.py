"""Power matrices (IEC TS 62600-100) from a sweep cube, and a site's mean power and energy.

A power matrix is one sweep: a cube with the axes ``wave.significant_height`` Hs [m] and
``wave.peak_period`` Tp [s] (or ``wave.energy_period`` Te [s]), and usually ``wave.seed``
(realisations of each sea state). :func:`power_matrix` reduces ``mean_power`` [W] over the
seeds, per (Hs, T) bin, into the standard's tables::

    mean_power  [W]  mean over the seeds whose status is ok
    std_power   [W]  their sample standard deviation (ddof = 1; NaN with fewer than 2)
    count       [-]  how many seeds are ok
    min_power, max_power [W]
    failed, outside_model, not_computed [-]  the seeds excluded, by reason

A failed cell (status 1-4), one outside the model (status 5: e.g. a trough that uncovers
the hull; the cube keeps its metrics) and one not computed (-1) are excluded and counted,
never averaged as numbers; a bin with no ok seed holds NaN. Any other cube axis is fixed by
``select`` (one of its values) or kept: the tables then have it as a leading dimension.

With a scatter table (:mod:`gyrowave.study.scatter`; occurrence over Hm0 x Te or Hs x Tp
bins, normalised to 1), each matrix value is placed in the scatter bin that holds its
(Hs, T) (low <= value < high; two cube values in one bin are refused), and

    site mean power  P_site = sum over bins of P(bin) x occurrence(bin)     [W]
    mean annual energy  E = 8 766 h x P_site                               [Wh]

(8 766 h = 365.25 days). The cube's ``electrical_power`` and ``net_power`` [W] (the losses,
docs/theory.md "Losses and net power") are reduced like the sea's metrics (their mean over
the ok seeds), and with a site ``site_net_power`` [W] is the same sum of the net power
(equal to the gross with every loss off). A scatter bin with occurrence but no matrix
value (outside the cube's grid, or no ok seed there) is *uncovered*: its share is
reported, and P_site is then
a **lower bound** (the PTO power B_g beta_dot^2 is never negative, so the missing bins can
only add), never a value; ``site_kind`` says which. No bin of the scatter matching any
matrix value is refused (the bins do not match).

Periods: if the cube is over Tp and the scatter over Te (or the reverse), the cube's
periods are converted with the cube's JONSWAP gamma (``wave.gamma``; 1 for Bretschneider)
by :func:`gyrowave.waves.spectra.peak_period_from_energy_period` (the ITTC fit the solve
uses for ``wave.energy_period``), and the conversion is recorded and printed.

The PM.h5 layout: docs/file-formats.md ("Power matrix").
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from .. import __version__
from ..config import ConfigError
from ..solvers.status import STATUS_OK, STATUS_OUTSIDE_MODEL
from .files import expect_kind, open_h5
from .scatter import SYMBOL, Scatter

HEIGHT_KEY = "wave.significant_height"
PEAK_KEY = "wave.peak_period"
ENERGY_KEY = "wave.energy_period"
PERIOD_KEYS = (PEAK_KEY, ENERGY_KEY)
SEED_KEY = "wave.seed"
GAMMA_KEY = "wave.gamma"
HOURS_PER_YEAR = 8766.0  # 365.25 days [h]
NOT_COMPUTED = -1
POWER_TABLES = ("mean_power", "std_power", "min_power", "max_power")
COUNT_TABLES = ("count", "failed", "outside_model", "not_computed")
TABLE_DOC = {
    "mean_power": ("W", "mean over the ok seeds of the cells' mean PTO power"),
    "std_power": ("W", "sample standard deviation (ddof = 1) over the ok seeds"),
    "min_power": ("W", "smallest over the ok seeds"),
    "max_power": ("W", "largest over the ok seeds"),
    "count": ("1", "seeds whose status is ok (the ones the statistics use)"),
    "failed": ("1", "seeds excluded: the solve failed (status 1 to 4)"),
    "outside_model": ("1", "seeds excluded: outside the model (status 5)"),
    "not_computed": ("1", "seeds excluded: not computed (status -1)"),
}
POWER_MATRIX_MARK = "power_matrix"  # the file attribute that says what PM.h5 is
# the cube's sea metrics (gyrowave.sea.SEA_METRICS) carried into PM.h5 as their mean over
# the ok seeds, where the cube has them: the record's realised Hm0 [m], the energy flux J
# [W/m], the capture width P / J [m], the share of the absorption limit [-]
SEA_TABLES = ("hm0_record", "energy_flux", "capture_width", "bound_share")
# with losses (docs/theory.md, "Losses and net power"): the electrical and the net power [W],
# their mean over the ok seeds likewise (and with a site, the site's net mean power)
LOSS_TABLES = ("electrical_power", "net_power")


def reduce_seeds(power, status, axis: int = -1) -> dict[str, np.ndarray]:
    """The power-matrix tables of ``power`` [W] over ``axis`` (the seeds), using only the
    cells whose ``status`` is ok (module docstring): mean, std (ddof 1), min, max [W] and
    count, failed, outside_model, not_computed [-]."""
    p = np.moveaxis(np.asarray(power, dtype=float), axis, -1)
    s = np.moveaxis(np.asarray(status), axis, -1)
    ok = s == STATUS_OK
    if np.any(ok & ~np.isfinite(p)):
        raise ConfigError("the cube is corrupt: a cell whose status is ok holds a non-finite "
                          "mean_power")
    n = ok.sum(-1)
    x = np.where(ok, p, 0.0)
    safe = np.maximum(n, 1)
    mean = np.where(n > 0, x.sum(-1) / safe, np.nan)
    dev = np.where(ok, p - mean[..., None], 0.0)
    std = np.where(n > 1, np.sqrt((dev**2).sum(-1) / np.maximum(n - 1, 1)), np.nan)
    lo = np.where(n > 0, np.where(ok, p, np.inf).min(-1), np.nan)
    hi = np.where(n > 0, np.where(ok, p, -np.inf).max(-1), np.nan)
    return {"mean_power": mean, "std_power": std, "min_power": lo, "max_power": hi,
            "count": n.astype(np.int64),
            "failed": ((s >= 1) & (s < STATUS_OUTSIDE_MODEL)).sum(-1).astype(np.int64),
            "outside_model": (s == STATUS_OUTSIDE_MODEL).sum(-1).astype(np.int64),
            "not_computed": (s == NOT_COMPUTED).sum(-1).astype(np.int64)}


def site_power(mean: np.ndarray, occurrence: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(P_site [W], uncovered share [-]) of a matrix ``mean`` (..., n_h, n_t) [W] (NaN: no
    value) against ``occurrence`` on the same bins (normalised over the scatter; bins of
    the scatter outside the matrix are not in it, so pass their share separately): the sum
    of mean x occurrence over the bins with a value, and the occurrence of those without."""
    has = np.isfinite(mean)
    p = np.where(has, mean, 0.0) * occurrence
    return p.sum((-2, -1)), np.where(has, 0.0, occurrence).sum((-2, -1))


@dataclass
class Site:
    """A scatter placed on a matrix: the figures of :class:`PowerMatrix` with a site."""

    scatter: Scatter
    occurrence: np.ndarray  # (n_h, n_t) on the matrix's bins (0 outside the scatter)
    h_bin: np.ndarray  # scatter bin of each matrix Hs (-1: outside)
    t_bin: np.ndarray  # scatter bin of each matrix period (converted) (-1: outside)
    periods: np.ndarray  # the matrix's periods in the scatter's key [s]
    conversion: str  # "" or how the periods were converted
    mean_power: np.ndarray  # (*kept) [W]
    uncovered: np.ndarray  # (*kept) share of the occurrence without a matrix value [-]
    net_power: np.ndarray | None  # (*kept) [W] the same sum of the net power (None: no net)
    covered: np.ndarray  # (*kept, scatter n_h, scatter n_t) bool: the bin has a value

    @property
    def kind(self) -> np.ndarray:
        return np.where(self.uncovered > 0, "lower bound", "complete")

    @property
    def annual_energy_wh(self) -> np.ndarray:
        """8 766 h x the site's mean power [Wh]."""
        return HOURS_PER_YEAR * self.mean_power


@dataclass
class PowerMatrix:
    """The tables over (*kept axes, Hs, T) and what they came from (module docstring)."""

    height: np.ndarray  # [m]
    period: np.ndarray  # [s]
    period_key: str
    kept: dict[str, np.ndarray]  # kept axes, in the cube's order
    tables: dict[str, np.ndarray]
    n_seeds: int
    seed_values: np.ndarray | None
    select: dict[str, float]
    cube_path: str
    cube_config: str
    cube_version: str
    gamma: float | None  # the cube's JONSWAP gamma (1: Bretschneider; None: unknown)
    site: Site | None = None
    extra: dict = field(default_factory=dict)

    def to_hdf5(self, path: str | Path) -> Path:
        """Write PM.h5 (docs/file-formats.md, "Power matrix")."""
        return _write(self, Path(path))

    def lines(self) -> list[str]:
        """The summary with units, one line each (what ``gyrowave power-matrix`` prints)."""
        return _lines(self)


def _cube_arrays(path: Path, names: tuple[str, ...]) -> tuple[dict, dict, dict]:
    """(axes, data, attrs) of a cube, read with h5py (no JAX); ``names`` the datasets."""
    try:
        with open_h5(path) as f:
            spec = json.loads(f.attrs["sweep"])
            axes = {k: np.asarray(f[k][()], dtype=float) for k, _ in spec["axes"]}
            data = {"status": f["status"][()]}
            data.update({n: f[n][()] for n in names if n in f and n != "status"})
            units = {n: str(f[n].attrs.get("units", "")) for n in names if n in f}
            attrs = {k: f.attrs[k] for k in ("config", "gyrowave_version") if k in f.attrs}
    except (OSError, KeyError, ValueError) as e:
        raise ConfigError(f"{path}: not a readable gyrowave cube ({e})") from None
    if "mean_power" not in data:
        raise ConfigError(f"{path}: the cube has no mean_power dataset")
    attrs["units"] = units
    return axes, data, attrs


def _matrix_axes(axes: dict, path: Path) -> str:
    """The cube's period key; ConfigError naming what is missing."""
    periods = [k for k in PERIOD_KEYS if k in axes]
    missing = [] if HEIGHT_KEY in axes else [f"{HEIGHT_KEY} [m]"]
    if not periods:
        missing.append(f"{PEAK_KEY} or {ENERGY_KEY} [s]")
    if missing:
        raise ConfigError(
            f"{path}: not a power-matrix cube: no {' and no '.join(missing)} axis (its axes: "
            f"{', '.join(axes) or 'none'}); sweep [sweep.axes] \"{HEIGHT_KEY}\" and "
            f"\"{PEAK_KEY}\" (and \"{SEED_KEY}\" for realisations)")
    if len(periods) > 1:
        raise ConfigError(f"{path}: both {PEAK_KEY} and {ENERGY_KEY} are axes; a power "
                          "matrix takes one period axis")
    return periods[0]


def _selection(axes: dict, select: dict, path: Path) -> dict[str, int]:
    """The index of each selected axis value; ConfigError for a key or value not in the
    cube."""
    out = {}
    for key, value in select.items():
        if key not in axes:
            raise ConfigError(f"--select {key}: not an axis of {path}; axes: "
                              f"{', '.join(axes)}")
        if key in (HEIGHT_KEY, *PERIOD_KEYS):
            raise ConfigError(f"--select {key}: an axis of the matrix itself; the matrix "
                              "keeps every value")
        hit = np.flatnonzero(np.isclose(axes[key], float(value), rtol=1e-12, atol=0))
        if not len(hit):
            raise ConfigError(f"--select {key}={value:g}: not a value of that axis in {path} "
                              f"(values: {', '.join(f'{v:g}' for v in axes[key][:8])}"
                              f"{', ...' if len(axes[key]) > 8 else ''})")
        out[key] = int(hit[0])
    return out


def _cube_gamma(config_text: str, axes: dict, select: dict[str, int]) -> float | None:
    """The cube's JONSWAP gamma (selected, or the config's); 1 for Bretschneider; None if
    the config says neither (or gamma is a kept axis)."""
    if GAMMA_KEY in axes:
        return float(axes[GAMMA_KEY][select[GAMMA_KEY]]) if GAMMA_KEY in select else None
    try:
        wave = tomllib.loads(config_text).get("wave", {})
    except tomllib.TOMLDecodeError:
        return None
    if wave.get("spectrum") == "bretschneider":
        return 1.0
    g = wave.get("gamma")
    return float(g) if isinstance(g, int | float) else None


def power_matrix(cube_path: str | Path, select: dict | None = None,
                 scatter: Scatter | str | Path | None = None) -> PowerMatrix:
    """The power matrix of a cube (module docstring), with a site if ``scatter`` (a
    :class:`Scatter` or the path of its CSV) is given. ``select``: {axis key: value} fixing
    axes other than Hs and the period; every other axis is kept. Raises ConfigError (a
    cube that is not a power-matrix cube, naming the missing axis; a bad selection; a
    scatter whose bins do not match) or InputFileError (a missing or corrupt file)."""
    path = expect_kind(cube_path, "cube")
    axes, data, attrs = _cube_arrays(path, ("mean_power", "status", *SEA_TABLES,
                                            *LOSS_TABLES))
    period_key = _matrix_axes(axes, path)
    index = _selection(axes, dict(select or {}), path)
    names = list(axes)
    sl = tuple(index.get(k, slice(None)) for k in names)
    left = [k for k in names if k not in index]
    kept = [k for k in left if k not in (HEIGHT_KEY, period_key, SEED_KEY)]
    order = [left.index(k) for k in (*kept, HEIGHT_KEY, period_key)]
    if SEED_KEY in left:
        order.append(left.index(SEED_KEY))

    def arrange(a):
        a = np.transpose(np.asarray(a)[sl], order)
        return a if SEED_KEY in left else a[..., None]

    status = arrange(data["status"])
    tables = reduce_seeds(arrange(data["mean_power"]), status)
    extra = {}
    for name in (*SEA_TABLES, *LOSS_TABLES):  # the mean over the ok seeds (as the power's)
        if name in data:
            ok = status == STATUS_OK
            v = np.where(ok, arrange(data[name]), 0.0).sum(-1)
            n = ok.sum(-1)
            extra[name] = (np.where(n > 0, v / np.maximum(n, 1), np.nan),
                           attrs["units"].get(name, ""))
    seeds = axes.get(SEED_KEY) if SEED_KEY in left else None
    pm = PowerMatrix(
        height=axes[HEIGHT_KEY], period=axes[period_key], period_key=period_key,
        kept={k: axes[k] for k in kept}, tables=tables,
        n_seeds=1 if seeds is None else len(seeds), seed_values=seeds,
        select={k: float(axes[k][i]) for k, i in index.items()}, cube_path=str(path),
        cube_config=str(attrs.get("config", "")),
        cube_version=str(attrs.get("gyrowave_version", "?")),
        gamma=_cube_gamma(str(attrs.get("config", "")), axes, index), extra=extra)
    if scatter is not None:
        from .scatter import read_scatter

        sc = scatter if isinstance(scatter, Scatter) else read_scatter(scatter)
        pm.site = place_site(pm, sc)
    return pm


def converted_periods(periods, from_key: str, to_key: str, gamma: float | None) -> tuple:
    """(periods in ``to_key`` [s], a sentence saying how) of ``periods`` [s] in
    ``from_key``; Te = F(gamma) Tp with the ITTC fit of
    :func:`gyrowave.waves.spectra.peak_period_from_energy_period`."""
    periods = np.asarray(periods, dtype=float)
    if from_key == to_key:
        return periods, ""
    if gamma is None:
        raise ConfigError(f"the cube is over {from_key} and the scatter over {to_key}: "
                          "converting needs the cube's wave.gamma (JONSWAP) or "
                          "wave.spectrum = 'bretschneider', and the cube states neither "
                          "(or wave.gamma is a kept axis: --select wave.gamma=VALUE)")
    from ..waves.spectra import peak_period_from_energy_period

    factor = 1.0 / float(peak_period_from_energy_period(1.0, gamma))  # Te / Tp
    out = periods * factor if from_key == PEAK_KEY else periods / factor
    how = (f"{SYMBOL[from_key]} converted to {SYMBOL[to_key]} with the cube's gamma "
           f"{gamma:g}: Te = {factor:.5f} Tp (ITTC 2002 fit, "
           "gyrowave.waves.spectra.peak_period_from_energy_period)")
    return out, how


def _bins(edges, values, key: str, scatter: Scatter, what: str) -> np.ndarray:
    """The scatter bin of each matrix value (-1 outside); two values in one bin refused."""
    b = Scatter.bin_of(edges, values)
    inside = b[b >= 0]
    if len(np.unique(inside)) < len(inside):
        dup = int(np.flatnonzero(np.bincount(inside) > 1)[0])  # the bin holding two
        vals = [f"{v:g}" for v, i in zip(values, b) if i == dup]
        raise ConfigError(f"--scatter {scatter.path}: the bins do not match the cube: the "
                          f"cube's {what} {' and '.join(vals)} fall in one {SYMBOL[key]} bin "
                          f"[{edges[dup]:g}, {edges[dup + 1]:g}) (one matrix value a bin)")
    return b


def place_site(pm: PowerMatrix, sc: Scatter) -> Site:
    """The scatter on the matrix's bins and the site's mean power (module docstring)."""
    periods, how = converted_periods(pm.period, pm.period_key, sc.period_key, pm.gamma)
    hb = _bins(sc.height_edges, pm.height, HEIGHT_KEY, sc, f"{HEIGHT_KEY} [m]")
    tb = _bins(sc.period_edges, periods, sc.period_key, sc, f"{sc.period_key} [s]"
               + (" (converted)" if how else ""))
    if not (np.any(hb >= 0) and np.any(tb >= 0)):
        raise ConfigError(
            f"--scatter {sc.path}: the bins do not match the cube: no cube (Hs, "
            f"{SYMBOL[sc.period_key]}) lies in a bin of the scatter (its bins: Hs "
            f"{sc.height_edges[0]:g} to {sc.height_edges[-1]:g} m, {SYMBOL[sc.period_key]} "
            f"{sc.period_edges[0]:g} to {sc.period_edges[-1]:g} s; the cube: Hs "
            f"{pm.height.min():g} to {pm.height.max():g} m, {SYMBOL[sc.period_key]} "
            f"{periods.min():g} to {periods.max():g} s)")
    inside = (hb[:, None] >= 0) & (tb[None, :] >= 0)
    occ = np.where(inside, sc.occurrence[np.maximum(hb, 0)][:, np.maximum(tb, 0)], 0.0)
    mean = pm.tables["mean_power"]
    p_site, _ = site_power(mean, occ)
    kept_shape = mean.shape[:-2]
    covered = np.zeros((*kept_shape, *sc.occurrence.shape), bool)
    ii, jj = np.nonzero(inside)
    covered[..., hb[ii], tb[jj]] = np.isfinite(mean[..., ii, jj])
    uncovered = np.where(covered, 0.0, sc.occurrence).sum((-2, -1))
    net = pm.extra.get("net_power")  # the same bins (net is finite where the mean is)
    return Site(scatter=sc, occurrence=occ, h_bin=hb, t_bin=tb, periods=periods,
                conversion=how, mean_power=p_site, uncovered=uncovered, covered=covered,
                net_power=None if net is None else site_power(net[0], occ)[0])


def _scale(f: h5py.File, name: str, values, unit: str, doc: str = "") -> h5py.Dataset:
    d = f.create_dataset(name, data=np.asarray(values, dtype=float))
    d.make_scale(name.rsplit("/", 1)[-1])
    d.attrs["units"] = unit
    if doc:
        d.attrs["description"] = doc
    return d


def _write(pm: PowerMatrix, path: Path) -> Path:
    """PM.h5: the tables over (kept..., Hs, T) with their axes as dimension scales, the
    site's figures as attributes, the cube's provenance."""
    with h5py.File(path, "w") as f:
        scales = [_scale(f, k, v, _unit(k)) for k, v in pm.kept.items()]
        scales += [_scale(f, HEIGHT_KEY, pm.height, "m", "the cube's Hs values (bins)"),
                   _scale(f, pm.period_key, pm.period, "s", "the cube's period values")]
        for name, a in pm.tables.items():
            d = f.create_dataset(name, data=a)
            d.attrs["units"], d.attrs["description"] = TABLE_DOC[name]
            for i, s in enumerate(scales):
                d.dims[i].attach_scale(s)
        for name, (a, unit) in pm.extra.items():
            d = f.create_dataset(name, data=a)
            d.attrs["units"] = unit
            d.attrs["description"] = f"mean over the ok seeds of the cells' {name}"
            for i, s in enumerate(scales):
                d.dims[i].attach_scale(s)
        f.attrs[POWER_MATRIX_MARK] = "IEC TS 62600-100 power matrix (gyrowave power-matrix)"
        f.attrs["gyrowave_version"] = __version__
        f.attrs["cube"] = pm.cube_path
        f.attrs["config"] = pm.cube_config
        f.attrs["cube_gyrowave_version"] = pm.cube_version
        f.attrs["seed_axis"] = SEED_KEY if pm.seed_values is not None else ""
        f.attrs["n_seeds"] = pm.n_seeds
        f.attrs["select"] = json.dumps(pm.select)
        f.attrs["kept_axes"] = json.dumps(list(pm.kept))
        f.attrs["period_key"] = pm.period_key
        f.attrs["std_ddof"] = 1
        f.attrs["gamma"] = np.nan if pm.gamma is None else pm.gamma
        if pm.seed_values is not None:  # the seeds reduced over: a scale of their own
            _scale(f, SEED_KEY, pm.seed_values, "1", "the cube's seeds (reduced over)")
        if pm.site is not None:
            _write_site(f, pm, scales)
    return path


def _write_site(f: h5py.File, pm: PowerMatrix, scales) -> None:
    s, sc = pm.site, pm.site.scatter
    d = f.create_dataset("occurrence", data=s.occurrence)
    d.attrs["units"] = "1"
    d.attrs["description"] = ("the scatter's occurrence of the bin holding each matrix "
                              "(Hs, T) (normalised over the scatter; 0 outside it)")
    for i, sca in enumerate(scales[-2:]):
        d.dims[i].attach_scale(sca)
    if s.conversion:
        c = f.create_dataset(f"{sc.period_key}_of_matrix", data=s.periods)
        c.attrs["units"] = "s"
        c.attrs["description"] = s.conversion
        c.dims[0].attach_scale(scales[-1])
    g = f.create_group("scatter")
    hs = _scale(f, "scatter/significant_height", sc.height_centres, "m", "bin centres")
    ts = _scale(f, f"scatter/{sc.period_key.split('.', 1)[1]}", sc.period_centres, "s",
                "bin centres")
    _scale(f, "scatter/significant_height_edges", sc.height_edges, "m", "bin edges")
    _scale(f, f"scatter/{sc.period_key.split('.', 1)[1]}_edges", sc.period_edges, "s",
           "bin edges")
    o = g.create_dataset("occurrence", data=sc.occurrence)
    o.attrs["units"] = "1"
    o.dims[0].attach_scale(hs)
    o.dims[1].attach_scale(ts)
    cov = g.create_dataset("covered", data=s.covered.astype(np.int8))
    cov.attrs["description"] = "1 where the scatter bin has a matrix value"
    for i, sca in enumerate(scales[:-2]):
        cov.dims[i].attach_scale(sca)
    cov.dims[cov.ndim - 2].attach_scale(hs)
    cov.dims[cov.ndim - 1].attach_scale(ts)
    g.attrs.update({"file": sc.path, "sha256": sc.sha256, "period_key": sc.period_key,
                    "total_as_given": sc.total, "comments": "\n".join(sc.comments)})
    f.attrs.update({
        "site_mean_power": s.mean_power, "units_site_mean_power": "W",
        "site_kind": json.dumps(s.kind.tolist()) if s.kind.ndim else str(s.kind),
        "uncovered_occurrence": s.uncovered, "units_uncovered_occurrence": "1",
        "annual_energy": s.annual_energy_wh, "units_annual_energy": "Wh",
        "hours_per_year": HOURS_PER_YEAR, "period_conversion": s.conversion})
    if s.net_power is not None:
        f.attrs.update({"site_net_power": s.net_power, "units_site_net_power": "W"})


def _unit(key: str) -> str:
    from ..config import key_info

    try:
        return key_info(key)["unit"]
    except (KeyError, ConfigError):
        return ""


def _fmt_energy(wh: float) -> str:
    return f"{wh:.4g} Wh = {wh / 1000:.4g} kWh"


def _lines(pm: PowerMatrix) -> list[str]:
    t = pm.tables
    sh, st = SYMBOL[HEIGHT_KEY], SYMBOL[pm.period_key]
    cells = {k: int(t[k].sum()) for k in COUNT_TABLES}
    out = [f"power matrix of {pm.cube_path}: {len(pm.height)} {sh} x {len(pm.period)} {st} "
           f"bins ({sh} {pm.height.min():g} to {pm.height.max():g} m, {st} "
           f"{pm.period.min():g} to {pm.period.max():g} s), {pm.n_seeds} seed(s) a bin"
           + (f", selected {json.dumps(pm.select)}" if pm.select else ""),
           f"  cells: {cells['count']} ok; excluded: {cells['failed']} failed, "
           f"{cells['outside_model']} outside the model, {cells['not_computed']} not computed"]
    if "hm0_record" in pm.extra:  # the records' realised Hm0 against the target Hs
        ratio = pm.extra["hm0_record"][0] / pm.height[:, None]
        if np.isfinite(ratio).any():
            out.append(f"  the records' realised Hm0: {np.nanmin(ratio):.4f} to "
                       f"{np.nanmax(ratio):.4f} x the bin's target Hs")
    kept = list(pm.kept)
    for idx in np.ndindex(*t["mean_power"].shape[:-2]):
        where = ", ".join(f"{k} = {pm.kept[k][i]:g}" for k, i in zip(kept, idx))
        if where:
            out.append(f"  at {where}:")
        out += _table_lines(pm, t["mean_power"][idx], t["count"][idx])
        if pm.site is not None:
            out += _site_lines(pm, idx)
    return out


def _table_lines(pm: PowerMatrix, mean: np.ndarray, count: np.ndarray) -> list[str]:
    """The mean-power table [W], rows Hs, columns T; '-' no ok seed, '*' some excluded."""
    head = f"  mean power [W] ({SYMBOL[HEIGHT_KEY]} [m] down, {SYMBOL[pm.period_key]} [s] across)"
    rows = [head, "  " + f"{'':>8}" + "".join(f"{v:>10.4g}" for v in pm.period)]
    for i, h in enumerate(pm.height):
        cells = []
        for j in range(len(pm.period)):
            v = mean[i, j]
            mark = "*" if 0 < count[i, j] < pm.n_seeds else " "
            cells.append(f"{'-':>9} " if not np.isfinite(v) else f"{v:>9.3g}{mark}")
        rows.append("  " + f"{h:>8.4g}" + "".join(cells))
    finite = np.isfinite(mean)
    if finite.any():
        i, j = np.unravel_index(np.nanargmax(np.where(finite, mean, -np.inf)), mean.shape)
        rows.append(f"  largest: {mean[i, j]:.4g} W at {SYMBOL[HEIGHT_KEY]} = "
                    f"{pm.height[i]:g} m, {SYMBOL[pm.period_key]} = {pm.period[j]:g} s"
                    + ("; '*': some seeds excluded, '-': none ok" if (~finite).any()
                       or np.any((count > 0) & (count < pm.n_seeds)) else ""))
    return rows


def off_centre(pm: PowerMatrix) -> str:
    """How far the matrix's values inside the scatter sit from their bins' centres, as
    text ("0.012 s in Te"), or "" where every one is at its centre (to 1e-9 of the bin)."""
    s, sc = pm.site, pm.site.scatter
    parts = []
    for values, bins, edges, key, unit in (
            (pm.height, s.h_bin, sc.height_edges, HEIGHT_KEY, "m"),
            (s.periods, s.t_bin, sc.period_edges, sc.period_key, "s")):
        inside = bins >= 0
        if not inside.any():
            continue
        b = bins[inside]
        centre = 0.5 * (edges[b] + edges[b + 1])
        d = np.abs(values[inside] - centre)
        if np.any(d > 1e-9 * (edges[b + 1] - edges[b])):
            parts.append(f"{d.max():.3g} {unit} in {SYMBOL[key]}")
    return ", ".join(parts)


def _site_lines(pm: PowerMatrix, idx) -> list[str]:
    s = pm.site
    p, unc = float(s.mean_power[idx]), float(s.uncovered[idx])
    out = [f"  site {s.scatter.path} ({s.scatter.source_line()})"]
    if s.conversion:
        out.append(f"  {s.conversion}")
    off = off_centre(pm)
    if off:
        out.append(f"  the cube's values sit off their bins' centres by up to {off} (each "
                   "bin takes the value of the cube's sea state inside it)")
    if unc > 0:
        out.append(f"  site mean power >= {p:.4g} W (a lower bound: bins holding "
                   f"{unc:.2%} of the occurrence have no matrix value); annual energy >= "
                   f"{_fmt_energy(HOURS_PER_YEAR * p)} (8 766 h x the mean power)")
    else:
        out.append(f"  site mean power {p:.4g} W (every bin with occurrence has a matrix "
                   f"value); annual energy {_fmt_energy(HOURS_PER_YEAR * p)} (8 766 h x "
                   "the mean power)")
    if s.net_power is not None and float(s.net_power[idx]) != p:  # losses on
        n = float(s.net_power[idx])
        out.append(f"  site net power {n:.4g} W (electrical less the spin motor's, over the "
                   f"same bins); net annual energy {_fmt_energy(HOURS_PER_YEAR * n)}")
    return out


def read_power_matrix(path: str | Path) -> dict:
    """PM.h5 as plain arrays: ``axes`` (kept, Hs, T), ``tables``, ``attrs``, and with a
    site ``occurrence`` and ``scatter`` (centres, edges, occurrence, covered)."""
    p = Path(path)
    try:
        with h5py.File(p, "r") as f:
            if POWER_MATRIX_MARK not in f.attrs:
                raise ConfigError(f"{p}: not a power matrix (PM.h5 written by gyrowave "
                                  "power-matrix)")
            attrs = dict(f.attrs)
            kept = json.loads(attrs["kept_axes"])
            pk = str(attrs["period_key"])
            out = {"axes": {k: f[k][()] for k in (*kept, HEIGHT_KEY, pk)},
                   "tables": {k: f[k][()] for k in (*POWER_TABLES, *COUNT_TABLES)},
                   "attrs": attrs, "kept": kept, "period_key": pk,
                   "sea": {k: f[k][()] for k in SEA_TABLES if k in f},
                   "losses": {k: f[k][()] for k in LOSS_TABLES if k in f}}
            if "scatter" in f:
                g = f["scatter"]
                out["occurrence"] = f["occurrence"][()]
                out["scatter"] = {k: g[k][()] for k in g}
                out["scatter_attrs"] = dict(g.attrs)
    except OSError:
        raise ConfigError(f"{p}: not a readable HDF5 file (corrupt or another format); "
                          "expected a power matrix written by gyrowave power-matrix") from None
    return out
