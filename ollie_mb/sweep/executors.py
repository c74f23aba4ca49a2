"""Where a sweep's solves run: a local process pool, or a Dask cluster.

Both run :func:`ollie_mb.sweep.worker.solve_point` and hand its result back to
the client, which writes the folders.  An executor offers

- ``capacity()``: how many solves may be under way at once (the pool's
  processes; the cluster's worker threads, as workers come and go);
- ``submit(item, task)``;
- ``poll(timeout)``: the solves that ended, as ``(item, result, error, lost)``:
  ``result`` is solve_point's dict, or ``error`` a one-line message; ``lost``
  says the worker died under the solve (the client retries such a point once);
- ``close()`` after a complete sweep; ``terminate()`` on an interruption (cancels
  what runs, ends the processes this program started, and nothing else).

Scheduler addresses: ``--scheduler tcp://HOST:PORT`` (or the environment
variable ``OLLIE_MB_SCHEDULER``) connects to a running ``dask scheduler``;
``--scheduler local`` starts a ``LocalCluster`` of ``--jobs`` single-threaded
worker processes on this machine for the sweep's duration.
"""

from __future__ import annotations

import signal
import time
import uuid
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from ..errors import InputError

SCHEDULER_ENV = "OLLIE_MB_SCHEDULER"

# A LocalCluster's workers as quiet as the pool's processes.  A Dask worker solves in a thread beside its event
# loop, which by default wakes every 20 ms (the tick), 10 times a second for the memory monitor and twice for
# the system monitor, and samples every thread's stack every 10 ms (the profiler): each wake-up takes Python's
# lock from the solve.  With these defaults a solve inside a worker took 10-40 % longer than the same solve in a
# pool process; with these settings the same (experiments/benchmark_sweep.py).  The memory monitor still ends
# a worker near its memory limit, once a second.  ``MALLOC_TRIM_THRESHOLD_`` (Dask sets 64 KiB, so that freed
# memory returns to the system at once) is left to glibc: a solve frees and allocates CasADi's work arrays all
# the time.  One BLAS/OpenMP thread per worker, as Dask sets, kept.
LOCAL_WORKER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.nanny.pre-spawn-environ": {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1, "OPENBLAS_NUM_THREADS": 1},
    "distributed.worker.preload": ["ollie_mb.sweep.dask_preload"],  # the solve's imports as a worker starts
}
CONNECT_TIMEOUT_S = 20.0  # to reach a scheduler
WORKER_WAIT_S = 120.0  # for a first worker to join a scheduler that has none


def _worker_init() -> None:
    # Ctrl-C goes to the whole process group: the main process handles it and ends the workers.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _exit_with_the_sweep()


def _exit_with_the_sweep() -> None:
    """End this worker process when the sweep's process dies without ending it (SIGKILL, out of memory).

    A pool worker holds both ends of its job queue's pipe, so it never sees the sweep go: it would wait
    for jobs, holding its solvers' memory, until the machine restarts.  A daemon thread waits on the
    parent's sentinel (a pipe only the parent writes to) and leaves at once when it closes; during a
    solve that holds Python's lock that is when the solve returns.  Nothing is lost: only the sweep's
    process writes results.
    """
    import multiprocessing as mp
    import os
    import threading

    parent = mp.parent_process()
    if parent is None:  # not a spawned child (called in-process): nothing to watch
        return

    def watch() -> None:
        parent.join()
        os._exit(1)

    threading.Thread(target=watch, name="ollie-mb: exit with the sweep", daemon=True).start()


def _one_line(exc: BaseException) -> str:
    return (f"{type(exc).__name__}: {exc}".splitlines() or [type(exc).__name__])[0]


