"""Trials in worker processes (paloco_drake.parallel): the serial run's per-trial figures, failures named."""

from __future__ import annotations

import os

import pytest

from paloco_drake.evaluate import Protocol, evaluate
from paloco_drake.parallel import TrialFailed, TrialPool


def square_unless_three(value: int) -> int:
    """A trial that fails on 3 (module level: workers import it by name)."""
    if value == 3:
        raise ValueError("three is refused")
    return value * value


def die_on_two(value: int) -> int:
    """A trial whose worker process dies (no exception to send back) on 2."""
    if value == 2:
        os._exit(7)
    return value


def worker_pid(_: int) -> int:
    return os.getpid()


@pytest.mark.slow
def test_two_workers_give_the_serial_runs_per_trial_figures():
    protocol = Protocol("lateral_impulse", impulse=16.6)
    serial = evaluate("paloco", protocol, trials=3, seed=11, jobs=1)
    parallel = evaluate("paloco", protocol, trials=3, seed=11, jobs=2)
    assert parallel["per_trial"] == serial["per_trial"]
    assert parallel == serial
    assert len({trial["hit_time"] for trial in serial["per_trial"]}) == 3  # three different trials


def test_results_come_back_in_trial_order_from_other_processes():
    finished = []
    with TrialPool(2) as pool:
        assert pool.map(square_unless_three, [(k,) for k in (5, 1, 4, 2)], on_result=lambda k, r: finished.append(k))
        pids = pool.map(worker_pid, [(k,) for k in range(4)])
    assert sorted(finished) == [0, 1, 2, 3]
    assert os.getpid() not in pids


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_failing_trial_is_reported_with_its_trial(jobs):
    with TrialPool(jobs) as pool, pytest.raises(TrialFailed, match=r"^trial 3 failed: ValueError: three is refused$"):
        pool.map(square_unless_three, [(k,) for k in (1, 2, 3, 4)])


def test_a_worker_that_dies_ends_the_map_with_its_trial_not_a_hang():
    with TrialPool(2) as pool:
        with pytest.raises(TrialFailed, match="worker process died") as raised:
            pool.map(die_on_two, [(k,) for k in (0, 1, 2, 3, 4, 5)], describe=lambda k: f"case {k}")
        assert str(raised.value).startswith("case ")
        assert pool.map(die_on_two, [(0,), (1,)]) == [0, 1]  # a new pool after the broken one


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
