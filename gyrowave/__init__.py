"""gyrowave: a gyroscopic wave-energy harvester inside an AUV, simulated, swept and explained.

Public API (everything a user needs, re-exported here; the modules behind it are the
implementation)::

    gyrowave.simulate(config=None, overrides=None) -> RunResult        one trajectory
    gyrowave.sweep(config=None, axes={...}, out=None, ...) -> Dataset  a grid of cells
    gyrowave.load_config(path=None, overrides=None) -> Config
    gyrowave.tune(config=None, overrides=None, tune={...}, source=None, per=None) -> TuneResult
    gyrowave.mission(config=None, overrides=None, source=None) -> Mission   energy budget
    gyrowave.load_sweep(path, overrides) -> (Config, SweepSpec)
    gyrowave.open_cube(path) -> Dataset, gyrowave.open_run(path) -> Dataset (dim t)
    gyrowave.HydroTable, gyrowave.load_table(cfg)
    gyrowave.STATUS_OK, STATUS_SOLVER_FAILED, STATUS_NON_FINITE, STATUS_MAX_STEPS,
    STATUS_INACCURATE, STATUS_OUTSIDE_MODEL, NOT_COMPUTED, STATUS_TEXT
    gyrowave.summary(path_or_result, per=None, csv=None) -> Summary   a table with units
    gyrowave.power_matrix(cube, select=None, scatter=None) -> PowerMatrix   IEC tables, a site
    gyrowave.read_scatter(path) -> Scatter                  a site's scatter table (CSV)
    gyrowave.plots.<figure>(...) -> matplotlib Figure      (imported on first use)

JAX's float64 mode is enabled inside gyrowave's own entry points only, never at import.
The entry points use JAX's persistent compilation cache like the CLI (opt out with
``GYROWAVE_CACHE_DIR=off``; :mod:`gyrowave.compile_cache`).
The heavy modules (JAX, equinox, diffrax) load on first use of a name that needs them, so
the command line can configure them first (see :mod:`gyrowave.cli`).

The sweep engine is the module :mod:`gyrowave.study.sweeper` (and the tuner :mod:`gyrowave.tuning`),
so that ``gyrowave.sweep`` and ``gyrowave.tune`` are the functions, never shadowed by a
submodule of the same name.
"""

__version__ = "0.1.0"

from . import _moved  # noqa: E402

_moved.install()  # old module paths (gyrowave.model, ...) import their new homes

from .config import Config, ConfigError, load_config  # noqa: E402

_LAZY = {
    "simulate": "study.run", "RunResult": "study.run",
    "sweep": "api", "open_cube": "api", "open_run": "api", "InputFileError": "api",
    "load_sweep": "study.grid", "SweepSpec": "study.grid",
    "HydroTable": "hydro.table", "load_table": "hydro.table",
    **{name: "solvers.status" for name in (  # the codes without JAX
        "STATUS_OK", "STATUS_SOLVER_FAILED", "STATUS_NON_FINITE", "STATUS_MAX_STEPS",
        "STATUS_INACCURATE", "STATUS_TEXT", "STATUS_OUTSIDE_MODEL")},
    "NOT_COMPUTED": "study.cube",
    "tune": "tuning", "TuneResult": "tuning",
    "summary": "report", "Summary": "report",
    "mission": "budget", "Mission": "budget",
    "power_matrix": "study.power_matrix", "PowerMatrix": "study.power_matrix",
    "read_scatter": "study.scatter", "Scatter": "study.scatter",
}
# Submodules reachable as attributes (``gyrowave.plots.power_map(cube)`` after ``import
# gyrowave``), imported on first use like the names above (matplotlib only then).
_SUBMODULES = ("plots",)

__all__ = ["Config", "ConfigError", "load_config", "__version__", *_LAZY, *_SUBMODULES]


def __getattr__(name):
    if name in _LAZY:
        import importlib

        from .compile_cache import set_error_mode

        # the API's entry: before its modules import equinox, which reads EQX_ON_ERROR
        # once (gyrowave.compile_cache: NaN checks where the cache is on)
        set_error_mode()

        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    if name in _SUBMODULES:
        import importlib

        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'gyrowave' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
