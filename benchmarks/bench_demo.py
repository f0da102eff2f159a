"""Benchmark of ``gyrowave demo`` (benchmarks/README.md, "Demo").

    python benchmarks/bench_demo.py [--baseline REV] [--out demo_results.json]

Runs ``gyrowave demo`` of this checkout, and of the revision ``--baseline`` (a git
worktree of it), each twice in a fresh process: cold (an empty JAX compilation cache) and
warm (the cache the cold run filled). For each: wall and CPU time, peak RSS, and the XLA
compilations (``JAX_LOG_COMPILES``: count and seconds of those over 0.5 s, the solver's
programs). The runs alternate (baseline cold, this cold, baseline warm, this warm) so that a
drift of the machine's speed falls on both.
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
BIG = 0.5  # [s] compilations above this are the solver's programs


def machine() -> str:
    model = "unknown CPU"
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            model = line.split(":", 1)[1].strip()
            break
    return (f"{model}, {os.cpu_count()} cores, {platform.system()}, load average "
            f"{os.getloadavg()[0]:.1f}")


def run_demo(src: Path, cache: Path, out: Path) -> dict:
    """One ``gyrowave demo`` of the sources in ``src`` (on PYTHONPATH) in a fresh process."""
    shutil.rmtree(out, ignore_errors=True)
    env = dict(os.environ, PYTHONPATH=str(src), GYROWAVE_CACHE_DIR=str(cache),
               JAX_LOG_COMPILES="1")
    code = "import sys; from gyrowave.cli import main; sys.exit(main(sys.argv[1:]))"
    with open(out.parent / "stdout.txt", "w+") as so, open(out.parent / "stderr.txt", "w+") as se:
        t0 = time.perf_counter()
        proc = subprocess.Popen([sys.executable, "-c", code, "demo", "--quiet", "--out",
                                 str(out)], env=env, stdout=so, stderr=se, cwd=src)
        _, status, usage = os.wait4(proc.pid, 0)  # this child's own CPU time and peak RSS
        proc.returncode = os.waitstatus_to_exitcode(status)
        wall = time.perf_counter() - t0
        so.seek(0)
        se.seek(0)
        stdout, stderr = so.read(), se.read()
    if proc.returncode != 0:
        raise RuntimeError(f"demo of {src} failed ({status}):\n{stderr[-3000:]}")
    compiles = [float(s) for s in re.findall(r"Finished XLA compilation of .* in ([0-9.e-]+) sec",
                                             stderr)]
    big = [s for s in compiles if s > BIG]
    return {"wall_s": round(wall, 2),
            "cpu_s": round(usage.ru_utime + usage.ru_stime, 2),
            "peak_rss_mib": round(usage.ru_maxrss / 1024, 1),
            "compilations": len(compiles), "solver_compilations": len(big),
            "solver_compile_s": round(sum(big), 2),
            "headline": [ln for ln in stdout.splitlines() if ln.startswith("headline")]}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--baseline", default=None, help="git revision to compare with")
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "demo_results.json"))
    args = p.parse_args()
    work = Path(tempfile.mkdtemp(prefix="gyrowave-bench-demo-"))
    sources = {"this": ROOT}
    rev = None
    try:
        if args.baseline:
            rev = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short",
                                  args.baseline], capture_output=True, text=True,
                                 check=True).stdout.strip()
            subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach",
                            str(work / "baseline"), rev], capture_output=True, check=True)
            sources = {"baseline": work / "baseline", "this": ROOT}
        results: dict = {name: {} for name in sources}
        for phase in ("cold", "warm"):
            for name, src in sources.items():
                results[name][phase] = run_demo(src, work / f"cache-{name}", work / f"out-{name}")
                print(name, phase, results[name][phase], flush=True)
        head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True).stdout.strip()
        report = {"machine": machine(), "date": time.strftime("%Y-%m-%d"),
                  "python": platform.python_version(), "this": head, "baseline": rev,
                  "results": results}
        if rev:
            report["ratio_baseline_to_this"] = {
                ph: round(results["baseline"][ph]["wall_s"] / results["this"][ph]["wall_s"], 2)
                for ph in ("cold", "warm")}
        Path(args.out).write_text(json.dumps(report, indent=2) + "\n")
        print(json.dumps(report, indent=2))
    finally:
        if rev:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                            str(work / "baseline")], capture_output=True)
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
