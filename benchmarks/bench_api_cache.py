"""A restarted Python process's first ``gyrowave.simulate`` with and without the persistent
compilation cache (benchmarks/README.md, "Notebook latency").

    python benchmarks/bench_api_cache.py [--out api_cache_results.json]

Four fresh processes, each ``import gyrowave`` then one ``gyrowave.simulate()`` (the
defaults, 200 s): two with ``GYROWAVE_CACHE_DIR=off`` (what the API did before it used
the cache: every process compiles), then two with a new, empty cache directory in /tmp (the
first fills it, the second is the restarted kernel that finds it). Each reports the import
time and the first call's time [s], measured inside the process (time.perf_counter), and
the process's CPU time (user + system, the whole process) [s], steadier on a loaded machine.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from bench_demo import machine  # noqa: E402

CODE = """import time
t0 = time.perf_counter()
import gyrowave
t1 = time.perf_counter()
r = gyrowave.simulate()
t2 = time.perf_counter()
assert r.ok
print(f"{t1 - t0:.3f} {t2 - t1:.3f}")
"""


def one(cache: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "EQX_ON_ERROR"}
    env.update(GYROWAVE_CACHE_DIR=cache, PYTHONPATH=str(ROOT))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run([sys.executable, "-c", CODE], env=env, capture_output=True,
                         text=True, check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    imp, first = map(float, out.stdout.split())
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return dict(import_s=imp, first_simulate_s=first, total_s=round(imp + first, 3),
                process_cpu_s=round(cpu, 2))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "api_cache_results.json"))
    args = ap.parse_args()
    res = {"machine_before": machine()}
    res["off"] = [one("off"), one("off")]
    with tempfile.TemporaryDirectory(prefix="gyrowave-cache-", dir="/tmp") as d:
        res["cache"] = [one(d), one(d)]
        res["cache_files"] = sum(1 for _ in Path(d).rglob("*") if _.is_file())
    res["machine_after"] = machine()
    Path(args.out).write_text(json.dumps(res, indent=2) + "\n")
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
