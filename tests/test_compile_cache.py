"""The Python API uses JAX's persistent compilation cache as the CLI does, with the same
opt-out (``GYROWAVE_CACHE_DIR=off``, which the suite sets: tests/conftest.py)."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SIMULATE = ("import gyrowave, os; "
            "r = gyrowave.simulate(None, {'simulation.duration': 20.0, "
            "'simulation.average_from': 10.0, 'simulation.ramp': 5.0}); "
            "print(r.ok, os.environ.get('EQX_ON_ERROR'))")
OFF = ("import os, gyrowave, jax; from gyrowave.compile_cache import enable_compile_cache; "
       "enable_compile_cache(); "
       "print(os.environ.get('EQX_ON_ERROR'), jax.config.jax_compilation_cache_dir)")


def _fresh_process(code: str, cache: str) -> str:
    env = {k: v for k, v in os.environ.items() if k != "EQX_ON_ERROR"}
    env.update(GYROWAVE_CACHE_DIR=cache, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_simulate_fills_the_cache_directory(tmp_path):
    """A fresh process's gyrowave.simulate stores its program where GYROWAVE_CACHE_DIR says
    (equinox's checks compiled to NaN, so that JAX stores it)."""
    cache = tmp_path / "jax"
    assert _fresh_process(SIMULATE, str(cache)) == "True nan"
    assert cache.is_dir() and any(p.is_file() for p in cache.rglob("*"))


def test_off_turns_it_off():
    assert _fresh_process(OFF, "off") == "None None"
