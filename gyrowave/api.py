"""The notebook-facing functions: sweeps without files, cubes and run files as xarray.

    gyrowave.sweep(config=None, axes={...}, out=None, overrides=None, **settings) -> Dataset
    gyrowave.open_cube(path) -> Dataset       (dimensions: the swept config keys)
    gyrowave.open_run(path) -> Dataset        (dimension: t [s])

They are thin: the grid is validated by :func:`gyrowave.study.grid.sweep_spec`, the cells are
computed by :func:`gyrowave.study.sweeper.run_sweep` (the engine of ``gyrowave sweep``), so a
Dataset from :func:`sweep` holds exactly what the cube file of the same sweep holds.

A missing, corrupt or wrong kind of file raises :class:`InputFileError` (a ``ConfigError``)
with one line naming the file and what was expected.
"""

from __future__ import annotations

import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .config import Config, ConfigError, assemble
from .spelling import python_names
from .study.files import (  # noqa: F401  (gyrowave.InputFileError; api.file_kind as before)
    CUBE,
    RUN,
    TUNE,
    InputFileError,
    expect_kind,
    file_kind,
)

SPEC_KEYS = ("chunk_size", "memory_mb", "series_every")  # the [sweep] settings
RUN_KEYS = ("resume", "overwrite", "executor", "scheduler", "workers", "progress", "table")


def open_cube(path: str | Path, *, lazy: bool = False):
    """A sweep cube as an ``xarray.Dataset`` (engine h5netcdf).

    Dimensions are the swept config keys ("wave.omega" [rad/s], ...), in the order of
    ``[sweep.axes]``; variables are the metrics (``mean_power`` [W], ..., ``status``), each
    with its ``units`` attribute; the file's attributes (config TOML, sweep spec, solver
    settings, timings) are the Dataset's. Loaded into memory unless ``lazy`` (then close
    it, or use it as a context manager). While a sweep writes the cube, it holds the
    cells committed so far (the others read as not computed: status -1, NaN).
    """
    from .study.cube import open_dataset

    p = expect_kind(path, "cube")
    try:  # while a sweep writes it: the cells committed so far
        return open_dataset(p, load=not lazy)
    except (OSError, ValueError) as e:
        raise InputFileError(f"{p}: cannot be read as {CUBE}: {e}") from None


def open_run(path: str | Path):
    """A run file as an ``xarray.Dataset`` with ``t`` [s] as its dimension.

    Variables: ``pitch`` [rad], ``pitch_rate`` [rad/s], ``precession`` [rad],
    ``precession_rate`` [rad/s], ``power`` [W] (``units`` attributes); attributes: the
    summary (``mean_power`` [W], ..., ``status``), ``config`` (TOML), version, solver.
    """
    import h5py
    import xarray as xr

    from .study.run import SERIES

    p = expect_kind(path, "run")
    try:
        with h5py.File(p, "r") as f:
            series = {k: (f[k][()], dict(f[k].attrs)) for k in SERIES}
            attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
    except (OSError, KeyError) as e:
        raise InputFileError(f"{p}: cannot be read as {RUN}: {e}") from None
    t, t_attrs = series.pop("t")
    data = {k: ("t", np.asarray(v), {"units": a.get("units", "")})
            for k, (v, a) in series.items()}
    return xr.Dataset(data, coords={"t": ("t", t, {"units": t_attrs.get("units", "s")})},
                      attrs=attrs)


