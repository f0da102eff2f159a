#!/usr/bin/env python
"""Accuracy of the fixed-step solvers against the tight reference, at equal cost per cell.

In one run, on this machine (issue 20, "Accuracy of the default"):

1. the reference: diffrax's adaptive Tsit5 at rtol ``--rtol`` (1e-10) / atol rtol / 10 on
   the cells below, itself checked against the independent SciPy reference
   (:func:`gyrowave.solvers.reference.reference_solve`, DOP853 at rtol 1e-11, or Radau
   with the exact Jacobian at the stiff corner) on ``--check`` cells;
2. the order at the stiff corner (omega 5.7 rad/s, B_g 10 N m s, 40 000 rpm) and on cells
   elsewhere: the mean power's relative error at 2, 4 and 8 substeps per output step,
   log2 of the ratio of successive errors, for ``exprk4`` (the default) and ``exprk4g``
   (:mod:`gyrowave.solvers.expgyro`);
3. the paper grid (``paper_grid.toml``): an evenly strided subset (``--stride-omega``,
   ``--stride-damping``, both ends of each axis kept, every spin), the worst and the
   quantiles of the mean power's relative error for both solvers at the default step
   (3 substeps: the same five right-hand sides per step, the same steps per cell), and for
   exprk4g at 2 substeps too (a third fewer);
4. the cost: both solvers on the same lanes (every ``--cost-stride``-th cell of the
   subset) at 3 substeps, compiled first, timed warm,
   interleaved, best of ``--repeats``: wall and process CPU time, ns per trajectory-step,
   the machine's load average beside them.

Usage::

    python benchmarks/bench_accuracy.py [--stride-omega 7] [--stride-damping 3]
        [--json benchmarks/accuracy_results.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)

from gyrowave.config import load_config  # noqa: E402
from gyrowave.edge import system_params  # noqa: E402
from gyrowave.hydro.table import default_table  # noqa: E402
from gyrowave.physics.model import resolve  # noqa: E402
from gyrowave.solvers.batch import broadcast_params, solve_batch  # noqa: E402
from gyrowave.solvers.reference import reference_solve  # noqa: E402
from gyrowave.solvers.solve import STATUS_OK, SolverSettings  # noqa: E402

STIFF = (5.7, 10.0, 40000.0)
# (omega [rad/s], B_g [N m s], spin [rpm]): the stiff corner, a mild cell, the headline,
# exprk4's largest errors on the paper grid, a stiff low-spin cell
ORDER_CELLS = [STIFF, (0.88, 0.1, 5000.0), (4.76, 0.3, 30000.0), (4.72, 2.3, 40000.0),
               (5.7, 1.43, 40000.0), (2.0, 10.0, 5000.0)]
SOLVERS = ("exprk4", "exprk4g")


def axis(spec: dict) -> np.ndarray:
    if spec.get("spacing") == "log":
        return np.geomspace(spec["start"], spec["stop"], spec["num"])
    return np.linspace(spec["start"], spec["stop"], spec["num"])


def strided(n: int, stride: int) -> list[int]:
    idx = list(range(0, n, stride))
    return idx if idx[-1] == n - 1 else idx + [n - 1]


def grid_cells(stride_omega: int, stride_damping: int) -> np.ndarray:
    import tomllib

    axes = tomllib.loads((ROOT / "benchmarks" / "paper_grid.toml").read_text())["sweep"]["axes"]
    w, b, s = (axis(axes[k]) for k in ("wave.omega", "pto.damping", "flywheel.spin_rpm"))
    w, b = w[strided(len(w), stride_omega)], b[strided(len(b), stride_damping)]
    return np.array([(wi, bi, si) for wi in w for bi in b for si in s])


def params(cells):
    c = np.asarray(cells, dtype=float)
    return broadcast_params(system_params(load_config(None)),
                            {"omega": c[:, 0], "pto_damping": c[:, 1], "spin_rpm": c[:, 2]})


def rel(out, ref, key="mean_power"):
    return np.abs(np.asarray(out[key]) / np.asarray(ref[key]) - 1)


def summary(err: np.ndarray) -> dict:
    q = np.quantile(err, [0.5, 0.9, 0.99])
    return dict(max=float(err.max()), median=float(q[0]), p90=float(q[1]), p99=float(q[2]),
                above_1e_4=int(np.sum(err > 1e-4)), cells=int(err.size))


def check_reference(cells, ref, table, n: int) -> list[dict]:
    """The Tsit5 reference against SciPy on n cells (the stiff corner first)."""
    rows = []
    for i in range(min(n, len(cells))):
        w, b, s = cells[i]
        cfg = load_config(None, [f"wave.omega={w}", f"pto.damping={b}",
                                 f"flywheel.spin_rpm={s}"])
        with jax.enable_x64(True):
            mp = resolve(system_params(cfg), table)
        stiff = b >= 3.0
        t0 = time.perf_counter()
        r = reference_solve(mp, 200.0, 0.05, 100.0, method="Radau" if stiff else "DOP853",
                            rtol=1e-11 if not stiff else 1e-10, atol=1e-12)
        rows.append(dict(cell=[w, b, s], method="Radau" if stiff else "DOP853",
                         seconds=time.perf_counter() - t0,
                         rel_diff=abs(float(ref["mean_power"][i]) / r["mean_power"] - 1)))
        print(f"  reference check {rows[-1]}", flush=True)
    return rows


def orders(table, rtol: float) -> dict:
    sps = params(ORDER_CELLS)
    ref = solve_batch(sps, table, SolverSettings(solver="tsit5", rtol=rtol, atol=rtol / 10))
    assert np.all(ref["status"] == STATUS_OK)
    out = {"cells": ORDER_CELLS, "reference": ref["mean_power"].tolist()}
    for solver in SOLVERS:
        err = {n: rel(solve_batch(sps, table, SolverSettings(solver=solver, substeps=n)), ref)
               for n in (2, 3, 4, 8)}
        out[solver] = dict(
            errors={str(n): e.tolist() for n, e in err.items()},
            order_2_4=np.log2(err[2] / err[4]).tolist(),
            order_4_8=np.log2(err[4] / err[8]).tolist())
        print(f"  {solver}: errors at 3 substeps {np.array2string(err[3], precision=2)}; "
              f"order 2->4 {np.round(out[solver]['order_2_4'], 2)}, "
              f"4->8 {np.round(out[solver]['order_4_8'], 2)}", flush=True)
    return out


def timed(sps, table, settings) -> dict:
    t0, c0 = time.perf_counter(), time.process_time()
    solve_batch(sps, table, settings)
    return dict(wall=time.perf_counter() - t0, cpu=time.process_time() - c0)


def cost(sps, table, repeats: int) -> dict:
    n = len(np.atleast_1d(sps.omega))
    steps = (SolverSettings().n_out - 1) * 3 * n
    res = {s: {"wall": [], "cpu": []} for s in SOLVERS}
    for s in SOLVERS:  # compile both first
        solve_batch(sps, table, SolverSettings(solver=s, substeps=3))
    for _ in range(repeats):  # interleaved
        for s in SOLVERS:
            r = timed(sps, table, SolverSettings(solver=s, substeps=3))
            res[s]["wall"].append(r["wall"])
            res[s]["cpu"].append(r["cpu"])
    out = {s: dict(wall_s=min(v["wall"]), cpu_s=min(v["cpu"]),
                   ns_per_step_wall=min(v["wall"]) / steps * 1e9,
                   ns_per_step_cpu=min(v["cpu"]) / steps * 1e9) for s, v in res.items()}
    out["ratio_cpu"] = out["exprk4g"]["cpu_s"] / out["exprk4"]["cpu_s"]
    out["ratio_wall"] = out["exprk4g"]["wall_s"] / out["exprk4"]["wall_s"]
    out["lanes"], out["trajectory_steps"] = n, steps
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stride-omega", type=int, default=7)
    ap.add_argument("--stride-damping", type=int, default=3)
    ap.add_argument("--rtol", type=float, default=1e-10)
    ap.add_argument("--check", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--cost-stride", type=int, default=4,
                    help="the cost is timed on every n-th cell of the subset")
    ap.add_argument("--json", default=str(ROOT / "benchmarks" / "accuracy_results.json"))
    ap.add_argument("--parts", default="order,grid,cost",
                    help="comma-separated parts to run; the others are kept from --json")
    args = ap.parse_args()
    parts = set(args.parts.split(","))
    table = default_table()
    result = {} if parts == {"order", "grid", "cost"} or not Path(args.json).exists() \
        else json.loads(Path(args.json).read_text())
    result.update(machine=f"{platform.processor() or platform.machine()}, "
                          f"{os.cpu_count()} cores, {platform.platform()}",
                  jax=jax.__version__, rtol=args.rtol)
    result[f"load_before_{args.parts}"] = os.getloadavg()
    if "order" in parts:
        print("order by step halving", flush=True)
        result["order"] = orders(table, args.rtol)
    cells = grid_cells(args.stride_omega, args.stride_damping)
    # the stiff corner first: the reference check starts there
    cells = cells[np.argsort([tuple(c) != STIFF for c in cells], kind="stable")]
    sps = params(cells)
    if "grid" in parts:
        grid(result, cells, sps, table, args)
    if "cost" in parts:
        print("cost (3 substeps both)", flush=True)
        some = params(cells[::args.cost_stride])
        result["cost"] = cost(some, table, args.repeats)
        print(json.dumps(result["cost"], indent=1))
    result[f"load_after_{args.parts}"] = os.getloadavg()
    print(f"load {os.getloadavg()}")
    Path(args.json).write_text(json.dumps(result, indent=1) + "\n")
    print(f"written {args.json}")


def grid(result: dict, cells, sps, table, args) -> None:
    """The paper grid subset: the reference, its check, both solvers' errors."""
    print(f"paper grid subset: {len(cells)} cells; reference", flush=True)
    t0 = time.perf_counter()
    ref = solve_batch(sps, table, SolverSettings(solver="tsit5", rtol=args.rtol,
                                                 atol=args.rtol / 10))
    result["reference_seconds"] = time.perf_counter() - t0
    ok = ref["status"] == STATUS_OK
    result["reference_check"] = check_reference(cells, ref, table, args.check)
    grid = dict(cells=len(cells), stride_omega=args.stride_omega,
                stride_damping=args.stride_damping, reference_ok=int(ok.sum()))
    for solver, n in (("exprk4", 3), ("exprk4g", 3), ("exprk4g", 2), ("exprk4", 6)):
        out = solve_batch(sps, table, SolverSettings(solver=solver, substeps=n))
        good = ok & (out["status"] == STATUS_OK)
        err = rel(out, ref)[good]
        i = int(np.argmax(np.where(good, rel(out, ref), -1)))
        grid[f"{solver}@{n}"] = dict(**summary(err), failed=int((~good).sum()),
                                     worst_cell=cells[i].tolist(),
                                     energy_residual_max=float(np.nanmax(np.abs(
                                         out["energy_residual"][good]))),
                                     peak_power_max=float(rel(out, ref, "peak_power")[good]
                                                          .max()))
        print(f"  {solver}@{n}: {grid[f'{solver}@{n}']}", flush=True)
    result["grid"] = grid


if __name__ == "__main__":
    main()
