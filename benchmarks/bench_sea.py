"""Irregular seas: the cost of a cell against a regular one, and the convergence of mean power.

    python benchmarks/bench_sea.py [--lanes 8] [--repeat 3] [--out benchmarks/sea_results.json]

Cost: one batch of ``--lanes`` cells of a JONSWAP sea (Hs 0.1 m, Tp 2.5 s, gamma 3.3) with
~250 components (state-space radiation where the tree has it) against the same batch of
regular waves (constant radiation, and state-space), same duration (450 s), dt (0.05 s) and
exprk4 step (3 substeps), timed after compiling (best of ``--repeat``); the ratio and the
ns per trajectory-step. Convergence (the same sea, 600 s): mean power against the number of
components (50, 100, 150, 300; seed 0) and its spread over seeds 0..9 (150 components).
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import jax
import numpy as np

from gyrowave import edge
from gyrowave.config import all_keys, load_config
from gyrowave.hydro.table import load_table
from gyrowave.solvers.batch import broadcast_params, solve_batch

# the radiation with memory an irregular sea needs, where this tree has the key
RADIATION = (["simulation.radiation=state-space"] if "simulation.radiation" in all_keys()
             else [])
SEA = ["wave.spectrum=jonswap", "wave.significant_height=0.1", "wave.peak_period=2.5",
       "wave.gamma=3.3", "simulation.substeps=3", *RADIATION]


def _timed(cells, table, settings, repeat):
    solve_batch(cells, table, settings)  # compile
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = solve_batch(cells, table, settings)
        best = min(best, time.perf_counter() - t0)
    return best, out


def cost(lanes: int, repeat: int, table) -> dict:
    common = ["simulation.duration=450", "simulation.average_from=200", "simulation.ramp=40"]
    res = {}
    cases = [("regular", [*common, "simulation.substeps=3"])]
    if RADIATION:
        cases.append(("regular_state_space", [*common, "simulation.substeps=3", *RADIATION]))
    cases.append(("irregular", [*SEA, "wave.components=250", *common]))
    for name, keys in cases:
        cfg = load_config(None, keys)
        p = edge.prepare(cfg, table)
        cells = broadcast_params(p.params, {"seed": np.arange(lanes, dtype=float)}
                                 if name == "irregular" else {}, n=lanes)
        wall, out = _timed(cells, table, p.settings, repeat)
        steps = (p.settings.n_out - 1) * p.settings.substeps
        res[name] = dict(wall_s=wall, steps=steps,
                         ns_per_trajectory_step=wall / (lanes * steps) * 1e9,
                         components=(p.params.sea_grid[2] - p.params.sea_grid[1] + 1
                                     if name == "irregular" else 0),
                         mean_power=float(np.mean(out["mean_power"])))
    res["ratio"] = res["irregular"]["wall_s"] / res["regular"]["wall_s"]
    if RADIATION:
        res["ratio_to_state_space"] = (res["irregular"]["wall_s"]
                                       / res["regular_state_space"]["wall_s"])
    return res


def convergence(table) -> dict:
    common = ["simulation.duration=600", "simulation.average_from=200", "simulation.ramp=40"]
    out = {"components": {}, "seeds": {}}
    for n in (50, 100, 150, 300):
        cfg = load_config(None, [*SEA, f"wave.components={n}", *common])
        p = edge.prepare(cfg, table)
        r = solve_batch(broadcast_params(p.params, {}, n=1), table, p.settings)
        out["components"][n] = dict(mean_power=float(r["mean_power"][0]),
                                    window_periods=float(r["window_periods"][0]),
                                    hm0_record=float(r["hm0_record"][0]))
    cfg = load_config(None, [*SEA, "wave.components=150", *common])
    p = edge.prepare(cfg, table)
    r = solve_batch(broadcast_params(p.params, {"seed": np.arange(10.0)}, n=10), table,
                    p.settings)
    mp = r["mean_power"]
    out["seeds"] = dict(mean_power=mp.tolist(), mean=float(mp.mean()),
                        std_share=float(mp.std(ddof=1) / mp.mean()),
                        deepest_trough=r["deepest_trough"].tolist())
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lanes", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-convergence", action="store_true")
    ap.add_argument("--out", default="benchmarks/sea_results.json")
    a = ap.parse_args()
    jax.config.update("jax_enable_x64", True)
    table = load_table(load_config(None, RADIATION))
    res = dict(machine=f"{platform.processor() or platform.machine()}, "
                       f"{jax.devices()[0].device_kind}", lanes=a.lanes,
               cost=cost(a.lanes, a.repeat, table))
    if not a.no_convergence:
        res["convergence"] = convergence(table)
    print(json.dumps(res, indent=1))
    with open(a.out, "w") as f:
        json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
