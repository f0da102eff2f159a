"""Benchmark of compilation (benchmarks/README.md, "Compilation out of the way").

    python benchmarks/bench_compile.py [--baseline 86821dd] [--repeats 2]
                                       [--out compile_results.json]

Runs this checkout and the revision ``--baseline`` (a git worktree of it) side by side,
alternating, each in fresh processes (``PYTHONPATH`` = the sources):

1. The paper grid (benchmarks/paper_grid.toml, 8 000 cells of 200 s) through the command
   line, cold (an empty cache directory) and warm (the cache the cold run filled). Each
   run's wall and CPU time (the child's, ``os.wait4``) and its compilation seconds from
   JAX's compile log (``JAX_LOG_COMPILES``: tracing, lowering to StableHLO, XLA's
   compilation or the persistent cache's read, summed over every program), and their share
   of the wall time.
2. A notebook's latencies: a cache filled by one process (``gyrowave.simulate()`` and a
   12-cell ``gyrowave.sweep``), then fresh processes that each time ``import gyrowave`` +
   the first default ``gyrowave.simulate()`` (from the process's first line), then a sweep
   of a size no earlier process ran (20, 28, 36, ... cells: new lane counts for the
   baseline, which pads to multiples of 8), then the same sweep again (the floor: no
   compilation).

Each figure is the best of ``--repeats`` runs; the load average is recorded with each.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from bench_demo import machine  # noqa: E402

LOG = re.compile(r"Finished (tracing|jaxpr to MLIR module conversion|XLA compilation) "
                 r"(?:of )?(\S+).* in ([0-9.e-]+) sec")
NOTEBOOK = """
import time
t0 = time.perf_counter()
import gyrowave
ti = time.perf_counter()
r = gyrowave.simulate()
t1 = time.perf_counter()
c1 = time.process_time()
axes = {"wave.omega": {"start": 2.0, "stop": 5.5, "num": N}}
ds = gyrowave.sweep(None, axes=axes, progress=False)
t2 = time.perf_counter()
c2 = time.process_time()
ds = gyrowave.sweep(None, axes=axes, progress=False)  # the same again: no compilation
t3 = time.perf_counter()
import json
print("RESULT", json.dumps({"import_s": ti - t0, "simulate_s": t1 - t0, "simulate_cpu_s": c1,
                            "sweep_s": t2 - t1, "sweep_cpu_s": c2 - c1,
                            "same_sweep_again_s": t3 - t2,
                            "same_sweep_again_cpu_s": time.process_time() - c2,
                            "mean_power": repr(r.summary["mean_power"])}))
