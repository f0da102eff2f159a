"""The sweep engine: a grid of cells, cut into chunks, solved by vmap, committed to a cube.

Each chunk is one call of the compiled, vmapped one-trajectory solve
(:func:`gyrowave.solvers.batch.solve_batch`) that reduces every trajectory to its metrics inside the
solve. Every chunk has the same number of cells, ``chunk_size`` (the last one is padded by
repeating its last cell), and every call a multiple of
:data:`gyrowave.solvers.batch.LANE_MULTIPLE` lanes, so a sweep compiles once and a cell equals
``gyrowave simulate`` of the same point bit for bit whatever the chunk size.

Order. With the fixed-step exprk4 every cell costs the same and cells keep the grid's order
(chunks are runs of neighbouring cells). Under an adaptive solver the grid is cut into
blocks of :data:`ORDER_BLOCK_CELLS` cells (a multiple of the chunk size; the whole grid if
it is smaller) and within each block the cells are processed in order of a cost estimate
(the stiffness rate B_g / J plus the coupled precession-pitch frequency), so lanes of one
chunk take similar numbers of steps. Ordering within blocks, not over the whole grid,
keeps planning memory bounded: a grid of more than one block is sorted less well than a
global sort would (cells of similar cost in different blocks do not share chunks). The
order is a pure function of the grid, the settings and the table; its rule and SHA-256 are
stored in the cube and a resume must match them, so a resumed sweep forms exactly the same
chunks and gives bit-identical results.

Memory. Nothing is held over the whole grid: planning, the cross-cell edge check
(:func:`gyrowave.edge.check_cells`, block by block) and the order work one block at a time,
the cube is created chunked with fill values, at most ``2 x threads`` chunks (or ``2 x`` the Dask
workers' threads) are submitted at a time, and each result is released once committed. A
grid the disk cannot hold is refused, sizes named, before any work.

Interruption. Ctrl-C (or any error) stops promptly: chunks not started are cancelled, the
ones in flight finish and are committed, the timings are recorded, and
:class:`SweepInterrupted` (for Ctrl-C) is raised; ``gyrowave sweep ... --resume``
completes the cube. The command line prints how and exits with 130.

Executors: ``local`` (in-process, the default: chunks on a thread per CPU of this process's
affinity mask) or ``dask`` (chunks become tasks on the workers of an existing cluster,
``scheduler=ADDRESS``, or of a local one, ``workers=N``); either way this process is the
only writer of the cube (:mod:`gyrowave.study.executors`). The planning and the dry run
are :mod:`gyrowave.study.plan`'s (re-exported here: ``plan_sweep``, ``estimate_sweep``,
``estimate_lines``, ``table_digest``, ``available_cpus``).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from ..config import Config, ConfigError
from ..hydro.table import HydroTable
from ..progress import Progress
from ..solvers.solve import METRICS, SolverSettings, not_settled
from ..solvers.status import STATUS_OK, STATUS_OUTSIDE_MODEL, STATUS_TEXT
from . import cube
from .executors import interrupt_guard, run_dask, run_local
from .grid import SweepSpec
from .plan import (  # noqa: F401  (re-exported: the sweep engine's public names)
    AUTO_CHUNK_SIZE,
    ORDER_BLOCK_CELLS,
    Plan,
    available_cpus,
    estimate_lines,
    estimate_sweep,
    plan_sweep,
    table_digest,
)


class SweepInterrupted(Exception):
    """The sweep was stopped (Ctrl-C); the cube holds every chunk committed so far."""

    def __init__(self, out: Path, done: int, total: int):
        self.out, self.done, self.total = out, done, total
        super().__init__(f"interrupted: {out} holds {done} of {total} chunks; complete it "
                         "with the same command and --resume")


def _prior(writer: cube.CubeWriter) -> dict:
    a = writer.attrs()
    return {k: a.get(k, 0) for k in ("time_wall_s", "time_compile_s", "cells_computed",
                                     "runs", "time_first_chunk_s")}


def run_sweep(cfg: Config, spec: SweepSpec, out: str | Path, *, resume: bool = False,
              overwrite: bool = False, executor: str = "local", scheduler: str | None = None,
              workers: int | None = None, progress: bool | None = None,
              table: HydroTable | None = None) -> dict:
    """Run (or complete, with ``resume``) a sweep into the cube ``out``; returns a summary.

    ``workers``: for ``executor="local"`` the number of threads (default: one per CPU of
    the affinity mask), for ``"dask"`` the size of a local cluster to start (default 2)
    when no ``scheduler`` is given. ``progress``: None shows the bar only when stderr is a
    terminal. Raises :class:`ConfigError` before any work for a bad grid or a resume that
    does not match, :class:`SweepInterrupted` on Ctrl-C (after committing the chunks in
    flight).
    """
    out = Path(out)
    if executor not in ("local", "dask"):
        raise ConfigError(f"--executor {executor!r}: accepted: 'local', 'dask'")
    if not resume:  # a grid the disk cannot hold: refused before any planning
        n_t = 0
        if spec.series_every:
            n_t = len(SolverSettings.from_config(cfg).ts[::spec.series_every])
        cube.check_space(out, spec, n_t)
    # the one writer: a cube another process writes is refused here ("in use by another
    # process"); the lock passes to the CubeWriter, which releases it when it closes
    lock = cube.WriteLock(out) if out.exists() and (resume or overwrite) else None
    try:
        plan = plan_sweep(cfg, spec, table)
        if resume:
            if not out.exists():
                raise ConfigError(f"--resume: {out} does not exist; run without --resume "
                                  "first")
            cube.clear_stale_flags(out)  # a killed writer's flag (no live writer: the lock)
            cube.check_resumable(out, cfg, spec, plan.provenance())
            pending = [int(i) for i in cube.pending_chunks(out)]
        else:
            if out.exists() and not overwrite:
                raise ConfigError(f"{out} exists; pass --resume to complete it or --overwrite "
                                  "to replace it")
            cube.create(out, cfg, spec, plan.settings, plan.n_chunks, plan.table.source,
                        plan.series_times, plan.provenance())
            pending = list(range(plan.n_chunks))
    except BaseException:
        if lock is not None:
            lock.release()
        raise
    # every chunk but the last holds chunk_size cells
    last = plan.n_chunks - 1
    todo = sum(plan.chunk_size for i in pending if i != last) + (
        spec.n_cells - last * plan.chunk_size if last in pending else 0)
    bar = Progress(spec.n_cells, spec.n_cells - todo, enabled=progress)
    t0 = time.perf_counter()
    first_chunk_s = 0.0
    computed = [0, 0]  # cells, chunks
    with cube.CubeWriter(out, spec, lock=lock) as writer:
        prior = _prior(writer)

        def commit(i: int, result: dict) -> None:
            nonlocal first_chunk_s
            cells = plan.cells(i)
            n = len(cells)
            trimmed = {k: np.asarray(result[k])[:n] for k in (*METRICS, *cube.chaos_names(result),
                                                            *cube.INT_OUTPUTS)}
            series = None
            if "series" in result:
                series = {k: v[:n] for k, v in result["series"].items()}
            writer.commit(i, cells, trimmed, series)
            first_chunk_s = first_chunk_s or time.perf_counter() - t0
            computed[0] += n
            computed[1] += 1
            bar.update(n)

        stats = {"compile_s": 0.0}
        try:
            if pending:
                with interrupt_guard() as stop:  # this sweep's own stop event
                    if executor == "local":
                        run_local(plan, pending, commit, workers, stats, stop)
                    else:
                        run_dask(plan, pending, commit, scheduler, workers, stats, stop)
        except KeyboardInterrupt:
            bar.close()
            _record(writer, prior, plan, executor, time.perf_counter() - t0,
                    stats["compile_s"], computed[0], first_chunk_s)
            done = plan.n_chunks - len(pending) + computed[1]
            raise SweepInterrupted(out, done, plan.n_chunks) from None
        except BaseException as e:
            bar.close()
            _record(writer, prior, plan, executor, time.perf_counter() - t0,
                    stats["compile_s"], computed[0], first_chunk_s)
            e.add_note(f"the cube {out} keeps every chunk committed; complete it with the "
                       "same command and --resume")
            raise
        bar.close()
        wall = time.perf_counter() - t0
        _record(writer, prior, plan, executor, wall, stats["compile_s"], computed[0],
                first_chunk_s)
    summary = summarize(out, wall=wall, computed=computed[0])
    if plan.step_note:
        summary["step_note"] = plan.step_note
    return summary


def _record(writer, prior, plan, executor, wall, compile_s, cells, first_chunk_s) -> None:
    """Add this run's timings and counts to the cube's (they accumulate over runs)."""
    attrs = {"time_wall_s": float(prior["time_wall_s"]) + wall,
             "time_compile_s": float(prior["time_compile_s"]) + compile_s,
             "cells_computed": int(prior["cells_computed"]) + cells,
             "runs": int(prior["runs"]) + 1,
             "chunk_size": plan.chunk_size, "executor": executor}
    if not prior["time_first_chunk_s"] and first_chunk_s:
        attrs["time_first_chunk_s"] = first_chunk_s
    writer.set_attrs(attrs)


def summarize(path: str | Path, wall: float | None = None, computed: int | None = None) -> dict:
    """Counts, failures, cells outside the model and the best cell of a cube (where, its
    mean power and the limit there): the best over the cells of status ok only, by the net
    power where the cube holds it (``best["by"]``; with every loss off it is the mean power,
    exactly: the same cell), else by the mean power."""
    counts: dict[int, int] = {}
    best = (-np.inf, None)
    n = unsettled = partial = 0
    drift_max = 0.0  # the largest |power_drift_share| of the cells not settled
    with cube.open_h5(path) as f:
        rank = "net_power" if "net_power" in f else "mean_power"  # losses: docs/theory.md
    for sl, d in cube.blocks(path, ("status", rank, "transient_share",
                                    "power_drift_share", "window_periods")):
        status, power = d["status"], d[rank]  # one HDF5 chunk: bounded memory
        n += status.size
        # cells whose statistics window has not settled (solve.not_settled)
        flag = (status == STATUS_OK) & not_settled(d["transient_share"], d["power_drift_share"])
        unsettled += int(np.sum(flag))
        if flag.any():
            drift_max = max(drift_max, float(np.nanmax(np.abs(d["power_drift_share"][flag]),
                                                       initial=0.0)))
        # cells whose window holds fewer than two wave periods (not whole periods)
        partial += int(np.sum((status == STATUS_OK) & (d["window_periods"] == 0)))
        for k, c in zip(*np.unique(status, return_counts=True)):
            counts[int(k)] = counts.get(int(k), 0) + int(c)
        power = np.where(status == STATUS_OK, power, np.nan)  # results only
        if np.any(np.isfinite(power)):
            j = np.unravel_index(int(np.nanargmax(power)), power.shape)
            if power[j] > best[0]:
                best = (float(power[j]), tuple((s.start or 0) + i for s, i in
                                               zip(sl, j)) if sl else j)
    failed = {STATUS_TEXT.get(k, str(k)): c for k, c in sorted(counts.items())
              if k not in (STATUS_OK, STATUS_OUTSIDE_MODEL, cube.NOT_COMPUTED)}
    summary = dict(cells=n, ok=counts.get(STATUS_OK, 0), failed=failed,
                   outside_model=counts.get(STATUS_OUTSIDE_MODEL, 0),
                   not_computed=counts.get(cube.NOT_COMPUTED, 0), wall_s=wall,
                   computed=computed, not_settled=unsettled, not_settled_drift=drift_max,
                   not_whole_periods=partial)
    if best[1] is not None:
        with cube.open_h5(path) as f:
            keys = [k for k, _ in json.loads(f.attrs["sweep"])["axes"]]
            summary["best"] = dict(mean_power=float(f["mean_power"][best[1]]),
                                   power_bound=float(f["power_bound"][best[1]]),
                                   at={k: float(f[k][i]) for k, i in zip(keys, best[1])},
                                   by=rank)
            if "net_power" in f:  # the best cell's net power (losses; docs/theory.md)
                summary["best"]["net_power"] = float(f["net_power"][best[1]])
            # the best cell's wave as stated (H = 0.3 m), the axes' keys left out
            from ..config import config_from_toml, wave_text

            at_best = config_from_toml(f.attrs["config"]).replace(**summary["best"]["at"])
            summary["best"]["wave"] = wave_text(at_best.wave, tuple(keys))
    return summary


def summary_line(summary: dict, out: str | Path) -> str:
    """One line: cells, failures, time, and the best cell's mean power with its absorption
    limit (with losses: the best net power, the gross and the limit there)."""
    failed = sum(summary["failed"].values())
    detail = (" (" + ", ".join(f"{v} {k}" for k, v in summary["failed"].items()) + ")"
              if failed else "")
    parts = [f"{summary['cells']} cells, {failed} failed{detail}"]
    if summary.get("not_computed"):
        parts[0] += (f", {summary['not_computed']} NOT COMPUTED (complete them with "
                     "--resume)")
    if summary.get("outside_model"):
        parts.append(f"{summary['outside_model']} OUTSIDE THE MODEL (pitch or roll "
                     f"amplitude > simulation.max_hull_angle, precession leaving (0, pi), or a "
                     "sea record's trough uncovering the hull; "
                     "metrics kept, not used as results)")
    if summary.get("not_settled"):
        parts.append(f"{summary['not_settled']} not settled: their halves' means within "
                     f"{summary.get('not_settled_drift', float('nan')):.2%} (power_drift); "
                     "try simulation.start = 'steady'")
    if summary.get("not_whole_periods"):
        parts.append(f"{summary['not_whole_periods']} averaged over less than two wave "
                     "periods (lengthen simulation.duration)")
    if summary.get("wall_s") is not None and summary.get("computed"):
        parts.append(f"{summary['computed']} computed in {summary['wall_s']:.1f} s "
                     f"({summary['computed'] / summary['wall_s']:.1f} cells/s)")
    if "best" in summary:
        b = summary["best"]
        where = ", ".join(f"{k}={v:g}" for k, v in b["at"].items())
        wave = f"{b['wave']}; " if b.get("wave") else ""
        if "net_power" in b and b["net_power"] != b["mean_power"]:  # losses: best by net
            parts.append(f"best net power {b['net_power']:.4g} W at {where} ({wave}gross "
                         f"mean power there {b['mean_power']:.4g} W, absorption limit "
                         f"{b['power_bound']:.4g} W)")
        else:
            parts.append(f"best mean power {b['mean_power']:.4g} W at {where} "
                         f"({wave}absorption limit there {b['power_bound']:.4g} W)")
    if summary.get("step_note"):
        parts.append(summary["step_note"])
    return "; ".join(parts) + f" -> {out}"
