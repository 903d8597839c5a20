"""Independent trials in several processes: ``TrialPool.map`` runs ``function(*arguments)`` for each trial.

Each trial is a deterministic function of its arguments (a Drake run from a fixed initial state), so a trial's
result does not depend on which process ran it or in what order: ``jobs=N`` gives ``jobs=1``'s per-trial results
(tests/test_parallel_trials.py). With ``jobs=N`` the trials run in N - 1 worker processes and in this process, which
has already imported everything and loaded what the trials share: whichever of them is free takes the next
unstarted trial (a thread here keeps the workers fed while this process is in a trial of its own). With ``jobs=1``
the trials run here, one after another.

Workers are forked by a fork server (``forkserver``: a fresh single-purpose process that has imported torch, Drake
and the trial's module, never this process with its threads; ``spawn`` where there is no fork server). Their start
(the fork server's imports, about a second and a half) is paid once per pool, and ``TrialPool.start`` begins it
without waiting, so that it overlaps this process's own start-up; until the workers are up, this process runs the
trials alone. While workers run, every process (this one included) runs BLAS and torch on one thread, as together
they already use the cores.

Failures: a trial's exception is raised again here as a ``TrialFailed`` naming the trial; a worker that dies (a
crash, a kill) ends the map with a ``TrialFailed`` naming the earliest trial left unfinished by it (the pool cannot
tell which of its workers' trials killed it), not a hang. After a failure no new trial starts, the trials already
running finish, and the earliest failed trial is the one named: as trials start in order, that is the trial a
serial run would have stopped at, whichever process ran it.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

__all__ = ["TrialFailed", "TrialPool", "available_cores"]


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity, which a container or taskset may narrow)."""
    return len(os.sched_getaffinity(0))


class TrialFailed(RuntimeError):
    """A trial raised (its exception is the __cause__) or its worker process died."""

    def __init__(self, trial: int, description: str, reason: str):
        super().__init__(f"{description} failed: {reason}")
        self.trial = trial


def _single_threaded_worker() -> None:
    """Worker set-up: one BLAS / OpenMP thread and one torch thread (the processes share the cores)."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    import torch

    torch.set_num_threads(1)


@contextlib.contextmanager
def _single_threaded_here() -> Iterator[None]:
    """This process's BLAS / OpenMP and torch on one thread while its trials share the cores with workers."""
    from threadpoolctl import threadpool_limits

    torch = sys.modules.get("torch")
    torch_threads = torch.get_num_threads() if torch is not None else None
    with threadpool_limits(1):
        if torch is not None:
            torch.set_num_threads(1)
        try:
            yield
        finally:
            if torch is not None:
                torch.set_num_threads(torch_threads)


def _nothing() -> None:
    """A worker's first call when there is nothing to warm up: it makes the executor start the process."""


PRELOADED_MODULES = ("torch", "pydrake.all", "paloco_drake.evaluation", "paloco_drake.policies")
"""What the fork server imports once, before it forks the workers (instead of each worker importing them)."""


