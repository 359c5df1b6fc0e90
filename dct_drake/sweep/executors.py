"""Where the trials run: in this process, in a local pool of processes, or on a Dask cluster.

Every executor takes plain ``TrialTask``s and yields a ``Completion`` per task as soon as it
finishes (in completion order); the sweep stores each record at once, so any executor resumes
the same way. A trial's metrics do not depend on where it ran: the worker builds the diagram
from the scenario file and the seed, and nothing else enters the trial.

Why Dask (``distributed``) for clusters, rather than Ray: it installs from PyPI as pure Python
(the ``cluster`` extra), its ``LocalCluster`` runs the same scheduler and workers on one
machine (the tests use it), and our tasks are plain functions over picklable specs, which is
exactly Dask's ``Client.submit``; we need no actors, object store or GPU scheduling.
"""

import collections
import concurrent.futures
from concurrent.futures.process import BrokenProcessPool
import dataclasses as dc
import multiprocessing
import os
import signal
import warnings

from dct_drake.sweep.plan import BenchError
from dct_drake.sweep.tasks import run_trial_task

EXECUTORS = ("local", "dask")
"""The ``--executor`` choices."""

DASK_WORKER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.memory.monitor-interval": "1s",
}
"""Dask configuration of the workers a sweep starts. A worker's event loop shares the GIL with
the trial's Python systems: Dask's statistical profiler (a stack sample of every worker thread
every 10 ms) and its 20 ms tick, 100 ms memory check and 500 ms system monitor made a trial
20-30 % slower than in the local pool (`experiments/sweep-scaling`). Remote workers read the
same settings from their environment (``DASK_WORKER_ENVIRONMENT``)."""

DASK_WORKER_ENVIRONMENT = {
    "DASK_" + key.upper().replace(".", "__").replace("-", "_"): str(value)
    for key, value in DASK_WORKER_CONFIG.items()
}
"""``DASK_WORKER_CONFIG`` as environment variables, for ``dask worker``."""


@dc.dataclass(kw_only=True)
class Completion:
    """The outcome of one task: its record, or why it was not run (nothing to store; a re-run
    retries it)."""

    task: object
    record: dict | None = None
    lost: str = ""


