"""The executors of a sweep: the chunks computed on threads or on Dask workers.

``local`` (in-process, the default: chunks on a thread per CPU of this process's affinity
mask) or ``dask`` (chunks become tasks on the workers of an existing cluster,
``scheduler=ADDRESS``, or of a local one, ``workers=N``); either way the calling thread
alone commits, so the cube has one writer. Each sweep has its own stop event
(:func:`interrupt_guard`): Ctrl-C stops the sweep it reaches, not every sweep of the process.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

from ..batch import broadcast_params, precompile
from ..config import ConfigError
from .plan import IN_FLIGHT_PER_THREAD, Plan, available_cpus, compute_chunk


def _dask_task(static, lanes, chunk):
    """One chunk on a Dask worker: (chunk, result, seconds this worker spent compiling)."""
    base, table, settings, series_every = static
    compile_s = precompile(broadcast_params(base, lanes), table, settings,
                           with_series=bool(series_every))
    return chunk, compute_chunk(base, table, settings, lanes, series_every), compile_s


@contextlib.contextmanager
def interrupt_guard():
    """A stop event of this sweep's own, set by Ctrl-C; the executor loops check it between
    chunks (:func:`check_stop`).

    A KeyboardInterrupt raised wherever the signal lands can be swallowed ("Exception
    ignored in ...", e.g. inside a weakref callback: seen, exit status 0), so the first
    SIGINT only sets the event; :func:`check_stop` raises it at a safe point. A second
    Ctrl-C interrupts at once. Only the main thread can own signal handlers; elsewhere the
    event is never set by a signal.
    """
    stop = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return

    def handler(signum, frame):
        stop.set()
        signal.signal(signal.SIGINT, signal.default_int_handler)  # a second one: at once

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield stop
    finally:
        signal.signal(signal.SIGINT, previous)


def check_stop(stop: threading.Event) -> None:
    """Raise KeyboardInterrupt once ``stop`` is set (at a point where that is safe)."""
    if stop.is_set():
        raise KeyboardInterrupt


def run_local(plan: Plan, pending, commit, threads: int | None, stats: dict,
              stop: threading.Event) -> None:
    """Compute the pending chunks on threads, committing each as it finishes; adds the
    compile seconds to ``stats["compile_s"]``. At most IN_FLIGHT_PER_THREAD x threads
    chunks are submitted at a time; ``stop`` (:func:`interrupt_guard`) is checked between
    chunks."""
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
            check_stop(stop)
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
            check_stop(stop)
    except BaseException:
        for fut in inflight:
            fut.cancel()
        pool.shutdown(wait=True, cancel_futures=True)
        for fut, i in inflight.items():  # chunks in flight finished: keep them
            if fut.done() and not fut.cancelled() and fut.exception() is None:
                commit(i, fut.result())
        raise
    pool.shutdown(wait=True)


def run_dask(plan: Plan, pending, commit, scheduler: str | None, workers: int | None,
             stats: dict, stop: threading.Event) -> None:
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
            check_stop(stop)
            nxt = submit()
            if nxt is not None:
                ac.add(nxt)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
