#!/usr/bin/env python
"""Recompute the shipped hydrodynamic table with Capytaine, converged by Richardson
extrapolation over three meshes whose order is measured.

For the default hull (Table I: L = 2 m, D = 0.243 m, LCG 1 m from the bow, VCG 0.133 m
below the top, axis 0.3 m deep, head waves, infinite depth, rho = 1025 kg/m^3,
g = 9.81 m/s^2) on :data:`gyrowave.hydro.bem.DEFAULT_OMEGAS`, two bands: 0.2-8 rad/s
(:data:`~gyrowave.hydro.bem.LOW_OMEGAS`, 80 nodes, computed first) and its extension
8.25-16 rad/s (:data:`~gyrowave.hydro.bem.HIGH_OMEGAS`, 42 nodes, every one on the three
meshes, the check mesh at :data:`HIGH_CHECK_IDX`), each band extrapolated with the order
observed at its own check frequencies; and A_inf, the omega = inf radiation problem on the
same four meshes (:func:`_a_inf_record`):

1. *compute*: Capytaine (direct method, dofs Pitch and Roll about the CoG) on the meshes
   :data:`MESHES` (panel sizes [m]) at every frequency, the coarsest also at the 79
   midpoints between them, plus the check mesh :data:`CHECK_MESH` at :data:`CHECK_IDX`;
   each (mesh, frequency) result is one JSON file in the cache folder, so an interrupted
   run resumes where it stopped (:func:`tasks` gives the order);
2. *build*: per column (A55, B55, A44, B44 and the complex pitch excitation X5, real and
   imaginary parts), the order ``p`` observed in the asymptotic range (the finer triple:
   the two finest meshes and the check mesh, at the check frequencies; the coarse
   triple's order, about 1.6 against 2, is recorded, not used), its median, and the
   Richardson extrapolation of the two finest meshes with it at every frequency; the
   remaining error is estimated (i) from the spread of ``p`` and (ii) by how far the
   three-mesh extrapolation moved when its triple moved one mesh finer (a bias where it
   has one sign); then the table's interpolant is measured against Capytaine at the
   midpoints (:func:`interpolation_check`); writes

* ``gyrowave/data/hydro_default.csv``: columns ``omega`` [rad/s], ``added_mass`` A55
  [kg m^2], ``radiation_damping`` B55 [N m s], ``excitation_amplitude`` [N m per m of
  wave amplitude], ``excitation_phase`` [rad] (``M(t) = a * amp * cos(omega t + phase)``),
  ``roll_added_mass`` A44 [kg m^2], ``roll_radiation_damping`` B44 [N m s];
* ``gyrowave/data/hydro_default.json``: provenance (inputs, meshes, observed orders,
  estimated remaining errors and biases, the interpolation error between nodes with the
  midpoint reference values, the measured roll excitation, Capytaine version, date).

Usage::

    OMP_NUM_THREADS=1 nice -n 10 python tools/make_hydro_table.py [--cache DIR]
        [--out-dir DIR] [--stage compute|build|all] [--full]

By default the first band is reused as shipped (its CSV lines verbatim, its convergence
record unchanged) and only the extension, A_inf and the coarsest mesh at every node and
midpoint (the interpolation check of the whole table) are computed: about 25 min on the
shared machine (2026-12-18: 0.04 m 1.3-2.8 s, 0.028 m 4-12 s, 0.02 m 10-25 s, 0.014 m
~100 s a frequency, OMP_NUM_THREADS=1, nice -n 19). ``--full`` computes and rebuilds the
first band too (the whole table from an empty cache, as below).

The first band: about 19 min on one idle core of a 2-core machine (0.04: 1.2 s, 0.028: 3.2 s, 0.02:
6.6 s, 0.014: 26 s a frequency, measured with Capytaine 3.0.0); the finer meshes at the
midpoints (last in :func:`tasks`, a further 13 min) are optional: the build uses them
where present. On the shared machine, loaded by other work, 1 to 4 times slower
(2026-12-17: 0.028 m 10-33 s, 0.02 m 24-65 s a frequency).
"""

from __future__ import annotations

import argparse
import gc
import json
import platform
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from gyrowave.hydro import bem  # noqa: E402
from gyrowave.hydro.convergence import (  # noqa: E402
    effective_size,
    observed_order,
    richardson,
)
from gyrowave.hydro.spline import spline  # noqa: E402
from gyrowave.hydro.table import INTERPOLATION, from_columns, write_csv  # noqa: E402

#: Panel sizes [m] of the Richardson sequence, coarse to fine (1080, 2184, 4320 panels).
MESHES = (0.04, 0.028, 0.02)
#: A finer mesh (8624 panels) at a few frequencies, to check the extrapolation.
CHECK_MESH = 0.014
CHECK_IDX = (20, 38, 48, 60)
#: The check mesh in the extension (indices into :data:`gyrowave.hydro.bem.HIGH_OMEGAS`:
#: 10, 12 and 14 rad/s, where B55 is still 19 %, 3 % and 0.3 % of its peak).
HIGH_CHECK_IDX = (7, 15, 25)
#: The infinite frequency (omega = inf) in the cache and in :func:`tasks`.
INF = float("inf")
#: Hull of the shipped table (Table I, default submergence) [m].
HULL = dict(length=2.0, diameter=0.243, submergence=0.3, vcg_from_top=0.133,
            lcg_from_bow=1.0)
RHO, G = 1025.0, 9.81
#: Where a column counts as significant (its relative errors are quoted there), as a
#: fraction of the column's largest magnitude: below it B55 < 0.04 N m s and
#: |X5| < 9 N m/m, immaterial next to the PTO and the peak excitation; at the lowest
#: frequencies B55 is 1e-13, at BEM round-off, and has no meaningful relative error.
SIGNIFICANT = {"A55": 0.0, "B55": 1e-3, "A44": 0.0, "B44": 1e-3, "X5": 1e-2}
COLUMNS = ("A55", "B55", "A44", "B44", "X5")
#: The order is measured where the coarsest and finest meshes differ by at least this
#: relative amount (A55 near 6.1 rad/s changes by 3e-4 only: its observed order, 0.2,
#: says nothing about the convergence).
MEASURABLE = 1e-3


def _key(h, omega):
    return f"h{h:.4f}_winf.json" if omega == INF else f"h{h:.4f}_w{omega:.6f}.json"


