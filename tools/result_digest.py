"""Digest of the results gyrowave writes on a fixed set of cases (a refactor's check).

Runs each case through the command line into a temporary folder and prints one line per file
and dataset (or attribute): its SHA-256 over the exact bytes, so that two trees can be
compared bit for bit::

    python tools/result_digest.py > before.txt      # on the old tree
    python tools/result_digest.py > after.txt       # on the new tree
    diff before.txt after.txt                       # empty: bit-identical

Attributes that describe when or where a file was written (``created``, the version, wall
times, paths) are left out; everything computed is in. The cases: a run on the defaults
(exprk4), the literal and the roll readings, a diffrax run, a small sweep cube, a cube-seeded
tune with ``--per`` and a limit, a point tune, a mission budget.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import h5py
import numpy as np

# what says when, where or by which build a file was made, not what was computed
VOLATILE = ("created", "gyrowave_version", "wall", "elapsed", "host", "path", "seconds",
            "git", "python", "jax_version", "platform", "started", "finished", "source_file",
            "cpu", "compile", "time_",
            # HDF5 object references (addresses); the scales they name are digested instead
            "dimension_list", "reference_list")

SWEEP = """
[wave]
amplitude = 0.15
[simulation]
duration = 60.0
average_from = 30.0
[sweep.axes]
"wave.omega" = [2.0, 4.19]
"pto.damping" = [0.3, 3.0]
"flywheel.spin_rpm" = [20000.0, 40000.0]
"""

CASES = [
    ("run", ["simulate", "--out", "run.h5"]),
    ("literal", ["simulate", "--set", "simulation.coupling=literal", "--out", "literal.h5"]),
    ("roll", ["simulate", "--set", "auv.roll=true", "--out", "roll.h5"]),
    ("diffrax", ["simulate", "--set", "simulation.solver=kvaerno5", "--set",
                 "simulation.duration=60", "--set", "simulation.average_from=30",
                 "--out", "diffrax.h5"]),
    ("cube", ["sweep", "sweep.toml", "--out", "cube.h5"]),
    ("tune_cube", ["tune", "sweep.toml", "--from", "cube.h5", "--per", "wave.omega",
                   "--tune", "pto.damping=0.3:3", "--tune", "flywheel.spin_rpm=20000:40000",
                   "--limit", "peak_power<=10", "--out", "tune_cube.h5"]),
    ("tune_point", ["tune", "--set", "simulation.duration=60", "--set",
                    "simulation.average_from=30", "--tune", "pto.damping=0.3:10",
                    "--out", "tune_point.h5"]),
    ("mission", ["mission", "--from", "run.h5", "--out", "mission.json"]),
]


def _volatile(name: str) -> bool:
    return any(v in name.lower() for v in VOLATILE)


def _digest(obj) -> str:
    if isinstance(obj, np.ndarray) and obj.dtype == object:  # strings: values, not pointers
        data = repr(obj.tolist()).encode() + str(obj.shape).encode()
    elif isinstance(obj, np.ndarray):
        data = (np.ascontiguousarray(obj).tobytes() + str(obj.dtype).encode()
                + str(obj.shape).encode())
    elif isinstance(obj, bytes):
        data = obj
    else:
        data = repr(obj).encode()
    return hashlib.sha256(data).hexdigest()[:16]


def _h5_lines(path: Path, case: str) -> list[str]:
    lines = []
    with h5py.File(path, "r") as f:
        def attrs(prefix, node):
            for k in sorted(node.attrs):
                if not _volatile(k):
                    v = node.attrs[k]
                    v = v if isinstance(v, (str, bytes)) else np.asarray(v)
                    lines.append(f"{case} {prefix}@{k} {_digest(v)}")

        attrs("/", f)

        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                lines.append(f"{case} {name} {_digest(np.asarray(obj[()]))}")
                scales = [[s.name for s in d.values()] for d in obj.dims]
                if any(scales):
                    lines.append(f"{case} {name}@dims {_digest(scales)}")
            attrs(name, obj)

        f.visititems(visit)
    return lines


def _json_lines(path: Path, case: str) -> list[str]:
    def walk(prefix, v, out):
        if isinstance(v, dict):
            for k in sorted(v):
                if not _volatile(k):
                    walk(f"{prefix}/{k}", v[k], out)
        else:
            out.append(f"{case} {prefix} {_digest(v)}")
        return out
    return walk("", json.loads(path.read_text()), [])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--keep", type=Path, help="write the files here (kept) instead of a temp folder")
    p.add_argument("--only", nargs="*", help="the cases to run (default: all)")
    a = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        work = a.keep or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        (work / "sweep.toml").write_text(SWEEP)
        for case, args in CASES:
            if a.only and case not in a.only:
                continue
            r = subprocess.run([sys.executable, "-m", "gyrowave.cli", *args], cwd=work,
                               capture_output=True, text=True)
            print(f"{case} exit {r.returncode}")
            out = work / args[args.index("--out") + 1]
            if not out.exists():
                print(f"{case} missing {out.name}: {r.stderr.strip().splitlines()[-1:]}")
                continue
            lines = _json_lines(out, case) if out.suffix == ".json" else _h5_lines(out, case)
            print("\n".join(lines), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
