"""Test configuration: float64 and strict numerics for the whole suite (diffrax's habit).

The library itself never flips JAX's global settings on import; its entry points enable
x64 for their own calls. Tests call lower-level functions directly, so they set it here.
"""

import logging
import os

import jax
import pytest

# One persistent compilation cache for the whole run, created fresh by the process that
# starts it (pytest-xdist's controller, or the only process) and inherited by its workers and
# by every subprocess a test starts (the CLI, notebook kernels): a program one worker compiled
# is read by the others, and nothing a user's earlier run left behind is used. Removed when the
# run ends. GYROWAVE_CACHE_DIR set by the caller (``off``, or a directory) wins.
if "GYROWAVE_CACHE_DIR" not in os.environ:
    import atexit
    import shutil
    import tempfile

    _suite_cache = tempfile.mkdtemp(prefix="gyrowave-suite-cache-")
    os.environ["GYROWAVE_CACHE_DIR"] = _suite_cache
    atexit.register(shutil.rmtree, _suite_cache, True)
# The suite's error mode, stated once: equinox's checks compile to NaN (a failed cell), the
# CLI's mode (gyrowave.cli.main sets it), whichever test module imports equinox first. It is
# also what lets JAX store the programs (host callbacks are not cached).
os.environ.setdefault("EQX_ON_ERROR", "nan")

jax.config.update("jax_enable_x64", True)
# Strict dtype promotion (diffrax's, optimistix's habit): mixed dtypes need an explicit cast.
jax.config.update("jax_numpy_dtype_promotion", "strict")


def _enable_suite_cache() -> None:
    from gyrowave.compile_cache import enable_compile_cache

    enable_compile_cache()  # tests that call lower-level functions than the API's share it too


_enable_suite_cache()


# XLA's CPU backend maps about three memory regions per compiled program, and a process may
# hold at most vm.max_map_count of them (65 530 on Linux by default): a process that compiles
# the whole suite's programs (tens of thousands, most of them one jax.numpy operation each)
# ran out and crashed inside XLA's compiler (a segmentation fault in CI, 2026-12-18, at 85 %
# of the suite). Past MAP_GUARD regions, the test's teardown drops JAX's compiled programs
# (jax.clear_caches: the next test that needs one compiles it again, which the guard prints).
MAP_GUARD = int(os.environ.get("GYROWAVE_MAP_GUARD", 40_000))  # lower it to test the guard


def mapped_regions() -> int:
    """The number of memory regions this process maps (lines of /proc/self/maps); 0 where
    the system has no /proc."""
    try:
        with open("/proc/self/maps", "rb") as f:
            return sum(1 for _ in f)
    except OSError:
        return 0


@pytest.hookimpl(trylast=True)
def pytest_runtest_teardown(item):
    regions = mapped_regions()
    if regions > MAP_GUARD:
        import gc

        jax.clear_caches()
        gc.collect()
        print(f"\n[conftest] {regions} memory regions mapped after {item.nodeid} "
              f"(guard {MAP_GUARD}): JAX's compiled programs dropped, {mapped_regions()} left")


@pytest.fixture(scope="session")
def table():
    from gyrowave.hydro.table import default_table

    return default_table()


@pytest.fixture(scope="session")
def paper_config():
    from gyrowave.config import load_config

    return load_config()


def random_cells(pto_inertia_min: float = 0.001):
    """Hypothesis strategy: the config overrides of a random cell over the paper's ranges
    (frequency, log damping, spin, amplitude, restoring coefficient and law, PTO inertia)."""
    from hypothesis import strategies as st

    return st.fixed_dictionaries({
        "wave.omega": st.floats(0.88, 5.7),
        "pto.damping": st.floats(-1.0, 1.0).map(lambda e: 10**e),
        "flywheel.spin_rpm": st.floats(5000, 40000),
        "wave.amplitude": st.floats(0.02, 0.17),  # < 0.1785 m: the trough clears the hull
        "pto.restoring_coefficient": st.floats(0.0, 10.0),
        "pto.restoring_law": st.sampled_from(["sine", "linear", "none"]),
        "pto.inertia": st.floats(pto_inertia_min, 0.01),
    })


# Short runs for the figure and tuner fixtures (20 s, statistics over the last 10 s).
SHORT_RUN = {"simulation.duration": 20.0, "simulation.average_from": 10.0,
             "simulation.ramp": 5.0}
# The short sweep of the engine's tests (test_sweep, test_sweep_engine, test_cube_live,
# test_dry_run): every one shares this one compiled shape (60 s, statistics over the last
# 30 s), and SWEEP_CONFIG's 3 x 2 grid in chunks of 2 cells.
SHORT_SWEEP = ["simulation.duration=60.0", "simulation.average_from=30.0",
               "simulation.ramp=10.0"]