def compute_point(h, omega, cache: Path) -> dict:
    """One Capytaine run (one mesh, one frequency), cached as JSON; ``omega`` = inf: the
    infinite-frequency radiation problem (:func:`gyrowave.hydro.bem.compute_infinite_frequency`,
    A55 and A44 only)."""
    path = cache / _key(h, omega)
    if path.exists():
        return json.loads(path.read_text())
    t0 = time.perf_counter()
    if omega == INF:
        r = bem.compute_infinite_frequency(panel_size=h, rho=RHO, g=G, roll=True,
                                           method=bem.DEFAULT_METHOD, **HULL)
        out = {"panel_size_m": h, "omega": "inf", "nb_panels": r["nb_panels"],
               "area_m2": r["area_m2"], "method": r["method"], "A55": r["A55_inf"],
               "A44": r["A44_inf"], "time_s": round(time.perf_counter() - t0, 2)}
        path.write_text(json.dumps(out))
        return out
    ds = bem.compute_dataset([omega], panel_size=h, rho=RHO, g=G, roll=True,
                             method=bem.DEFAULT_METHOD, **HULL)
    dt = time.perf_counter() - t0
    t = bem.table_from_dataset(ds)
    x5 = t["excitation_amplitude"][0] * np.exp(1j * t["excitation_phase"][0])
    f4 = bem.roll_excitation(ds)[0]
    out = {"panel_size_m": h, "omega": float(omega), "nb_panels": ds.attrs["gyrowave_nb_panels"],
           "area_m2": ds.attrs["gyrowave_mesh_area_m2"], "method": ds.attrs["gyrowave_method"],
           "A55": float(t["added_mass"][0]), "B55": float(t["radiation_damping"][0]),
           "A44": float(t["roll_added_mass"][0]), "B44": float(t["roll_radiation_damping"][0]),
           "X5_re": float(x5.real), "X5_im": float(x5.imag),
           "F4_abs": float(abs(f4)), "time_s": round(dt, 2),
           "capytaine_version": ds.attrs["gyrowave_capytaine_version"],
           "capytaine_settings": {k: str(v) for k, v in ds.attrs.items()
                                  if not k.startswith("gyrowave_")}}
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(out))
    tmp.replace(path)
    return out


def midpoints(omegas=None) -> np.ndarray:
    """The midpoints between consecutive table frequencies [rad/s] (of ``omegas``; default
    the whole table, 111 of them), where the interpolant is checked against Capytaine
    (:func:`stage_build`)."""
    w = np.asarray(bem.DEFAULT_OMEGAS if omegas is None else omegas, dtype=float)
    return 0.5 * (w[:-1] + w[1:])


def _low_tasks():
    """The first band's tasks, in the order the table of 2026-12-18 computed them."""
    w = [float(x) for x in bem.LOW_OMEGAS]
    n = len(w)
    mid = [float(x) for x in midpoints(bem.LOW_OMEGAS)]
    first = sorted(set(range(0, n, 4)) | {n - 1})
    second = [i for i in range(0, n, 2) if i not in first]
    rest = [i for i in range(n) if i not in first and i not in second]
    out = [(MESHES[0], x) for x in w + mid]
    for idx in (first, second):
        out += [(h, w[i]) for h in MESHES[1:] for i in idx]
    out += [(CHECK_MESH, w[i]) for i in CHECK_IDX]
    out += [(h, w[i]) for h in MESHES[1:] for i in rest]
    out += [(h, x) for h in MESHES[1:] for x in mid]
    return out


def tasks(low=True):
    """(panel size, frequency [rad/s]) in the order computed. The extension (8.25 to 16
    rad/s) and A_inf first: every node on the three meshes (coarse to fine), omega = inf on
    them and the check mesh, the check mesh at :data:`HIGH_CHECK_IDX`, the coarsest mesh
    at the midpoints from 8 rad/s up and at the first band's nodes and midpoints (the
    interpolation check of the whole table). With ``low``, then the first band: every
    table frequency and midpoint on the coarsest mesh; the finer two meshes at every
    fourth frequency and the last, then at every other one; the check mesh; the remaining
    frequencies and the midpoints on the finer two (so a partial cache is useful early:
    see :func:`stage_build`)."""
    hi = [float(x) for x in bem.HIGH_OMEGAS]
    out = [(h, x) for h in MESHES for x in hi]
    out += [(h, INF) for h in MESHES + (CHECK_MESH,)]
    out += [(CHECK_MESH, hi[i]) for i in HIGH_CHECK_IDX]
    top = np.concatenate([bem.LOW_OMEGAS[-1:], bem.HIGH_OMEGAS])
    out += [(MESHES[0], float(x)) for x in midpoints(top)]
    out += [(MESHES[0], float(x)) for x in np.concatenate([bem.LOW_OMEGAS,
                                                           midpoints(bem.LOW_OMEGAS)])]
    if low:
        out += [t for t in _low_tasks() if t not in out]
    return out


def _compute_points(cache: Path, h: float, omegas: list[float]) -> None:
    for w in omegas:
        r = compute_point(h, w, cache)
        print(f"h={h} m ({r['nb_panels']} panels) omega={w:.4f} rad/s: {r['time_s']} s",
              flush=True)
        gc.collect()


def stage_compute(cache: Path, low: bool = False) -> None:
    """Every task of :func:`tasks` not in the cache, a few at a time in a fresh Python
    process: Capytaine keeps memory across solves (measured: +0.3 to 0.5 GB a solve at
    4320 panels, even after ``gc.collect()``), which a finer mesh would turn into GBs."""
    import subprocess

    cache.mkdir(parents=True, exist_ok=True)
    todo = [(h, w) for h, w in tasks(low) if not (cache / _key(h, w)).exists()]
    print(f"{len(todo)} of {len(tasks(low))} (mesh, frequency) runs to do", flush=True)
    while todo:
        h = todo[0][0]
        per = 1 if h <= 0.015 else 4 if h <= 0.02 else 10
        batch = [w for hh, w in todo[:per] if hh == h]
        subprocess.run([sys.executable, __file__, "--stage", "points", "--cache", str(cache),
                        "--h", repr(h), "--omegas", ",".join(map(repr, batch))], check=True)
        todo = todo[len(batch):]


def _load(cache: Path, h, omegas):
    """Columns at the frequencies ``omegas`` [rad/s] on mesh ``h``, the mesh's effective
    panel size, its first record and the summed solve time [s]."""
    rows = [json.loads((cache / _key(h, float(w))).read_text()) for w in omegas]
    cols = {c: np.array([r[c] for r in rows]) for c in ("A55", "B55", "A44", "B44")}
    cols["X5"] = np.array([r["X5_re"] + 1j * r["X5_im"] for r in rows])
    cols["F4_abs"] = np.array([r["F4_abs"] for r in rows])
    meta = rows[0]
    return cols, effective_size(meta["area_m2"], meta["nb_panels"]), meta, sum(
        r["time_s"] for r in rows)


