#!/usr/bin/env python
"""Per-step cost, cold compile time and results of gyrowave under several JAX versions.

JAX's CPU runtime (the thunk runtime, default since jaxlib 0.4.32) has run loop-heavy code
2-20x slower than 0.4.31 in reported cases (jax-ml/jax#26021, #26145, #25190, #36799); the
opt-out flag ``--xla_cpu_use_thunk_runtime=false`` is honoured up to 0.6.2 and gone from
0.7 (jax-ml/jax#40150). This script measures what that means for gyrowave (issue 20, "A
pinned, watched JAX"), each version in its own virtual environment, one subprocess per run:

1. the per-step cost: :func:`gyrowave.solvers.batch.solve_batch` (the default exprk4) on
   ``--lanes`` cells of the paper grid (evenly strided, as benchmarks/bench_numba.py's
   gyrowave side), compiled first, then timed warm in one call, best of ``--repeats``; in
   ns of process CPU time (every thread: core time) per trajectory-step, wall time beside it;
2. the cold compile time of that program: :func:`gyrowave.solvers.batch.precompile`
   (tracing, lowering, XLA) in a fresh process with ``GYROWAVE_CACHE_DIR=off`` and JAX's
   persistent cache off; wall and CPU time;
3. the results: every lane's mean power against the first venv's (the reference, the
   package's default JAX), the worst relative difference over the lanes and that of the
   batch mean; the bytes' SHA-256 per version;
4. with ``--tests``, the named test files under each version (``pytest -n 0``): which
   versions work.

The versions' runs are interleaved (``--rounds`` rounds over all venvs, best per venv) on a
shared machine; the load average is printed and stored with each run. Versions before 0.8.0
lack ``jax.enable_x64`` (the package's float64 context): the child then borrows
``jax.experimental.enable_x64`` for the timing only and says so (``shim_enable_x64``);
whether the package itself works there is what ``--tests`` answers.

Usage (venvs made as in benchmarks/README.md, "JAX versions")::

    python benchmarks/bench_jax_versions.py (--venvs-dir DIR | --venv VENV ...)
        [--lanes 1024] [--repeats 3] [--rounds 2] [--no-thunk]
        [--tests tests/test_expint.py tests/test_api.py]
        [--json benchmarks/jax_versions_results.json]
"""

from __future__ import annotations

import argparse
import glob
import hashlib
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
THUNK_OFF = "--xla_cpu_use_thunk_runtime=false"


def paper_cells(n: int):
    """n cells of the paper grid (benchmarks/paper_grid.toml: 50 omega x 20 damping x 8
    spin), evenly strided over its 8 000 cells: bench_numba.paper_cells (not imported:
    that module needs numba, which these venvs lack)."""
    import numpy as np
    om = np.linspace(0.88, 5.7, 50)
    bg = np.logspace(-1.0, 1.0, 20)
    rpm = np.linspace(5000.0, 40000.0, 8)
    grid = np.stack(np.meshgrid(om, bg, rpm, indexing="ij"), -1).reshape(-1, 3)
    pick = (np.arange(n) * len(grid)) // n
    return {"omega": grid[pick, 0], "pto_damping": grid[pick, 1], "spin_rpm": grid[pick, 2]}


def child(lanes: int, repeats: int) -> dict:
    """One run in this interpreter: compile cold, time warm; returns the figures."""
    t0, c0 = time.perf_counter(), time.process_time()
    import jax
    import numpy as np
    shim = not hasattr(jax, "enable_x64")
    if shim:  # old JAX: the context manager lived in jax.experimental only
        from jax.experimental import enable_x64
        jax.enable_x64 = enable_x64
    jax.config.update("jax_enable_compilation_cache", False)
    from gyrowave.config import load_config
    from gyrowave.edge import system_params
    from gyrowave.hydro.table import load_table
    from gyrowave.solvers import batch
    from gyrowave.solvers.solve import SolverSettings
    import_s = (time.perf_counter() - t0, time.process_time() - c0)

    cfg = load_config(None)
    base, table = system_params(cfg), load_table(cfg)
    settings = SolverSettings.from_config(cfg)
    sps = batch.broadcast_params(base, paper_cells(lanes))
    steps = (settings.n_out - 1) * settings.substeps  # per lane, as bench_numba counts
    t0, c0 = time.perf_counter(), time.process_time()
    batch.precompile(sps, table, settings)
    compile_s = (time.perf_counter() - t0, time.process_time() - c0)
    t0, c0 = time.perf_counter(), time.process_time()
    out = batch.solve_batch(sps, table, settings)  # the first call: compiled, dispatched
    first = (time.perf_counter() - t0, time.process_time() - c0)
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        batch.solve_batch(sps, table, settings)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    mp = np.asarray(out["mean_power"], np.float64)
    import jaxlib
    return dict(jax=jax.__version__, jaxlib=getattr(jaxlib, "__version__", "?"),
                numpy=np.__version__, shim_enable_x64=shim,
                xla_flags=os.environ.get("XLA_FLAGS", ""), lanes=lanes,
                steps_per_lane=steps, import_wall_s=import_s[0], import_cpu_s=import_s[1],
                compile_wall_s=compile_s[0], compile_cpu_s=compile_s[1],
                first_call_wall_s=first[0], first_call_cpu_s=first[1],
                wall_s=wall, cpu_s=cpu,
                ns_per_step_cpu=min(cpu) / (lanes * steps) * 1e9,
                ns_per_step_wall=min(wall) / (lanes * steps) * 1e9,
                mean_power=mp.tolist(), mean_power_sha256=hashlib.sha256(mp.tobytes()).hexdigest(),
                load=os.getloadavg())