@python_names  # a Python caller's error names overwrite=, resume=, not the CLI's flags
def sweep(config: Config | str | Path | None = None, axes: Mapping[str, Any] | None = None,
          out: str | Path | None = None, overrides: Mapping[str, Any] | list[str] | None = None,
          **settings):
    """Sweep a grid and return the cube as an ``xarray.Dataset``.

    Parameters
    ----------
    config : a :class:`Config`, a TOML path (its ``[sweep]`` section is read too), or None
        for the defaults (Table I).
    axes : ``{"wave.omega": [4.2, 4.76], "pto.damping": {"start": 0.1, "stop": 10, "num":
        20, "spacing": "log"}}``, the same mapping as ``[sweep.axes]``, in the cube's order;
        replaces the file's axes when given.
    out : the cube file to write; None computes into a temporary file and returns the
        Dataset in memory (the file is removed).
    overrides : ``{"simulation.duration": 60.0}`` or ``["simulation.duration=60"]``.
    settings : ``chunk_size``, ``memory_mb``, ``series_every`` (as in ``[sweep]``) and
        ``resume``, ``overwrite``, ``executor``, ``scheduler``, ``workers``, ``progress``,
        ``table`` (as :func:`gyrowave.study.sweeper.run_sweep`).

    dry_run : True: compute nothing into a cube; return the dict of
        :func:`gyrowave.study.sweeper.estimate_sweep` (cells, chunks, memory, cube size and an
        estimated wall time from one timed chunk, ``lines`` the report of ``gyrowave
        sweep --dry-run``).

    Returns
    -------
    xarray.Dataset over the axes, loaded in memory, with the run summary in
    ``attrs["summary_line"]``. Raises :class:`ConfigError` on bad input.
    """
    from .compile_cache import enable_compile_cache
    from .study import sweeper as engine
    from .study.grid import refuse_axis_overrides, sweep_spec

    enable_compile_cache()  # as the CLI (gyrowave.compile_cache)
    dry_run = bool(settings.pop("dry_run", False))
    unknown = set(settings) - set(SPEC_KEYS) - set(RUN_KEYS)
    if unknown:
        # config keys (set={...}, the CLI's --set) go in overrides=: name it, with the
        # caller's own first key as the example where one was given
        given = next((settings[k] for k in sorted(unknown)
                      if isinstance(settings[k], Mapping) and settings[k]), None)
        example = (f"{{{next(iter(given))!r}: {given[next(iter(given))]!r}}}" if given
                   else "{'simulation.duration': 60.0}")
        raise ConfigError(f"gyrowave.sweep: unknown setting(s) {', '.join(sorted(unknown))}; "
                          f"a config key goes in overrides= (overrides={example}); the "
                          f"keywords: config, axes, out, overrides and the settings "
                          f"{', '.join((*SPEC_KEYS, *RUN_KEYS, 'dry_run'))}")
    inputs = assemble(config, overrides, ("sweep",))  # the file's [sweep] and sweep.* too
    cfg, section = inputs.config, inputs.section("sweep")
    if axes is not None:
        if not isinstance(axes, Mapping):
            raise ConfigError(f"axes = {axes!r}: expected a mapping of config key to a list "
                              "or {start, stop, num, spacing}")
        section["axes"] = dict(axes)
    for k in SPEC_KEYS:
        if k in settings:
            section[k] = settings.pop(k)
    spec = sweep_spec(section, cfg)
    refuse_axis_overrides(list(inputs.config_overrides), spec, python=True)
    if dry_run:  # the cost, measured here, nothing written (gyrowave sweep --dry-run)
        est = engine.estimate_sweep(cfg, spec, out, resume=bool(settings.get("resume")),
                                    workers=settings.get("workers"),
                                    overwrite=bool(settings.get("overwrite")),
                                    table=settings.get("table"))
        est["lines"] = engine.estimate_lines(est, spec, out)
        return est
    if out is not None:
        summary = engine.run_sweep(cfg, spec, out, **settings)
        ds = open_cube(out)
    else:
        with tempfile.TemporaryDirectory(prefix="gyrowave-") as tmp:
            path = Path(tmp) / "cube.h5"
            summary = engine.run_sweep(cfg, spec, path, **settings)
            ds = open_cube(path)
    ds.attrs["summary_line"] = engine.summary_line(summary, out or "memory")
    return ds