def _load_w(cache: Path, h, omegas):
    """Columns at the frequencies ``omegas`` on mesh ``h`` (X5 complex, in the table's
    phase convention, as :func:`compute_point` stores it) and the mesh's panel count."""
    rows = [json.loads((cache / _key(h, float(w))).read_text()) for w in omegas]
    cols = {c: np.array([r[c] for r in rows]) for c in ("A55", "B55", "A44", "B44")}
    cols["X5"] = np.array([r["X5_re"] + 1j * r["X5_im"] for r in rows])
    cols["nb_panels"] = rows[0]["nb_panels"]
    return cols


def _done(cache: Path, h, omegas):
    """Indices of ``omegas`` computed on mesh ``h``."""
    return [i for i, w in enumerate(omegas) if (cache / _key(h, float(w))).exists()]


def _parts(col, values):
    """Real observations of a column (real and imaginary parts of the excitation)."""
    return [values.real, values.imag] if col == "X5" else [values]


def _rel_err(col, approx, ref, scale=None):
    """Relative error where the column is significant (see :data:`SIGNIFICANT`)."""
    scale = np.abs(ref).max() if scale is None else scale
    sig = np.abs(ref) >= SIGNIFICANT[col] * scale
    return float(np.max(np.abs(approx[sig] - ref[sig]) / np.abs(ref[sig])))


def _sample(col, values):
    if col == "X5":
        return [[float(v.real), float(v.imag)] for v in values]
    return [float(v) for v in values]


#: Where the interpolation error between nodes is quoted relative, as a fraction of the
#: column's largest value: B55 and B44 from 1e-8 of their peaks (B55 > 4.5e-7 N m s,
#: above about 0.8 rad/s; below, the coarse mesh's B55 is 1e-14 of its peak at 0.2 rad/s,
#: round-off), |X5| from 1e-3 (its zero near 0.31 rad/s, where a relative error has no
#: meaning: there the error is quoted relative to the peak); A55, A44 everywhere.
INTERP_FLOOR = {"A55": 0.0, "B55": 1e-8, "A44": 0.0, "B44": 1e-8, "X5": 1e-3}
#: Required interpolation error between nodes (relative, above :data:`INTERP_FLOOR`).
INTERP_TARGET = 5e-3


#: Above their peak frequency, the dampings are quoted relative only down to this fraction
#: of their peaks: below it (B55 above about 13 rad/s, under 0.45 N m s) the BEM's values
#: carry noise of 1 to a few % (second differences of log B of +-2 to 10 % with random signs
#: node to node, on every mesh, at 0.125 rad/s spacing; the wave term of the Green function
#: is exponentially small there), which no interpolant follows (the spline's error against
#: the reference: 3.9 % at 0.25 rad/s spacing and the same at 0.125, where a smooth column
#: would gain 16 times); there the error is quoted relative to the peak
#: (``max_error_below_that_over_max``: 3.9e-5 for B55).
INTERP_FLOOR_ABOVE_PEAK = {"B55": 1e-2, "B44": 1e-2}


def _interp_errors(col, approx, ref, omega):
    """(max relative error where quoted, where, the mask): above :data:`INTERP_FLOOR`, and
    above the peak frequency above :data:`INTERP_FLOOR_ABOVE_PEAK` (``omega`` [rad/s])."""
    big = np.abs(ref) >= INTERP_FLOOR[col] * np.abs(ref).max()
    if col in INTERP_FLOOR_ABOVE_PEAK:
        past = np.asarray(omega) > np.asarray(omega)[int(np.argmax(np.abs(ref)))]
        big &= ~past | (np.abs(ref) >= INTERP_FLOOR_ABOVE_PEAK[col] * np.abs(ref).max())
    rel = np.where(big, np.abs(approx - ref) / np.abs(ref), 0.0)
    return float(rel.max()), int(np.argmax(rel)), big


