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
(:func:`check_cells`, block by block) and the order work one block at a time, the cube is
created chunked with fill values, at most ``2 x threads`` chunks (or ``2 x`` the Dask
workers' threads) are submitted at a time, and each result is released once committed. A
grid the disk cannot hold is refused, sizes named, before any work.

Interruption. Ctrl-C (or any error) stops promptly: chunks not started are cancelled, the
ones in flight finish and are committed, the timings are recorded, and
:class:`SweepInterrupted` (for Ctrl-C) is raised; ``gyrowave sweep ... --resume``
completes the cube. The command line prints how and exits with 130.

Executors: ``local`` (in-process, the default: chunks on a thread per CPU of this process's
affinity mask) or ``dask`` (chunks become tasks on the workers of an existing cluster,
``scheduler=ADDRESS``, or of a local one, ``workers=N``); either way this process is the
only writer of the cube.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
import signal
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from pathlib import Path

import numpy as np

from . import __version__, cube
from .config import Config, ConfigError
from .edge import check_cells, check_wave, choose_step, solver_settings, system_params
from .grid import SweepSpec
from .hydro.table import COLUMNS, HydroTable, load_table
from .physics.derived import pto_power
from .physics.model import SystemParams
from .progress import Progress
from .solvers.batch import broadcast_params, padded_lanes, precompile, solve_batch
from .solvers.solve import (
    METRICS,
    STATUS_OK,
    STATUS_OUTSIDE_MODEL,
    STATUS_TEXT,
    STORED_STATUSES,
    SolverSettings,
    not_settled,
)

# sweep.chunk_size = 0: exprk4's per-step cost falls with the lanes of a call (258 ns at 128,
# 170 at 1 024, one call); an adaptive solver's lanes wait for the slowest one of their
# chunk, and its 800-cell test grid ran in 27.7 s at 128 lanes against 36.0 s at 400.
AUTO_CHUNK_SIZE = {"fixed": 1024, "adaptive": 128}
BYTES_PER_SAMPLE = 9 * 8 * 4  # 9 float64 states, x4 for the solver's working copies
# cells planned, checked and (adaptive solvers) ordered at a time: about 2 MiB per array
ORDER_BLOCK_CELLS = 2**18
IN_FLIGHT_PER_THREAD = 2  # chunks submitted but not committed, per thread or Dask thread


class SweepInterrupted(Exception):
    """The sweep was stopped (Ctrl-C); the cube holds every chunk committed so far."""

    def __init__(self, out: Path, done: int, total: int):
        self.out, self.done, self.total = out, done, total
        super().__init__(f"interrupted: {out} holds {done} of {total} chunks; complete it "
                         "with the same command and --resume")


def available_cpus() -> int:
    """CPUs this process may run on (its affinity mask, e.g. under ``taskset``)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not on Linux
        return os.cpu_count() or 1


def table_digest(table: HydroTable) -> str:
    """SHA-256 of the table's content (its five float64 columns) and of how it is
    interpolated (:data:`gyrowave.hydro.table.INTERPOLATION`), not of its path."""
    from .hydro.table import INTERPOLATION

    h = hashlib.sha256()
    h.update(INTERPOLATION.encode())
    for c in COLUMNS:
        h.update(c.encode())
        h.update(np.ascontiguousarray(np.asarray(getattr(table, c), dtype="<f8")).tobytes())
    return h.hexdigest()


@dataclasses.dataclass
class Plan:
    """Everything needed to compute any chunk of a sweep (memory bounded by one block)."""

    spec: SweepSpec
    table: HydroTable
    settings: SolverSettings
    base: SystemParams
    chunk_size: int  # cells per chunk
    block: int  # cells per ordering block (a multiple of chunk_size)
    coupling: str  # simulation.coupling (the edge check needs it)
    order_sha256: str = ""
    step_note: str = ""  # what automatic substeps picked (edge.choose_step), or ''
    _cache: dict = dataclasses.field(default_factory=dict, repr=False)

    @property
    def n_chunks(self) -> int:
        return -(-self.spec.n_cells // self.chunk_size)

    @property
    def lanes_per_call(self) -> int:
        return padded_lanes(self.chunk_size)

    @property
    def order_rule(self) -> str:
        if self.settings.fixed_step:
            return "grid order (C order of the axes)"
        return (f"cost order (B_g/J + coupled frequency, descending, stable) within blocks "
                f"of {self.block} cells")

    @property
    def chunk_rule(self) -> str:
        return (f"{self.chunk_size} cells a chunk in processing order, the last one padded; "
                f"calls of {self.lanes_per_call} lanes")

    def provenance(self) -> dict:
        """What the cells depend on beyond config and spec (stored; a resume must match)."""
        return {"gyrowave_version": __version__, "hydro_sha256": table_digest(self.table),
                "chunk_size": int(self.chunk_size), "chunk_lanes": int(self.lanes_per_call),
                "chunk_rule": self.chunk_rule, "order_rule": self.order_rule,
                "order_sha256": self.order_sha256}

    def block_params(self, start: int, stop: int) -> SystemParams:
        flat = np.arange(start, stop, dtype=np.int64)
        return broadcast_params(self.base, self.spec.cell_fields(flat), n=len(flat))

    def block_order(self, b: int) -> np.ndarray:
        """Flat cell indices of block ``b`` in processing order."""
        flat = self._cache.get(b)
        if flat is None:
            start, stop = b * self.block, min((b + 1) * self.block, self.spec.n_cells)
            flat = np.arange(start, stop, dtype=np.int64)
            if not self.settings.fixed_step:
                sps = self.block_params(start, stop)
                flat = start + _cost_order(sps, check_cells(sps, self.table, self.settings,
                                                            self.coupling))
            # two blocks at most: the one being committed and the one being submitted
            self._cache = {k: v for k, v in self._cache.items() if k == b - 1}
            self._cache[b] = flat
        return flat

    def cells(self, chunk: int) -> np.ndarray:
        """Flat indices of the cells of ``chunk`` (at most chunk_size)."""
        first = chunk * self.chunk_size
        if self.settings.fixed_step:
            return np.arange(first, min(first + self.chunk_size, self.spec.n_cells),
                             dtype=np.int64)
        b = first // self.block
        off = first - b * self.block
        return self.block_order(b)[off:off + self.chunk_size]

    def lanes(self, chunk: int) -> dict[str, np.ndarray]:
        """SystemParams field values of the chunk's lanes, padded to ``chunk_size``."""
        cells = self.cells(chunk)
        padded = np.concatenate([cells, np.repeat(cells[-1:], self.chunk_size - len(cells))])
        return self.spec.cell_fields(padded)

    @property
    def series_times(self) -> np.ndarray | None:
        every = self.spec.series_every
        return self.settings.ts[::every] if every else None


def _cost_order(cells: SystemParams, freqs: dict) -> np.ndarray:
    """Indices into ``cells``, most expensive first (stiffness + coupled oscillation, 1/s):
    lanes of one chunk then take similar numbers of adaptive steps."""
    cost = freqs["damping_rate"] + freqs["coupled"]
    return np.argsort(-cost, kind="stable")


def plan_sweep(cfg: Config, spec: SweepSpec, table: HydroTable | None = None) -> Plan:
    """Check the grid against the table and fix the chunking and order (raises ConfigError).

    Works block by block (:data:`ORDER_BLOCK_CELLS`): memory does not grow with the grid.
    """
    table = load_table(cfg) if table is None else table
    check_wave(cfg, table, {k: spec.values(k) for k in spec.keys})
    settings = solver_settings(cfg)
    base = system_params(cfg)
    if spec.series_every:
        samples = settings.n_out
    elif settings.fixed_step:
        samples = 4  # reduced while integrating: stage values and coefficients only
    else:
        samples = settings.n_out - settings.window_start
    per_lane = samples * BYTES_PER_SAMPLE
    cap = int(spec.memory_mb * 2**20 // per_lane)
    if cap < padded_lanes(1):
        raise ConfigError(f"sweep.memory_mb = {spec.memory_mb:g} MiB is too small for one "
                          f"call of {padded_lanes(1)} lanes "
                          f"({padded_lanes(1) * per_lane / 2**20:.2f} MiB)")
    size = spec.chunk_size or AUTO_CHUNK_SIZE["fixed" if settings.fixed_step else "adaptive"]
    chunk = max(1, min(size, cap, spec.n_cells))
    if padded_lanes(chunk) > cap:  # the lanes of a call must fit the budget too
        chunk = cap // padded_lanes(1) * padded_lanes(1)
    n = spec.n_cells
    block = max(chunk, ORDER_BLOCK_CELLS // chunk * chunk)
    if cfg.simulation.substeps == 0 and settings.fixed_step:
        # automatic substeps: those the fastest cell of the whole grid needs (block by block)
        picks = []
        for b in range(-(-n // block)):
            start, stop = b * block, min((b + 1) * block, n)
            sps = broadcast_params(base, spec.cell_fields(np.arange(start, stop)),
                                   n=stop - start)
            picks.append(choose_step(sps, table, settings, cfg))
        settings, step_note = max(picks, key=lambda p: p[0].substeps)
    else:
        step_note = ""
    plan = Plan(spec, table, settings, base, chunk, block, cfg.simulation.coupling,
                step_note=step_note)
    # the cross-cell edge check, and the order, block by block
    h = hashlib.sha256(plan.order_rule.encode())
    for b in range(-(-n // block)):
        start, stop = b * block, min((b + 1) * block, n)
        sps = plan.block_params(start, stop)
        freqs = check_cells(sps, table, settings, cfg.simulation.coupling)
        if not settings.fixed_step:
            order = start + _cost_order(sps, freqs)
            h.update(np.ascontiguousarray(order, dtype="<i8").tobytes())
            if b == 0:
                plan._cache[0] = order
    plan.order_sha256 = h.hexdigest()
    return plan


def compute_chunk(base: SystemParams, table: HydroTable, settings: SolverSettings,
                  lanes: dict[str, np.ndarray], series_every: int = 0) -> dict:
    """Solve one chunk's lanes; metrics (and decimated series if asked) as numpy arrays."""
    sps = broadcast_params(base, lanes)
    out = solve_batch(sps, table, settings, with_series=bool(series_every))
    if series_every:
        ys = out.pop("ys")[:, ::series_every]
        damping = np.asarray(sps.pto_damping)[:, None]
        ok = np.isin(out["status"], STORED_STATUSES)[:, None]  # stored with the metrics
        out["series"] = {"precession": np.where(ok, ys[..., 2], np.nan),
                         "power": np.where(ok, pto_power(damping, ys[..., 3]), np.nan)}
    return out


def _dask_task(static, lanes, chunk):
    """One chunk on a Dask worker: (chunk, result, seconds this worker spent compiling)."""
    base, table, settings, series_every = static
    compile_s = precompile(broadcast_params(base, lanes), table, settings,
                           with_series=bool(series_every))
    return chunk, compute_chunk(base, table, settings, lanes, series_every), compile_s


_STOP = threading.Event()  # set by the SIGINT handler of _interrupt_guard


@contextlib.contextmanager
def _interrupt_guard():
    """Turn Ctrl-C into a flag that the executor loops check between chunks.

    A KeyboardInterrupt raised wherever the signal lands can be swallowed ("Exception
    ignored in ...", e.g. inside a weakref callback: seen, exit status 0), so the first
    SIGINT only sets :data:`_STOP`; :func:`_check_stop` raises it at a safe point. A second
    Ctrl-C interrupts at once. Only the main thread can own signal handlers; elsewhere this
    does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _STOP.clear()

    def handler(signum, frame):
        _STOP.set()
        signal.signal(signal.SIGINT, signal.default_int_handler)  # a second one: at once

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _check_stop() -> None:
    if _STOP.is_set():
        raise KeyboardInterrupt


def _run_local(plan: Plan, pending, commit, threads: int | None, stats: dict) -> None:
    """Compute the pending chunks on threads, committing each as it finishes; adds the
    compile seconds to ``stats["compile_s"]``. At most IN_FLIGHT_PER_THREAD x threads
    chunks are submitted at a time."""
    # XLA spreads one large call over the cores only partly (measured: 2 048 lanes ran on
    # one core); chunks on parallel threads keep every core busy. JAX releases the GIL
    # while a call runs. This thread alone commits, so the cube has one writer.
    threads = max(1, min(threads or available_cpus(), len(pending)))
    stats["compile_s"] += precompile(broadcast_params(plan.base, plan.lanes(pending[0])),
                                     plan.table, plan.settings,
                                     with_series=bool(plan.spec.series_every))

    def work(lanes):
        return compute_chunk(plan.base, plan.table, plan.settings, lanes,
                             plan.spec.series_every)

    if threads == 1:
        for i in pending:
            _check_stop()
            commit(i, work(plan.lanes(i)))
        return
    todo = iter(pending)
    pool = ThreadPoolExecutor(threads)
    inflight: dict = {}
    try:
        while True:
            while len(inflight) < IN_FLIGHT_PER_THREAD * threads:
                i = next(todo, None)
                if i is None:
                    break
                inflight[pool.submit(work, plan.lanes(i))] = i  # planned in this thread
            if not inflight:
                break
            # a timeout, so that Ctrl-C reaches this thread promptly
            done, _ = wait(inflight, timeout=0.25, return_when=FIRST_COMPLETED)
            for fut in done:
                commit(inflight.pop(fut), fut.result())  # the result is dropped here
            _check_stop()
    except BaseException:
        for fut in inflight:
            fut.cancel()
        pool.shutdown(wait=True, cancel_futures=True)
        for fut, i in inflight.items():  # chunks in flight finished: keep them
            if fut.done() and not fut.cancelled() and fut.exception() is None:
                commit(i, fut.result())
        raise
    pool.shutdown(wait=True)


def _run_dask(plan: Plan, pending, commit, scheduler: str | None, workers: int | None,
              stats: dict) -> None:
    """Compute the pending chunks as Dask tasks, submitted a few at a time; adds the
    compile seconds, summed over the workers, to ``stats["compile_s"]``."""
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise ConfigError("--executor dask needs Dask: pip install 'gyrowave[dask]'") from None
    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        cluster = LocalCluster(n_workers=workers or 2, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    try:
        # hash=False: a key of this client's own. Scattered data is keyed by its content by
        # default, so a resume after a killed client shared the dead client's key, and the
        # scheduler's clean-up of that client cancelled the new tasks ("lost dependencies").
        static = client.scatter((plan.base, plan.table, plan.settings, plan.spec.series_every),
                                broadcast=True, hash=False)
        slots = IN_FLIGHT_PER_THREAD * max(1, sum(client.nthreads().values()))
        todo = iter(pending)

        def submit():
            i = next(todo, None)
            if i is None:
                return None
            return client.submit(_dask_task, static, plan.lanes(i), i, pure=False)

        ac = as_completed([f for f in (submit() for _ in range(slots)) if f is not None])
        for fut in ac:
            i, result, seconds = fut.result()
            fut.release()  # the scheduler forgets the result; the worker frees it
            del fut
            stats["compile_s"] += seconds
            commit(i, result)
            del result
            _check_stop()
            nxt = submit()
            if nxt is not None:
                ac.add(nxt)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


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
            trimmed = {k: np.asarray(result[k])[:n] for k in (*METRICS, *cube.INT_OUTPUTS)}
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
                with _interrupt_guard():
                    if executor == "local":
                        _run_local(plan, pending, commit, workers, stats)
                    else:
                        _run_dask(plan, pending, commit, scheduler, workers, stats)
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
    """Counts, failures, cells outside the model and the best mean power of a cube (where,
    and the limit there): the best over the cells of status ok only."""
    counts: dict[int, int] = {}
    best = (-np.inf, None)
    n = unsettled = partial = 0
    drift_max = 0.0  # the largest |power_drift_share| of the cells not settled
    for sl, d in cube.blocks(path, ("status", "mean_power", "transient_share",
                                    "power_drift_share", "window_periods")):
        status, power = d["status"], d["mean_power"]  # one HDF5 chunk: bounded memory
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
            summary["best"] = dict(mean_power=best[0],
                                   power_bound=float(f["power_bound"][best[1]]),
                                   at={k: float(f[k][i]) for k, i in zip(keys, best[1])})
            # the best cell's wave as stated (H = 0.3 m), the axes' keys left out
            from .config import config_from_toml, wave_text

            at_best = config_from_toml(f.attrs["config"]).replace(**summary["best"]["at"])
            summary["best"]["wave"] = wave_text(at_best.wave, tuple(keys))
    return summary


def summary_line(summary: dict, out: str | Path) -> str:
    """One line: cells, failures, time, and the best mean power with its absorption limit."""
    failed = sum(summary["failed"].values())
    detail = (" (" + ", ".join(f"{v} {k}" for k, v in summary["failed"].items()) + ")"
              if failed else "")
    parts = [f"{summary['cells']} cells, {failed} failed{detail}"]
    if summary.get("not_computed"):
        parts[0] += (f", {summary['not_computed']} NOT COMPUTED (complete them with "
                     "--resume)")
    if summary.get("outside_model"):
        parts.append(f"{summary['outside_model']} OUTSIDE THE MODEL (pitch or roll "
                     f"amplitude > simulation.max_hull_angle, or precession leaving (0, pi); "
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
        parts.append(f"best mean power {b['mean_power']:.4g} W at {where} "
                     f"({wave}absorption limit there {b['power_bound']:.4g} W)")
    if summary.get("step_note"):
        parts.append(summary["step_note"])
    return "; ".join(parts) + f" -> {out}"


def _samples_per_lane(spec: SweepSpec, settings: SolverSettings) -> int:
    """Saved samples a lane holds while it integrates (as :func:`plan_sweep` counts them)."""
    if spec.series_every:
        return settings.n_out
    if settings.fixed_step:
        return 4  # reduced while integrating: stage values and coefficients only
    return settings.n_out - settings.window_start


def estimate_sweep(cfg: Config, spec: SweepSpec, out: str | Path | None = None, *,
                   resume: bool = False, workers: int | None = None,
                   table: HydroTable | None = None, calibrate: bool = True,
                   overwrite: bool = False) -> dict:
    """What a sweep will cost, without writing anything (``gyrowave sweep --dry-run``).

    First the refusals of the real command (:func:`run_sweep`), so that a dry run does not
    estimate what would be refused: an ``out`` that exists without ``resume`` or
    ``overwrite``, a ``resume`` without ``out``, of a cube that does not exist or does not
    match the grid, a grid the disk cannot hold (:class:`ConfigError`). With ``resume``,
    only the chunks left are counted and timed.

    Returns a dict: ``cells``, ``todo_cells`` (all, or those a ``resume`` of ``out`` still
    computes), ``chunks``, ``todo_chunks``, ``chunk_size`` (cells), ``lanes_per_call``,
    ``threads``, ``states`` (the model's state components: 9, 11 with ``auv.roll``),
    ``samples`` (per lane), ``call_bytes`` (working memory of one call: lanes x samples x
    states x 8 B x 4 working copies), ``memory_bytes`` (``threads`` calls at once plus the
    results in flight), ``cube_bytes`` (the datasets of the finished cube on disk), and with
    ``calibrate`` the measurement: ``compile_s`` (compiling the sweep's program now, 0 if
    this process has it), ``round_s`` (one round: ``threads`` chunks of real cells from the
    middle of the processing order computed at once, one a thread, as the sweep runs them,
    timed after compiling), ``calibration_chunks``, ``commit_s`` (committing one such chunk,
    timed in memory: :func:`gyrowave.cube.commit_seconds`), ``wall_s`` (the estimate:
    ``planning_s`` (planning the grid, measured now, with JAX's import if it came first) +
    ``compile_s`` + ceil(``todo_chunks`` / ``threads``) x ``round_s`` + ``todo_chunks`` x
    ``commit_s``, the commits counted as if they did not overlap the computing) [s].
    """
    from .physics.model import n_states

    if resume and out is None:
        raise ConfigError("--dry-run --resume: needs --out CUBE.h5 (the cube to complete, "
                          "whose chunks left are estimated)")
    out = Path(out) if out is not None else None
    if out is not None and not resume:  # as run_sweep refuses them, before any planning
        if out.exists() and not overwrite:
            raise ConfigError(f"{out} exists; pass --resume to complete it or --overwrite "
                              "to replace it")
        n_t = 0
        if spec.series_every:
            n_t = len(SolverSettings.from_config(cfg).ts[::spec.series_every])
        cube.check_space(out, spec, n_t)
    if resume and not out.exists():
        raise ConfigError(f"--resume: {out} does not exist; run without --resume first")
    t_plan = time.perf_counter()
    plan = plan_sweep(cfg, spec, table)
    planning_s = time.perf_counter() - t_plan
    if resume:  # a cube of another grid or model is refused, as the real resume does
        cube.check_resumable(out, cfg, spec, plan.provenance())
    settings = plan.settings
    n_t = 0 if plan.series_times is None else len(plan.series_times)
    todo_chunks = plan.n_chunks
    todo_cells = spec.n_cells
    if resume:
        pending = cube.pending_chunks(out)
        last = plan.n_chunks - 1
        todo_chunks = len(pending)
        todo_cells = sum(plan.chunk_size for i in pending if i != last) + (
            spec.n_cells - last * plan.chunk_size if last in pending else 0)
    threads = max(1, min(workers or available_cpus(), max(todo_chunks, 1)))
    states = n_states(plan.base)  # BYTES_PER_SAMPLE assumes 9
    samples = _samples_per_lane(spec, settings)
    call_bytes = plan.lanes_per_call * samples * states * 8 * 4
    result_bytes = plan.chunk_size * (8 * len(METRICS) + 16 + 8 * 2 * n_t)
    est = dict(cells=spec.n_cells, todo_cells=todo_cells, chunks=plan.n_chunks,
               todo_chunks=todo_chunks, chunk_size=plan.chunk_size,
               lanes_per_call=plan.lanes_per_call, threads=threads, states=states,
               samples=samples, call_bytes=call_bytes,
               memory_bytes=threads * call_bytes
               + IN_FLIGHT_PER_THREAD * threads * result_bytes,
               cube_bytes=cube.cube_bytes(spec, n_t), fixed_step=settings.fixed_step,
               planning_s=planning_s)
    if calibrate and todo_chunks:
        # a chunk from the middle of the first block: under an adaptive solver the cells
        # are in descending cost order there, so it is a typical one, not the costliest
        first = min(plan.n_chunks, -(-plan.block // plan.chunk_size)) // 2
        chunks = [min(first + j, plan.n_chunks - 1) for j in range(threads)]
        est["compile_s"] = precompile(broadcast_params(plan.base, plan.lanes(chunks[0])),
                                      plan.table, settings,
                                      with_series=bool(spec.series_every))

        def work(i):
            return compute_chunk(plan.base, plan.table, settings, plan.lanes(i),
                                 spec.series_every)

        # one chunk per thread at once, as the sweep runs them: the time of a round
        t0 = time.perf_counter()
        with ThreadPoolExecutor(threads) as pool:
            results = list(pool.map(work, chunks))
        est["round_s"] = time.perf_counter() - t0
        est["calibration_chunks"] = chunks
        n = len(plan.cells(chunks[0]))
        est["commit_s"] = cube.commit_seconds(
            {k: np.asarray(results[0][k])[:n] for k in (*METRICS, *cube.INT_OUTPUTS)})
        est["wall_s"] = (planning_s + est["compile_s"]
                         + -(-todo_chunks // threads) * est["round_s"]
                         + todo_chunks * est["commit_s"])
    return est


def _size(n: float) -> str:
    for unit, f in (("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= f:
            return f"{n / f:.3g} {unit}"
    return f"{n:.0f} B"


def estimate_lines(est: dict, spec: SweepSpec, out: str | Path | None = None) -> list[str]:
    """The dry run's report, one fact a line, units and how each number was found."""
    axes = " x ".join(f"{len(v)} ({k})" for k, v in spec.axes)
    lines = [f"cells: {est['cells']} = {axes}"
             + (f"; {est['todo_cells']} still to compute" if est["todo_cells"] !=
                est["cells"] else ""),
             f"chunks: {est['todo_chunks']}"
             + (f" of {est['chunks']} still to run" if est["todo_chunks"] != est["chunks"]
                else "")
             + f" ({est['chunk_size']} cell{'s' if est['chunk_size'] != 1 else ''} each; "
             f"calls of {est['lanes_per_call']} lanes), on {est['threads']} thread(s)",
             f"memory: about {_size(est['memory_bytes'])} ({est['threads']} call(s) at once "
             f"x {_size(est['call_bytes'])}: {est['lanes_per_call']} lanes x "
             f"{est['samples']} samples x {est['states']} states x 8 B x 4 working copies, "
             "plus the results in flight)",
             f"cube on disk: {_size(est['cube_bytes'])} once every cell is written"
             + (f" ({out})" if out else "")]
    if "wall_s" in est:
        rounds = -(-est["todo_chunks"] // est["threads"])
        how = ("every cell costs the same (fixed step)" if est["fixed_step"] else
               "adaptive steps: cells differ, a chunk from the middle of the cost order")
        lines.append(
            f"wall time: about {est['wall_s'] + est.get('startup_s', 0.0):.3g} s (an "
            "estimate: "
            + (f"starting {est['startup_s']:.3g} s + " if "startup_s" in est else "")
            + f"planning {est['planning_s']:.3g} s + compiling "
            f"{est['compile_s']:.3g} s, measured now; + {rounds} round(s) x "
            f"{est['round_s']:.3g} s, a round of {est['threads']} chunk(s) of "
            f"{est['chunk_size']} real cells, one a thread, timed after compiling on this "
            f"machine now; + {est['todo_chunks']} commit(s) x {est['commit_s'] * 1e3:.3g} ms, "
            f"timed in memory; {how})")
    lines.append("nothing written (dry run)")
    return lines
