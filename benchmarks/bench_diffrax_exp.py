#!/usr/bin/env python
"""The exprk4 step as a diffrax solver against the hand loop (issue 20, "diffrax").

In one process, on the same lanes (cells of the paper grid, evenly strided over its 8 000;
the conservative 1-DOF reading, constant radiation, Table I otherwise; 200 s from rest):

* ``hand``: :func:`gyrowave.solvers.expint.integrate`, the hand-written fixed-step loop;
* ``diffrax``: :class:`gyrowave.solvers.diffrax_exp.ExpRK4` in ``diffrax.diffeqsolve``
  with ``ConstantStepSize`` at the same h (the brief's controller); ``diffrax, StepTo``
  beside it (``StepTo`` on t_k = float(k) h: the hand loop's step times to the bit).

Two like-for-like comparisons, each vmapped over the lanes and jitted:

* **bare**: 12 000 steps of h = 200 s / 12 000 and the final state, nothing else
  (the hand loop as one output step of 12 000 substeps: its window reduction runs once;
  diffrax with ``SaveAt(t1=True)``). The five energy quadratures are state components in
  both (the model's vector field integrates them), so they are in both.
* **window**: what each path must do for the statistics: the output samples every dt =
  0.05 s (3 steps each) from the earliest window start (100 s) on, reduced to the window's
  extrema and sums (:data:`gyrowave.physics.model.WINDOW_EXTREMA`, ``WINDOW_SUMS``) from
  each lane's own first window sample. The hand loop reduces inside its loop (no history);
  diffrax saves the samples (``SaveAt(ts=..., fn=observed)``) and
  :func:`gyrowave.solvers.solve.summarize_window` reduces them after (as the adaptive
  solvers' path in :func:`gyrowave.solvers.solve.trajectory` does). Neither takes the
  exact-time marks t_w, t_m (the hand loop's ``marks``; diffrax would clip a step there).

Reported: (a) the agreement of the states and window reductions (relative difference,
per lane; beside it the hand loop against itself compiled with the step traced, as
:mod:`gyrowave.solvers.batch` runs it: the size of a rounding difference after 12 000
steps); (b) ns per trajectory-step, process CPU time (core time), compiled first, timed
warm, interleaved, best of ``--repeats`` x 2 rounds, and diffrax's over the hand loop's;
(c) the seconds to trace and lower, the seconds of XLA compilation (wall and process CPU),
and the lowered program's size: StableHLO operations counted in ``lowered.as_text()``
(lines of the form ``%x = stablehlo.op`` or ``stablehlo.op``), with no persistent cache.

Usage::

    python benchmarks/bench_diffrax_exp.py [--lanes 256 1024] [--repeats 5]
                                           [--json benchmarks/diffrax_exp_results.json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import re
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import diffrax  # noqa: E402
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_enable_compilation_cache", False)  # compile times from scratch

from bench_demo import machine  # noqa: E402

from gyrowave.config import load_config  # noqa: E402
from gyrowave.edge import system_params  # noqa: E402
from gyrowave.hydro.table import load_table  # noqa: E402
from gyrowave.physics.model import initial_state, observed, resolve  # noqa: E402
from gyrowave.solvers import diffrax_exp, expint  # noqa: E402
from gyrowave.solvers.batch import broadcast_params  # noqa: E402
from gyrowave.solvers.solve import (  # noqa: E402
    SolverSettings,
    first_window_sample,
    summarize_window,
    window_times,
)

OP = re.compile(r"^\s*(?:%[^=]+=\s*)?\"?(?:stablehlo|chlo)\.[a-z_]+", re.M)


def paper_cells(n: int) -> dict:
    """n cells of the paper grid (50 omega x 20 damping x 8 spin), evenly strided."""
    om, bg = np.linspace(0.88, 5.7, 50), np.logspace(-1.0, 1.0, 20)
    rpm = np.linspace(5000.0, 40000.0, 8)
    grid = np.stack(np.meshgrid(om, bg, rpm, indexing="ij"), -1).reshape(-1, 3)
    pick = (np.arange(n) * len(grid)) // n
    return {"omega": grid[pick, 0], "pto_damping": grid[pick, 1], "spin_rpm": grid[pick, 2]}


def programs(s: SolverSettings) -> dict:
    """The compared one-lane functions of (system params, table), to be vmapped: each
    returns a dict of arrays."""
    n_steps = (s.n_out - 1) * s.substeps
    h_bare = s.duration / n_steps
    h = s.dt / s.substeps
    i0 = s.window_start

    def first_sample(mp):
        return first_window_sample(window_times(mp.omega, s.duration, s.average_from)[0], s)

    def hand_bare(mp, substeps=n_steps):
        window, _ = expint.integrate(mp, s.duration, substeps, 2, 1)
        return dict(y_end=window["y_end"])

    def dfx_bare(mp, controller="constant", adjoint=None):
        sol = diffrax_exp.solve(mp, initial_state(mp), h_bare, n_steps,
                                diffrax.SaveAt(t1=True), controller, adjoint)
        return dict(y_end=observed(jnp.stack([v[-1] for v in sol.ys]), mp))

    def hand_window(mp, substeps=s.substeps):
        window, _ = expint.integrate(mp, s.dt, substeps, s.n_out, first_sample(mp))
        return window

    def dfx_window(mp, controller="constant"):
        k = np.arange(i0, s.n_out) * s.substeps  # the output samples' step indices
        # the save times on the controller's own step times (so on step ends exactly)
        ts = (jnp.asarray(k, float) * h if controller == "step_to"
              else s.duration * (jnp.asarray(k, float) / n_steps))
        sol = diffrax_exp.solve(mp, initial_state(mp), h, n_steps, diffrax.SaveAt(
            ts=ts, fn=lambda t, y, args: observed(jnp.stack(y), args)), controller)
        t_out = jnp.asarray(np.arange(i0, s.n_out), float) * s.dt  # the hand loop's t_out
        return summarize_window(sol.ys, t_out, mp, first_sample(mp) - i0)

    def dfx_window_steps(mp):  # every substeps-th step saved: no save-time search
        save = lambda t, y, args: observed(jnp.stack(y), args)  # noqa: E731
        sol = diffrax_exp.solve(mp, initial_state(mp), h, n_steps,
                                diffrax.SaveAt(steps=s.substeps, fn=save), "constant")
        t_out = jnp.asarray(np.arange(i0, s.n_out), float) * s.dt
        # sample i (t = i dt) is the i-th saved, at index i - 1
        return summarize_window(sol.ys[i0 - 1:], t_out, mp, first_sample(mp) - i0)

    return {
        "bare: hand loop": hand_bare,
        "bare: diffrax, ConstantStepSize": dfx_bare,
        "bare: diffrax, StepTo": lambda mp: dfx_bare(mp, "step_to"),
        # diffrax's plain while loop (ForwardMode: no checkpointing machinery)
        "bare: diffrax, ConstantStepSize, ForwardMode": lambda mp: dfx_bare(
            mp, "constant", diffrax.ForwardMode()),
        "window: hand loop": hand_window,
        "window: diffrax, ConstantStepSize": dfx_window,
        "window: diffrax, StepTo": lambda mp: dfx_window(mp, "step_to"),
        "window: diffrax, SaveAt(steps)": dfx_window_steps,
        # the hand loop with the step traced (an argument of the compiled call, as
        # gyrowave.solvers.batch runs it): the same arithmetic compiled differently, for the
        # size of a rounding difference
        "bare: hand loop, step traced": (hand_bare, n_steps),
        "window: hand loop, step traced": (hand_window, s.substeps),
    }


TIMED = ("bare: hand loop", "bare: diffrax, ConstantStepSize", "bare: diffrax, StepTo",
         "bare: diffrax, ConstantStepSize, ForwardMode",
         "window: hand loop", "window: diffrax, ConstantStepSize", "window: diffrax, StepTo",
         "window: diffrax, SaveAt(steps)")


def batched(one):
    """The vmapped, jitted program of (system params, table, substeps) and its arguments'
    last: ``one`` a function of the resolved params, or (f, substeps): f(mp, substeps)
    with the substeps traced."""
    if isinstance(one, tuple):
        f, k = one
        return jax.jit(lambda sps, table, k: jax.vmap(
            lambda sp: f(resolve(sp, table), k))(sps)), np.int32(k)
    return jax.jit(lambda sps, table, k: jax.vmap(lambda sp: one(resolve(sp, table)))(sps)), None


def compiled(fn, args) -> tuple:
    """(executable, trace-and-lower [s], XLA compile wall [s], compile CPU [s], ops)."""
    t0 = time.perf_counter()
    lowered = fn.lower(*args)
    t1, c1 = time.perf_counter(), time.process_time()
    exe = lowered.compile()
    t2, c2 = time.perf_counter(), time.process_time()
    return exe, t1 - t0, t2 - t1, c2 - c1, len(OP.findall(lowered.as_text()))


def rel_diff(a: dict, b: dict) -> dict:
    """Per lane, the largest |a - b| / max(|a|, |b|) over each key's components."""
    out = {}
    for k in a:
        x, y = np.asarray(a[k], float), np.asarray(b[k], float)
        scale = np.maximum(np.maximum(np.abs(x), np.abs(y)), 1e-300)
        d = np.where(x == y, 0.0, np.abs(x - y) / scale)
        out[k] = d.reshape(len(d), -1).max(axis=1)
    return out


