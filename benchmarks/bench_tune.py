"""Benchmark of the tuner (benchmarks/README.md, "Tuner").

    PYTHONPATH=$PWD nice python benchmarks/bench_tune.py [--cube /tmp/paper.h5] [--out tune.json]

1. Gradient cost: 1 024 lanes of the paper's 200 s cells, two tuned keys: the tuner's
   value-and-forward-mode-gradient evaluation (gyrowave.tuner.evaluate, 64-lane calls on
   two threads) against the forward solve of the same lanes (gyrowave.batch.solve_batch)
   done three ways: one call (a sweep chunk), two calls on two threads, 64-lane calls on
   two threads; the ratio is to the fastest. All compiled first. And the peak RSS of a
   fresh process computing those 1 024 gradients.
2. Reaching the optimum within 1 %, on the linear-theory case of tests/test_tune.py (an
   interior optimum, known exactly): the tuner; a grid search (n x n, log damping x
   linear spin, n doubled until its best cell is within 1 %); SciPy's Nelder-Mead calling
   gyrowave.simulate from the same start. Solves and wall times, as ratios, in one run.
3. The 50-frequency schedule on the paper cube (tuning B_g in 0.1-10 N m s and the spin in
   5 000-40 000 rpm): wall time cold (a fresh process, no compilation cache) and warm (the
   same call again in that process), and whether every frequency beats the cube's best cell.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import textwrap
import time
from pathlib import Path

os.environ.setdefault("GYROWAVE_CACHE_DIR", "off")
ROOT = Path(__file__).resolve().parents[1]

LINEAR = ["wave.amplitude=0.001", "pto.restoring_law='linear'", "pto.inertia=0.05",
          "simulation.duration=80", "simulation.average_from=40", "simulation.ramp=10",
          "wave.omega=4.76", "pto.restoring_coefficient=0.5"]
BOUNDS = {"pto.damping": (1e-3, 10.0), "flywheel.spin_rpm": (2000.0, 40000.0)}


def machine() -> str:
    model = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return f"{model}, {os.cpu_count()} cores, {platform.system()}, load average {load:.1f}"


def _child(code: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT), GYROWAVE_CACHE_DIR="off")
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=env,
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


GRADIENT_CHILD = """
import json, resource, time, numpy as np, jax, jax.numpy as jnp
from concurrent.futures import ThreadPoolExecutor
jax.config.update("jax_enable_x64", True)
from gyrowave.batch import broadcast_params, solve_batch
from gyrowave.config import load_config
from gyrowave.hydro.table import default_table
from gyrowave.model import system_params
from gyrowave.solve import SolverSettings
from gyrowave.tuner import Problem, evaluate, parse_tune
MODE = "{mode}"
cfg = load_config(); table = default_table(); s = SolverSettings.from_config(cfg)
n = 1024
rng = np.random.default_rng(0)
v = dict(omega=rng.uniform(0.88, 5.7, n), pto_damping=10 ** rng.uniform(-1, 1, n),
         spin_rpm=rng.uniform(5000, 40000, n))
sps = broadcast_params(system_params(cfg), v)
out = {{}}
tuned = parse_tune({{"pto.damping": (0.1, 10.0), "flywheel.spin_rpm": (5000.0, 40000.0)}}, cfg)
p = Problem(tuned=tuned, settings=s, objective="mean_power", limits=(), smoothing=0.02)
u = jnp.asarray(np.stack([t.to_internal(v[t.field]) for t in tuned], 1))
args = (jax.tree.map(jnp.asarray, sps), table, jnp.ones(n), None, None)
pool = ThreadPoolExecutor(2)
def split(size):
    return [jax.tree.map(lambda a: np.asarray(a)[i:i + size], sps) for i in range(0, n, size)]