def interpolation_check(cache: Path, table, orders, hs, full) -> dict | None:
    """The table's interpolant against Capytaine at the midpoints between its nodes.

    The reference at each midpoint is the coarsest mesh there times the table's mesh
    correction (``table / coarsest`` at the nodes, a difference for the complex X5)
    interpolated by a spline; the correction's own interpolation error is measured by
    predicting every other node from the rest (a doubled spacing: conservative). Where the
    finer two meshes were computed at a midpoint, the reference is also compared with
    their Richardson extrapolation. None if the coarsest mesh lacks a midpoint."""
    omegas = np.asarray(table.omega)
    mid = midpoints()
    h0 = MESHES[0]
    if not all((cache / _key(h0, float(w))).exists() for w in mid):
        return None
    node = _load_w(cache, h0, omegas)
    at_mid = _load_w(cache, h0, mid)
    tab = table.to_columns()
    x5 = tab["excitation_amplitude"] * np.exp(1j * tab["excitation_phase"])
    tcol = {"A55": tab["added_mass"], "B55": tab["radiation_damping"],
            "A44": tab["roll_added_mass"], "B44": tab["roll_radiation_damping"], "X5": x5}
    ref, ref_err = {}, {}
    # the correction's interpolation error: every other frequency where the finer meshes
    # were computed predicted from the rest (a doubled spacing); elsewhere the table's own
    # nodes carry the same interpolated correction (stage_build)
    odd, even = full[1:-1:2], np.setdiff1d(full, full[1:-1:2])
    for col, t in tcol.items():
        if col == "X5":
            d = t - node[col]
            ref[col] = at_mid[col] + spline(omegas, d.real, mid, np) + 1j * spline(
                omegas, d.imag, mid, np)
            loo = node[col][odd] + spline(omegas[even], d.real[even], omegas[odd], np) + (
                1j * spline(omegas[even], d.imag[even], omegas[odd], np))
        else:
            f = t / node[col]
            ref[col] = at_mid[col] * spline(omegas, f, mid, np)
            loo = node[col][odd] * spline(omegas[even], f[even], omegas[odd], np)
        ref_err[col] = _interp_errors(col, loo, t[odd], omegas[odd])[0]
    # the direct extrapolation at midpoints where the finer meshes were computed
    direct = {}
    have = [k for k, w in enumerate(mid)
            if all((cache / _key(h, float(w))).exists() for h in MESHES[1:])]
    if have:
        f2, f3 = (_load_w(cache, h, mid[have]) for h in MESHES[1:])
        for col in tcol:
            ext = richardson(f2[col], f3[col], hs[1], hs[2], orders[col])
            r = ref[col][have]
            big = np.abs(r) >= INTERP_FLOOR[col] * np.abs(ref[col]).max()
            direct[col] = float(np.max(np.abs(ext[big] - r[big]) / np.abs(r[big]))) if (
                big.any()) else None
    # the table's interpolant, and linear interpolation for comparison
    a55, b55, amp, ph = table.at(mid, np)
    a44, b44 = table.roll_at(mid, np)
    got = {"A55": a55, "B55": b55, "A44": a44, "B44": b44, "X5": amp * np.exp(1j * ph)}
    lin = {c: np.interp(mid, omegas, t.real) + (1j * np.interp(mid, omegas, t.imag)
                                                 if c == "X5" else 0) for c, t in tcol.items()}
    out_cols = {}
    for col in tcol:
        e, k, big = _interp_errors(col, got[col], ref[col], mid)
        el, kl, _ = _interp_errors(col, lin[col], ref[col], mid)
        row = {"max_rel_error": round(e, 6), "at_omega": round(float(mid[k]), 4),
               "linear_max_rel_error": round(el, 5),
               "linear_at_omega": round(float(mid[kl]), 4),
               "quoted_above_fraction_of_max": INTERP_FLOOR[col],
               "quoted_above_fraction_of_max_above_peak": INTERP_FLOOR_ABOVE_PEAK.get(col),
               "max_error_below_that_over_max": round(float(np.max(np.where(
                   big, 0.0, np.abs(got[col] - ref[col]))) / np.abs(ref[col]).max()), 9),
               "reference_est_rel_error": round(ref_err[col], 6)}
        if col == "X5":
            r = ref[col][big]
            row["amplitude_max_rel_error"] = round(float(np.max(np.abs(
                np.abs(got[col][big]) / np.abs(r) - 1))), 6)
            row["phase_max_error_rad"] = round(float(np.max(np.abs(np.angle(
                got[col][big] / r)))), 6)
        if col in direct:
            row["reference_vs_direct_extrapolation_max_rel"] = (
                None if direct[col] is None else round(direct[col], 6))
        out_cols[col] = row
    print("interpolation between nodes (max rel. error, spline / linear): " + ", ".join(
        f"{c} {r['max_rel_error']:.3%} / {r['linear_max_rel_error']:.2%}"
        for c, r in out_cols.items()))
    return {
        "method": INTERPOLATION,
        "measured": f"against Capytaine at the {len(mid)} midpoints between the nodes: the "
                    f"{node['nb_panels']}-panel mesh there times the table's mesh correction "
                    "(table / that mesh at the nodes, a difference for X5) interpolated by "
                    "a spline (the table's own nodes between those where the finer meshes "
                    "were computed carry the same correction); reference_est_rel_error: "
                    "that correction's interpolation error at a doubled spacing (every "
                    "other computed node predicted from the rest: conservative), common "
                    "to the table and the reference; reference_vs_direct_extrapolation_"
                    "max_rel: the "
                    "reference against the Richardson extrapolation of the finer two "
                    "meshes at the midpoints where they were computed",
        "target_max_rel_error": INTERP_TARGET,
        "midpoints_with_direct_extrapolation": [round(float(mid[k]), 6) for k in have],
        "columns": out_cols,
        "reference": {"note": "Capytaine reference at the midpoints (see measured); X5 as "
                              "[re, im], in the table's phase convention (arg = "
                              "excitation_phase)",
                      "omegas": [float(w) for w in mid],
                      "coarse_mesh": {c: _sample(c, at_mid[c]) for c in tcol},
                      **{c: _sample(c, ref[c]) for c in tcol}},
    }


