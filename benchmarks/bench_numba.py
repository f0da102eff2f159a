#!/usr/bin/env python
"""Per-step cost of gyrowave's exprk4 against a numba baseline and the arithmetic limit.

In one run, on this machine, on the same lanes (issue 20, "Per-step cost"):

1. gyrowave: :func:`gyrowave.solvers.batch.solve_batch` (the default fixed-step exponential
   integrator, exprk4) on ``--lanes`` cells of the paper grid, compiled first (compile
   excluded), then timed warm, best of ``--repeats``; on one thread (one call of all lanes)
   and on a thread per core (the lanes split into one call per core, as ``gyrowave sweep``
   runs its chunks on a thread per CPU);
2. the baseline a user who needs speed would write: ``numba.njit(fastmath=FASTMATH)``, the
   same vector field as :func:`gyrowave.physics.model.vector_field` (the conservative 1-DOF
   reading, constant radiation, the sine restoring law, the same five quadratures), the same
   step (the five-stage exponential Runge-Kutta method of :mod:`gyrowave.solvers.expint`, its
   phi-function coefficients computed once per lane), the same sin/cos polynomials
   (:mod:`gyrowave.solvers.fastmath`, ported: no libm sin/cos), structure of arrays with the
   lane loop innermost, ``numba.prange`` over blocks of lanes (a thread per core); compile
   excluded, best of ``--repeats``, on one thread and on a thread per core;
3. correctness first: the baseline's mean power per lane (over the same whole-period window,
   the state at its start advanced to the exact time as gyrowave does) must equal
   gyrowave's to ``--rtol`` (1e-10) relative: asserted, or nothing is reported;
4. the arithmetic limit: the floating-point operations of one stage (counted from this
   file's kernel, :data:`FLOPS_PER_STAGE`) over the machine's vector peak (FMA width x FMA
   units x cores x clock, from /proc/cpuinfo and lscpu; the assumption is printed and
   stored).

5. beside them, the same gyrowave program compiled with XLA's default 256-bit vectors (as
   before :data:`gyrowave.solvers.expint.COMPILER_OPTIONS`), timed in the same rounds, and
   a census of one exprk4 step in each optimised program (:func:`hlo_census`: fusions,
   arrays read and written, sincos, divisions per step).

Figures: ns per trajectory-stage and per trajectory-step (5 stages a step) in core time
(wall time x threads / (lanes x steps)), and gyrowave's over numba's.

Usage::

    pip install -e '.[bench]'         # numba: a benchmark dependency, not the package's
    python benchmarks/bench_numba.py [--lanes 1024] [--repeats 5] [--one-core]
                                     [--json benchmarks/numba_results.json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numba
import numpy as np
from numba import njit, prange

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

# ---------------------------------------------------------------------------------------
# The sin/cos of gyrowave.solvers.fastmath, ported: Cody-Waite reduction by pi/2 in three
# parts, Taylor polynomials of degree 19 and 18 on [-pi/4, pi/4], picked by quadrant.
from gyrowave.solvers.fastmath import _C1, _C2, _C3, _COS, _SIN  # noqa: E402

C1, C2, C3 = _C1, _C2, _C3
S1, S2, S3, S4, S5, S6, S7, S8, S9 = _SIN
K1, K2, K3, K4, K5, K6, K7, K8, K9 = _COS
TWO_OVER_PI = 2.0 / math.pi
NODES = (0.0, 0.5, 0.5, 1.0, 0.5)
N_STATE = 9
BLOCK = 16  # lanes per block: two AVX-512 registers of float64 per state component
# fastmath on (the baseline); GYROWAVE_BENCH_FASTMATH=0 compiles it with IEEE semantics
FASTMATH = os.environ.get("GYROWAVE_BENCH_FASTMATH", "1") != "0"


@njit(fastmath=FASTMATH, inline="always")
def sincos(x):
    j = math.floor(x * TWO_OVER_PI + 0.5)
    r = ((x - j * C1) - j * C2) - j * C3
    r2 = r * r
    ps = S9
    ps = ps * r2 + S8
    ps = ps * r2 + S7
    ps = ps * r2 + S6
    ps = ps * r2 + S5
    ps = ps * r2 + S4
    ps = ps * r2 + S3
    ps = ps * r2 + S2
    ps = ps * r2 + S1
    pc = K9
    pc = pc * r2 + K8
    pc = pc * r2 + K7
    pc = pc * r2 + K6
    pc = pc * r2 + K5
    pc = pc * r2 + K4
    pc = pc * r2 + K3
    pc = pc * r2 + K2
    pc = pc * r2 + K1
    s = r + r * r2 * ps
    c = 1.0 + r2 * pc
    q = j - 4.0 * math.floor(0.25 * j)  # the quadrant j mod 4, as a float (0, 1, 2, 3)
    sn = s if q == 0.0 else (c if q == 1.0 else (-s if q == 2.0 else -c))
    cs = c if q == 0.0 else (-s if q == 1.0 else (-c if q == 2.0 else s))
    return sn, cs


# ---------------------------------------------------------------------------------------
# phi_k(z) and the tableau of gyrowave.solvers.expint (Hochbruck & Ostermann, eq. 5.19).
@njit(fastmath=FASTMATH)
def phi123(z):
    if abs(z) < 1.0:
        out = np.zeros(3)
        for k in range(1, 4):
            acc = 0.0
            for j in range(24, -1, -1):
                acc = acc * z + 1.0 / math.gamma(j + k + 1.0)
            out[k - 1] = acc
        return out[0], out[1], out[2]
    p1 = math.expm1(z) / z
    p2 = (p1 - 1.0) / z
    p3 = (p2 - 0.5) / z
    return p1, p2, p3


@njit(fastmath=FASTMATH)
def tableau(z, a, b):
    """Fill a (5, 5) and b (5,) with the stage coefficients a[i][j] and weights at z."""
    p1, p2, p3 = phi123(z)
    q1, q2, q3 = phi123(0.5 * z)
    a52 = 0.5 * q2 - p3 + 0.25 * p2 - 0.5 * q3
    a54 = 0.25 * q2 - a52
    a[:, :] = 0.0
    a[1, 0] = 0.5 * q1
    a[2, 0], a[2, 1] = 0.5 * q1 - q2, q2
    a[3, 0], a[3, 1], a[3, 2] = p1 - 2.0 * p2, p2, p2
    a[4, 0], a[4, 1], a[4, 2], a[4, 3] = 0.5 * q1 - 2.0 * a52 - a54, a52, a52, a54
    b[:] = 0.0
    b[0] = p1 - 3.0 * p2 + 4.0 * p3
    b[3] = 4.0 * p3 - p2
    b[4] = 4.0 * p2 - 8.0 * p3


# Parameters per lane, one row each (structure of arrays): the ModelParams of a lane.
PARAMS = ("inertia", "damping", "restoring", "excitation", "phase", "omega", "ramp",
          "momentum", "gimbal_inertia", "pto_damping", "restoring_coefficient",
          "coupling_sign")
(P_M, P_B55, P_C55, P_F5, P_PH, P_OM, P_RAMP, P_H, P_J, P_BG, P_C, P_S) = range(len(PARAMS))


@njit(fastmath=FASTMATH, inline="always")
def rhs(t, u, p, inv_m, inv_j, lam, out, nb):
    """N = f - L y of gyrowave.physics.model.vector_field for the lanes of one block:
    u (>= 4, nb) the stage state, out (9, nb) the stage derivatives."""
    for ln in range(nb):  # the lane loop innermost
        phi, phi_dot, beta, beta_dot = u[0, ln], u[1, ln], u[2, ln], u[3, ln]
        ramp = p[P_RAMP, ln]
        r = min(max(t / ramp, 0.0), 1.0)
        r = r if ramp > 0.0 else 1.0
        _, cw = sincos(p[P_OM, ln] * t + p[P_PH, ln])
        m = r * p[P_F5, ln] * cw
        sb, cb = sincos(beta)
        gyro = p[P_H, ln] * sb
        drive = p[P_S, ln] * p[P_H, ln] * sb * phi_dot
        bg = p[P_BG, ln]
        beta_ddot = (drive - bg * beta_dot + p[P_C, ln] * cb) * inv_j[ln]
        phi_ddot = (m - p[P_B55, ln] * phi_dot - p[P_C55, ln] * phi + gyro * beta_dot) * inv_m[ln]
        power = bg * beta_dot * beta_dot
        out[0, ln] = phi_dot
        out[1, ln] = phi_ddot
        out[2, ln] = beta_dot
        out[3, ln] = beta_ddot + lam[ln] * beta_dot
        out[4, ln] = m * phi_dot
        out[5, ln] = p[P_B55, ln] * phi_dot * phi_dot
        out[6, ln] = power
        out[7, ln] = power * power
        out[8, ln] = (1.0 + p[P_S, ln]) * gyro * phi_dot * beta_dot


@njit(fastmath=FASTMATH, inline="always")
def step(y, t, h, we, ws, be, bs, en, p, inv_m, inv_j, lam, u, ns, nb):
    """One exprk4 step of length h [s] of the lanes of a block, in place on y (9, nb).

    we (5, 5), be (5,): the explicit weights times h (shared); ws (5, 5, nb), bs (5, nb):
    the stiff component's, per lane; en (5, nb): e^{c_i z} per stage, en[0] = e^z."""
    rhs(t, y, p, inv_m, inv_j, lam, ns[0], nb)
    for i in range(1, 5):
        for m in range(3):  # the right-hand side reads phi, phi_dot, beta, beta_dot only
            for ln in range(nb):
                acc = y[m, ln]
                for j in range(i):
                    acc += we[i, j] * ns[j, m, ln]
                u[m, ln] = acc
        for ln in range(nb):  # the stiff component: e^{c_i z} y + per-lane weights
            acc = en[i, ln] * y[3, ln]
            for j in range(i):
                acc += ws[i, j, ln] * ns[j, 3, ln]
            u[3, ln] = acc
        rhs(t + NODES_A[i] * h, u, p, inv_m, inv_j, lam, ns[i], nb)
    for m in range(N_STATE):
        if m == 3:
            for ln in range(nb):
                acc = en[0, ln] * y[3, ln]
                for j in range(5):
                    acc += bs[j, ln] * ns[j, 3, ln]
                y[3, ln] = acc
        else:
            for ln in range(nb):
                y[m, ln] = (y[m, ln] + be[0] * ns[0, m, ln] + be[3] * ns[3, m, ln]
                           + be[4] * ns[4, m, ln])  # b_2 = b_3 = 0 for the explicit ones


