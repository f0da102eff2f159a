"""The Python API uses JAX's persistent compilation cache as the CLI does, with the same
opt-out (``GYROWAVE_CACHE_DIR=off``, which the suite sets: tests/conftest.py)."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CODE = ("import gyrowave, os; "
        "r = gyrowave.simulate(None, {'simulation.duration': 20.0, "
        "'simulation.average_from': 10.0, 'simulation.ramp': 5.0}); "
        "print(r.ok, os.environ.get('EQX_ON_ERROR'))")


def _simulate_in_a_fresh_process(cache: str) -> str:
    env = {k: v for k, v in os.environ.items() if k != "EQX_ON_ERROR"}
    env.update(GYROWAVE_CACHE_DIR=cache, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", CODE], env=env, capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_simulate_fills_the_cache_directory_and_off_turns_it_off(tmp_path):
    cache = tmp_path / "jax"
    assert _simulate_in_a_fresh_process(str(cache)) == "True nan"
    assert cache.is_dir() and any(cache.iterdir())  # programs stored for the next process
    # off: no cache, and equinox's checks keep their default
    assert _simulate_in_a_fresh_process("off") == "True None"