class PoolExecutor:
    """``jobs`` spawned processes on this machine (concurrent.futures); a dead pool is replaced."""

    name = "process pool"

    def __init__(self, jobs: int):
        self.jobs = jobs
        self.pool = self._make()
        self.running: dict = {}

    def _make(self):
        import multiprocessing as mp

        return ProcessPoolExecutor(max_workers=self.jobs, mp_context=mp.get_context("spawn"),
                                   initializer=_worker_init)

    def describe(self) -> str:
        return f"{self.jobs} local process(es)"

    def capacity(self) -> int:
        return self.jobs

    def in_flight(self) -> int:
        """Solves submitted at a time: one per process (the next point is picked when one ends, from the
        neighbours solved by then)."""
        return self.jobs

    def submit(self, item, task) -> None:
        from .worker import solve_point

        self.running[self.pool.submit(solve_point, task)] = item

    def poll(self, timeout: float = 0.5) -> list:
        if not self.running:
            return []
        done, _ = wait(list(self.running), timeout=timeout, return_when=FIRST_COMPLETED)
        out, broken = [], False
        for fut in done:
            item = self.running.pop(fut)
            try:
                out.append((item, fut.result(), None, False))
            except BrokenProcessPool:
                broken = True
                out.append((item, None, "the worker process died (out of memory? killed?)", True))
            except Exception as exc:  # one point's error does not stop the others
                out.append((item, None, _one_line(exc), False))
        if broken:  # the pool is gone: every solve in it was lost with it
            for fut, item in list(self.running.items()):
                out.append((item, None, "the worker process died (out of memory? killed?)", True))
            self.running.clear()
            self.pool.shutdown(wait=False, cancel_futures=True)
            self.pool = self._make()
        return out

    def close(self) -> None:
        if self.running:
            self.pool.shutdown(wait=True)
        else:  # every solve has ended: the idle workers hold only their caches (measured: a graceful
            self.terminate()  # exit frees hundreds of MB of solvers, 1-2 s), so end them at once

    def terminate(self) -> None:
        """End our worker processes (by their ids) and the pool."""
        procs = list(getattr(self.pool, "_processes", {}).values())
        for p in procs:
            try:
                p.terminate()
            except Exception:
                pass
        for p in procs:
            try:
                p.join(timeout=5)
            except Exception:
                pass
        try:
            self.pool.shutdown(wait=False, cancel_futures=True)
        except Exception:
            pass


class _NotDask(Exception):
    """A server answered at the scheduler's address, but not with Dask's handshake."""


def _handshake(address: str, timeout: float) -> None:
    """Open one Dask connection to ``address`` and close it: its handshake within ``timeout`` s.

    ``distributed.Client`` (and ``distributed.comm.connect``) wait for the other side's handshake with no time
    limit once a TCP connection is made, so an address where another server listens (a web server, say) hangs
    it for ever.  Raises OSError when nothing answers, :class:`_NotDask` when something else does."""
    import asyncio

    from distributed.comm import connect

    async def go():
        task = asyncio.ensure_future(connect(address, timeout=timeout))
        done, _ = await asyncio.wait({task}, timeout=timeout + 1.0)
        if not done:
            task.cancel()
            raise _NotDask(f"no Dask handshake within {timeout:.0f} s")
        try:
            comm = task.result()
        except (OSError, TimeoutError):
            raise
        except Exception as exc:  # noqa: BLE001 - a reply that is not Dask's: bytes its protocol cannot read
            raise _NotDask(_one_line(exc)) from None
        await comm.close()

    asyncio.run(go())