def _band_columns(cache: Path, omegas, check_idx, fallback=None) -> dict:
    """Extrapolate one band of the table (its frequencies ``omegas`` [rad/s], the check
    mesh at ``check_idx``). Where the two finer meshes were not computed (a partial
    cache), the band is the coarsest mesh plus the extrapolation's correction
    ``f_inf - f_coarsest`` interpolated by a spline in omega from the frequencies that have
    all three meshes; the error of that interpolation is measured by predicting every
    other such frequency from the rest (a doubled spacing, so conservative) and added to
    the estimate. A column whose order is not measurable on the finer triple at any check
    frequency (its meshes agree to :data:`MEASURABLE`: A55 and A44 above 8 rad/s) is
    extrapolated with ``fallback[col]`` (the first band's order) and its whole Richardson
    correction counted as error. Returns the band's columns, orders, errors and
    convergence summaries."""
    omegas = np.asarray(omegas, dtype=float)
    n = len(omegas)
    full = sorted(set.intersection(*(set(_done(cache, h, omegas)) for h in MESHES)))
    if len(full) < 5:
        raise SystemExit(f"{omegas[0]:g}-{omegas[-1]:g} rad/s: only {len(full)} frequencies "
                         "have all three meshes; run --stage compute first")
    coarse, h1, meta1, cpu = _load(cache, MESHES[0], omegas)
    data, hs, metas = [], [], []
    for h in MESHES:
        cols, he, meta, t = _load(cache, h, omegas[full])
        data.append(cols)
        hs.append(he)
        metas.append(meta)
        cpu += t if h != MESHES[0] else 0.0
    check_idx = [i for i in check_idx if i in full and i in _done(cache, CHECK_MESH, omegas)]
    if not check_idx:
        raise SystemExit(f"the check mesh ({CHECK_MESH} m) has no frequency yet; run "
                         "--stage compute first")
    check, h4, meta4, t4 = _load(cache, CHECK_MESH, omegas[check_idx])
    cpu += t4
    pos = [full.index(i) for i in check_idx]
    w_full = omegas[full]
    missing = [i for i in range(n) if i not in full]

    orders, final, errors, summaries = {}, {}, {}, {}
    for col in COLUMNS:
        scale = max(np.abs(d[col]).max() for d in data)

        def orders_on(triple, hs3, col=col, scale=scale):
            """Observed orders of ``col`` on three meshes, where significant and
            measurable (see :data:`SIGNIFICANT`, :data:`MEASURABLE`)."""
            ps = []
            for parts in zip(*(_parts(col, d) for d in triple)):
                p = observed_order(parts, hs3)
                sig = np.abs(triple[-1]) >= SIGNIFICANT[col] * scale
                if col == "X5":  # a part that is itself small carries no order information
                    sig &= np.abs(parts[-1]) >= SIGNIFICANT[col] * scale
                # nor a value the meshes change by less than MEASURABLE (converged already;
                # the differences are then dominated by cancelling error terms)
                sig &= np.abs(parts[0] - parts[-1]) >= MEASURABLE * np.abs(parts[-1])
                ps.append(p[sig & np.isfinite(p)])
            return np.concatenate(ps)

        # the coarse triple (1080, 2184, 4320 panels) at every frequency: the order the
        # former table used (about 1.6), not yet asymptotic
        ps = orders_on([d[col] for d in data], hs)
        p_coarse, p25, p75 = ((float(np.percentile(ps, q)) for q in (50, 25, 75)) if ps.size
                              else (None, None, None))
        # the finer triple (2184, 4320, 8624 panels) at the check frequencies: the order in
        # the asymptotic range, used for the extrapolation
        p_check = orders_on([data[1][col][pos], data[2][col][pos], check[col]],
                            hs[1:] + [h4])
        p_from = ("median of the orders observed on the finer triple (2184, 4320, 8624 "
                  "panels) at the check frequencies")
        if p_check.size == 0 and not (fallback and col in fallback):
            raise SystemExit(f"{col}: no measurable order on the finer triple")
        if p_check.size == 0:  # converged to MEASURABLE already: the first band's order
            p_fine = float(fallback[col])
            p_from = (f"not measurable here (the meshes agree to < {MEASURABLE:g} at every "
                      "check frequency): the first band's order")
        else:
            p_fine = float(np.median(p_check))
        ext = richardson(data[1][col], data[2][col], hs[1], hs[2], p_fine)
        # (i) the spread of the asymptotic order: the extrapolation with its extremes (with
        # no order measured, the whole correction from the finest mesh)
        spread = max(_rel_err(col, richardson(data[1][col], data[2][col], hs[1], hs[2], q),
                              ext) for q in (float(p_check.min()), float(p_check.max()))) if (
            p_check.size) else _rel_err(col, data[2][col], ext)
        # (ii) the model error the finer triple cannot see (f = f_inf + C h^p fits three
        # meshes exactly): how far the three-mesh extrapolation (each frequency with its own
        # order) moved when the triple moved one mesh finer, at the check frequencies. The
        # extrapolation of finer meshes moves less, so this bounds the table's remaining
        # error; where the move has one sign the error is a bias: the converged value lies
        # beyond, so the table is, if anything, off against the move's direction
        # (bias_at_most_rel: table minus converged, signed, at most this far)
        def three_mesh(triple, hs3):
            parts = list(zip(*(_parts(col, d) for d in triple)))
            outs = []
            for f in parts:
                q = observed_order(f, hs3)
                # where the order is not measurable (the meshes agree to MEASURABLE, or do
                # not converge monotonically) the finest mesh stands for the extrapolation
                ok = np.isfinite(q) & (np.abs(f[0] - f[2]) >= MEASURABLE * np.abs(f[2]))
                r = (hs3[1] / hs3[2]) ** np.where(ok, q, 1.0)  # richardson, per q
                outs.append(np.where(ok, f[2] + (f[2] - f[1]) / (r - 1.0), f[2]))
            return outs[0] + 1j * outs[1] if col == "X5" else outs[0]

        e_c = three_mesh([d[col][pos] for d in data], hs)
        e_f = three_mesh([data[1][col][pos], data[2][col][pos], check[col]], hs[1:] + [h4])
        sig4 = np.abs(e_f) >= SIGNIFICANT[col] * scale
        move = ((np.abs(e_f) - np.abs(e_c)) if col == "X5" else (e_f - e_c))[sig4] / np.abs(
            e_f[sig4])
        vs_check = float(np.max(np.abs(move))) if move.size else 0.0
        bias = (-float(move.max()) if np.all(move > 0) else -float(move.min())) if (
            move.size and (np.all(move > 0) or np.all(move < 0))) else None
        # the table against the three-mesh extrapolation of the finer triple there
        ext4 = e_f
        signed = ((np.abs(ext[pos]) - np.abs(ext4)) if col == "X5" else (ext[pos] - ext4))[
            sig4] / np.abs(ext4[sig4])
        # (iii) the former extrapolation (the coarse triple's order) against this one
        sigf = np.abs(ext) >= SIGNIFICANT[col] * scale
        dfor = None
        if p_coarse is not None:
            former = richardson(data[1][col], data[2][col], hs[1], hs[2], p_coarse)
            dfor = ((np.abs(former) - np.abs(ext)) / np.abs(ext) if col == "X5"
                    else (former - ext) / np.abs(ext))[sigf]
        # the whole grid: coarsest mesh + interpolated correction where the others are missing
        # (a factor for the positive real columns, which are smooth in omega; a difference
        # for the complex X5, which passes through zero near 0.31 rad/s), by the table's
        # own interpolant (a spline)
        if col == "X5":
            corr = ext - data[0][col]
            table_col = coarse[col] + (spline(w_full, corr.real, omegas, np)
                                       + 1j * spline(w_full, corr.imag, omegas, np))
        else:
            corr = ext / data[0][col]
            table_col = coarse[col] * spline(w_full, corr, omegas, np)
        table_col[full] = ext
        interp_err = 0.0
        if missing:  # each computed frequency predicted from every other one (doubled spacing)
            k = np.arange(1, len(full) - 1, 2)
            keep = np.setdiff1d(np.arange(len(full)), k)
            if col == "X5":
                pred = (spline(w_full[keep], corr.real[keep], w_full[k], np)
                        + 1j * spline(w_full[keep], corr.imag[keep], w_full[k], np))
                approx = data[0][col][k] + pred
            else:
                approx = data[0][col][k] * spline(w_full[keep], corr[keep], w_full[k], np)
            interp_err = _rel_err(col, approx, ext[k], scale)
        finest = _rel_err(col, data[2][col], ext)
        coarsest = _rel_err(col, data[0][col], ext)
        orders[col] = p_fine
        final[col] = table_col
        errors[col] = max(spread, vs_check) + interp_err
        summaries[col] = {
            "order_used": p_fine,  # full precision: the tests recompute with it
            "order_used_from": p_from,
            "observed_order_check_mesh": [round(float(x), 4) for x in p_check],
            "observed_order_coarse_triple_median": p_coarse,
            "observed_order_coarse_triple_quartiles": None if p25 is None else [
                round(p25, 3), round(p75, 3)],
            "observed_order_coarse_triple_n": int(ps.size),
            "significant_above_fraction_of_max": SIGNIFICANT[col],
            "order_measured_where_meshes_differ_by_at_least": MEASURABLE,
            "max_rel_change_finest_mesh_to_extrapolated": round(finest, 5),
            "max_rel_change_coarsest_mesh_to_extrapolated": round(coarsest, 5),
            "est_rel_error_from_order_spread": round(spread, 5),
            "move_of_three_mesh_extrapolation_rel": [round(float(x), 6) for x in move],
            "est_rel_error_from_that_move": round(vs_check, 5),
            "bias_at_most_rel": None if bias is None else round(bias, 5),
            "table_minus_finer_three_mesh_extrapolation_rel": [round(float(x), 6)
                                                               for x in signed],
            "former_extrapolation_minus_this_rel": None if dfor is None else [
                round(float(dfor.min()), 5), round(float(dfor.max()), 5)],
            "est_rel_error_of_correction_interpolation": round(interp_err, 5),
            "est_remaining_rel_error": round(errors[col], 5),
        }

    return dict(omegas=omegas, full=full, missing=missing, coarse=coarse, data=data, hs=hs,
                metas=metas, check=check, h4=h4, meta4=meta4, check_idx=check_idx, pos=pos,
                cpu=cpu, orders=orders, final=final, errors=errors, summaries=summaries)