"""


def _child(args: list[str], src: Path, cache: Path, cwd: Path) -> tuple[float, float, str, str]:
    """(wall, CPU, stdout, stderr) of ``python args`` with the sources of ``src``."""
    env = dict(os.environ, PYTHONPATH=str(src), GYROWAVE_CACHE_DIR=str(cache),
               JAX_LOG_COMPILES="1")
    env.pop("EQX_ON_ERROR", None)
    with open(cwd / "stdout.txt", "w+") as so, open(cwd / "stderr.txt", "w+") as se:
        t0 = time.perf_counter()
        proc = subprocess.Popen([sys.executable, *args], env=env, stdout=so, stderr=se,
                                cwd=src)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        so.seek(0)
        se.seek(0)
        out, err = so.read(), se.read()
    if os.waitstatus_to_exitcode(status) != 0:
        raise RuntimeError(f"{args} of {src} failed:\n{err[-3000:]}")
    return wall, usage.ru_utime + usage.ru_stime, out, err


def compile_seconds(log: str) -> dict:
    """Tracing, lowering and XLA seconds of a compile log, summed."""
    sums = {"tracing": 0.0, "jaxpr to MLIR module conversion": 0.0, "XLA compilation": 0.0}
    for what, _name, secs in LOG.findall(log):
        sums[what] += float(secs)
    return {"tracing_s": round(sums["tracing"], 3),
            "lowering_s": round(sums["jaxpr to MLIR module conversion"], 3),
            "xla_s": round(sums["XLA compilation"], 3),
            "compile_s": round(sum(sums.values()), 3),
            "xla_compilations": len(re.findall(r"Finished XLA compilation", log)),
            "persistent_cache_hits": len(re.findall(r"Persistent compilation cache hit", log))}


def paper_grid(src: Path, cache: Path, work: Path) -> dict:
    out = work / "grid.h5"
    out.unlink(missing_ok=True)
    wall, cpu, _, err = _child(["-m", "gyrowave.cli", "sweep",
                                str(ROOT / "benchmarks" / "paper_grid.toml"), "--out",
                                str(out), "--quiet"], src, cache, work)
    c = compile_seconds(err)
    return {"wall_s": round(wall, 2), "cpu_s": round(cpu, 2), **c,
            "compile_share": round(c["compile_s"] / wall, 3),
            "load_average": round(os.getloadavg()[0], 1)}


def notebook(src: Path, cache: Path, work: Path, n: int) -> dict:
    wall, cpu, out, err = _child(["-c", NOTEBOOK.replace("N}", f"{n}}}")], src, cache, work)
    line = next(ln for ln in out.splitlines() if ln.startswith("RESULT"))
    r = json.loads(line.split(" ", 1)[1])
    return {**{k: (round(v, 3) if isinstance(v, float) else v) for k, v in r.items()},
            "process_wall_s": round(wall, 2), "process_cpu_s": round(cpu, 2),
            "compile": compile_seconds(err), "load_average": round(os.getloadavg()[0], 1)}


def best(runs: list[dict], key: str) -> dict:
    return min(runs, key=lambda r: r[key])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--baseline", default="86821dd", help="git revision to compare with")
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "compile_results.json"))
    p.add_argument("--skip-grid", action="store_true",
                   help="the notebook part only (the grid's results kept from --out)")
    args = p.parse_args()
    work = Path(tempfile.mkdtemp(prefix="gyrowave-bench-compile-"))
    rev = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", args.baseline],
                         capture_output=True, text=True, check=True).stdout.strip()
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach",
                    str(work / "baseline"), rev], capture_output=True, check=True)
    sources = {"baseline": work / "baseline", "this": ROOT}
    for name in sources:
        (work / name).mkdir(exist_ok=True)
    earlier = json.loads(Path(args.out).read_text()) if args.skip_grid else {}
    results: dict = {name: {"grid_cold": [], "grid_warm": [], "notebook": []}
                     for name in sources}
    try:
        for name in sources if earlier else ():
            for phase in ("grid_cold", "grid_warm"):
                results[name][phase] = earlier["results"][name][phase]
        for _ in range(0 if args.skip_grid else args.repeats):
            for name, src in sources.items():
                cache = work / f"grid-cache-{name}"
                shutil.rmtree(cache, ignore_errors=True)
                results[name]["grid_cold"].append(paper_grid(src, cache, work / name))
                print(name, "grid cold", results[name]["grid_cold"][-1], flush=True)
            for name, src in sources.items():
                results[name]["grid_warm"].append(
                    paper_grid(src, work / f"grid-cache-{name}", work / name))
                print(name, "grid warm", results[name]["grid_warm"][-1], flush=True)
        for name, src in sources.items():  # the notebook's earlier session fills its cache
            notebook(src, work / f"nb-cache-{name}", work / name, 12)
        for i in range(args.repeats + 1):
            for name, src in sources.items():
                results[name]["notebook"].append(
                    notebook(src, work / f"nb-cache-{name}", work / name, 20 + 8 * i))
                print(name, "notebook", results[name]["notebook"][-1], flush=True)
        head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True).stdout.strip()
        summary = {}
        for name in sources:
            r = results[name]
            s = {}
            if r["grid_cold"]:
                cold, warm = best(r["grid_cold"], "wall_s"), best(r["grid_warm"], "wall_s")
                s.update(grid_cold_wall_s=cold["wall_s"], grid_cold_compile_s=cold["compile_s"],
                         grid_cold_compile_share=cold["compile_share"],
                         grid_warm_wall_s=warm["wall_s"], grid_warm_compile_s=warm["compile_s"],
                         grid_warm_compile_share=warm["compile_share"])
            nb_sim = best(r["notebook"], "simulate_s")
            nb_sw = best(r["notebook"], "sweep_s")
            nb_again = best(r["notebook"], "same_sweep_again_s")
            s.update(import_s=best(r["notebook"], "import_s")["import_s"],
                     first_simulate_s=nb_sim["simulate_s"],
                     first_simulate_cpu_s=nb_sim["simulate_cpu_s"],
                     new_sweep_size_s=nb_sw["sweep_s"], new_sweep_size_cpu_s=nb_sw["sweep_cpu_s"],
                     same_sweep_again_s=nb_again["same_sweep_again_s"],
                     same_sweep_again_cpu_s=nb_again["same_sweep_again_cpu_s"])
            summary[name] = s
        powers = {name: {x["mean_power"] for x in results[name]["notebook"]} for name in sources}
        grid_from = earlier.get("grid_from", earlier.get("this")) if earlier else head
        report = {"machine": machine(),
                  "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                  "python": platform.python_version(), "this": head, "baseline": rev,
                  "grid_from": grid_from,
                  "load_average_end": round(os.getloadavg()[0], 1), "summary": summary,
                  "simulate_mean_power_same": powers["this"] == powers["baseline"]
                  and len(powers["this"]) == 1, "results": results}
        Path(args.out).write_text(json.dumps(report, indent=2) + "\n")
        print(json.dumps({k: v for k, v in report.items() if k != "results"}, indent=2))
    finally:
        subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                        str(work / "baseline")], capture_output=True)
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
