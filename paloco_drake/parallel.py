"""Independent trials in worker processes: ``TrialPool.map`` runs ``function(*arguments)`` for each trial.

Each trial is a deterministic function of its arguments (a Drake run from a fixed initial state), so a trial's
result does not depend on which process ran it or in what order: ``jobs=N`` gives ``jobs=1``'s per-trial results
(tests/test_parallel_trials.py). With ``jobs=1`` the trials run in this process, one after another.

Workers are forked by a fork server (``forkserver``: a fresh single-purpose process that has imported torch, Drake
and the trial's module, never this process with its threads; ``spawn`` where there is no fork server) and each runs
its BLAS and torch on one thread, as the workers together already use the cores. A trial's exception is raised again
here as a ``TrialFailed`` naming the trial; a worker that dies (a crash, a kill) ends the map with a ``TrialFailed``
naming the earliest trial left unfinished by it (the pool cannot tell which of its workers' trials killed it), not a
hang.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Sequence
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


def _describe_default(trial: int) -> str:
    return f"trial {trial + 1}"


class TrialPool:
    """Runs trials in `jobs` worker processes (default: available_cores()), or in this process for jobs=1.

    The workers start at the first map with jobs > 1 and serve every later map (their start, a few seconds of
    imports, is paid once); ``close`` (or leaving the ``with`` block) stops them.
    """

    def __init__(self, jobs: int | None = None):
        self.jobs = available_cores() if jobs is None else int(jobs)
        if self.jobs < 1:
            raise ValueError(f"jobs must be at least 1, got {self.jobs}")
        self._executor: ProcessPoolExecutor | None = None

    def __enter__(self) -> TrialPool:
        return self

    def __exit__(self, *exception) -> None:
        self.close()

    def close(self) -> None:
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None

    def map(
        self,
        function: Callable[..., Any],
        arguments: Sequence[tuple],
        describe: Callable[[int], str] = _describe_default,
        on_result: Callable[[int, Any], None] | None = None,
    ) -> list:
        """[function(*arguments[k]) for k], in order; on_result(k, result) as each trial finishes (e.g. a progress
        bar). `function` must be a module-level function (workers import it by name); describe(k) names trial k
        in a failure's message. The first failure cancels the trials not yet started and raises TrialFailed."""
        if self.jobs == 1 or len(arguments) <= 1:
            return self._map_here(function, arguments, describe, on_result)
        if self._executor is None:
            self._executor = ProcessPoolExecutor(
                max_workers=self.jobs, mp_context=_worker_context(function), initializer=_single_threaded_worker
            )
        futures: dict[Future, int] = {
            self._executor.submit(function, *trial_arguments): k for k, trial_arguments in enumerate(arguments)
        }
        results: list = [None] * len(arguments)
        pending = set(futures)
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                # Report the earliest failed trial of this batch, the one a serial run would have stopped at.
                for future in sorted(done, key=futures.__getitem__):
                    k = futures[future]
                    error = future.exception()
                    if isinstance(error, BrokenProcessPool):
                        raise TrialFailed(k, describe(k), "its worker process died (or another one did)") from error
                    if error is not None:
                        raise TrialFailed(k, describe(k), f"{type(error).__name__}: {error}") from error
                    results[k] = future.result()
                    if on_result is not None:
                        on_result(k, results[k])
        except BaseException:
            for future in pending:
                future.cancel()
            if any(isinstance(f.exception(), BrokenProcessPool) for f in futures if f.done() and not f.cancelled()):
                self._executor.shutdown(wait=False, cancel_futures=True)
                self._executor = None  # a broken pool takes no more work: the next map starts a new one
            raise
        return results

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