def _band_table(b) -> dict:
    """A band's table columns (the CSV's) from :func:`_band_columns`."""
    final = b["final"]
    return {"omega": b["omegas"], "added_mass": final["A55"],
            "radiation_damping": final["B55"], "excitation_amplitude": np.abs(final["X5"]),
            "excitation_phase": np.angle(final["X5"]), "roll_added_mass": final["A44"],
            "roll_radiation_damping": final["B44"]}


def _convergence_record(b) -> dict:
    """The band's convergence record: meshes, orders, errors, samples (JSON)."""
    omegas, full, missing = b["omegas"], b["full"], b["missing"]
    meta4, check_idx, pos, data = b["meta4"], b["check_idx"], b["pos"], b["data"]
    summaries = b["summaries"]
    return {
            "meshes": [{"panel_size_m": m["panel_size_m"], "nb_panels": m["nb_panels"],
                        "area_m2": m["area_m2"], "h_eff_m": round(he, 6),
                        "frequencies": len(omegas) if k == 0 else len(full)}
                       for k, (m, he) in enumerate(zip(b["metas"], b["hs"]))],
            "extrapolated_omegas": "all" if not missing else [float(w) for w in omegas[full]],
            "interpolated_correction_omegas": [float(omegas[i]) for i in missing],
            "check_mesh": {"panel_size_m": meta4["panel_size_m"],
                           "nb_panels": meta4["nb_panels"], "area_m2": meta4["area_m2"],
                           "h_eff_m": round(b["h4"], 6),
                           "omegas": [float(omegas[i]) for i in check_idx]},
            "columns": summaries,
            "samples": {
                "note": "values at the check frequencies on each mesh (coarse to fine, then "
                        "the check mesh); X5 as [re, im]: the observed order and the "
                        "extrapolation can be recomputed from them (tests/test_table.py)",
                "omegas": [float(omegas[i]) for i in check_idx],
                **{col: {"meshes": [_sample(col, d[col][pos]) for d in data],
                         "check_mesh": _sample(col, b["check"][col])} for col in COLUMNS},
            },
            "est_remaining_rel_error": {c: summaries[c]["est_remaining_rel_error"]
                                        for c in COLUMNS},
        }


def _low_provenance(b) -> dict:
    """The provenance of the table's first band (0.2-8 rad/s), as the table had it before
    the extension: the record the rest is added to (:func:`stage_build`)."""
    final, data, coarse = b["final"], b["data"], b["coarse"]
    metas, b55 = b["metas"], b["final"]["B55"]
    f4_ratio = max(float(np.max(d["F4_abs"] / np.abs(d["X5"]).max())) for d in data + [coarse])
    provenance = {
        "description": "Pitch (and roll) hydrodynamics of the gyrowave AUV hull (capsule), "
                       "computed with Capytaine (direct method) on three meshes and "
                       "Richardson-extrapolated with the measured order, by "
                       "tools/make_hydro_table.py",
        "columns": {
            "omega": "angular frequency [rad/s]",
            "added_mass": "pitch added mass A55 about the CoG [kg m^2]",
            "radiation_damping": "pitch radiation damping B55 about the CoG [N m s]",
            "excitation_amplitude": "|X5|, pitch wave-excitation moment per metre of wave "
                                    "amplitude [N m / m]",
            "excitation_phase": "phase [rad]: M(t) = a * excitation_amplitude * "
                                "cos(omega t + excitation_phase), wave crest at x = 0 "
                                "at t = 0; equals -arg(F) of Capytaine's exp(-i omega t) "
                                "complex amplitude",
            "roll_added_mass": "roll added mass A44 about the CoG [kg m^2]",
            "roll_radiation_damping": "roll radiation damping B44 about the CoG [N m s]",
        },
        "inputs": {
            **{f"{k}_m": v for k, v in HULL.items()},
            "rotation_centre_m": [float(c) for c in bem.centre_of_gravity(**HULL)],
            "rho_kg_m3": RHO,
            "g_m_s2": G,
            "wave_direction_rad": float(bem.HEAD_WAVE_DIRECTION),
            "wave_direction_note": "pi = head waves propagating toward -x (bow at +x)",
            "water_depth": "infinite",
            "omegas": "numpy.linspace(0.2, 8.0, 80)",
            "method": bem.DEFAULT_METHOD,
        },
        "convergence": {
            "model": "f(h) = f_inf + C h^p, h = sqrt(mesh area / panels); p observed on "
                     "the finer triple (2184, 4320 and the check mesh's 8624 panels) at the "
                     "check frequencies where the column is significant and measurable "
                     "(X5: real and imaginary parts), its median used (the asymptotic "
                     "range: the coarse triple's order, about 1.6, is recorded, not used); "
                     "f_inf = Richardson extrapolation of the two finest meshes of the "
                     "sequence (2184, 4320 panels) at every frequency; the excitation is "
                     "extrapolated as a complex number (real and imaginary parts). The "
                     "remaining error: the larger of the extrapolation's change over the "
                     "finer triple's orders and its difference from the same extrapolation "
                     "one mesh finer (4320, 8624 panels), stated as a bias (bias_rel: the "
                     "table minus the finer extrapolation, relative) where that difference "
                     "has one sign at every check frequency",
            **_convergence_record(b),
        },
        "roll": {
            "roll_excitation_max_over_max_pitch_excitation": f4_ratio,
            "roll_excitation_note": "|F4| in head waves, every mesh and frequency, relative "
                                    "to max |X5|: zero by symmetry (round-off)",
            "b44_max_over_b55_max": float(np.abs(final["B44"]).max() / np.abs(b55).max()),
        },
        "nb_panels": metas[0]["nb_panels"],
        "capytaine_version": metas[0]["capytaine_version"],
        "capytaine_settings": metas[-1]["capytaine_settings"],
        "date_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "compute_time_s": round(b["cpu"], 1),
        "python": platform.python_version(),
        "numpy": np.__version__,
    }
    return provenance


