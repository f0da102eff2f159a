#!/usr/bin/env python
"""Benchmark `gyrowave sweep` on the paper grid against the tools a user would pick instead.

In one run, on this machine:

1. the cold CLI run of the paper grid (fresh process, empty compilation cache) with the
   default fixed-step exponential integrator (exprk4): wall time, compile time, cost per
   trajectory-step [ns] (wall minus compile over the integration steps of all cells);
2. the warm CLI run (same command again, JAX's persistent compilation cache populated);
2b. the same CLI sweep with the adaptive diffrax Tsit5 at rtol 1e-8 (the previous engine,
   and the reference every cell of the exprk4 cube is compared with; ``--no-adaptive``
   skips it: about 8 minutes here);
3. a SciPy ``solve_ivp`` loop (RK45, the paper's ODE45 family, same tolerances) over
   sampled cells, extrapolated to the grid;
4. a NumPy-vectorised fixed-step RK4 of the same equations over all cells at once (h = 1 ms,
   the largest power of ten stable at the stiff corner), timed on a slice of the run and
   extrapolated, and its accuracy on the sampled cells over the full run;
5. the accuracy of sampled cells of both cubes (the stiff corner included) against a tight
   independent reference (gyrowave.reference, DOP853 at rtol 1e-11), and of every cell of
   the exprk4 cube against the Tsit5 cube.

Usage::

    python benchmarks/bench_sweep.py [--grid benchmarks/paper_grid.toml] [--samples 8]
                                     [--json benchmarks/results.json]

Results are printed as a table and written as JSON; benchmarks/README.md records them.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def machine() -> dict:
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import diffrax
    import jax

    return dict(cpu=cpu, cores=os.cpu_count(), python=platform.python_version(),
                jax=jax.__version__, diffrax=diffrax.__version__,
                platform=platform.platform(), devices=[str(d) for d in jax.devices()])


def cli_run(grid: Path, out: Path, cache: str, *sets: str) -> dict:
    env = dict(os.environ, GYROWAVE_CACHE_DIR=cache)
    cmd = ["gyrowave", "sweep", str(grid), "--quiet", "--overwrite", "--out", str(out)]
    for item in sets:
        cmd += ["--set", item]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"sweep failed: {proc.stderr}")
    import h5py

    with h5py.File(out, "r") as f:
        steps = int(f["num_steps"][()].sum())
        attrs = {k: f.attrs[k] for k in ("time_wall_s", "time_compile_s",
                                         "time_first_chunk_s", "chunk_size")}
        status = f["status"][()]
    compile_s = float(attrs["time_compile_s"])
    run_s = float(attrs["time_wall_s"]) - compile_s
    return dict(wall_s=wall, sweep_wall_s=float(attrs["time_wall_s"]), compile_s=compile_s,
                steps=steps, cells=int(status.size), failed=int(np.sum(status != 0)),
                ns_per_step=run_s / steps * 1e9, chunk_size=int(attrs["chunk_size"]),
                summary=proc.stdout.strip())


def numpy_rk4(c: dict, duration: float, h: float, t_from: float, n_steps: int | None = None):
    """Vectorised RK4 of the conservative equations; returns the mean PTO power over
    [t_from, duration] (by an integrated quadrature state, like gyrowave) per lane."""
    n = len(c["inertia"])
    y = np.zeros((5, n))
    y[2] = np.pi / 2
    ramp = c["ramp"]

    def f(t, y):
        phi, dphi, beta, dbeta = y[0], y[1], y[2], y[3]
        r = min(t / ramp, 1.0) if ramp > 0 else 1.0
        m = r * c["excitation"] * np.cos(c["omega"] * t + c["phase"])
        gyro = c["momentum"] * np.sin(beta)
        ddphi = (m - c["damping"] * dphi - c["restoring"] * phi + gyro * dbeta) / c["inertia"]
        torque = c["restoring_coefficient"] * np.sin(beta - np.pi / 2)
        ddbeta = (-gyro * dphi - c["pto_damping"] * dbeta - torque) / c["gimbal_inertia"]
        return np.stack([dphi, ddphi, dbeta, ddbeta, c["pto_damping"] * dbeta**2])

    total = int(round(duration / h)) if n_steps is None else n_steps
    i_from = int(round(t_from / h))
    e_from = np.zeros(n)
    t = 0.0
    for i in range(total):
        if i == i_from:
            e_from = y[4].copy()
        k1 = f(t, y)
        k2 = f(t + h / 2, y + h / 2 * k1)
        k3 = f(t + h / 2, y + h / 2 * k2)
        k4 = f(t + h, y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t = (i + 1) * h
    return (y[4] - e_from) / (duration - t_from)


def resolved_cells(cfg, table, spec, flat):
    """ModelParams of the cells with C-order indices ``flat`` (leaves batched over them),
    made by the package's own resolve, vmapped."""
    import jax

    from gyrowave.batch import broadcast_params
    from gyrowave.model import CONFIG_FIELDS, resolve, system_params

    sps = broadcast_params(system_params(cfg), {CONFIG_FIELDS[k]: v for k, v in
                                                spec.cell_values(flat).items()})
    with jax.enable_x64(True):
        return jax.vmap(lambda s: resolve(s, table))(sps)


