"""Planning a sweep: the chunks, their order, the memory they take, and the dry run.

A grid is cut into chunks of ``chunk_size`` cells (:func:`plan_sweep`); under an adaptive
solver the cells are ordered by a cost estimate within blocks of :data:`ORDER_BLOCK_CELLS`
(see :mod:`gyrowave.study.sweeper`). The memory of one call is lanes x samples x states x
8 B x 4 working copies, the states counted from the model (:func:`state_count`: 9, 11
with free roll). :func:`estimate_sweep` measures what a sweep will cost without writing
(``gyrowave sweep --dry-run``); :func:`compute_chunk` is the work of one chunk, for the
executors (:mod:`gyrowave.study.executors`) and the dry run's calibration alike.
"""

from __future__ import annotations

import dataclasses
import hashlib
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from .. import __version__
from ..config import Config, ConfigError
from ..cpus import available_cpus
from ..edge import (
    check_cells,
    check_wave,
    choose_step,
    solver_settings,
    system_params,
    with_friction,
)
from ..hydro.table import COLUMNS, HydroTable, for_radiation, load_table
from ..physics.derived import pto_power
from ..physics.model import SystemParams, n_states
from ..solvers.batch import LANE_BUCKETS, broadcast_params, padded_lanes, precompile, solve_batch
from ..solvers.solve import METRICS, SolverSettings
from ..solvers.status import STORED_STATUSES
from . import cube
from .grid import SweepSpec

# sweep.chunk_size = 0: exprk4's per-step cost falls with the lanes of a call (258 ns at 128,
# 170 at 1 024, one call); an adaptive solver's lanes wait for the slowest one of their
# chunk, and its 800-cell test grid ran in 27.7 s at 128 lanes against 36.0 s at 400.
AUTO_CHUNK_SIZE = {"fixed": 1024, "adaptive": 128}
STATE_BYTES = 8 * 4  # one float64 state component, x4 for the solver's working copies
# cells planned, checked and (adaptive solvers) ordered at a time: about 2 MiB per array
ORDER_BLOCK_CELLS = 2**18
IN_FLIGHT_PER_THREAD = 2  # chunks submitted but not committed, per thread or Dask thread


def state_count(p: SystemParams) -> int:
    """Components of the model's state for the cells of ``p``: 9, 11 with free roll
    (``auv.roll``: the roll angle and rate)."""
    return n_states(p)


def bytes_per_sample(p: SystemParams) -> int:
    """Working memory of one saved sample of one lane [B]: the states x 8 B x 4 copies."""
    return state_count(p) * STATE_BYTES


def table_digest(table: HydroTable) -> str:
    """SHA-256 of the table's content (its five float64 columns) and of how it is
    interpolated (:data:`gyrowave.hydro.table.INTERPOLATION`), not of its path."""
    from ..hydro.table import INTERPOLATION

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
    A given ``table`` gets the radiation model ``cfg`` asks for (``for_radiation``).
    """
    table = load_table(cfg) if table is None else for_radiation(table, cfg)
    check_wave(cfg, table, {k: spec.values(k) for k in spec.keys})
    settings = solver_settings(cfg)
    base = system_params(cfg, spec.keys)  # a Te or Tp axis: which the sea reads
    base = with_friction(base, {k: spec.values(k) for k in spec.keys})
    samples = samples_per_lane(spec, settings)
    per_lane = samples * bytes_per_sample(base)
    cap = int(spec.memory_mb * 2**20 // per_lane)
    if cap < padded_lanes(1):
        raise ConfigError(f"sweep.memory_mb = {spec.memory_mb:g} MiB is too small for one "
                          f"call of {padded_lanes(1)} lanes "
                          f"({padded_lanes(1) * per_lane / 2**20:.2f} MiB)")
    size = spec.chunk_size or AUTO_CHUNK_SIZE["fixed" if settings.fixed_step else "adaptive"]
    chunk = max(1, min(size, cap, spec.n_cells))
    if padded_lanes(chunk) > cap:  # the lanes of a call must fit the budget too
        chunk = max(b for b in LANE_BUCKETS if b <= cap)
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

def samples_per_lane(spec: SweepSpec, settings: SolverSettings) -> int:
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
    ``calibrate`` the measurement: ``compile_s`` (compiling the sweep's program now, about a
    millisecond if this process has it), ``round_s`` (one round: ``threads`` chunks of real
    cells from the middle of the processing order computed at once, one a thread, as the
    sweep runs them, timed after compiling), ``calibration_chunks``, ``commit_s``
    (committing one such chunk, timed in memory: :func:`gyrowave.study.cube.commit_seconds`),
    ``wall_s`` (the estimate:
    ``planning_s`` (planning the grid, measured now, with JAX's import if it came first) +
    ``compile_s`` + ceil(``todo_chunks`` / ``threads``) x ``round_s`` + ``todo_chunks`` x
    ``commit_s``, the commits counted as if they did not overlap the computing) [s].
    """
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
    states = state_count(plan.base)
    samples = samples_per_lane(spec, settings)
    call_bytes = plan.lanes_per_call * samples * bytes_per_sample(plan.base)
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
            {k: np.asarray(results[0][k])[:n] for k in (*METRICS, *cube.chaos_names(results[0]),
                                                    *cube.INT_OUTPUTS)})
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