#: How far the finer triple's observed order of A_inf may be from the coarse triple's (a
#: factor) for it to be used (:func:`_a_inf_record`).
ORDER_AGREEMENT = 1.5


def _a_inf_record(cache: Path, band_orders: dict, fallback: dict) -> dict:
    """A_inf (A55 and A44 at omega = inf) on the three meshes and the check mesh, Richardson-
    extrapolated like the table: the order observed on the finer triple (2184, 4320, 8624
    panels), the two finest meshes of the sequence extrapolated with it; the remaining
    error, the larger of (i) the extrapolation's change over the orders the table's column
    observed at its check frequencies (``band_orders``: col -> list) and (ii) the move of the
    three-mesh extrapolation from the coarse triple to the finer one. The finer triple's
    order counts as the asymptotic one where it agrees with the coarse triple's within a
    factor :data:`ORDER_AGREEMENT` (A55: 1.38 and 1.49); where it does not (A44: 0.41 and
    1.1, its meshes differing by 1e-3 only: still changing how they converge), the
    first band's order is used (``fallback``: col -> order) and the whole correction from the
    finest mesh is counted as error."""
    rows = [json.loads((cache / _key(h, INF)).read_text()) for h in MESHES + (CHECK_MESH,)]
    hs = [effective_size(r["area_m2"], r["nb_panels"]) for r in rows]
    out = {"problem": "Capytaine RadiationProblem(omega=inf, water_depth=inf): the free "
                      "surface is a zero-potential plane (no waves), the added mass the "
                      "Cummins equation's A_inf; direct method, dofs Pitch and Roll about "
                      "the CoG, by gyrowave.hydro.bem.compute_infinite_frequency",
           "meshes": [{"panel_size_m": r["panel_size_m"], "nb_panels": r["nb_panels"],
                       "area_m2": r["area_m2"], "h_eff_m": round(h, 6)}
                      for r, h in zip(rows, hs)],
           "compute_time_s": round(sum(r["time_s"] for r in rows), 1)}
    for col in ("A55", "A44"):
        f = np.array([r[col] for r in rows])
        p_fine = float(observed_order(f[1:], hs[1:]))
        p_coarse = float(observed_order(f[:3], hs[:3]))
        if not np.isfinite(p_fine):
            raise SystemExit(f"{col} at omega = inf: no measurable order on the finer triple "
                             f"({f[1:]})")
        agree = np.isfinite(p_coarse) and 1 / ORDER_AGREEMENT <= p_fine / p_coarse <= (
            ORDER_AGREEMENT)
        p_used = p_fine if agree else float(fallback[col])
        ext = float(richardson(f[1], f[2], hs[1], hs[2], p_used))
        three_c = float(richardson(f[1], f[2], hs[1], hs[2], p_coarse))
        three_f = float(richardson(f[2], f[3], hs[2], hs[3], p_fine))
        move = (three_f - three_c) / abs(three_f)
        qs = list(band_orders[col]) + [p_used]
        spread = max(abs(float(richardson(f[1], f[2], hs[1], hs[2], q)) - ext) / abs(ext)
                     for q in (min(qs), max(qs)))
        if not agree:  # no asymptotic order: the whole correction is uncertain
            spread = max(spread, abs(f[2] - ext) / abs(ext), abs(three_f - ext) / abs(ext))
        out[col] = {
            "value_kg_m2": ext,
            "meshes_kg_m2": [float(x) for x in f],
            "observed_order_finer_triple": p_fine,
            "observed_order_coarse_triple": p_coarse,
            "order_used": p_used,
            "order_used_from": "observed on the finer triple (2184, 4320, 8624 panels)" if (
                agree) else (f"the first band's: the finer triple's order is not within a "
                             f"factor {ORDER_AGREEMENT:g} of the coarse triple's"),
            "three_mesh_extrapolation_coarse_triple": three_c,
            "three_mesh_extrapolation_finer_triple": three_f,
            "move_of_three_mesh_extrapolation_rel": round(move, 7),
            "est_rel_error_from_order_spread": round(spread, 6),
            "orders_for_spread": [round(float(q), 4) for q in (min(qs), max(qs))],
            "max_rel_change_finest_mesh_to_extrapolated": round(abs(f[2] - ext) / ext, 6),
            "max_rel_change_coarsest_mesh_to_extrapolated": round(abs(f[0] - ext) / ext, 6),
            "est_remaining_rel_error": round(max(spread, abs(move)), 6),
        }
    return out


def _shipped_low():
    """The first band (0.2-8 rad/s) as shipped: its CSV lines (verbatim), its columns and
    the provenance it came with (the extension's keys dropped)."""
    data = REPO / "gyrowave" / "data"
    text = (data / "hydro_default.csv").read_text().splitlines()
    header, body = text[0], [ln for ln in text[1:] if ln.strip()]
    names = header.split(",")
    rows = [ln for ln in body if float(ln.split(",")[0]) <= float(bem.LOW_OMEGAS[-1])]
    vals = np.array([[float(x) for x in ln.split(",")] for ln in rows])
    if len(rows) != len(bem.LOW_OMEGAS) or not np.array_equal(vals[:, 0], bem.LOW_OMEGAS):
        raise SystemExit("the shipped table's first band is not bem.LOW_OMEGAS")
    prov = json.loads((data / "hydro_default.json").read_text())
    prov["convergence"].pop("extension", None)
    for k in ("infinite_frequency", "extension", "interpolation"):
        prov.pop(k, None)
    return header, rows, {c: vals[:, i] for i, c in enumerate(names)}, prov