def _worker_context(function: Callable) -> multiprocessing.context.BaseContext:
    """The fork server where there is one (Linux): a fresh process, not this one, that imports the trial's
    modules once and forks each worker from there, so a worker starts in a fraction of a second instead of
    importing torch and Drake itself (about 4 s here); spawn elsewhere."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload([*PRELOADED_MODULES, function.__module__])
    return context


FORK_WAIT_S = 10.0
"""s; at most this long ``close`` waits for workers being forked (milliseconds each once the fork server is up)."""


def _describe_default(trial: int) -> str:
    return f"trial {trial + 1}"


class _WorkerStart:
    """The worker processes of a TrialPool, started by a thread of their own: starting a process blocks until
    the fork server has finished its imports, and the caller should go on with its own start-up meanwhile.
    ``ready`` resolves to the executor once every worker has been started (or to the error that stopped that).

    The fork server's imports are waited for with a probe (a bare process that does nothing) before the executor
    asks for its workers: a fork asked for and left pending when this process exits (a refused input, say) is
    still served, and a bare process then ends quietly, where an executor's worker would fail on the executor's
    queues, gone with this process, and print a traceback. Once the fork server is up, the workers' forks take
    milliseconds, and ``stop`` waits for them."""

    def __init__(self, workers: int, function: Callable, warm_up: tuple[Callable, tuple] | None):
        self.workers = workers
        self.ready: Future = Future()
        self._lock = threading.Lock()
        self._stopped = False
        self._forking = threading.Event()  # the fork server is up and the executor is forking its workers
        self._done = threading.Event()
        thread = threading.Thread(target=self._start, args=(function, warm_up), name="TrialPool start", daemon=True)
        thread.start()

    def _start(self, function: Callable, warm_up: tuple[Callable, tuple] | None) -> None:
        warm_up_function, warm_up_arguments = warm_up if warm_up is not None else (_nothing, ())
        executor = None
        try:
            context = _worker_context(function)
            if context.get_start_method() == "forkserver":
                probe = context.Process(target=_nothing, name="TrialPool fork server probe", daemon=True)
                probe.start()  # returns once the fork server, its imports done, has forked it
                probe.join()
            with self._lock:
                if self._stopped:
                    return
                self._forking.set()
            executor = ProcessPoolExecutor(
                max_workers=self.workers, mp_context=context, initializer=_single_threaded_worker
            )
            # The executor starts a process per submitted call while none is idle: one call per worker starts
            # them all. Their results are not read: a worker that dies in it fails the trials it is given next.
            for _ in range(self.workers):
                executor.submit(warm_up_function, *warm_up_arguments)
        except BaseException as error:  # noqa: BLE001 -- any failure to start is handed to map via ready
            with self._lock:
                if not self._stopped:
                    self.ready.set_exception(error)
            if executor is not None:
                executor.shutdown(wait=False, cancel_futures=True)
            return
        finally:
            self._done.set()
        with self._lock:
            stopped = self._stopped
            if not stopped:
                self.ready.set_result(executor)
        if stopped:  # closed while forking its workers: nobody will use them
            executor.shutdown(wait=False, cancel_futures=True)

    def executor(self) -> ProcessPoolExecutor | None:
        """The started executor, or None while the workers are still starting (raises what stopped the start)."""
        return self.ready.result() if self.ready.done() else None

    def stop(self, wait: bool) -> None:
        """Shuts the workers down; with wait, after their calls under way have finished. The fork server's imports
        are never waited for (the start thread then forks no workers); the workers' forks, once asked for, are."""
        with self._lock:
            self._stopped = True
            forking = self._forking.is_set()
        if forking:
            self._done.wait(FORK_WAIT_S)
        with self._lock:
            executor = self.ready.result() if self.ready.done() and self.ready.exception() is None else None
        if executor is not None:
            executor.shutdown(wait=wait, cancel_futures=True)


class TrialPool:
    """Runs trials in this process and `jobs` - 1 worker processes (default jobs: available_cores()), or in this
    process alone for jobs=1.

    ``start`` begins starting the workers and returns at once; otherwise the first map with jobs > 1 does. The
    workers serve every later map (their start is paid once); ``close`` (or leaving the ``with`` block) stops them.
    """

    WORKER_QUEUE = 2
    """Trials in flight per worker while many are left: one running, one queued behind it, so that a worker goes
    straight on to its next trial instead of waiting for this process (busy with a trial of its own) to hand it
    one. Near the end it is one, so that no worker is left with a queue while this process has nothing to do."""

    def __init__(self, jobs: int | None = None):
        self.jobs = available_cores() if jobs is None else int(jobs)
        if self.jobs < 1:
            raise ValueError(f"jobs must be at least 1, got {self.jobs}")
        self._workers: _WorkerStart | None = None

    def __enter__(self) -> TrialPool:
        return self

    def __exit__(self, *exception) -> None:
        self.close()

    def start(self, function: Callable[..., Any], warm_up: tuple[Callable, tuple] | None = None) -> TrialPool:
        """Begins starting the jobs - 1 workers for trials of `function` and returns without waiting (no-op for
        jobs=1 or when they are already started). Each worker first calls warm_up = (f, arguments), if given: a
        module-level f that loads what its trials share (e.g. the policy), its result and its errors ignored."""
        if self.jobs > 1 and self._workers is None:
            self._workers = _WorkerStart(self.jobs - 1, function, warm_up)
        return self

    def close(self, wait: bool = True) -> None:
        """Stops the workers. With wait (the default), after the calls they are running have finished; without,
        at once (e.g. a refused input after start: the workers' start is never waited for either way)."""
        workers, self._workers = self._workers, None
        if workers is not None:
            workers.stop(wait)

    def map(
        self,
        function: Callable[..., Any],
        arguments: Sequence[tuple],
        describe: Callable[[int], str] = _describe_default,
        on_result: Callable[[int, Any], None] | None = None,
    ) -> list:
        """[function(*arguments[k]) for k], in order; on_result(k, result) as each trial finishes (e.g. a progress
        bar; never two calls at once, though a worker's trial is reported from another thread). `function` must
        be a module-level function (workers import it by name); describe(k) names trial k in a failure's message.
        The first failure stops new trials from starting; the earliest failed trial is raised as TrialFailed."""
        if self.jobs == 1 or len(arguments) <= 1:
            return self._map_here(function, arguments, describe, on_result)
        self.start(function)
        shared = _SharedMap(self._workers, function, arguments, on_result, self.WORKER_QUEUE)
        try:
            shared.run()
        finally:
            start_failed = self._workers.ready.done() and self._workers.ready.exception() is not None
            if shared.worker_died or start_failed:  # a broken pool takes no more work: the next map starts anew
                self._workers.stop(wait=False)
                self._workers = None
        return shared.results_or_failure(describe)

    @staticmethod
    def _map_here(function, arguments, describe, on_result) -> list:
        results = []
        for k, trial_arguments in enumerate(arguments):
            try:
                result = function(*trial_arguments)
            except Exception as error:
                raise TrialFailed(k, describe(k), f"{type(error).__name__}: {error}") from error
            results.append(result)
            if on_result is not None:
                on_result(k, result)
        return results


