"""The sweep cube: one HDF5 file, one dataset per metric over the swept axes.

Layout (h5py; opens with ``xarray.open_dataset(path, engine="h5netcdf")``)::

    /<axis key>          1-D, a dimension scale named by its config key ("wave.omega", ...),
                         attribute ``units``
    /<metric>            N-D over the axes (mean_power, rms_power, peak_power, power_bound,
                         energy_residual, energy_created, wave_work, precession_min,
                         precession_max, pitch_amplitude, roll_amplitude: float64, NaN
                         where failed (kept where outside the model);
                         status: int8; num_steps: int64), attribute ``units``
    /series_<name>       optional (sweep.series_every > 0): (*axes, time) histories of
                         precession [rad] and power [W]; /time is its scale [s]
    /bookkeeping/chunk_done
                         internal, not a result: 1-D over the sweep's chunks (in processing
                         order), 1 once that chunk's cells are committed. A group of its own,
                         so xarray shows only the results.
    attributes           config (resolved TOML; every swept key is commented out there, the
                         axis gives its values), swept_keys (JSON list), sweep (spec JSON),
                         gyrowave_version, solver_* settings, hydro_source, hydro_sha256,
                         chunk_size, chunk_lanes, chunk_rule, order_rule, order_sha256,
                         timings (time_*), cells_computed, runs, executor, status_codes

Status codes: -1 not computed yet, 0 ok, 1 solver failure, 2 non-finite, 3 max steps,
4 inaccurate (energy audit), 5 outside the model (metrics kept;
gyrowave.solvers.solve.outside_model).

What a resume must match (:func:`check_resumable`): the config (but for the swept keys, the
keys whose metadata says ``informational``, and ``hydro.source``, which is compared by the
table's content, ``hydro_sha256``), the sweep spec, the gyrowave version, the chunking
(``chunk_size``, ``chunk_lanes``, ``chunk_rule``) and the processing order (``order_rule``
and the SHA-256 of the order, ``order_sha256``). A difference is refused, named.

Timings and counts accumulate over the runs that made the cube (a resume adds to them):
``time_wall_s`` [s], ``time_compile_s`` [s] (compilation of the solve: in this process, or
summed over the Dask workers), ``time_first_chunk_s`` [s] (first run that computed a chunk),
``cells_computed``, ``runs``.

Datasets are HDF5-chunked with a fill value (NaN, or -1 for status), so creating a cube
costs no memory. A cube of up to :data:`EARLY_ALLOC_BYTES` is allocated in full on disk when
created, so committing a chunk writes raw data only (no metadata changes); a larger one
allocates its HDF5 chunks as they are first written. Either way every commit is flushed,
status last (series, then metrics, then status), and the chunk's ``chunk_done`` flag is set
and flushed after its data. A process killed at any point leaves a readable file in which
every flagged chunk is complete and every cell with a status has all its data; ``--resume``
recomputes the rest.

A cube being written. The cube is created with HDF5's latest file format and its writer
(:class:`CubeWriter`) switches to single-writer/multiple-reader mode (SWMR) once it has
opened the file, so other processes can read it while the sweep runs: :func:`open_h5`
(h5py) and :func:`open_dataset` (xarray) see every committed cell (the rest reads as not
computed). Plain ``h5py.File(path)`` or ``xarray.open_dataset`` without ``swmr=True`` are
refused by HDF5 while the file is open for writing ("already open for write"). A second
writer is refused as "in use by another process": the writer holds an advisory lock on the
file (:class:`WriteLock`, an open-file-description lock on Linux, ``lockf`` elsewhere),
which the operating system releases when the process ends, however it ends. A writer that
was killed leaves HDF5's "open for write" flag in the superblock; the next writer, holding
the lock and finding no process with the file open, clears it (as ``h5clear -s`` would:
:func:`clear_stale_flags`), so ``--resume`` works as before, and readers read such a file
meanwhile through :func:`open_h5` (SWMR read).
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import time
from pathlib import Path

import h5py
import numpy as np
import tomli_w

from .. import __version__
from ..config import STATED, Config, ConfigError, config_from_toml, key_info
from ..edge import SEA_FIELDS
from ..solvers.solve import METRIC_UNITS, METRICS, SolverSettings
from ..solvers.status import (
    CHAOS_METRICS,
    CHAOS_UNITS,
    REGIME_CODES_JSON,
    REGIME_UNDEFINED,
    STATUS_TEXT,
)
from .files import (  # noqa: F401  (the cube's readers and its lock, as before)
    IN_USE,
    CubeInUse,
    InputFileError,
    WriteLock,
    clear_stale_flags,
    file_kind,
    in_use_error,
    open_h5,
)
from .grid import SweepSpec, partner

NOT_COMPUTED = -1
STATUS_CODES = {NOT_COMPUTED: "not computed", **STATUS_TEXT}
STATUS_CODES_JSON = json.dumps({str(k): v for k, v in STATUS_CODES.items()})
SERIES_UNITS = {"precession": "rad", "power": "W"}
# status last: commit writes in this order, so a cell whose status is set has all its
# metrics (and series), even if a kill lands before the chunk's flag
INT_OUTPUTS = {"num_steps": np.int64, "status": np.int8}
BOOKKEEPING = "bookkeeping"
CHUNK_DONE = f"{BOOKKEEPING}/chunk_done"
CHUNK_DONE_DOC = ("internal bookkeeping of the sweep engine, not a result: 1 once the chunk "
                  "(of sweep chunk_size cells, in the cube's processing order) is committed; "
                  "gyrowave sweep --resume computes the chunks still 0")
EARLY_ALLOC_BYTES = 256 * 2**20  # cubes up to this size are allocated in full at creation
HDF5_CHUNK_ELEMENTS = 2**16  # elements of one HDF5 chunk (512 KiB of float64)
# what the cells depend on beyond config and spec; a resume must match every one
PROVENANCE = ("gyrowave_version", "hydro_sha256", "chunk_size", "chunk_lanes", "chunk_rule",
              "order_rule", "order_sha256")


LIBVER = "latest"  # SWMR needs the latest file format (superblock version 3)
# attributes written in SWMR mode (HDF5 >= 2.0; earlier: the file is reopened for them)
SWMR_ATTRS = h5py.version.hdf5_version_tuple >= (2, 0, 0)


def open_dataset(path: str | Path, wait_s: float = 2.0, load: bool = False):
    """The cube as an ``xarray.Dataset`` (engine h5netcdf), also while a sweep writes it
    (SWMR read); errors as :func:`open_h5`. Lazy unless ``load``.

    ``load`` reads a consistent snapshot of a cube being written: ``status`` first, then
    the rest, and every cell whose status was "not computed" then reads as not computed
    (NaN, -1), although its chunk may have been committed while the others were read. A
    lazy Dataset of a cube being written reads each variable when it is accessed.
    """
    import xarray as xr

    with open_h5(path, wait_s) as f:  # waits out a moment's exclusive hold; says in use
        swmr = bool(f.swmr_mode)
    kw = {"driver_kwds": {"swmr": True}} if swmr else {}
    ds = xr.open_dataset(path, engine="h5netcdf", **kw)
    if not load:
        return ds
    with ds:
        status = np.array(ds["status"].values)  # first: a cell with a status has its data
        ds = ds.load()
    if swmr and "status" in ds:
        ds["status"].values[...] = status
        pending = status == NOT_COMPUTED
        for name, v in ds.data_vars.items():
            if name != "status" and v.dims[:pending.ndim] == ds["status"].dims:
                v.values[pending] = NOT_COMPUTED if v.dtype.kind == "i" else np.nan
    return ds


def hdf5_chunks(shape: tuple[int, ...], target: int = HDF5_CHUNK_ELEMENTS) -> tuple[int, ...]:
    """HDF5 chunk shape: whole trailing axes first (C order, the grid's cell order), about
    ``target`` elements."""
    out = []
    left = target
    for n in reversed(shape):
        c = max(1, min(n, left))
        out.append(c)
        left = max(1, left // c)
    return tuple(reversed(out))


def cube_bytes(spec: SweepSpec, n_times: int) -> int:
    """Bytes the cube's datasets take once every cell is written (a Python int)."""
    per_cell = 8 * len(METRICS) + sum(np.dtype(t).itemsize for t in INT_OUTPUTS.values())
    per_cell += 8 * len(SERIES_UNITS) * n_times
    return spec.n_cells * per_cell


def check_space(path: str | Path, spec: SweepSpec, n_times: int) -> None:
    """Refuse (OSError, one line with the sizes) a cube the disk under ``path`` cannot hold."""
    path = Path(path)
    need = cube_bytes(spec, n_times)
    parent = path.resolve().parent
    if parent.is_dir():
        free = shutil.disk_usage(parent).free
        if need > free:
            raise OSError(f"cannot create the cube {path}: the finished cube takes "
                          f"{need / 2**30:.3g} GiB ({spec.n_cells} cells x "
                          f"{need // spec.n_cells} bytes), the disk has "
                          f"{free / 2**30:.3g} GiB free")


def _config_text(cfg: Config, swept: tuple[str, ...]) -> str:
    """The resolved config as TOML, the swept keys commented out (their axis applies), and
    with them the other key of a stated pair (a ``wave.period`` axis sets ``wave.omega``)."""
    d = cfg.to_dict()
    notes: dict[str, list[str]] = {}
    for key in swept:
        for name_key in filter(None, (key, partner(key))):
            section, name = name_key.split(".", 1)
            if name_key in SEA_FIELDS:  # kept: an irregular sea's config needs its value
                if name not in d[section]:
                    continue
            elif d[section].pop(name, None) is None and name_key != key:
                continue  # the other key of the pair was not stated: nothing to note
            how = "swept, see" if name_key == key else "replaced by"
            notes.setdefault(section, []).append(
                f"# {name}: {how} the axis \"{key}\" (the base value does not apply)")
    lines = []
    for line in tomli_w.dumps(d).splitlines():
        lines.append(line)
        m = re.fullmatch(r"\[(\w+)\]", line)
        if m and m.group(1) in notes:
            lines += notes[m.group(1)]
    return "\n".join(lines) + "\n"


def _creation_error(path: Path, err: OSError) -> OSError:
    parent = path.resolve().parent
    if not parent.is_dir():
        reason = f"the directory {parent} does not exist"
    elif not os.access(parent, os.W_OK):
        reason = f"no permission to write in {parent}"
    elif path.is_dir():
        reason = "it is a directory"
    else:
        m = re.search(r"error message = '([^']*)'", str(err))
        reason = m.group(1) if m else str(err).split("(")[0].strip() or type(err).__name__
    return OSError(f"cannot create the cube {path}: {reason}")


def _dataset(f: h5py.File, name: str, shape: tuple[int, ...], dtype, fill, early: bool):
    dcpl = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
    if early:
        dcpl.set_alloc_time(h5py.h5d.ALLOC_TIME_EARLY)
    return f.create_dataset(name, shape=shape, dtype=dtype, fillvalue=fill,
                            chunks=hdf5_chunks(shape), dcpl=dcpl)


def create(path: str | Path, cfg: Config, spec: SweepSpec, settings: SolverSettings,
           n_chunks: int, hydro_source: str, series_times: np.ndarray | None,
           provenance: dict | None = None) -> None:
    """Write an empty cube (NaN / not computed everywhere; no memory over the grid).

    ``provenance``: the :data:`PROVENANCE` attributes (from
    :func:`gyrowave.study.plan.plan_sweep`).
    Raises :class:`OSError` with one line naming the path and the reason if the file cannot
    be created, or if the disk cannot hold the finished cube.
    """
    path = Path(path)
    n_t = 0 if series_times is None else len(series_times)
    check_space(path, spec, n_t)
    early = cube_bytes(spec, n_t) <= EARLY_ALLOC_BYTES
    try:
        f = h5py.File(path, "w", libver=LIBVER)
    except OSError as e:
        if "unable to lock file" in str(e):
            raise in_use_error(path, e) from None
        raise _creation_error(path, e) from None
    with f:
        scales = []
        for key, values in spec.axes:
            d = f.create_dataset(key, data=np.asarray(values, dtype=float))
            d.make_scale(key)
            d.attrs["units"] = key_info(key)["unit"]
            scales.append(d)
        shape = spec.shape
        for name in (*settings.metrics, *INT_OUTPUTS):
            dtype = INT_OUTPUTS.get(name, np.int8 if name == "regime" else np.float64)
            fill = (NOT_COMPUTED if name in INT_OUTPUTS else
                    REGIME_UNDEFINED if name == "regime" else np.nan)
            d = _dataset(f, name, shape, dtype, fill, early)
            d.attrs["units"] = METRIC_UNITS.get(name, CHAOS_UNITS.get(name, "1"))
            for i, s in enumerate(scales):
                d.dims[i].attach_scale(s)
        f["status"].attrs["codes"] = STATUS_CODES_JSON
        if settings.lyapunov:  # the chaos indicator's regime codes, as the status's
            f["regime"].attrs["codes"] = REGIME_CODES_JSON
            f.attrs["regime_codes"] = REGIME_CODES_JSON
        g = f.create_group(BOOKKEEPING)
        g.attrs["description"] = ("internal state of the sweep engine (not results): "
                                  "which chunks are committed")
        done = _dataset(f, CHUNK_DONE, (n_chunks,), np.int8, 0, True)
        done.attrs["description"] = CHUNK_DONE_DOC
        if series_times is not None:
            t = f.create_dataset("time", data=np.asarray(series_times, dtype=float))
            t.make_scale("time")
            t.attrs["units"] = "s"
            for name, unit in SERIES_UNITS.items():
                d = _dataset(f, f"series_{name}", (*shape, n_t), np.float64, np.nan, early)
                d.attrs["units"] = unit
                for i, s in enumerate(scales):
                    d.dims[i].attach_scale(s)
                d.dims[len(shape)].attach_scale(t)
        f.attrs["config"] = _config_text(cfg, spec.keys)
        f.attrs["swept_keys"] = json.dumps(list(spec.keys))
        f.attrs["sweep"] = spec.to_json()
        f.attrs["gyrowave_version"] = __version__
        f.attrs["hydro_source"] = hydro_source
        f.attrs["status_codes"] = STATUS_CODES_JSON
        for k, v in (provenance or {}).items():
            f.attrs[k] = v
        for k, v in settings.as_attrs().items():
            f.attrs[k] = v


def _diff(a: dict, b: dict, prefix: str = "") -> list[str]:
    out = []
    for k in sorted(set(a) | set(b)):
        va, vb = a.get(k), b.get(k)
        if isinstance(va, dict) and isinstance(vb, dict):
            out += _diff(va, vb, f"{prefix}{k}.")
        elif va != vb:
            out.append(f"{prefix}{k}: {va!r} in the file, {vb!r} now")
    return out


def _compared(cfg: dict, skip: set[str]) -> dict:
    """The config dict without the keys a resume does not compare."""
    return {s: {k: v for k, v in body.items() if f"{s}.{k}" not in skip}
            for s, body in cfg.items()}


def not_compared_keys(spec: SweepSpec) -> set[str]:
    """Config keys outside the resume comparison: the swept keys and the other key of their
    stated pair (their axis applies), ``hydro.source`` (compared by content,
    ``hydro_sha256``), every key whose config metadata is ``informational`` (it does not
    enter the results) and the stated ``wave.height`` and ``wave.period`` (the resolved
    ``wave.amplitude`` and ``wave.omega`` they set are compared)."""
    from ..config import all_keys

    skip = set(spec.keys) | {p for p in map(partner, spec.keys) if p} | {"hydro.source"}
    skip |= {k for k in all_keys() if key_info(k).get("informational")}
    return skip | set(STATED)


def check_resumable(path: str | Path, cfg: Config, spec: SweepSpec,
                    provenance: dict | None = None) -> None:
    """Refuse to resume a cube made with another config, grid, table, version, chunking or
    order (names what differs); refuse a file that is not a cube, saying what it is."""
    try:
        kind = file_kind(path)
    except InputFileError:
        kind = "not hdf5"
    if kind != "cube":
        what = {"run": "a gyrowave run file (written by gyrowave simulate)",
                "tune": "a gyrowave tune record (written by gyrowave tune)",
                "not hdf5": "not an HDF5 file"}.get(kind, "an HDF5 file not written by gyrowave")
        raise ConfigError(f"--resume: {path} is {what}; expected a sweep cube written by "
                          "gyrowave sweep")
    with open_h5(path) as f:
        if CHUNK_DONE not in f:
            raise ConfigError(f"--resume: {path} was written by an earlier gyrowave "
                              f"({f.attrs.get('gyrowave_version', '?')}: no {CHUNK_DONE}); "
                              "write a new cube (--overwrite)")
    try:
        with open_h5(path) as f:
            stored_cfg = config_from_toml(f.attrs["config"])
            stored_spec = json.loads(f.attrs["sweep"])
            stored = {k: f.attrs.get(k) for k in PROVENANCE}
    except (OSError, KeyError, ValueError) as e:
        raise ConfigError(f"--resume: {path} is not a readable gyrowave cube: {e}") from None
    skip = not_compared_keys(spec)
    diffs = _diff(_compared(stored_cfg.to_dict(), skip), _compared(cfg.to_dict(), skip))
    diffs += _diff({"sweep": stored_spec}, {"sweep": json.loads(spec.to_json())})
    now = {**(provenance or {}), "gyrowave_version": __version__}
    for k in PROVENANCE:
        if k not in now:
            continue
        a = stored[k]
        a = a.item() if isinstance(a, np.generic) else a
        if a != now[k]:
            what = {"hydro_sha256": "hydrodynamic table content (SHA-256)"}.get(k, k)
            diffs.append(f"{what}: {a!r} in the file, {now[k]!r} now")
    if diffs:
        shown = "; ".join(diffs[:4]) + (f"; and {len(diffs) - 4} more" if len(diffs) > 4 else "")
        raise ConfigError(f"--resume: {path} was made with a different configuration ({shown}); "
                          "resume with the same config, table and gyrowave version, or write a "
                          "new cube")


def pending_chunks(path: str | Path) -> np.ndarray:
    """Indices of the chunks not yet committed."""
    with open_h5(path) as f:
        return np.flatnonzero(f[CHUNK_DONE][()] == 0)


def _write_points(dset: h5py.Dataset, coords: np.ndarray, data: np.ndarray) -> None:
    """Write ``data`` at the N-D points ``coords`` (n, ndim) with an HDF5 point selection."""
    data = np.ascontiguousarray(data, dtype=dset.dtype)
    space = dset.id.get_space()
    space.select_elements(np.ascontiguousarray(coords, dtype=np.uint64))
    mem = h5py.h5s.create_simple(data.shape)
    dset.id.write(mem, space, data)


def _write_cells(dset: h5py.Dataset, cells: np.ndarray, data: np.ndarray) -> None:
    """Write ``data`` at the flat (C-order) cell indices ``cells`` of ``dset``.

    Runs of consecutive cells along the last axis become one hyperslab each, so a chunk of
    contiguous cells is a handful of writes; scattered cells (cost-ordered chunks) fall
    back to a point selection. Either way in sorted order, one write call per dataset.
    """
    order = np.argsort(cells, kind="stable")
    cells, data = cells[order], np.ascontiguousarray(data[order], dtype=dset.dtype)
    shape = dset.shape
    breaks = np.flatnonzero((np.diff(cells) != 1) | (cells[1:] % shape[-1] == 0)) + 1
    starts, ends = np.r_[0, breaks], np.r_[breaks, len(cells)]
    if len(starts) > max(8, len(cells) // 16):
        _write_points(dset, np.stack(np.unravel_index(cells, shape), axis=1), data)
        return
    space = dset.id.get_space()
    space.select_none()
    for a, b in zip(starts, ends):
        start = np.unravel_index(cells[a], shape)
        count = (1,) * (len(shape) - 1) + (int(b - a),)
        space.select_hyperslab(tuple(int(i) for i in start), count, op=h5py.h5s.SELECT_OR)
    dset.id.write(h5py.h5s.create_simple(data.shape), space, data)


class CubeWriter:
    """Commits finished chunks to an existing cube (the single writer of the file).

    Opens it, then switches to SWMR mode (readers see each flushed commit); a cube of an
    earlier gyrowave (older file format) is written without SWMR. It holds the
    :class:`WriteLock` (``lock``, or one it takes: :class:`CubeInUse` if another process
    writes the cube) until :meth:`close`.
    """

    def __init__(self, path: str | Path, spec: SweepSpec, lock: WriteLock | None = None):
        self.spec = spec
        self.lock = lock or WriteLock(path)  # a second writer: CubeInUse
        try:
            clear_stale_flags(path)
            self.file = h5py.File(path, "r+", libver=LIBVER, rdcc_nbytes=16 * 2**20)
        except OSError as e:
            self.lock.release()
            if "unable to lock file" in str(e) or "already open for write" in str(e):
                raise in_use_error(path, e) from None
            raise
        except BaseException:
            self.lock.release()
            raise
        self.swmr = False
        with contextlib.suppress(ValueError, OSError, RuntimeError):
            self.file.swmr_mode = True  # needs superblock version 3: not an older cube
            self.swmr = True

    def commit(self, chunk: int, cells: np.ndarray, results: dict[str, np.ndarray],
               series: dict[str, np.ndarray] | None = None) -> None:
        """Write the results of ``cells`` (flat indices), flush, then flag ``chunk`` done.

        Order: series, metrics, status (each flushed before the status), then the flag.
        """
        if series:
            coords = np.stack(np.unravel_index(cells, self.spec.shape), axis=1)
            n_t = self.file["time"].shape[0]
            for name, values in series.items():
                d = self.file[f"series_{name}"]
                full = np.concatenate([np.repeat(coords, n_t, axis=0),
                                       np.tile(np.arange(n_t), len(cells))[:, None]], axis=1)
                _write_points(d, full, values.reshape(-1))
        for name in (*METRICS, *chaos_names(results), *INT_OUTPUTS):
            if name == "status":
                self.file.flush()
            values = np.asarray(results[name])
            if name == "regime":  # stored as its integer code (NaN: undefined)
                values = np.where(np.isfinite(values), values, REGIME_UNDEFINED).astype(np.int8)
            _write_cells(self.file[name], cells, values)
        self.file.flush()
        self.file[CHUNK_DONE][chunk] = 1
        self.file.flush()

    def attrs(self) -> dict:
        return dict(self.file.attrs)

    def set_attrs(self, attrs: dict) -> None:
        """Write file attributes (the run's timings: at its end). HDF5 2.0 writes and
        creates attributes in SWMR mode (readers see them: tests/test_cube_live.py); before
        2.0 SWMR promised only the raw data of existing datasets, so there the file is
        reopened without SWMR first, without HDF5's file lock, so that a reader holding the
        file open cannot fail the sweep at its end (the :class:`WriteLock` still keeps
        other writers out)."""
        if self.swmr and not SWMR_ATTRS:
            path = self.file.filename
            self.file.close()
            self.file = h5py.File(path, "r+", libver=LIBVER, locking=False)
            self.swmr = False
        for k, v in attrs.items():
            self.file.attrs[k] = v
        self.file.flush()

    def close(self) -> None:
        try:
            self.file.close()
        finally:
            self.lock.release()

    def __enter__(self) -> CubeWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def commit_seconds(results: dict[str, np.ndarray], repeat: int = 3) -> float:
    """Seconds one :meth:`CubeWriter.commit` of ``results`` (one chunk's metrics) takes,
    measured in an HDF5 file held in memory (the core driver: nothing is written to disk).
    A commit's cost is HDF5's own work (its flushes), measured the same in memory and on a
    local disk (12 ms a commit of 14 small datasets both ways, on a loaded 2-core machine).
    Series are left out."""
    n = len(results["status"])
    with h5py.File(f"gyrowave-commit-{os.getpid()}.h5", "w", driver="core",
                   backing_store=False, libver=LIBVER) as f:
        for name in (*METRICS, *INT_OUTPUTS):
            fill = NOT_COMPUTED if name in INT_OUTPUTS else np.nan
            _dataset(f, name, (n,), INT_OUTPUTS.get(name, np.float64), fill, True)
        _dataset(f, CHUNK_DONE, (repeat,), np.int8, 0, True)
        writer = CubeWriter.__new__(CubeWriter)  # the commit code on this file, no lock
        writer.file, writer.spec = f, None
        cells = np.arange(n, dtype=np.int64)
        t0 = time.perf_counter()
        for i in range(repeat):
            writer.commit(i, cells, results)
        return (time.perf_counter() - t0) / repeat


def chaos_names(where) -> tuple[str, ...]:
    """The chaos indicator's metrics (:data:`gyrowave.solvers.status.CHAOS_METRICS`) that
    ``where`` (a result mapping, an open cube) holds: all or none (simulation.lyapunov)."""
    return tuple(name for name in CHAOS_METRICS if name in where)


def blocks(path: str | Path, names: tuple[str, ...]):
    """Yield ``{name: values}`` over the cube's HDF5 chunks (bounded memory at any size)."""
    with open_h5(path) as f:
        first = f[names[0]]
        slabs = first.iter_chunks() if first.chunks else [()]
        for sl in slabs:
            yield sl, {n: f[n][sl] for n in names}


def read(path: str | Path) -> dict:
    """The cube's axes, metrics and attributes as numpy arrays and plain values (the whole
    cube in memory: for large cubes use :func:`blocks` or xarray)."""
    with open_h5(path) as f:
        spec = json.loads(f.attrs["sweep"])
        axes = {k: f[k][()] for k, _ in spec["axes"]}
        # status first (while a sweep writes: a cell with a status has all its metrics)
        data = {"status": f["status"][()]}
        data.update({name: f[name][()] for name in (*METRICS, *chaos_names(f), *INT_OUTPUTS)
                     if name != "status"})
        pending = data["status"] == NOT_COMPUTED
        for name in (*METRICS, *chaos_names(f)):  # committed after the status was read
            data[name][pending] = REGIME_UNDEFINED if name == "regime" else np.nan
        data["num_steps"][pending] = NOT_COMPUTED
        attrs = dict(f.attrs)
    return dict(axes=axes, data=data, attrs=attrs)