def _extension_record(high) -> dict:
    """The extension's convergence record, with the wavelength its meshes resolve."""
    top = float(high["omegas"][-1])
    lam = 2 * np.pi * G / top**2
    return {
        "omegas": "numpy.linspace(8.25, 13.5, 22) and numpy.linspace(13.625, 16.0, 20) "
                  "(gyrowave.hydro.bem.HIGH_OMEGAS)",
        "model": "as the first band's (convergence.model), with the order observed on the "
                 "finer triple at the extension's check frequencies and used for it",
        **_convergence_record(high),
        "wavelength": {
            "at_omega_rad_s": top, "wavelength_m": lam,
            "panels_per_wavelength": {str(m["panel_size_m"]): round(lam / m["panel_size_m"], 2)
                                      for m in high["metas"]},
            "note": "Capytaine's own criterion (largest panel radius < wavelength / 8) holds "
                    "on every mesh up to 16 rad/s (the 0.04 m mesh's 0.028 m radius: "
                    "wavelength / 8.6 at 16 rad/s; it warns from about 16.6 rad/s); the "
                    "observed orders at 10-14 rad/s are in the columns"},
    }


def stage_build(cache: Path, out_dir: Path, reuse_low: bool = True) -> dict:
    """Extrapolate and write the table: the first band (0.2-8 rad/s) from the cache, or,
    with ``reuse_low`` (or where the cache lacks it), as shipped, unchanged; the extension
    (8.25-16 rad/s) and A_inf from the cache; then the interpolation check of the whole
    table. Writes the CSV and JSON in ``out_dir``."""
    low_full = set.intersection(*(set(_done(cache, h, bem.LOW_OMEGAS)) for h in MESHES))
    low_rows = None
    if reuse_low or len(low_full) < 5 or not _done(cache, CHECK_MESH, bem.LOW_OMEGAS):
        header, low_rows, low_cols, provenance = _shipped_low()
        ext_w = provenance["convergence"]["extrapolated_omegas"]
        full_low = (list(range(len(bem.LOW_OMEGAS))) if ext_w == "all" else
                    [int(np.argmin(np.abs(bem.LOW_OMEGAS - w))) for w in ext_w])
        low_orders = {c: provenance["convergence"]["columns"][c]["observed_order_check_mesh"]
                      for c in COLUMNS}
        low_p = {c: provenance["convergence"]["columns"][c]["order_used"] for c in COLUMNS}
        high = _band_columns(cache, bem.HIGH_OMEGAS, HIGH_CHECK_IDX, fallback=low_p)
        orders, hs = high["orders"], high["hs"]
    else:
        low = _band_columns(cache, bem.LOW_OMEGAS, CHECK_IDX)
        provenance = _low_provenance(low)
        low_cols = from_columns(_band_table(low), "capytaine").to_columns()
        full_low = low["full"]
        low_orders = {c: low["summaries"][c]["observed_order_check_mesh"] for c in COLUMNS}
        orders, hs = low["orders"], low["hs"]
        high = _band_columns(cache, bem.HIGH_OMEGAS, HIGH_CHECK_IDX, fallback=low["orders"])
    hi_cols = _band_table(high)
    table = {c: np.concatenate([low_cols[c], hi_cols[c]]) for c in hi_cols}
    shipped = from_columns(table, "capytaine")
    n_low = len(bem.LOW_OMEGAS)
    full = list(full_low) + [n_low + i for i in high["full"]]
    band_orders = {c: low_orders[c] + high["summaries"][c]["observed_order_check_mesh"]
                   for c in ("A55", "A44")}
    provenance["inputs"]["omegas"] = ("numpy.linspace(0.2, 8.0, 80), then "
                                      "gyrowave.hydro.bem.HIGH_OMEGAS (8.25 to 16 rad/s)")
    provenance["convergence"]["extension"] = _extension_record(high)
    provenance["infinite_frequency"] = _a_inf_record(
        cache, band_orders, {c: provenance["convergence"]["columns"][c]["order_used"]
                             for c in ("A55", "A44")})
    f4 = float(np.max(high["coarse"]["F4_abs"]) / np.abs(table["excitation_amplitude"]).max())
    roll = provenance["roll"]
    roll["roll_excitation_max_over_max_pitch_excitation"] = max(
        roll["roll_excitation_max_over_max_pitch_excitation"], f4)
    roll["b44_max_over_b55_max"] = float(np.abs(table["roll_radiation_damping"]).max()
                                         / np.abs(table["radiation_damping"]).max())
    provenance["extension_compute_time_s"] = round(
        high["cpu"] + provenance["infinite_frequency"]["compute_time_s"], 1)
    provenance["extension_date_utc"] = datetime.now(UTC).isoformat(timespec="seconds")
    check = interpolation_check(cache, shipped, orders, hs, np.asarray(full))
    if check is not None:
        provenance["interpolation"] = check
    out_dir.mkdir(parents=True, exist_ok=True)
    csv_path, json_path = out_dir / "hydro_default.csv", out_dir / "hydro_default.json"
    write_csv(shipped, csv_path)
    if low_rows is not None:  # the first band's lines verbatim (the CSV round trip of the
        lines = csv_path.read_text().splitlines()  # phase may move its last bit)
        csv_path.write_text("\n".join([lines[0]] + low_rows + lines[1 + n_low:]) + "\n")
    with open(json_path, "w", encoding="utf-8") as fh:
        json.dump(provenance, fh, indent=2)
        fh.write("\n")
    a = provenance["infinite_frequency"]["A55"]
    print(f"wrote {csv_path} and {json_path}: extension orders "
          + ", ".join(f"{c} {high['orders'][c]:.2f}" for c in COLUMNS)
          + "; est. remaining error " + ", ".join(f"{c} {high['errors'][c]:.2%}"
                                                  for c in COLUMNS)
          + f"; A_inf {a['value_kg_m2']:.4f} kg m^2 (order {a['order_used']:.2f}, "
          f"est. {a['est_remaining_rel_error']:.3%})")
    return provenance


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out-dir", type=Path, default=REPO / "gyrowave" / "data")
    parser.add_argument("--cache", type=Path, default=REPO / "build" / "hydro_cache",
                        help="folder of the per-(mesh, frequency) results (resumable)")
    parser.add_argument("--stage", choices=("compute", "build", "all", "points"),
                        default="all")
    parser.add_argument("--full", action="store_true",
                        help="also compute and rebuild the first band (0.2-8 rad/s; about "
                             "40 min) instead of reusing the shipped one")
    parser.add_argument("--h", type=float, help=argparse.SUPPRESS)  # --stage points
    parser.add_argument("--omegas", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.stage == "points":
        _compute_points(args.cache, args.h, [float(w) for w in args.omegas.split(",")])
        return 0
    if args.stage in ("compute", "all"):
        stage_compute(args.cache, low=args.full)
    if args.stage in ("build", "all"):
        stage_build(args.cache, args.out_dir, reuse_low=not args.full)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

