"""Cost per cell of the radiation memory: order-4 dense (the former fit), order-8 dense,
order-8 modal (blocks), in one process, alternated, best of N (bench_sea's cells).

    python benchmarks/bench_memory_cost.py [REPEATS [FIT4.npz]]

bench_sea.py's cells (8 lanes, 450 s, dt 0.05 s, exprk4 at 3 substeps; the JONSWAP sea of
250 components) with three realisations of the memory: the former order-4 fit (dense
balanced A, ``benchmarks/fit_order4.npz``: A, b, c, a_inf as the former fit_radiation gave
them), the order-8 fit with its modal blocks ignored (dense products) and as shipped (2 x 2
blocks). Every case is compiled first, then all are timed in turn, REPEATS (7) rounds, the
best of each kept, so that a loaded machine's drift falls on all alike.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time

import jax
import numpy as np

from gyrowave import edge
from gyrowave.config import load_config
from gyrowave.hydro.table import RadiationMemory, load_table
from gyrowave.solvers.batch import broadcast_params, solve_batch

RAD = ["simulation.radiation=state-space"]
COMMON = ["simulation.duration=450", "simulation.average_from=200", "simulation.ramp=40",
          "simulation.substeps=3"]
SEA = ["wave.spectrum=jonswap", "wave.significant_height=0.1", "wave.peak_period=2.5",
       "wave.gamma=3.3", "wave.components=250"]
LANES = 8


def _jobs(fit4: str) -> dict:
    base = load_table(load_config(None, RAD))
    mem = base.memory
    f4 = np.load(fit4)
    tables = {"order4_dense": dataclasses.replace(base, memory=RadiationMemory(
                  a=f4["a"], b=f4["b"], c=f4["c"], a_inf=mem.a_inf)),
              "order8_dense": dataclasses.replace(base, memory=dataclasses.replace(
                  mem, blocks=())),
              "order8_modal": base}
    const = load_table(load_config())
    p = edge.prepare(load_config(None, COMMON), const)
    jobs = {"regular_constant": (broadcast_params(p.params, {}, n=LANES), const, p.settings)}
    for name, t in tables.items():
        for kind, keys in (("regular", COMMON), ("irregular", COMMON + SEA)):
            p = edge.prepare(load_config(None, keys + RAD), t)
            axes = {"seed": np.arange(LANES, dtype=float)} if kind == "irregular" else {}
            jobs[f"{kind}_{name}"] = (broadcast_params(p.params, axes, n=LANES), t, p.settings)
    return jobs


def main() -> None:
    jax.config.update("jax_enable_x64", True)
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 7
    jobs = _jobs(sys.argv[2] if len(sys.argv) > 2 else "benchmarks/fit_order4.npz")
    for c, t, s in jobs.values():
        solve_batch(c, t, s)  # compile
    best = {k: np.inf for k in jobs}
    for _ in range(repeats):
        for k, (c, t, s) in jobs.items():
            t0 = time.perf_counter()
            solve_batch(c, t, s)
            best[k] = min(best[k], time.perf_counter() - t0)
    print(json.dumps({k: round(v, 4) for k, v in best.items()}, indent=1))
    ref = best["regular_constant"]
    for n in ("order4_dense", "order8_dense", "order8_modal"):
        print(f"{n}: irregular / regular constant {best['irregular_' + n] / ref:.3f}, "
              f"regular state-space / regular constant {best['regular_' + n] / ref:.3f}")


if __name__ == "__main__":
    main()
