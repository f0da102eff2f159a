"""The sweep cube: one HDF5 file, one dataset per metric over the swept axes.

Layout (h5py; opens with ``xarray.open_dataset(path, engine="h5netcdf")``)::

    /<axis key>          1-D, a dimension scale named by its config key ("wave.omega", ...),
                         attribute ``units``
    /<metric>            N-D over the axes (mean_power, rms_power, peak_power, power_bound,
                         energy_residual, energy_created, wave_work, precession_min,
                         precession_max, pitch_amplitude: float64, NaN where not ok;
                         status: int8; num_steps: int64), attribute ``units``
    /chunk_done          1-D over ``chunk``: 1 once that chunk's cells are committed
    /series_<name>       optional (sweep.series_every > 0): (*axes, time) histories of
                         precession [rad] and power [W]; /time is its scale [s]
    attributes           config (resolved TOML), sweep (spec JSON), gyrowave_version,
                         solver_* settings, hydro_source, timings (time_*), status_codes

Status codes: -1 not computed yet, 0 ok, 1 solver failure, 2 non-finite, 3 max steps,
4 inaccurate (energy audit).

Nothing lost: every dataset is allocated in full when the file is created, so committing a
chunk writes raw data only (no metadata changes) and is followed by a flush; the chunk's
``chunk_done`` flag is set and flushed after its data. A process killed at any point leaves
a readable file in which every flagged chunk is complete; ``--resume`` recomputes the rest.
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np

from . import __version__
from .config import Config, ConfigError, config_from_toml, key_info
from .grid import SweepSpec
from .solve import METRIC_UNITS, METRICS, STATUS_TEXT, SolverSettings

NOT_COMPUTED = -1
STATUS_CODES = {NOT_COMPUTED: "not computed", **STATUS_TEXT}
STATUS_CODES_JSON = json.dumps({str(k): v for k, v in STATUS_CODES.items()})
SERIES_UNITS = {"precession": "rad", "power": "W"}
# status last: commit writes in this order, so a cell whose status is set has all its
# metrics, even if a kill lands before the chunk's flag
INT_OUTPUTS = {"num_steps": np.int64, "status": np.int8}


def create(path: str | Path, cfg: Config, spec: SweepSpec, settings: SolverSettings,
           n_chunks: int, hydro_source: str, series_times: np.ndarray | None) -> None:
    """Write an empty cube (every dataset allocated, NaN / not computed)."""
    with h5py.File(path, "w") as f:
        scales = []
        for key, values in spec.axes:
            d = f.create_dataset(key, data=np.asarray(values, dtype=float))
            d.make_scale(key)
            d.attrs["units"] = key_info(key)["unit"]
            scales.append(d)
        shape = spec.shape
        for name in (*METRICS, *INT_OUTPUTS):
            dtype = INT_OUTPUTS.get(name, np.float64)
            fill = NOT_COMPUTED if name in INT_OUTPUTS else np.nan
            d = f.create_dataset(name, data=np.full(shape, fill, dtype=dtype))
            d.attrs["units"] = METRIC_UNITS.get(name, "1")
            for i, s in enumerate(scales):
                d.dims[i].attach_scale(s)
        f["status"].attrs["codes"] = STATUS_CODES_JSON
        c = f.create_dataset("chunk", data=np.arange(n_chunks, dtype=np.int64))
        c.make_scale("chunk")
        done = f.create_dataset("chunk_done", data=np.zeros(n_chunks, dtype=np.int8))
        done.dims[0].attach_scale(c)
        if series_times is not None:
            t = f.create_dataset("time", data=np.asarray(series_times, dtype=float))
            t.make_scale("time")
            t.attrs["units"] = "s"
            for name, unit in SERIES_UNITS.items():
                d = f.create_dataset(f"series_{name}",
                                     data=np.full((*shape, len(series_times)), np.nan))
                d.attrs["units"] = unit
                for i, s in enumerate(scales):
                    d.dims[i].attach_scale(s)
                d.dims[len(shape)].attach_scale(t)
        f.attrs["config"] = cfg.to_toml()
        f.attrs["sweep"] = spec.to_json()
        f.attrs["gyrowave_version"] = __version__
        f.attrs["hydro_source"] = hydro_source
        f.attrs["status_codes"] = STATUS_CODES_JSON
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


def check_resumable(path: str | Path, cfg: Config, spec: SweepSpec) -> None:
    """Refuse to resume a cube made with another config or grid (names what differs)."""
    try:
        with h5py.File(path, "r") as f:
            stored_cfg = config_from_toml(f.attrs["config"])
            stored_spec = json.loads(f.attrs["sweep"])
            f["chunk_done"].shape  # noqa: B018 - the dataset must exist
    except (OSError, KeyError, ConfigError) as e:
        raise ConfigError(f"--resume: {path} is not a readable gyrowave cube: {e}") from None
    diffs = _diff(stored_cfg.to_dict(), cfg.to_dict())
    diffs += _diff({"sweep": stored_spec}, {"sweep": json.loads(spec.to_json())})
    if diffs:
        shown = "; ".join(diffs[:4]) + (f"; and {len(diffs) - 4} more" if len(diffs) > 4 else "")
        raise ConfigError(f"--resume: {path} was made with a different configuration ({shown}); "
                          "resume with the same config, or write a new cube")


def pending_chunks(path: str | Path) -> np.ndarray:
    """Indices of the chunks not yet committed."""
    with h5py.File(path, "r") as f:
        return np.flatnonzero(f["chunk_done"][()] == 0)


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
    """Commits finished chunks to an existing cube (the single writer of the file)."""

    def __init__(self, path: str | Path, spec: SweepSpec):
        self.spec = spec
        self.file = h5py.File(path, "r+")

    def commit(self, chunk: int, cells: np.ndarray, results: dict[str, np.ndarray],
               series: dict[str, np.ndarray] | None = None) -> None:
        """Write the results of ``cells`` (flat indices), flush, then flag ``chunk`` done."""
        for name in (*METRICS, *INT_OUTPUTS):
            _write_cells(self.file[name], cells, np.asarray(results[name]))
        if series:
            coords = np.stack(np.unravel_index(cells, self.spec.shape), axis=1)
            n_t = self.file["time"].shape[0]
            for name, values in series.items():
                d = self.file[f"series_{name}"]
                full = np.concatenate([np.repeat(coords, n_t, axis=0),
                                       np.tile(np.arange(n_t), len(cells))[:, None]], axis=1)
                _write_points(d, full, values.reshape(-1))
        self.file.flush()
        self.file["chunk_done"][chunk] = 1
        self.file.flush()

    def set_attrs(self, attrs: dict) -> None:
        for k, v in attrs.items():
            self.file.attrs[k] = v
        self.file.flush()

    def close(self) -> None:
        self.file.close()

    def __enter__(self) -> CubeWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def read(path: str | Path) -> dict:
    """The cube's axes, metrics and attributes as numpy arrays and plain values."""
    with h5py.File(path, "r") as f:
        spec = json.loads(f.attrs["sweep"])
        axes = {k: f[k][()] for k, _ in spec["axes"]}
        data = {name: f[name][()] for name in (*METRICS, *INT_OUTPUTS)}
        attrs = dict(f.attrs)
    return dict(axes=axes, data=data, attrs=attrs)