SWEEP_CONFIG = """
[sweep]
chunk_size = 2
[sweep.axes]
"wave.omega" = [3.0, 4.76, 5.7]
"pto.damping" = { start = 0.3, stop = 10.0, num = 2, spacing = "log" }
"""
TUNE_BOUNDS = {"pto.damping": (0.1, 10.0), "flywheel.spin_rpm": (20000.0, 40000.0)}


@pytest.fixture(scope="session")
def cube3(tmp_path_factory):
    """ω 3, 4.76 rad/s x B_g 0.3-3 N m s (log, 3) x 20 000, 40 000 rpm, short runs."""
    import gyrowave

    out = tmp_path_factory.mktemp("cube") / "cube3.h5"
    gyrowave.sweep(axes={"wave.omega": [3.0, 4.76], "pto.damping": {"start": 0.3, "stop": 3.0,
                                                                    "num": 3, "spacing": "log"},
                         "flywheel.spin_rpm": [20000.0, 40000.0]},
                   out=out, overrides=SHORT_RUN, progress=False)
    return out


@pytest.fixture(scope="session")
def tune_records(tmp_path_factory, cube3):
    """Two small TUNE.h5 records over TUNE_BOUNDS (damping in log), short runs, 3
    iterations: ``point`` at ω = 4.76 rad/s from B_g = 1 N m s, 30 000 rpm, and
    ``schedule``, tuned per value of cube3's ω axis from its best cells. Returns
    {"point": path, "schedule": path}. Each costs one compile of the tuner (~12 s)."""
    from gyrowave.tuning import tune

    d = tmp_path_factory.mktemp("tune")
    settings = {"iterations": 3, "starts": 1}
    tune(None, {**SHORT_RUN, "pto.damping": 1.0, "flywheel.spin_rpm": 30000.0},
         tune=TUNE_BOUNDS, settings=settings).to_hdf5(d / "point.h5")
    tune(None, tune=TUNE_BOUNDS, source=cube3, per="wave.omega",
         settings=settings).to_hdf5(d / "schedule.h5")
    return {"point": d / "point.h5", "schedule": d / "schedule.h5"}


@pytest.fixture(scope="session")
def regime_cube(tmp_path_factory):
    """A cube with the chaos indicator (simulation.lyapunov): ω 3, 4.76 rad/s x B_g 0.3,
    3 N m s x 20 000, 40 000 rpm, short runs (its regime metric and map)."""
    import gyrowave

    out = tmp_path_factory.mktemp("regime") / "regime.h5"
    gyrowave.sweep(axes={"wave.omega": [3.0, 4.76], "pto.damping": [0.3, 3.0],
                         "flywheel.spin_rpm": [20000.0, 40000.0]}, out=out,
                   overrides={**SHORT_RUN, "simulation.lyapunov": True}, progress=False)
    return out


def write_cube(path, axes, arrays, config):
    """A cube from known arrays in the layout of gyrowave.study.cube (axes as dimension
    scales named by their keys, one dataset per metric, status, the sweep and config
    attributes): the power-matrix and mission tests' stand-in for a sweep."""
    import json

    import h5py
    import numpy as np

    with h5py.File(path, "w") as f:
        scales = []
        for key, values in axes:
            d = f.create_dataset(key, data=np.asarray(values, dtype=float))
            d.make_scale(key)
            scales.append(d)
        for name, a in arrays.items():
            d = f.create_dataset(name, data=a)
            for i, s in enumerate(scales):
                d.dims[i].attach_scale(s)
        f.attrs["sweep"] = json.dumps({"axes": [[k, list(v)] for k, v in axes]})
        f.attrs["swept_keys"] = json.dumps([k for k, _ in axes])
        f.attrs["config"] = config
        f.attrs["gyrowave_version"] = "test"
    return path


class _Compiles(logging.Handler):
    def __init__(self):
        super().__init__(logging.DEBUG)
        self.names = []

    def emit(self, record):
        message = record.getMessage()
        if message.startswith("Compiling "):
            self.names.append(message.split()[1])


def compiled_during(fn, name: str) -> list[str]:
    """The programs whose name contains ``name`` that XLA compiled while ``fn()`` ran, by
    JAX's own compile log (``jax.log_compiles``): the names of the jitted functions, a
    stored program's with ``_stored`` (gyrowave.solvers.programs)."""
    handler = _Compiles()
    root = logging.getLogger("jax")
    root.addHandler(handler)
    try:
        with jax.log_compiles(True):
            fn()
    finally:
        root.removeHandler(handler)
    return [n for n in handler.names if name in n]
