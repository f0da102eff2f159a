"""The Python API uses JAX's persistent compilation cache as the CLI does, with the same
opt-out (``GYROWAVE_CACHE_DIR=off``), and a second process runs the stored program
(gyrowave.solvers.programs) without tracing the solve again."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# a fresh process's simulate: ok, equinox's error mode, what gyrowave.solvers.programs did
# (STATS), the mean power (repr: every digit) and the functions JAX traced (its compile log)
SIMULATE = ("import json, logging, os, gyrowave, jax; names = []; h = logging.Handler(); "
            "h.emit = lambda r: names.append(r.getMessage()); "
            "logging.getLogger('jax').addHandler(h); jax.config.update('jax_log_compiles', True); "
            "r = gyrowave.simulate(None, {'simulation.duration': 20.0, "
            "'simulation.average_from': 10.0, 'simulation.ramp': 5.0}); "
            "from gyrowave.solvers.programs import STATS; "
            "print(json.dumps({'ok': r.ok, 'mode': os.environ.get('EQX_ON_ERROR'), "
            "'stats': dict(STATS), 'power': repr(r.summary['mean_power']), "
            "'traced': [n.split()[2] for n in names if n.startswith('Finished tracing')]}))")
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


@pytest.mark.slow  # two fresh processes, the first compiling simulate's program
def test_simulate_fills_the_cache_and_a_second_process_skips_tracing(tmp_path):
    """A fresh process's gyrowave.simulate stores its program where GYROWAVE_CACHE_DIR says
    (equinox's checks compiled to NaN, so that JAX stores it): XLA's executable and the
    exported program (gyrowave.solvers.programs). A second process loads the exported
    program, traces only its small wrapper, not the solve, and gets the same mean power to
    the bit."""
    cache = tmp_path / "jax"
    first = json.loads(_fresh_process(SIMULATE, str(cache)).splitlines()[-1])
    assert first["ok"] and first["mode"] == "nan"
    assert any(p.name.endswith("-cache") for p in cache.iterdir())  # XLA's
    assert first["stats"] == {"built": 1} and "_solve_batch" in first["traced"]
    assert len(list((cache / "programs").iterdir())) == 1
    second = json.loads(_fresh_process(SIMULATE, str(cache)).splitlines()[-1])
    assert second["stats"] == {"loaded": 1}, second
    assert "_solve_batch" not in second["traced"], second["traced"]
    assert "_solve_batch_stored" in second["traced"]
    assert second["power"] == first["power"]


def test_off_turns_it_off():
    assert _fresh_process(OFF, "off") == "None None"