class _SharedMap:
    """One map over this process and the workers: both take trials in order from one counter. This thread runs
    trials here; a feeder thread submits trials to the workers and collects their results."""

    def __init__(self, workers: _WorkerStart, function: Callable, arguments: Sequence[tuple], on_result, queue: int):
        self.workers, self.function, self.arguments, self.on_result = workers, function, arguments, on_result
        self.queue = queue
        self.results: list = [None] * len(arguments)
        self.failures: dict[int, tuple[str, BaseException]] = {}
        self.worker_died = False
        self._next_trial = 0
        self._stopped = False  # no trial starts any more (a failure, or this thread was interrupted)
        self._abandoned = False  # and the feeder does not wait for the workers' trials under way
        self._lock = threading.Lock()  # the counter, the failures, and on_result calls
        self._wake_feeder: Future = Future()  # set once nothing is left to hand out
        self._feeder_error: BaseException | None = None

    def _claim(self) -> int | None:
        with self._lock:
            if self._stopped or self._next_trial == len(self.arguments):
                return None
            self._next_trial += 1
            return self._next_trial - 1

    def _finish(self, k: int, result: Any = None, failure: tuple[str, BaseException] | None = None) -> None:
        with self._lock:
            if failure is not None:
                self.failures[k] = failure
                self._stopped = True
                return
            self.results[k] = result
            if self.on_result is not None and not self._abandoned:
                try:
                    self.on_result(k, result)
                except BaseException:
                    self._stopped = True
                    raise

    def run(self) -> None:
        feeder = threading.Thread(target=self._feed, name="TrialPool feeder", daemon=True)
        feeder.start()
        try:
            with _single_threaded_here():
                while (k := self._claim()) is not None:
                    try:
                        result = self.function(*self.arguments[k])
                    except Exception as error:
                        self._finish(k, failure=("raised", error))
                        break
                    self._finish(k, result)
            if not self._wake_feeder.done():
                self._wake_feeder.set_result(None)
            feeder.join()  # after the workers' trials under way: their failures may be earlier trials
        except BaseException:
            with self._lock:
                self._stopped = self._abandoned = True
            if not self._wake_feeder.done():
                self._wake_feeder.set_result(None)
            raise
        if self._feeder_error is not None:
            raise self._feeder_error

    def _feed(self) -> None:
        try:
            wait([self.workers.ready, self._wake_feeder], return_when=FIRST_COMPLETED)
            executor = self.workers.executor()
            if executor is None:  # this thread ran every trial before the workers were up
                return
            in_flight: dict[Future, int] = {}
            while not self._abandoned:
                while len(in_flight) < self._in_flight_limit():
                    k = self._claim()
                    if k is None:
                        break
                    try:
                        in_flight[executor.submit(self.function, *self.arguments[k])] = k
                    except BrokenProcessPool as error:
                        self.worker_died = True
                        self._finish(k, failure=("died", error))
                if not in_flight:
                    return
                done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
                for future in sorted(done, key=in_flight.__getitem__):
                    k = in_flight.pop(future)
                    error = future.exception()
                    if isinstance(error, BrokenProcessPool):
                        self.worker_died = True
                        self._finish(k, failure=("died", error))
                    elif error is not None:
                        self._finish(k, failure=("raised", error))
                    else:
                        self._finish(k, future.result())
        except BaseException as error:  # noqa: BLE001 -- raised again by run() in the map's thread
            self._feeder_error = error
            with self._lock:
                self._stopped = True

    def _in_flight_limit(self) -> int:
        workers = self.workers.workers
        unstarted = len(self.arguments) - self._next_trial
        return workers * (self.queue if unstarted > self.queue * (workers + 1) else 1)

    def results_or_failure(self, describe: Callable[[int], str]) -> list:
        if not self.failures:
            return self.results
        k = min(self.failures)
        kind, error = self.failures[k]
        if kind == "died":
            raise TrialFailed(k, describe(k), "its worker process died (or another one did)") from error
        raise TrialFailed(k, describe(k), f"{type(error).__name__}: {error}") from error