def _ignore_interrupts():
    """A pool worker leaves Ctrl-C (SIGINT, sent to the whole terminal's process group) to the
    sweep's main process, which stops the pool; the workers print no traceback of their own."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class LocalExecutor:
    """``workers`` spawned processes (default ``os.cpu_count()``), or this process when 0.

    The pool uses "spawn": Drake objects do not survive ``fork``. It holds one trial per
    worker, so a worker that dies (killed, or a crash in C++) loses the trials running then,
    its own and those the broken pool stops beside it, and no others: the rest go on in a new
    pool. When two pools in a row break before finishing a trial, the workers cannot run here
    and the rest are lost (a re-run retries them).
    """

    def __init__(self, *, workers=None):
        self.workers = (os.cpu_count() or 1) if workers is None else int(workers)
        self.description = (
            "in this process" if self.workers <= 0 else f"{self.workers} local process(es)")

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def run(self, tasks, function=run_trial_task):
        tasks = list(tasks)
        if not tasks:
            return
        if self.workers <= 0:
            for task in tasks:
                try:
                    record = function(task)
                except Exception as e:
                    yield Completion(task=task, lost=f"{type(e).__name__}: {e}")
                else:
                    yield Completion(task=task, record=record)
            return
        queue = collections.deque(tasks)
        barren = 0
        while queue:
            finished = yield from self._run_pool(queue, function)
            barren = 0 if finished else barren + 1
            if barren == 2:
                for task in queue:
                    yield Completion(task=task, lost="two pools in a row broke before "
                                                     "finishing a trial")
                return

    def _run_pool(self, queue, function):
        """Runs the tasks of ``queue`` (taking them from it) on a new pool until it is empty
        or the pool breaks; returns how many finished."""
        workers = min(self.workers, len(queue))
        pool = concurrent.futures.ProcessPoolExecutor(
            max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
            initializer=_ignore_interrupts)
        running, finished, broken = {}, 0, False
        with pool:
            try:
                while running or (queue and not broken):
                    while queue and not broken and len(running) < workers:
                        try:
                            future = pool.submit(function, queue[0])
                        except BrokenProcessPool:  # Broken before its running trials failed.
                            broken = True
                        else:
                            running[future] = queue.popleft()
                    done, _ = concurrent.futures.wait(
                        running, return_when=concurrent.futures.FIRST_COMPLETED)
                    for future in done:
                        task = running.pop(future)
                        try:
                            record = future.result()
                        except BrokenProcessPool as e:
                            broken = True
                            yield Completion(task=task, lost=(
                                f"{type(e).__name__}: a worker process died while this trial "
                                "or one beside it ran"))
                        except Exception as e:
                            yield Completion(task=task, lost=f"{type(e).__name__}: {e}")
                        else:
                            finished += 1
                            yield Completion(task=task, record=record)
            except BaseException:
                # Ctrl-C: drop the queued trials and stop the running ones (their workers
                # ignore SIGINT) rather than wait for them; what finished is stored already.
                # Then wait for the pool's manager thread, which the dead workers end: left
                # running, it closes its wake-up pipe while the interpreter's exit writes to
                # it (a traceback after the exit code).
                processes = getattr(pool, "_processes", None) or {}
                for process in list(processes.values()):
                    process.terminate()
                pool.shutdown(wait=True, cancel_futures=True)
                raise
        return finished


def _worker_settings():
    """This process's values of ``DASK_WORKER_CONFIG``'s keys (on a worker, through
    ``Client.run``)."""
    import dask

    return {key: dask.config.get(key) for key in DASK_WORKER_CONFIG}


class DaskExecutor:
    """A Dask ``distributed`` cluster: the scheduler at ``address`` (``tcp://host:8786``), or
    without one a ``LocalCluster`` of ``workers`` processes with one thread each.

    Run remote workers with one thread each (``dask worker ADDRESS --nthreads 1 --nworkers
    N``): a trial is single-threaded Python and C++, so threads would only share one GIL; and
    without Dask's profiler and fast monitors (``DASK_WORKER_ENVIRONMENT``; a warning says when
    a worker runs them). The local cluster's workers are started so.
    Every worker needs this package installed and the scenario files at the paths the sweep
    resolved (the same checkout path, or a shared filesystem); a worker whose scenario differs
    loses the trial (``ScenarioMismatch``) instead of recording it.
    """

    def __init__(self, *, address=None, workers=None):
        try:
            import distributed  # noqa: F401 (checked here, imported where used)
        except ImportError as e:
            raise BenchError(
                "--executor dask: the dask distributed package is not installed "
                "(pip install 'dct-drake[cluster]')"
            ) from e
        self.address = address
        self.workers = (os.cpu_count() or 1) if workers is None else int(workers)
        if address is None and self.workers < 1:
            raise BenchError(f"--workers: ({workers}) a local Dask cluster needs at least 1")
        self.description = (
            f"Dask scheduler {address}" if address else
            f"a local Dask cluster of {self.workers} process(es)")
        self._cluster = None
        self._client = None

    def __enter__(self):
        from distributed import Client, LocalCluster

        import dask

        if self.address is None:
            # The nanny hands its configuration to the worker process it spawns.
            with dask.config.set(DASK_WORKER_CONFIG):
                self._cluster = LocalCluster(
                    n_workers=self.workers, threads_per_worker=1, processes=True,
                    dashboard_address=None,
                )
            self._client = Client(self._cluster)
        else:
            try:
                self._client = Client(self.address, timeout="30s")
            except (OSError, TimeoutError) as e:
                raise BenchError(f"--address: cannot reach the Dask scheduler at "
                                 f"{self.address}: {e}") from e
            unlike = {worker for worker, settings in self._client.run(_worker_settings).items()
                      if settings != DASK_WORKER_CONFIG}
            if unlike:
                warnings.warn(
                    f"{len(unlike)} Dask worker(s) run Dask's profiler or its fast monitors, "
                    "which slow a trial by a quarter; start them with "
                    + " ".join(f"{k}={v}" for k, v in DASK_WORKER_ENVIRONMENT.items()),
                    RuntimeWarning, stacklevel=2)
        return self

    def __exit__(self, *exc):
        if self._client is not None:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()
        self._client = self._cluster = None
        return False

    @property
    def client(self):
        return self._client

    def run(self, tasks, function=run_trial_task):
        from distributed import as_completed

        if self._client is None:
            raise RuntimeError("DaskExecutor.run outside its `with` block")
        tasks = list(tasks)
        if not tasks:
            return
        # pure=False: two tasks are never merged by Dask's result cache.
        futures = {self._client.submit(function, task, pure=False): task for task in tasks}
        try:
            for future in as_completed(futures):
                task = futures[future]
                try:
                    record = future.result()
                except Exception as e:
                    # E.g. KilledWorker (a worker died on this task too often), or the
                    # worker's ScenarioMismatch or MethodUnavailable.
                    yield Completion(task=task, lost=f"{type(e).__name__}: {e}")
                else:
                    yield Completion(task=task, record=record)
                future.release()
        except BaseException:
            self._client.cancel(list(futures))
            raise


def make_executor(kind="local", *, workers=None, address=None):
    """The executor of ``--executor``/``--workers``/``--address``."""
    if kind == "local":
        if address is not None:
            raise BenchError("--address: only with --executor dask")
        return LocalExecutor(workers=workers)
    if kind == "dask":
        return DaskExecutor(address=address, workers=workers)
    raise BenchError(f"--executor: ({kind!r}) must be one of {', '.join(EXECUTORS)}")
