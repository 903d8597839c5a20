"""Data-parallel training in two gloo processes on the CPU (training.stages.distributed, torchrun)."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from paloco_drake.typed_yaml import ConfigError
from training.stages import distributed

pytestmark = pytest.mark.slow

REPOSITORY = Path(__file__).resolve().parents[3]


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _torchrun(*arguments: str, timeout: float = 240.0) -> subprocess.CompletedProcess:
    environment = {**os.environ, "PYTHONPATH": str(REPOSITORY), "OMP_NUM_THREADS": "1"}
    command = [
        sys.executable,
        "-m",
        "torch.distributed.run",
        "--nproc-per-node",
        "2",
        "--master-addr",
        "127.0.0.1",
        "--master-port",
        str(_free_port()),
        *arguments,
    ]
    return subprocess.run(
        command, cwd=REPOSITORY, env=environment, capture_output=True, text=True, timeout=timeout, check=False
    )


def test_every_stage_trains_in_two_processes(tmp_path):
    runs = {stage: tmp_path / stage for stage in ("teacher", "student", "residual")}
    stage_arguments = {
        "teacher": [],
        "student": ["--teacher", str(runs["teacher"])],
        "residual": ["--student", str(runs["student"])],
    }
    for stage, extra in stage_arguments.items():
        result = _torchrun(
            "-m", "training.train", stage, "--preset", "smoke", "--run-dir", str(runs[stage]), "--no-progress", *extra
        )
        assert result.returncode == 0, result.stderr[-3000:]
        # Process 0 alone reports and writes; the step count is both processes' worlds.
        assert result.stdout.count("x 2 processes") == 1
        assert "256 env steps" in result.stdout
        assert (runs[stage] / "policy.pt").is_file()
        assert sorted(path.name for path in runs[stage].glob("checkpoint_*.pt")) == [
            "checkpoint_000001.pt",
            "checkpoint_000002.pt",
        ]


def test_the_processes_hold_one_policy_trained_on_different_worlds(tmp_path):
    """Gradients are averaged and networks broadcast: the actors agree exactly. Without that (the broken case,
    rsl_rl's synchronization switched off) they drift apart within two iterations."""
    figures = {}
    for mode in ("synchronized", "unsynchronized"):
        result = _torchrun("tests/training/stages/distributed_check.py", mode, str(tmp_path))
        assert result.returncode == 0, result.stderr[-3000:]
        figures[mode] = json.loads((tmp_path / f"{mode}.json").read_text())
    assert figures["synchronized"]["world_size"] == 2
    assert figures["synchronized"]["max_actor_difference"] == 0.0
    assert figures["synchronized"]["max_command_difference"] > 0.0
    assert figures["unsynchronized"]["max_actor_difference"] > 1.0e-3


def test_a_group_without_a_run_folder_is_refused(tmp_path):
    result = _torchrun("-m", "training.train", "teacher", "--preset", "smoke", "--no-progress")
    assert result.returncode != 0
    assert "error: a run of several processes needs --run-dir" in result.stderr
    # Process 0 cannot make the run folder: every process stops with its message (none waits for process 0).
    (tmp_path / "config.yaml").write_text("stage: teacher\n")
    result = _torchrun(
        "-m", "training.train", "teacher", "--preset", "smoke", "--run-dir", str(tmp_path), "--no-progress", timeout=120
    )
    assert result.returncode != 0
    assert result.stderr.count("already holds a run") == 2


def test_process_group_variables_are_checked(monkeypatch):
    monkeypatch.setenv("WORLD_SIZE", "2")
    monkeypatch.setenv("RANK", "2")
    with pytest.raises(ConfigError, match="RANK 2"):
        distributed.process_group_from_environment()
    monkeypatch.setenv("RANK", "one")
    with pytest.raises(ConfigError, match="RANK='one' is not an integer"):
        distributed.process_group_from_environment()
    monkeypatch.setenv("RANK", "1")
    monkeypatch.setenv("LOCAL_RANK", "1")
    group = distributed.process_group_from_environment()
    assert (group.world_size, group.rank, group.local_rank, group.is_main) == (2, 1, 1, False)
    assert distributed.process_device("cuda", group) == "cuda:1"
    assert distributed.process_device("cpu", group) == "cpu"
