"""TUNE.h5: the record of a :func:`gyrowave.tune` run (h5py; opens with
``xarray.open_dataset(path, engine="h5netcdf")`` like a cube).

Layout::

    /iteration, /start       dimension scales of the history
    /<per key>               with --per: the schedule axis, a dimension scale named by its
                             config key ("wave.omega"), attribute ``units``
    /history_<name>          (iteration, start), or (iteration, <per key>, start) for a
                             schedule: every tuned key's value, ``objective`` [W],
                             ``grad_<key>`` (d objective / d key), ``limit_<metric>``
                             (measured window extrema), ``loss``; a start that
                             stopped repeats its final values
    /<key>, /mean_power, /power_bound, /objective, /converged, /trustworthy, /iterations,
    /limits_met, /outside_model, /stop_reason, /reason, /rerun
                             schedule only: the result over the per axis
    attributes               mean_power, objective, one per tuned key named by the key
                             (final value), limit_<metric> (measured), converged,
                             iterations, stop_reason,
                             trustworthy, reason, limits_met, outside_model (any
                             result outside the model), rerun (the command that
                             simulates the tuned point) -- for a schedule the first
                             value's; config (resolved TOML, tuned values in place),
                             tuned (JSON bounds), limits, settings (JSON), gyrowave_version,
                             wall_time [s], evaluations, status ("complete", written last)

Crash safety: every dataset is allocated and written before ``status`` is set, so a file
without ``status == "complete"`` is a run that did not finish.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import h5py
import numpy as np

from .. import __version__
from ..config import Config, config_from_toml, key_info
from .stops import stop_kind


def rerun_command(cfg: Config, out: str = "RUN.h5") -> str:
    """``gyrowave simulate --set ... --out RUN.h5`` reproducing ``cfg`` exactly (every key
    that differs from the defaults, floats at full precision)."""
    default = Config().to_dict()
    parts = ["gyrowave simulate"]
    for section, body in cfg.to_dict().items():
        for k, v in body.items():
            if default[section].get(k) != v:  # a stated wave.period: None by default
                parts.append(f"--set {section}.{k}={v!r}" if not isinstance(v, str)
                             else f"--set {section}.{k}='{v}'")
    return " ".join(parts + [f"--out {out}"])


def _scale(f: h5py.File, name: str, values, units: str = "1") -> h5py.Dataset:
    d = f.create_dataset(name, data=np.asarray(values))
    d.make_scale(name)
    d.attrs["units"] = units
    return d


def write(result, path: str | Path) -> None:
    """Write ``result`` (a :class:`gyrowave.tuning.TuneResult`) to ``path``."""
    from ..solvers.solve import METRIC_UNITS

    path = Path(path)
    result = result.grouped()  # a point tune's scalars as arrays of one group
    hist = result.history
    n_it, n_groups, n_starts = next(iter(hist.values())).shape
    schedule = result.per is not None
    units = {t.key: key_info(t.key)["unit"] for t in result.tuned}
    units.update({f"limit_{m}": METRIC_UNITS.get(m, "1") for m in result.limit_values})
    with h5py.File(path, "w") as f:
        f.attrs["status"] = "incomplete"
        it = _scale(f, "iteration", np.arange(n_it))
        st = _scale(f, "start", np.arange(n_starts))
        scales = [it]
        if schedule:
            key, values = result.per
            pax = _scale(f, key, np.asarray(values, dtype=float), key_info(key)["unit"])
            scales.append(pax)
        scales.append(st)
        for name, v in hist.items():
            data = v if schedule else v[:, 0, :]
            d = f.create_dataset(f"history_{name}", data=np.asarray(data, dtype=float))
            base = name.removeprefix("grad_")
            d.attrs["units"] = (units.get(base, "W" if name == "objective" else "1")
                                if not name.startswith("grad_") else
                                f"W/({units.get(base, '1')})")
            for i, s in enumerate(scales):
                d.dims[i].attach_scale(s)
        reruns = [rerun_command(c) for c in result.configs]
        if schedule:
            per_data = {**{t.key: result.values[t.key] for t in result.tuned},
                        "mean_power": result.mean_power, "power_bound": result.power_bound,
                        "objective": result.objective,
                        "converged": result.converged.astype(np.int8),
                        "trustworthy": result.trustworthy.astype(np.int8),
                        "limits_met": result.limits_met.astype(np.int8),
                        **({"outside_model": np.asarray(result.outside_model, np.int8)}
                           if result.outside_model is not None else {}),
                        **({"chaotic": np.asarray(result.chaotic, np.int8)}
                           if result.chaotic is not None else {}),
                        "iterations": np.asarray(result.iterations, dtype=np.int64),
                        **({"cube_best": result.cube_best}
                           if result.cube_best is not None else {}),
                        **{f"limit_{m}": v for m, v in result.limit_values.items()}}
            for name, v in per_data.items():
                d = f.create_dataset(name, data=np.asarray(v))
                d.attrs["units"] = units.get(name, "W" if "power" in name or
                                             name in ("objective", "cube_best") else "1")
                d.dims[0].attach_scale(pax)
            for name, v in (("stop_reason", result.stop_reason), ("reason", result.reason),
                            ("rerun", reruns)):
                d = f.create_dataset(name, data=np.asarray(v, dtype=object),
                                     dtype=h5py.string_dtype())
                d.dims[0].attach_scale(pax)
        a = f.attrs
        a["mean_power"] = float(result.mean_power[0])
        a["objective"] = result.objective_name
        a["objective_value"] = float(result.objective[0])
        a["power_bound"] = float(result.power_bound[0])
        for t in result.tuned:
            a[t.key] = float(result.values[t.key][0])
        for m, v in result.limit_values.items():  # the measured window extremum
            a[f"limit_{m}"] = float(v[0])
        a["converged"] = bool(np.all(result.converged))
        a["iterations"] = int(np.max(result.iterations))
        # a schedule's count per kind (each value's in full below)
        kinds = [stop_kind(r) for r in result.stop_reason]
        a["stop_reason"] = result.stop_reason[0] if not schedule else ", ".join(
            f"{kinds.count(r)} {r}" for r in dict.fromkeys(kinds))
        a["trustworthy"] = bool(np.all(result.trustworthy))
        a["reason"] = "; ".join(r for r in dict.fromkeys(result.reason) if r)
        a["limits_met"] = bool(np.all(result.limits_met))
        if result.outside_model is not None:  # any group's result outside the model
            a["outside_model"] = bool(np.any(result.outside_model))
        if result.chaotic is not None:  # the chaos indicator's check (simulation.lyapunov)
            a["chaotic"] = bool(np.any(result.chaotic))
        a["limits"] = json.dumps([str(lim) for lim in result.limits])
        a["tuned"] = json.dumps([[t.key, t.lo, t.hi, "log" if t.log else "linear"]
                                 for t in result.tuned])
        a["settings"] = json.dumps(dataclasses.asdict(result.settings), sort_keys=True)
        a["config"] = result.config.to_toml()
        a["rerun"] = reruns[0]
        a["source"] = result.source or ""
        if result.cube_best is not None:
            a["cube_best"] = float(result.cube_best[0])
        if getattr(result, "seeds", None) is not None:  # the objective: the seeds' mean
            a["seeds"] = np.asarray(result.seeds, dtype=float)
            a["seed_axis"] = "wave.seed"
        a["per"] = result.per[0] if schedule else ""
        a["wall_time"] = float(result.wall_time)
        a["evaluations"] = int(result.evaluations)
        a["probes"] = int(result.probes)
        a["gyrowave_version"] = __version__
        f.flush()
        a["status"] = "complete"


def read(path: str | Path) -> dict:
    """The record's datasets and attributes as numpy arrays and plain values; ``config``
    as a :class:`gyrowave.config.Config`. Raises ValueError for an unfinished record."""
    with h5py.File(path, "r") as f:
        attrs = dict(f.attrs)
        data = {k: f[k][()] for k in f.keys()}
    if attrs.get("status") != "complete":
        raise ValueError(f"{path}: the tune run that wrote it did not finish")
    attrs["config"] = config_from_toml(attrs["config"])
    return dict(attrs=attrs, data=data)