def venv_python(venv: str) -> str:
    return str(Path(venv) / "bin" / "python")


def version_of(venv: str) -> str:
    return subprocess.run([venv_python(venv), "-c", "import jax; print(jax.__version__)"],
                          capture_output=True, text=True).stdout.strip() or "?"


def thunk_flag_applies(version: str) -> bool:
    """The thunk runtime (0.4.32 on) with its opt-out still honoured (to 0.6.2)."""
    try:
        v = tuple(int(x) for x in version.split(".")[:3])
    except ValueError:
        return False
    return (0, 4, 32) <= v <= (0, 6, 2)


def env_for(extra_xla: str = "") -> dict:
    env = dict(os.environ, GYROWAVE_CACHE_DIR="off", JAX_ENABLE_COMPILATION_CACHE="false",
               PYTHONPATH=str(ROOT))
    env.pop("XLA_FLAGS", None)
    if extra_xla:
        env["XLA_FLAGS"] = extra_xla
    return env


def run_child(venv: str, lanes: int, repeats: int, xla: str) -> dict:
    cmd = [venv_python(venv), str(Path(__file__).resolve()), "--child", "--lanes", str(lanes),
           "--repeats", str(repeats)]
    p = subprocess.run(cmd, capture_output=True, text=True, env=env_for(xla), cwd=ROOT)
    if p.returncode:
        return dict(error=(p.stderr or p.stdout)[-2000:])
    return json.loads(p.stdout.strip().splitlines()[-1])


def run_tests(venv: str, files: list[str]) -> dict:
    # -x: a version that fails stops at its first failure (the versions before 0.8.0 at once)
    cmd = [venv_python(venv), "-m", "pytest", *files, "-q", "-x", "-n", "0",
           "-p", "no:cacheprovider"]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, env=env_for(), cwd=ROOT)
    tail = p.stdout.strip().splitlines()[-1] if p.stdout.strip() else p.stderr[-300:]
    counts = {k: int(n) for n, k in re.findall(r"(\d+) (passed|failed|error|errors|skipped)",
                                               tail)}
    first_failure = re.findall(r"^(?:FAILED|ERROR) (.*)$", p.stdout, re.M)[:5]
    return dict(files=files, returncode=p.returncode, summary=tail, counts=counts,
                first_failures=first_failure, wall_s=time.perf_counter() - t0)