NODES_A = np.array(NODES)


@njit(fastmath=FASTMATH)
def lane_coefficients(h, lam, ea, eb, ws, bs, en, we, be, lanes):
    """The h-scaled weights of each lane for step length h[ln] (array) and rate lam."""
    a = np.zeros((5, 5))
    b = np.zeros(5)
    for k in range(lanes.size):
        ln = lanes[k]
        z = -h[ln] * lam[ln]
        tableau(z, a, b)
        for i in range(5):
            bs[i, k] = h[ln] * b[i]
            en[i, k] = math.exp(NODES_A[i] * z) if i > 0 else math.exp(z)
            for j in range(5):
                ws[i, j, k] = h[ln] * a[i, j]
    for i in range(5):
        be[i] = h[lanes[0]] * eb[i]
        for j in range(5):
            we[i, j] = h[lanes[0]] * ea[i, j]


@njit(fastmath=FASTMATH, parallel=True)
def solve(params, dt, substeps, n_out, t_w, t_end):
    """Every lane (params (12, n), n a multiple of BLOCK) from rest over n_out - 1 output
    steps of ``substeps`` steps; returns the mean power [W] over [t_w, t_end] per lane."""
    n = params.shape[1]
    out = np.empty(n)
    ea = np.zeros((5, 5))
    eb = np.zeros(5)
    tableau(0.0, ea, eb)  # the explicit weights: the tableau at z = 0
    for blk in prange(n // BLOCK):
        lanes = np.arange(blk * BLOCK, (blk + 1) * BLOCK)
        p = params[:, blk * BLOCK:(blk + 1) * BLOCK].copy()
        inv_m = 1.0 / p[P_M]
        inv_j = 1.0 / p[P_J]
        lam = p[P_BG] * inv_j
        hs = np.full(BLOCK, dt / substeps)
        ws, bs, en = np.zeros((5, 5, BLOCK)), np.zeros((5, BLOCK)), np.zeros((5, BLOCK))
        we, be = np.zeros((5, 5)), np.zeros(5)
        lane_coefficients(hs, lam, ea, eb, ws, bs, en, we, be, np.arange(BLOCK))
        y = np.zeros((N_STATE, BLOCK))
        y[2, :] = math.pi / 2
        u = np.zeros((4, BLOCK))
        ns = np.zeros((5, N_STATE, BLOCK))
        jw = np.empty(BLOCK, np.int64)
        for ln in range(BLOCK):
            jw[ln] = min(max(math.floor(t_w[lanes[ln]] / dt), 0), n_out - 1)
        snap = y.copy()
        h = dt / substeps
        for i in range(n_out - 1):
            for k in range(substeps):
                step(y, float(i * substeps + k) * h, h, we, ws, be, bs, en, p, inv_m, inv_j,
                     lam, u, ns, BLOCK)
            for ln in range(BLOCK):
                if i + 1 == jw[ln]:
                    for m in range(N_STATE):
                        snap[m, ln] = y[m, ln]
        # the exact state at t_w: advanced from output step jw by substeps steps of
        # (t_w - jw dt) / substeps, each lane with its own step (as gyrowave's marks)
        for ln in range(BLOCK):
            t_j = jw[ln] * dt
            hk = np.full(1, (t_w[lanes[ln]] - t_j) / substeps)
            one = np.zeros(1, np.int64)
            wsk, bsk, enk = np.zeros((5, 5, 1)), np.zeros((5, 1)), np.zeros((5, 1))
            wek, bek = np.zeros((5, 5)), np.zeros(5)
            lam1 = lam[ln:ln + 1].copy()
            lane_coefficients(hk, lam1, ea, eb, wsk, bsk, enk, wek, bek, one)
            ys = snap[:, ln:ln + 1].copy()
            p1 = p[:, ln:ln + 1].copy()
            u1, ns1 = np.zeros((4, 1)), np.zeros((5, N_STATE, 1))
            for k in range(substeps):
                step(ys, t_j + k * hk[0], hk[0], wek, wsk, bek, bsk, enk, p1,
                     inv_m[ln:ln + 1].copy(), inv_j[ln:ln + 1].copy(), lam1, u1, ns1, 1)
            out[lanes[ln]] = (y[6, ln] - ys[6, 0]) / (t_end - t_w[lanes[ln]])
    return out


# ---------------------------------------------------------------------------------------
# Floating-point operations of one stage of the kernel above, per lane (a fused
# multiply-add counts 2, min/max/select/compare 1, a division by a per-lane constant is a
# multiplication by its reciprocal, formed once per lane).
FLOPS = {
    # vector field: the stage time t + c_i h (1 fma: 2), the ramp (1 mul + min + max: 3),
    # omega t + phase (1 fma: 2), r F5 cos (2 mul), gyro h sin(beta) (1) and the drive
    # s h sin(beta) phi_dot (3), the precession and pitch accelerations (5 + 7, the divisions
    # by J and M as multiplications by reciprocals formed once per lane), N3 = f3 + lam y3
    # (2), the power (2) and the quadratures (1 + 2 + 1 + 4)
    "vector field (less sin/cos)": 2 + 3 + 2 + 2 + 1 + 3 + 5 + 7 + 2 + 2 + 1 + 2 + 1 + 4,
    # two sincos (the wave's cos and the gimbal's sin and cos): reduction floor(x 2/pi + 1/2)
    # (1 fma + floor: 3) and 3 fma (6), r^2 (1), two Horner chains of 8 fma (32), sin
    # r + r r^2 P (3), cos 1 + r^2 Q (1 fma: 2), the quadrant: convert, and, 6 selects (8)
    "2 x sincos": 2 * (3 + 6 + 1 + 32 + 3 + 2 + 8),
    # the stage combinations: stages 2-5 form the 4 components the field reads from 1, 2, 3, 4
    # earlier stages (one fma each, the stiff one 1 mul more: 84); the step's end combines
    # 9 components from the 5 stages (the 8 explicit ones: 3 nonzero weights, 48; the stiff
    # one: 5 weights and e^z y, 11): 143 a step, over its five stages
    "stage combinations (per stage)": (4 * (1 + 2 + 3 + 4) * 2 + 4 * 1
                                       + (8 * 3 * 2 + 5 * 2 + 1)) / 5,
}
FLOPS_PER_STAGE = sum(FLOPS.values())


def lscpu() -> dict:
    info = {}
    try:
        for line in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines():
            k, _, v = line.partition(":")
            info[k.strip()] = v.strip()
    except OSError:
        pass
    return info


def machine() -> dict:
    info = lscpu()
    flags = info.get("Flags", "")
    cores = os.cpu_count() or 1
    mhz = None
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("cpu MHz"):
            mhz = float(line.split(":")[1])
            break
    bogo = float(info.get("BogoMIPS", 0) or 0)
    # the clock: the TSC rate (BogoMIPS / 2 on this kernel's x86) unless cpuinfo says more
    clock_ghz = max(bogo / 2000.0, (mhz or 0.0) / 1000.0)
    width = 8 if "avx512f" in flags else (4 if "avx2" in flags else 2)
    fma_units = 2  # assumed: two FMA ports per core (Skylake-SP and later Xeons, AVX-512)
    peak = width * fma_units * 2 * cores * clock_ghz  # GFLOP/s, float64
    import jax
    return dict(cpu=info.get("Model name", "unknown"), cores=cores,
                threads_per_core=info.get("Thread(s) per core"), bogomips=bogo,
                cpu_mhz=mhz, clock_ghz=clock_ghz, float64_lanes=width, fma_units=fma_units,
                peak_gflops=peak,
                peak_assumption=(f"{width} float64 lanes x {fma_units} FMA units x 2 flops x "
                                 f"{cores} cores x {clock_ghz:.2f} GHz (no turbo assumed)"),
                uptime=subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip(),
                numba=numba.__version__, jax=jax.__version__, numpy=np.__version__)


def paper_cells(n: int):
    """n cells of the paper grid (benchmarks/paper_grid.toml: 50 omega x 20 damping x 8
    spin), evenly strided over its 8 000 cells."""
    om = np.linspace(0.88, 5.7, 50)
    bg = np.logspace(-1.0, 1.0, 20)
    rpm = np.linspace(5000.0, 40000.0, 8)
    grid = np.stack(np.meshgrid(om, bg, rpm, indexing="ij"), -1).reshape(-1, 3)
    pick = (np.arange(n) * len(grid)) // n
    return {"omega": grid[pick, 0], "pto_damping": grid[pick, 1], "spin_rpm": grid[pick, 2]}


def best_of(fn, repeats: int) -> tuple[list[float], list[float]]:
    """Wall times [s] and this process's CPU times [s] (every thread: the core time) of
    ``repeats`` calls of fn."""
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return wall, cpu


def hlo_census(text: str) -> dict:
    """What one exprk4 step costs in XLA's optimised program ``text`` (its HLO): per step
    (the body of the step loop), its fusions (each a pass over
    the lanes), the arrays they read and write (lane vectors: the passes over memory), the
    sincos reductions (``round-nearest-even``: one per sin/cos polynomial pair evaluated),
    divisions and the other arithmetic inside them."""
    import re
    comps, cur = {}, None
    for line in text.splitlines():
        if not line.startswith(" ") and line.endswith("{"):
            cur = re.match(r"^(?:ENTRY )?%?(\S+) ", line).group(1)
            comps[cur] = []
        elif cur and line.strip() == "}":
            cur = None
        elif cur:
            comps[cur].append(line)

    def ops(name):
        k = {}
        for line in comps.get(name, ()):
            m = re.search(r"= (?:\([^=]*\)|\S+) ([a-z][\w-]*)\(", line)
            if m:
                k[m.group(1)] = k.get(m.group(1), 0) + 1
        return k

    def census(body):
        out = dict(fusions=0, arrays_read=0, arrays_written=0)
        for line in comps[body]:
            m = re.search(r"= (\S+|\([^=]*\)) fusion\(.*calls=%?([\w.\-]+)", line)
            if not m:
                continue
            out["fusions"] += 1
            out["arrays_written"] += max(1, m.group(1).count("f64["))
            for k, v in ops(m.group(2)).items():
                key = {"parameter": "arrays_read", "round-nearest-even": "sincos",
                       "divide": "divides", "multiply": "multiplies", "add": "adds",
                       "subtract": "subtracts", "select": "selects"}.get(k)
                if key:
                    out[key] = out.get(key, 0) + v
        return out

    # the step loop's body: the while body whose fusions evaluate the most sincos (the
    # output step's body around it evaluates the field once more, for the drive power)
    bodies = sorted(set(re.findall(r"body=%?([\w.\-]+)", text)))
    return max((census(b) for b in bodies), key=lambda c: (c.get("sincos", 0), c["fusions"]))


def gyrowave_program(sps, table, settings, options: dict):
    """solve_batch's program (the vmapped trajectory, substeps traced) compiled with the
    XLA ``options`` given, from public names: (run, optimised HLO text). ``run()`` solves
    every lane and waits for the result."""
    import dataclasses

    import jax

    from gyrowave.physics.model import resolve
    from gyrowave.solvers.solve import trajectory

    static = dataclasses.replace(settings, substeps=0)
    sub = np.asarray(settings.substeps, np.int32)
    with jax.enable_x64(True):
        fn = jax.jit(jax.vmap(lambda sp, k: trajectory(resolve(sp, table), static,
                                                       full_series=False, substeps=k),
                              in_axes=(0, None)), compiler_options=options)
        compiled = fn.lower(sps, sub).compile()

    def run():
        with jax.enable_x64(True):
            jax.block_until_ready(compiled(sps, sub))
    return run, compiled.as_text()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lanes", type=int, default=1024)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--rtol", type=float, default=1e-10)
    ap.add_argument("--json", default=None,
                    help="default benchmarks/numba_results.json (numba_one_core.json with "
                         "--one-core)")
    ap.add_argument("--one-core", action="store_true",
                    help="pin this process to CPU 0 first (before XLA sizes its thread pool "
                         "from the affinity): one call of gyrowave then runs on one core, "
                         "as numba's one thread does; the threaded rows are left out")
    args = ap.parse_args(argv)
    if args.one_core:
        os.sched_setaffinity(0, {0})
    args.json = args.json or str(ROOT / "benchmarks" / ("numba_one_core.json" if args.one_core
                                                         else "numba_results.json"))
    if args.lanes % (2 * BLOCK):
        ap.error(f"--lanes must be a multiple of {2 * BLOCK}")

    import jax

    from gyrowave.config import load_config
    from gyrowave.edge import system_params
    from gyrowave.hydro.table import load_table
    from gyrowave.physics.model import resolve
    from gyrowave.solvers.batch import broadcast_params, solve_batch
    from gyrowave.solvers.solve import SolverSettings, window_times

    cfg = load_config(None)
    base, table = system_params(cfg), load_table(cfg)
    settings = SolverSettings.from_config(cfg)
    assert settings.solver == "exprk4" and base.restoring_law == "sine"
    assert base.radiation == "constant" and not base.roll and not base.first_order
    cells = paper_cells(args.lanes)
    sps = broadcast_params(base, cells)
    n, cores = args.lanes, os.cpu_count() or 1
    steps = (settings.n_out - 1) * settings.substeps  # per lane (the marks' 6 not counted)

    # ---- gyrowave ------------------------------------------------------------------------
    ref = solve_batch(sps, table, settings)  # compiles the n-lane program; the result
    parts = [jax.tree_util.tree_map(lambda v, a=a: np.asarray(v)[a:a + n // cores], sps)
             for a in range(0, n, n // cores)]
    solve_batch(parts[0], table, settings)  # compiles the per-core program
    # the same program with XLA's default 256-bit vectors (main before 2026-12-18) beside it,
    # and both programs' step censuses from their optimised HLO
    from gyrowave.solvers.expint import COMPILER_OPTIONS
    gw_256, hlo_256 = gyrowave_program(sps, table, settings,
                                       {"xla_cpu_prefer_vector_width": "256"})
    _, hlo_now = gyrowave_program(sps, table, settings, COMPILER_OPTIONS)
    census = {"256-bit vectors": hlo_census(hlo_256), "as solve_batch": hlo_census(hlo_now)}
    for k, v in census.items():
        print(f"HLO, one exprk4 step ({k}): {v}")

    def gw_threads():
        ts = [threading.Thread(target=solve_batch, args=(part, table, settings))
              for part in parts]
        for t in ts:
            t.start()
        for t in ts:
            t.join()

    # ---- numba ---------------------------------------------------------------------------
    mp = resolve(sps, table, np)
    params = np.ascontiguousarray(np.stack([np.broadcast_to(np.asarray(getattr(mp, k), float),
                                                            (n,)) for k in PARAMS]))
    with jax.enable_x64(True):  # window_times is jax.numpy: float64 as inside the solve
        t_w = np.asarray(window_times(np.asarray(cells["omega"]), settings.duration,
                                      settings.average_from)[0], float)
    t_end = float(settings.ts[-1])
    args_nb = (params, settings.dt, settings.substeps, settings.n_out, t_w, t_end)
    t0 = time.perf_counter()
    mean_nb = solve(*args_nb)  # compiles
    compile_nb = time.perf_counter() - t0

    ok = np.isfinite(ref["mean_power"])
    rel = np.abs(mean_nb[ok] - ref["mean_power"][ok]) / np.abs(ref["mean_power"][ok])
    worst = float(rel.max())
    print(f"correctness: {ok.sum()} of {n} lanes with a finite gyrowave mean power; "
          f"worst relative difference {worst:.2e} (tolerance {args.rtol:g})")
    assert ok.sum() > 0.9 * n, "too few finite lanes to compare"
    assert worst <= args.rtol, f"numba baseline differs from gyrowave: {worst:.3e}"

    samples: dict[str, tuple[int, list, list]] = {}

    def record(name, threads, times):
        wall, cpu = samples.setdefault(name, (threads, [], []))[1:]
        wall += times[0]
        cpu += times[1]
        print(f"{name:22s} cpu {min(times[1]):7.3f} s  wall {min(times[0]):7.3f} s", flush=True)

    print(f"{n} lanes x {settings.duration:g} s at dt {settings.dt:g}, {settings.substeps} "
          f"substeps: {steps} steps a lane; machine load: {os.getloadavg()}")
    for _ in range(2):  # interleaved, twice, on a shared machine
        numba.set_num_threads(1)
        record("numba, 1 thread", 1, best_of(lambda: solve(*args_nb), args.repeats))
        if not args.one_core:
            numba.set_num_threads(cores)
            record(f"numba, {cores} threads", cores,
                   best_of(lambda: solve(*args_nb), args.repeats))
        record("gyrowave, 1 call", 1, best_of(lambda: solve_batch(sps, table, settings),
                                              args.repeats))
        if not args.one_core:
            record(f"gyrowave, {cores} threads", cores, best_of(gw_threads, args.repeats))
        record("gyrowave, 256-bit", 1, best_of(gw_256, args.repeats))
    rows = {}
    for name, (threads, wall, cpu) in samples.items():
        # core time = the process's CPU time (on a shared machine the wall time of a
        # thread includes the time other processes held its core); wall x threads beside it
        best = min(cpu)
        ns_step = best / (n * steps) * 1e9
        ns_wall = min(wall) * threads / (n * steps) * 1e9
        rows[name] = dict(threads=threads, wall_s=wall, cpu_s=cpu, best_cpu_s=best,
                          best_wall_s=min(wall), spread=(max(cpu) - best) / best,
                          ns_per_step=ns_step, ns_per_stage=ns_step / 5,
                          ns_per_stage_wall_x_threads=ns_wall / 5)
        print(f"{name:22s} {threads} thr  best cpu {best:7.3f} s  "
              f"spread {rows[name]['spread']:6.1%}"
              f"  {ns_step / 5:6.2f} ns/stage  {ns_step:7.2f} ns/step (core time; "
              f"wall x threads {ns_wall / 5:6.2f} ns/stage)")
    mach = machine()
    limit = FLOPS_PER_STAGE / mach["peak_gflops"] * cores  # core-ns per stage at the peak
    ratio_1 = rows["gyrowave, 1 call"]["ns_per_stage"] / rows["numba, 1 thread"]["ns_per_stage"]
    ratios = {"1 thread": ratio_1}
    if not args.one_core:
        ratios[f"{cores} threads"] = (rows[f"gyrowave, {cores} threads"]["ns_per_stage"]
                                      / rows[f"numba, {cores} threads"]["ns_per_stage"])
    print("gyrowave / numba per stage: "
          + ", ".join(f"{v:.2f} ({k})" for k, v in ratios.items())
          + (" (pinned to one core)" if args.one_core else ""))
    print(f"arithmetic limit: {FLOPS_PER_STAGE:.0f} flops a stage at "
          f"{mach['peak_gflops'] / cores:.1f} GFLOP/s a core = {limit:.2f} core-ns per stage "
          f"({mach['peak_assumption']})")
    result = dict(lanes=n, cells="paper grid, evenly strided", duration=settings.duration,
                  dt=settings.dt, substeps=settings.substeps, steps_per_lane=steps,
                  block=BLOCK, compile_numba_s=compile_nb, correctness_worst_rel=worst,
                  correctness_lanes=int(ok.sum()), rows=rows,
                  ratio_gyrowave_over_numba=ratios, one_core=args.one_core,
                  flops_per_stage=FLOPS_PER_STAGE, flops_breakdown=FLOPS,
                  arithmetic_limit_ns_per_stage=limit, machine=mach,
                  xla_options=COMPILER_OPTIONS, hlo_step_census=census,
                  load_after=os.getloadavg(),
                  date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()))
    Path(args.json).write_text(json.dumps(result, indent=1) + "\n")
    print(f"written {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