def lane(mp, i):
    """One cell of a batched ModelParams."""
    import jax

    return jax.tree_util.tree_map(lambda x: x[i], mp)


def coefficients(mp) -> dict:
    """The batched coefficients as numpy arrays for :func:`numpy_rk4`."""
    names = ("inertia", "damping", "restoring", "excitation", "phase", "omega",
             "momentum", "gimbal_inertia", "pto_damping", "restoring_coefficient")
    out = {k: np.asarray(getattr(mp, k)) for k in names}
    out["ramp"] = float(np.asarray(mp.ramp).ravel()[0])
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=Path, default=HERE / "paper_grid.toml")
    ap.add_argument("--samples", type=int, default=8, help="random cells for the baselines")
    ap.add_argument("--json", type=Path, default=HERE / "results.json")
    ap.add_argument("--skip-cli", action="store_true", help="reuse --cube instead of running")
    ap.add_argument("--cube", type=Path, default=None)
    ap.add_argument("--no-adaptive", action="store_true", help="skip the Tsit5 sweep")
    ap.add_argument("--adaptive-cube", type=Path, default=None,
                    help="reuse this Tsit5 cube instead of running it")
    args = ap.parse_args(argv)

    import jax

    jax.config.update("jax_enable_x64", True)
    from gyrowave.hydro.table import load_table
    from gyrowave.reference import reference_solve
    from gyrowave.solve import SolverSettings
    from gyrowave.study.grid import load_sweep

    results: dict = {"machine": machine(), "grid": str(args.grid)}
    tmp = Path(tempfile.mkdtemp(prefix="gyrowave-bench-"))
    cube = args.cube or tmp / "cube.h5"
    if not args.skip_cli:
        cache = str(tmp / "jax-cache")
        print("cold CLI run ...", flush=True)
        results["cold"] = cli_run(args.grid, cube, cache)
        print(f"  {results['cold']}", flush=True)
        print("warm CLI run (persistent compilation cache) ...", flush=True)
        results["warm"] = cli_run(args.grid, cube, cache)
        print(f"  {results['warm']}", flush=True)
    adaptive = args.adaptive_cube
    if adaptive is None and not args.no_adaptive:
        adaptive = tmp / "adaptive.h5"
        print("adaptive CLI run (tsit5, rtol 1e-8) ...", flush=True)
        results["adaptive"] = cli_run(args.grid, adaptive, "off", "simulation.solver='tsit5'")
        print(f"  {results['adaptive']}", flush=True)

    import h5py

    cfg, spec = load_sweep(args.grid)
    table = load_table(cfg)
    settings = SolverSettings.from_config(cfg)
    with h5py.File(cube, "r") as f:
        cube_power = f["mean_power"][()]
        cube_steps = f["num_steps"][()]
        if adaptive is not None:
            with h5py.File(adaptive, "r") as g:
                adaptive_power = g["mean_power"][()]
                grid_err = {}
                for name in ("mean_power", "rms_power", "peak_power", "precession_min",
                             "precession_max", "pitch_amplitude"):
                    e = np.abs(f[name][()] / g[name][()] - 1)
                    grid_err[name] = dict(max=float(np.max(e)),
                                          p99=float(np.percentile(e, 99)),
                                          median=float(np.median(e)))
                e = np.abs(f["energy_residual"][()])
                grid_err["abs_energy_residual"] = dict(max=float(e.max()),
                                                       p99=float(np.percentile(e, 99)),
                                                       median=float(np.median(e)))
            results["grid_vs_adaptive"] = grid_err
            print(f"  every cell vs tsit5: {grid_err}", flush=True)
    rng = np.random.default_rng(2026)
    shape = spec.shape
    picks = [tuple(int(rng.integers(s)) for s in shape) for _ in range(args.samples)]
    # the stiff corner: highest damping and spin, and the resonant frequency
    dims = {k: i for i, k in enumerate(spec.keys)}
    corner = [0] * len(shape)
    corner[dims["pto.damping"]] = shape[dims["pto.damping"]] - 1
    corner[dims["flywheel.spin_rpm"]] = shape[dims["flywheel.spin_rpm"]] - 1
    corner[dims["wave.omega"]] = int(np.argmin(np.abs(spec.values("wave.omega") - 4.76)))
    picks.append(tuple(corner))
    picked = resolved_cells(cfg, table, spec, np.ravel_multi_index(tuple(zip(*picks)), shape))
    mps = [lane(picked, i) for i in range(len(picks))]

    print("reference (DOP853, rtol 1e-11) and SciPy RK45 loop on sampled cells ...", flush=True)
    acc, acc_adaptive, scipy_t, scipy_err, ref_power = [], [], [], [], []
    for p, mp in zip(picks, mps):
        ref = reference_solve(mp, settings.duration, settings.dt, settings.average_from)
        t0 = time.perf_counter()
        base = reference_solve(mp, settings.duration, settings.dt, settings.average_from,
                               method="RK45", rtol=settings.rtol, atol=settings.atol)
        scipy_t.append(time.perf_counter() - t0)
        ref_power.append(ref["mean_power"])
        acc.append(abs(cube_power[p] / ref["mean_power"] - 1))
        if adaptive is not None:
            acc_adaptive.append(abs(adaptive_power[p] / ref["mean_power"] - 1))
        scipy_err.append(abs(base["mean_power"] / ref["mean_power"] - 1))
        print(f"  cell {p}: cube rel. error {acc[-1]:.2e}, scipy RK45 {scipy_t[-1]:.1f} s "
              f"(rel. error {scipy_err[-1]:.2e}), steps {int(cube_steps[p])}", flush=True)
    n_cells = spec.n_cells
    results["accuracy"] = dict(cells=[list(p) for p in picks], rel_error=acc,
                               max_rel_error=max(acc), stiff_corner=list(corner),
                               stiff_corner_rel_error=acc[-1],
                               adaptive_rel_error=acc_adaptive or None)
    results["scipy"] = dict(per_cell_s=float(np.mean(scipy_t)),
                            grid_extrapolated_s=float(np.mean(scipy_t)) * n_cells,
                            max_rel_error=max(scipy_err))

    print("NumPy-vectorised RK4 (h = 1 ms) ...", flush=True)
    c_small = coefficients(picked)
    t0 = time.perf_counter()
    rk4_power = numpy_rk4(c_small, settings.duration, 1e-3, settings.window_start * settings.dt)
    rk4_small_s = time.perf_counter() - t0
    rk4_err = np.abs(rk4_power / np.asarray(ref_power) - 1)
    # full grid, timed over a slice of the steps and extrapolated
    c_all = coefficients(resolved_cells(cfg, table, spec, np.arange(n_cells)))
    slice_steps = 2000
    t0 = time.perf_counter()
    numpy_rk4(c_all, settings.duration, 1e-3, settings.duration, n_steps=slice_steps)
    slice_s = time.perf_counter() - t0
    total_steps = int(round(settings.duration / 1e-3))
    results["numpy_rk4"] = dict(h_s=1e-3, grid_extrapolated_s=slice_s * total_steps / slice_steps,
                                ns_per_step=slice_s / (slice_steps * n_cells) * 1e9,
                                sampled_cells_s=rk4_small_s,
                                max_rel_error=float(np.max(rk4_err)))
    if "cold" in results:
        cold, warm = results["cold"], results["warm"]
        results["ratios"] = dict(
            scipy_over_cold=results["scipy"]["grid_extrapolated_s"] / cold["wall_s"],
            numpy_rk4_over_cold=results["numpy_rk4"]["grid_extrapolated_s"] / cold["wall_s"],
            cold_over_warm=cold["wall_s"] / warm["wall_s"])
        if "adaptive" in results:
            results["ratios"]["adaptive_over_cold"] = (results["adaptive"]["wall_s"]
                                                       / cold["wall_s"])
    args.json.write_text(json.dumps(results, indent=2, default=float) + "\n")
    print(json.dumps(results, indent=2, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