def summarise(runs: dict, ref_key: str) -> dict:
    import numpy as np
    out = {}
    ref = np.asarray(runs[ref_key][0]["mean_power"]) if "error" not in runs[ref_key][0] else None
    for key, rs in runs.items():
        ok = [r for r in rs if "error" not in r]
        if not ok:
            out[key] = dict(error=rs[0]["error"])
            continue
        best = min(ok, key=lambda r: r["ns_per_step_cpu"])
        row = {k: best[k] for k in ("jax", "jaxlib", "numpy", "shim_enable_x64", "xla_flags",
                                    "mean_power_sha256")}
        row.update(ns_per_step_cpu=best["ns_per_step_cpu"],
                   ns_per_step_wall=min(r["ns_per_step_wall"] for r in ok),
                   ns_per_step_cpu_all=[r["ns_per_step_cpu"] for r in ok],
                   compile_wall_s=min(r["compile_wall_s"] for r in ok),
                   compile_cpu_s=min(r["compile_cpu_s"] for r in ok),
                   compile_wall_all=[r["compile_wall_s"] for r in ok],
                   import_wall_s=min(r["import_wall_s"] for r in ok),
                   loads=[r["load"] for r in ok])
        mp = np.asarray(best["mean_power"])
        if ref is not None:
            fin = np.isfinite(ref) & np.isfinite(mp)
            rel = np.abs(mp[fin] - ref[fin]) / np.abs(ref[fin])
            row.update(lanes_compared=int(fin.sum()),
                       finite_mismatch=int((np.isfinite(ref) != np.isfinite(mp)).sum()),
                       worst_lane_rel_diff=float(rel.max()) if rel.size else None,
                       batch_mean_rel_diff=float(abs(mp[fin].mean() - ref[fin].mean())
                                                 / abs(ref[fin].mean())),
                       bit_identical=bool(np.array_equal(mp, ref, equal_nan=True)))
        out[key] = row
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--venv", action="append", help="a virtual environment (repeatable); "
                    "the first is the reference of the results")
    ap.add_argument("--venvs-dir", help="every DIR/jax-<version> venv, newest first (the "
                    "newest is the reference)")
    ap.add_argument("--lanes", type=int, default=1024)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--rounds", type=int, default=2, help="0: no timing (with --tests)")
    ap.add_argument("--no-thunk", action="store_true",
                    help=f"also run versions 0.4.32-0.6.2 with XLA_FLAGS={THUNK_OFF}")
    ap.add_argument("--tests", nargs="*", default=[], help="test files to run per version")
    ap.add_argument("--json", default=str(ROOT / "benchmarks" / "jax_versions_results.json"))
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(child(args.lanes, args.repeats)))
        return 0

    def key(v):
        return tuple(int(x) if x.isdigit() else 0 for x in Path(v).name.split("-")[-1].split("."))
    venvs = args.venv or sorted(glob.glob(str(Path(args.venvs_dir or ".") / "jax-*")), key=key,
                                reverse=True)
    if not venvs:
        ap.error("no venvs: give --venv or a --venvs-dir holding jax-<version> venvs")
    versions = {v: version_of(v) for v in venvs}
    specs = [(f"jax {versions[v]}", v, "") for v in venvs]
    if args.no_thunk:
        specs += [(f"jax {versions[v]}, thunk runtime off", v, THUNK_OFF) for v in venvs
                  if thunk_flag_applies(versions[v])]
    print(f"{len(specs)} runs x {args.rounds} rounds, {args.lanes} lanes; "
          f"load {os.getloadavg()}", flush=True)
    runs: dict[str, list] = {}
    for rnd in range(args.rounds):  # interleaved: every version once a round
        for name, venv, xla in specs:
            r = run_child(venv, args.lanes, args.repeats, xla)
            runs.setdefault(name, []).append(r)
            if "error" in r:
                print(f"round {rnd} {name:34s} FAILED: {r['error'].splitlines()[-1]}", flush=True)
            else:
                print(f"round {rnd} {name:34s} {r['ns_per_step_cpu']:7.1f} ns/step cpu "
                      f"({r['ns_per_step_wall']:7.1f} wall)  compile {r['compile_wall_s']:5.2f} s"
                      f" wall {r['compile_cpu_s']:5.2f} s cpu  load {r['load'][0]:.2f}",
                      flush=True)
    table = summarise(runs, specs[0][0]) if runs else {}  # --rounds 0: the tests only
    tests = {}
    for name, venv, _ in specs:
        if args.tests and not name.endswith("off"):
            tests[name] = run_tests(venv, args.tests)
            print(f"tests {name:34s} {tests[name]['summary']}", flush=True)
    for name, row in table.items():
        if "error" in row:
            print(f"{name:34s} FAILED")
            continue
        print(f"{name:34s} {row['ns_per_step_cpu']:7.1f} ns/step  compile "
              f"{row['compile_wall_s']:5.2f} s  worst lane {row.get('worst_lane_rel_diff')}")
    uname = os.uname()
    cpu = next((ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text()
                .splitlines() if ln.startswith("model name")), "?")
    result = dict(lanes=args.lanes, repeats=args.repeats, rounds=args.rounds,
                  cells="paper grid, evenly strided", reference=specs[0][0],
                  rows=table, tests=tests, runs={k: [{kk: vv for kk, vv in r.items()
                                                     if kk != "mean_power"} for r in rs]
                                                for k, rs in runs.items()},
                  machine=dict(cpu=cpu, cores=os.cpu_count(), kernel=uname.release,
                               python=sys.version.split()[0]),
                  load_after=os.getloadavg(),
                  date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()))
    Path(args.json).write_text(json.dumps(result, indent=1) + "\n")
    print(f"written {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
