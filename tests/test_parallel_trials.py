"""Trials in worker processes (paloco_drake.parallel): the serial run's per-trial figures, failures named."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from paloco_drake.evaluate import Protocol, evaluate
from paloco_drake.parallel import TrialFailed, TrialPool


def square_unless_three(value: int) -> int:
    """A trial that fails on 3 (module level: workers import it by name)."""
    if value == 3:
        raise ValueError("three is refused")
    return value * value


def identity(value: int) -> int:
    return value


PARENT_WAIT_S = 120.0
"""s; how long a trial in the test's own process waits for a worker to run a trial meanwhile (the workers' start
takes a few seconds on a loaded machine)."""


def trial_alongside_a_worker(value: int, parent_pid: int, marker: str, refuse_in: str) -> int:
    """A trial that records which process ran it (its pid) and runs in the test's process only while a worker
    runs one too: there it waits until a worker's trial has left `marker`, so that both processes must take
    trials. Raises in the process named by refuse_in ("parent", "worker"; anything else: nowhere)."""
    in_parent = os.getpid() == parent_pid
    if in_parent:
        deadline = time.monotonic() + PARENT_WAIT_S
        while not Path(marker).exists():
            if time.monotonic() > deadline:
                raise TimeoutError("no worker ran a trial while this process was in one")
            time.sleep(0.01)
    else:
        Path(marker).touch()
    if refuse_in == ("parent" if in_parent else "worker"):
        raise ValueError(f"trial {value + 1} refused in the {refuse_in}")
    return os.getpid()


def die_in_a_worker(value: int, parent_pid: int, marker: str) -> int:
    """A trial whose worker process dies (no exception to send back); in the test's process it waits, as
    trial_alongside_a_worker does, until a worker has taken a trial (and died in it)."""
    if os.getpid() != parent_pid:
        Path(marker).touch()
        os._exit(7)
    return trial_alongside_a_worker(value, parent_pid, marker, "nowhere")


@pytest.mark.slow
def test_two_workers_give_the_serial_runs_per_trial_figures():
    protocol = Protocol("lateral_impulse", impulse=16.6)
    serial = evaluate("paloco", protocol, trials=3, seed=11, jobs=1)
    parallel = evaluate("paloco", protocol, trials=3, seed=11, jobs=2)
    assert parallel["per_trial"] == serial["per_trial"]
    assert parallel == serial
    assert len({trial["hit_time"] for trial in serial["per_trial"]}) == 3  # three different trials


def test_results_come_back_in_trial_order_from_both_processes(tmp_path):
    finished = []
    with TrialPool(2) as pool:
        marker = str(tmp_path / "a worker ran a trial")
        arguments = [(k, os.getpid(), marker, "nowhere") for k in range(6)]
        pids = pool.map(trial_alongside_a_worker, arguments, on_result=lambda k, r: finished.append(k))
        assert pool.map(square_unless_three, [(k,) for k in (5, 1, 4, 2)]) == [25, 1, 16, 4]
    assert sorted(finished) == list(range(6))
    assert os.getpid() in pids  # this process ran trials (it waited in each for a worker to run one too)
    assert len(set(pids)) == 2  # and so did the worker


@pytest.mark.parametrize("refuse_in", ["parent", "worker"])
def test_a_trial_failing_in_either_process_is_named(refuse_in, tmp_path):
    arguments = [(k, os.getpid(), str(tmp_path / "marker"), refuse_in) for k in range(6)]
    with TrialPool(2) as pool, pytest.raises(TrialFailed) as raised:
        pool.map(trial_alongside_a_worker, arguments, describe=lambda k: f"case {k + 1}")
    k = raised.value.trial
    assert str(raised.value) == f"case {k + 1} failed: ValueError: trial {k + 1} refused in the {refuse_in}"
    assert isinstance(raised.value.__cause__, ValueError)


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_failing_trial_is_reported_with_its_trial(jobs):
    with TrialPool(jobs) as pool, pytest.raises(TrialFailed, match=r"^trial 3 failed: ValueError: three is refused$"):
        pool.map(square_unless_three, [(k,) for k in (1, 2, 3, 4)])


def test_a_worker_that_dies_ends_the_map_with_its_trial_not_a_hang(tmp_path):
    arguments = [(k, os.getpid(), str(tmp_path / "marker")) for k in range(6)]
    with TrialPool(2) as pool:
        with pytest.raises(TrialFailed, match="worker process died") as raised:
            pool.map(die_in_a_worker, arguments, describe=lambda k: f"case {k}")
        assert str(raised.value).startswith(f"case {raised.value.trial} failed")
        assert pool.map(identity, [(0,), (1,)]) == [0, 1]  # a new pool after the broken one


def announce_then_sleep(marker: str, seconds: float) -> None:
    """A worker's warm-up that says it has begun (it leaves `marker`) and then takes `seconds`."""
    Path(marker).touch()
    time.sleep(seconds)


def test_a_started_pool_closes_at_once_without_waiting_for_its_workers(tmp_path):
    pool = TrialPool(2).start(identity)
    clock = time.perf_counter()
    pool.close(wait=False)  # its workers' start is under way (or just done)
    assert time.perf_counter() - clock < 1.0
    marker = tmp_path / "the worker is up"
    pool = TrialPool(2).start(identity, warm_up=(announce_then_sleep, (str(marker), 5.0)))
    deadline = time.monotonic() + PARENT_WAIT_S
    while not marker.exists():
        assert time.monotonic() < deadline, "the worker did not start"
        time.sleep(0.01)
    clock = time.perf_counter()
    pool.close(wait=False)
    assert time.perf_counter() - clock < 1.0  # not after the worker's 5 s warm-up


def test_a_refused_input_after_the_workers_started_is_one_line_and_the_process_exits():
    command = [sys.executable, "-m", "paloco_drake.evaluate", "--policy", "paloco", "--protocol", "lateral_impulse"]
    command += ["--impulse", "1000", "--jobs", "2"]
    repository = Path(__file__).resolve().parents[1]
    finished = subprocess.run(command, capture_output=True, text=True, timeout=120, cwd=repository)
    assert finished.returncode == 2
    assert finished.stderr.strip().splitlines() == ["error: --impulse 1000.0 N s is outside [0, 100.0]"]


@pytest.mark.slow
def test_the_papers_drake_cells_give_the_same_trials_in_workers(tmp_path):
    from dataclasses import replace

    from analysis.paper.common import QUICK, Run
    from analysis.paper.sweep import sweep_cell
    from analysis.paper.table5 import drake_cell

    sizes = replace(QUICK, table5_trials=2, sweep_trials=2)
    cells = {}
    for jobs in (1, 2):
        run = Run(out=tmp_path / f"jobs{jobs}", sizes=sizes, quick=True, progress=True, use_cache=False, jobs=jobs)
        bar = run.progress_bar(4, "cells")
        try:
            cells[jobs] = (drake_cell(run, "paloco", 2.2, bar), sweep_cell(run, "paloco", 35.0, bar))
        finally:
            run.close()
        assert bar.n == 4  # the bar counted every trial
    assert cells[2] == cells[1]
    assert len({trial["hit_time"] for trial in cells[1][0]}) == 2


def test_analysis_paper_refuses_no_jobs_in_one_line(capsys):
    from analysis.paper.__main__ import main

    with pytest.raises(SystemExit) as exit_info:
        main(["--jobs", "0", "--out", "/tmp/unused"])
    assert exit_info.value.code == 2
    assert capsys.readouterr().err.strip().splitlines() == ["error: --jobs must be at least 1, got 0 (see --help)"]