halves, chunks = split(n // 2), split(64)
def forward_one_call():  # a sweep's chunk of 1 024 cells: one call
    solve_batch(sps, table, s)
def forward_two_threads():  # the same lanes as two calls on two threads
    list(pool.map(lambda h: solve_batch(h, table, s), halves))
def forward_chunks_64():  # as the tuner splits its lanes: 64 per call, on two threads
    list(pool.map(lambda h: solve_batch(h, table, s), chunks))
def gradient():  # the tuner's own evaluation: value and forward-mode gradient
    jax.block_until_ready(evaluate(p, u, args))
todo = dict(forward_one_call=forward_one_call, forward_two_threads=forward_two_threads,
            forward_chunks_64=forward_chunks_64, gradient=gradient)
if MODE != "all":
    todo = {{k: f for k, f in todo.items() if k.startswith(MODE)}}
for f in todo.values():
    f()  # compile
# alternate, best of three each: the machine may be shared, and its load drifts
times = {{k: [] for k in todo}}
for _ in range(3):
    for k, f in todo.items():
        t = time.perf_counter(); f(); times[k].append(time.perf_counter() - t)
for k, ts in times.items():
    out[k + "_s"] = min(ts)
    out[k + "_all_s"] = ts
out["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(out))
"""

SCHEDULE_CHILD = """
import json, time, numpy as np
t0 = time.perf_counter()
from gyrowave.tuner import tune
kw = dict(tune={{"pto.damping": (0.1, 10.0), "flywheel.spin_rpm": (5000.0, 40000.0)}},
          source="{cube}", per="wave.omega")
r = tune(None, **kw)
cold = time.perf_counter() - t0
t1 = time.perf_counter(); r2 = tune(None, **kw); warm = time.perf_counter() - t1
print(json.dumps(dict(cold_s=cold, warm_s=warm, n=len(r.mean_power),
                      beats=bool(np.all(r.mean_power >= r.cube_best)),
                      min_ratio=float(np.min(r.mean_power / r.cube_best)),
                      max_ratio=float(np.max(r.mean_power / r.cube_best)),
                      stops={{s: r.stop_reason.count(s) for s in set(r.stop_reason)}},
                      evaluations=r.evaluations, iterations=int(np.max(r.iterations)))))
"""


def gradient_cost() -> dict:
    every = _child(GRADIENT_CHILD.format(mode="all"))
    grad_only = _child(GRADIENT_CHILD.format(mode="gradient"))
    fwd_only = _child(GRADIENT_CHILD.format(mode="forward_one_call"))
    forwards = {k: v for k, v in every.items()
                if k.startswith("forward") and k.endswith("_s") and not k.endswith("_all_s")}
    fastest = min(forwards, key=forwards.get)
    return dict(lanes=1024, **{k: v for k, v in every.items() if k != "peak_rss_mib"},
                fastest_forward=fastest[:-2],
                ratio=every["gradient_s"] / forwards[fastest],
                ratio_to_one_call=every["gradient_s"] / every["forward_one_call_s"],
                peak_rss_gradient_mib=grad_only["peak_rss_mib"],
                peak_rss_forward_mib=fwd_only["peak_rss_mib"])


def reach_optimum() -> dict:
    import numpy as np
    from scipy.optimize import minimize

    from gyrowave.batch import broadcast_params, solve_batch
    from gyrowave.config import load_config
    from gyrowave.hydro.table import default_table
    from gyrowave.model import system_params
    from gyrowave.solve import SolverSettings
    from gyrowave.study.run import simulate
    from gyrowave.tuner import tune

    cfg = load_config(overrides=LINEAR)
    start = cfg.replace(**{"pto.damping": 0.2, "flywheel.spin_rpm": 26000.0})
    table = default_table()
    # the tuner, cold (compiles) and warm
    t = time.perf_counter()
    r = tune(start, tune=BOUNDS, settings={"iterations": 60})
    tuner_cold = time.perf_counter() - t
    t = time.perf_counter()
    r = tune(start, tune=BOUNDS, settings={"iterations": 60})
    tuner_warm = time.perf_counter() - t
    opt = float(r.mean_power)
    hist = r.history["objective"][:, 0, 0]
    first = int(np.flatnonzero(hist >= 0.99 * opt)[0])
    tuner_evals = first + 1  # one value + gradient solve per iteration, counting the start

    # grid search: n x n cells, n doubled until the best cell is within 1 %
    settings = SolverSettings.from_config(cfg)
    base = system_params(cfg)
    grid = []
    t_total = 0.0
    n = 4
    while True:
        b = np.geomspace(*BOUNDS["pto.damping"], n)
        sp = np.linspace(*BOUNDS["flywheel.spin_rpm"], n)
        bb, ss = np.meshgrid(b, sp, indexing="ij")
        lanes = broadcast_params(base, {"pto_damping": bb.ravel(), "spin_rpm": ss.ravel()})
        solve_batch(lanes, table, settings)  # compile for this shape
        t = time.perf_counter()
        out = solve_batch(lanes, table, settings)
        dt = time.perf_counter() - t
        t_total += dt
        best = float(np.nanmax(out["mean_power"]))
        grid.append(dict(n=n, cells=n * n, best=best, wall_s=dt))
        if best >= 0.99 * opt or n >= 512:
            break
        n *= 2

    # SciPy Nelder-Mead on gyrowave.simulate, log damping and spin, from the same start
    calls = []
    t0 = time.perf_counter()

    def f(z):
        c = start.replace(**{"pto.damping": float(10 ** z[0]),
                             "flywheel.spin_rpm": float(z[1] * 1e4)})
        p = simulate(c, table=table).summary["mean_power"]
        calls.append((time.perf_counter() - t0, p))
        return -p

    simulate(start, table=table)  # compile first, like the others
    t0 = time.perf_counter()
    res = minimize(f, [np.log10(0.2), 2.6], method="Nelder-Mead",
                   bounds=[(-3, 1), (0.2, 4.0)], options=dict(xatol=1e-4, fatol=1e-9))
    nm_first = next(i for i, (_, p) in enumerate(calls) if p >= 0.99 * opt)
    return dict(
        optimum_w=opt, tuner_iterations_to_1pc=tuner_evals,
        tuner_stop=r.stop_reason[0], tuner_cold_s=tuner_cold, tuner_warm_s=tuner_warm,
        tuner_iterations_total=int(r.iterations[0]),
        grid=grid, grid_cells=grid[-1]["cells"], grid_wall_s=grid[-1]["wall_s"],
        grid_wall_total_s=t_total,
        nm_solves_to_1pc=nm_first + 1, nm_wall_to_1pc_s=calls[nm_first][0],
        nm_solves_total=len(calls), nm_wall_total_s=calls[-1][0], nm_best=float(-res.fun))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cube", default="/tmp/paper.h5",
                    help="the paper cube (gyrowave sweep benchmarks/paper_grid.toml)")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "tune_results.json"))
    ap.add_argument("--skip", nargs="*", default=[], choices=("gradient", "optimum",
                                                              "schedule"))
    a = ap.parse_args()
    res: dict = dict(machine=machine())
    if "gradient" not in a.skip:
        res["gradient"] = gradient_cost()
        print("gradient", json.dumps(res["gradient"]), flush=True)
    if "optimum" not in a.skip:
        res["optimum"] = reach_optimum()
        print("optimum", json.dumps(res["optimum"]), flush=True)
    if "schedule" not in a.skip:
        res["schedule"] = _child(SCHEDULE_CHILD.format(cube=a.cube))
        print("schedule", json.dumps(res["schedule"]), flush=True)
    res["machine_after"] = machine()
    Path(a.out).write_text(json.dumps(res, indent=1))
    print(f"-> {a.out}")


if __name__ == "__main__":
    main()