class DaskExecutor:
    """Solves on a ``dask.distributed`` cluster: a running scheduler, or a LocalCluster started here.

    A task whose worker dies is rescheduled by the scheduler on another worker
    (up to ``distributed.scheduler.allowed-failures`` times, then it reports
    ``KilledWorker``: a lost solve, retried once by the client); a task that
    raises is retried once by Dask (``retries=1``), then reported as an error.
    """

    name = "dask"

    def __init__(self, address: str, jobs: int, say=None):
        try:
            import distributed
        except ImportError as exc:
            raise InputError(f"--scheduler {address}: dask.distributed is not installed ({exc}); "
                             f"pip install 'dask[distributed]'") from None
        import logging

        self.address, self.jobs, self.say = address, jobs, (say or (lambda text: None))
        self.cluster = None
        self.running: dict = {}
        self._cap, self._cap_t = 0, 0.0
        if address == "local":
            import dask

            dask.config.set(LOCAL_WORKER_CONFIG)
            self.cluster = distributed.LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                                    host="127.0.0.1", dashboard_address=None,
                                                    silence_logs=logging.ERROR)
            self.client = distributed.Client(self.cluster)
        else:
            try:
                _handshake(address, CONNECT_TIMEOUT_S)  # Client itself waits for ever on what is not a scheduler
                self.client = distributed.Client(address, timeout=CONNECT_TIMEOUT_S)
            except _NotDask as exc:
                raise InputError(f"--scheduler {address}: something answers there, but not as a Dask scheduler "
                                 f"({exc}); expected the address a running `dask scheduler` prints, e.g. "
                                 f"tcp://192.168.1.10:8786") from None
            except (OSError, TimeoutError, ValueError) as exc:
                raise InputError(f"--scheduler {address}: cannot reach a Dask scheduler there ({_one_line(exc)}); "
                                 f"expected the address a running `dask scheduler` prints, e.g. "
                                 f"tcp://192.168.1.10:8786") from None
        if not self.client.nthreads():
            self.say(f"waiting up to {WORKER_WAIT_S:.0f} s for a Dask worker to join {self.client.scheduler.address}")
            try:
                self.client.wait_for_workers(1, timeout=WORKER_WAIT_S)
            except (TimeoutError, OSError) as exc:
                self.close()
                raise InputError(f"--scheduler {address}: no worker joined the scheduler within "
                                 f"{WORKER_WAIT_S:.0f} s ({_one_line(exc)}); start one with "
                                 f"`dask worker {self.client.scheduler.address} --nthreads 1`") from None

    def describe(self) -> str:
        where = "a LocalCluster" if self.cluster is not None else f"the scheduler {self.client.scheduler.address}"
        return f"Dask, {where}, {self.capacity()} worker thread(s)"

    def capacity(self) -> int:
        now = time.monotonic()
        if now - self._cap_t > 2.0:
            try:
                self._cap = int(sum(self.client.nthreads().values()))
            except Exception:
                pass
            self._cap_t = now
        return max(1, self._cap)

    def in_flight(self) -> int:
        """Solves submitted at a time: two per worker thread, so a worker starts its next solve as it ends one
        (a result's way back to this client and the next task's way out take ~40 ms on localhost, and the
        client writes the result meanwhile: with one per thread the workers waited ~20 % of the time,
        experiments/benchmark_sweep.py)."""
        return 2 * self.capacity()

    def submit(self, item, task) -> None:
        from .worker import solve_point

        fut = self.client.submit(solve_point, task, key=f"ollie-mb-solve-{uuid.uuid4().hex}", pure=False, retries=1)
        self.running[fut] = item

    def poll(self, timeout: float = 0.5) -> list:
        from distributed import KilledWorker

        end = time.monotonic() + timeout
        while True:
            done = [f for f in self.running if f.status in ("finished", "error", "cancelled", "lost")]
            if done or not self.running or time.monotonic() >= end:
                break
            time.sleep(0.05)
        out = []
        for fut in done:
            item = self.running.pop(fut)
            if fut.status == "finished":
                try:
                    out.append((item, fut.result(), None, False))
                except Exception as exc:
                    out.append((item, None, _one_line(exc), False))
                continue
            try:
                exc = fut.exception()
            except Exception as err:  # cancelled or lost: no exception to fetch
                exc = err
            lost = isinstance(exc, KilledWorker) or fut.status in ("cancelled", "lost")
            msg = (f"the Dask worker(s) running it died ({_one_line(exc)})" if lost else _one_line(exc))
            out.append((item, None, msg, lost))
            fut.release()
        return out

    def close(self) -> None:
        try:
            self.client.close()
        finally:
            if self.cluster is not None:
                self.cluster.close()

    def terminate(self) -> None:
        """Cancel every solve still under way (the cluster's own workers stay up), close what this program started."""
        try:
            if self.running:
                self.client.cancel(list(self.running), force=True)
        except Exception:
            pass
        self.running.clear()
        try:
            self.close()
        except Exception:
            pass


def make_executor(scheduler: str | None, jobs: int, say=None):
    """A :class:`PoolExecutor` (``scheduler`` None) or a :class:`DaskExecutor`."""
    if scheduler is None or scheduler == "":
        return PoolExecutor(jobs)
    return DaskExecutor(scheduler, jobs, say)


__all__ = ["PoolExecutor", "DaskExecutor", "make_executor", "SCHEDULER_ENV"]