def summary(d: dict) -> dict:
    worst = np.max(np.stack(list(d.values())), axis=0)  # per lane, over the keys
    return dict(max=float(worst.max()), p99=float(np.quantile(worst, 0.99)),
                median=float(np.median(worst)), bitwise_equal_lanes=int(np.sum(worst == 0)),
                worst_key=max(d, key=lambda k: d[k].max()))


def time_all(exes: dict, args, repeats: int, lanes: int, steps: int) -> dict:
    cpu = {k: [] for k in exes}
    wall = {k: [] for k in exes}
    for _ in range(2):  # two interleaved rounds of ``repeats`` each
        for k, exe in exes.items():
            for _ in range(repeats):
                t0, c0 = time.perf_counter(), time.process_time()
                jax.block_until_ready(exe(*args))
                wall[k].append(time.perf_counter() - t0)
                cpu[k].append(time.process_time() - c0)
    return {k: dict(cpu_s=cpu[k], wall_s=wall[k], best_cpu_s=min(cpu[k]),
                    spread=(max(cpu[k]) - min(cpu[k])) / min(cpu[k]),
                    ns_per_step=min(cpu[k]) / (lanes * steps) * 1e9,
                    ns_per_step_wall=min(wall[k]) / (lanes * steps) * 1e9) for k in exes}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lanes", type=int, nargs="+", default=[256, 1024])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--rtol", type=float, default=1e-10,
                    help="largest relative difference allowed on non-chaotic lanes")
    ap.add_argument("--duration", type=float, default=None,
                    help="a shorter run [s] (statistics over its second half): a smoke test")
    ap.add_argument("--json", default=str(ROOT / "benchmarks" / "diffrax_exp_results.json"))
    args = ap.parse_args(argv)

    cfg = load_config(None)
    base, table = system_params(cfg), load_table(cfg)
    s = SolverSettings.from_config(cfg)
    if args.duration is not None:
        s = dataclasses.replace(s, duration=args.duration, average_from=args.duration / 2)
    assert s.solver == "exprk4" and base.radiation == "constant" and not base.roll
    steps = (s.n_out - 1) * s.substeps
    res = dict(machine_before=machine(), jax=jax.__version__, diffrax=diffrax.__version__,
               duration_s=s.duration, dt_s=s.dt, substeps=s.substeps, steps_per_lane=steps,
               runs={})
    print(res["machine_before"], f"JAX {jax.__version__}, diffrax {diffrax.__version__}")
    one = programs(s)
    for lanes in args.lanes:
        sps = broadcast_params(base, paper_cells(lanes))
        fn_args = (sps, table)
        run = dict(compile={}, agreement={})
        exes, outs = {}, {}
        for name, f in one.items():
            fn, k = batched(f)
            exe, lower_s, xla_s, xla_cpu_s, ops = compiled(fn, (*fn_args, k))
            exes[name] = lambda *a, exe=exe, k=k: exe(*a, k)
            outs[name] = jax.device_get(exes[name](*fn_args))
            run["compile"][name] = dict(trace_lower_s=lower_s, xla_s=xla_s,
                                        xla_cpu_s=xla_cpu_s, stablehlo_ops=ops)
            print(f"{lanes:5d} lanes  {name:44s} lower {lower_s:5.2f} s  XLA {xla_s:6.2f} s "
                  f"(cpu {xla_cpu_s:6.2f} s)  {ops:6d} ops", flush=True)
        for kind in ("bare", "window"):
            ref = outs[f"{kind}: hand loop"]
            for other in ("diffrax, ConstantStepSize", "diffrax, StepTo", "hand loop, step traced",
                          *(("diffrax, ConstantStepSize, ForwardMode",) if kind == "bare"
                            else ("diffrax, SaveAt(steps)",))):
                d = rel_diff(ref, outs[f"{kind}: {other}"])
                run["agreement"][f"{kind}: {other}"] = summary(d)
                print(f"{lanes:5d} lanes  {kind} hand loop vs {other:26s} "
                      f"{run['agreement'][f'{kind}: {other}']}", flush=True)
        run["timing"] = time_all({k: exes[k] for k in TIMED}, fn_args, args.repeats, lanes,
                                 steps)
        for k in TIMED:
            t = run["timing"][k]
            print(f"{lanes:5d} lanes  {k:44s} {t['ns_per_step']:7.1f} ns/step (core time; "
                  f"spread {t['spread']:.0%}, wall {t['ns_per_step_wall']:.1f})", flush=True)
        run["ratio"] = {k: run["timing"][k]["best_cpu_s"]
                        / run["timing"][k.split(":")[0] + ": hand loop"]["best_cpu_s"]
                        for k in TIMED if "diffrax" in k}
        print(f"{lanes:5d} lanes  diffrax / hand loop (core time): {run['ratio']}", flush=True)
        res["runs"][str(lanes)] = run
    res["machine_after"] = machine()
    res["uptime_after"] = os.popen("uptime").read().strip()
    print(res["machine_after"])
    Path(args.json).write_text(json.dumps(res, indent=1) + "\n")
    # the agreement: within rounding wherever the dynamics do not amplify it (checked after
    # writing the record, so that a failing run still leaves its numbers)
    for lanes, run in res["runs"].items():
        for key, a in run["agreement"].items():
            if "diffrax" in key and a["median"] > args.rtol:
                print(f"DISAGREEMENT {lanes} lanes {key}: median {a['median']:.3g}")
                return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
