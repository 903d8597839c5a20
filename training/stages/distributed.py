"""Data-parallel training across processes: ``torchrun --nproc-per-node N python -m training.train STAGE ...``.

rsl_rl 5.5 averages the gradients of PPO and distillation across processes and broadcasts the networks from
process 0 (plain ``torch.distributed`` calls), but its runner initializes NCCL and a CUDA device per process.
Here the process group is set up before anything else: NCCL when the stage runs on CUDA devices (process r on
``cuda:<local rank>``), gloo on the CPU, so that a machine without GPUs runs (and tests) the same code.

Each process steps its own worlds (``num_envs`` each) with its own seed (the run's seed + rank); process 0 alone
writes the run folder (config.yaml, checkpoints, train.log, policy.pt); the others wait for it at the points
where they read it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch
import torch.distributed

from paloco_drake.typed_yaml import ConfigError


@dataclass(frozen=True)
class ProcessGroup:
    world_size: int = 1
    rank: int = 0
    local_rank: int = 0

    @property
    def is_distributed(self) -> bool:
        return self.world_size > 1

    @property
    def is_main(self) -> bool:
        """Process 0, which writes the run folder and logs."""
        return self.rank == 0


def _integer_variable(name: str, default: int) -> int:
    value = os.environ.get(name)
    if value is None:
        return default
    try:
        return int(value)
    except ValueError:
        raise ConfigError(f"environment variable {name}={value!r} is not an integer") from None


def process_group_from_environment() -> ProcessGroup:
    """The process's place in the group from torchrun's variables (WORLD_SIZE, RANK, LOCAL_RANK); one process
    without them."""
    world_size = _integer_variable("WORLD_SIZE", 1)
    rank = _integer_variable("RANK", 0)
    local_rank = _integer_variable("LOCAL_RANK", rank)
    if world_size < 1 or not 0 <= rank < world_size or not 0 <= local_rank < world_size:
        raise ConfigError(f"RANK {rank} and LOCAL_RANK {local_rank} must be in [0, WORLD_SIZE={world_size})")
    return ProcessGroup(world_size, rank, local_rank)


_current = ProcessGroup()


def current() -> ProcessGroup:
    """This process's group (one process until setup())."""
    return _current


def process_device(device: str, group: ProcessGroup) -> str:
    """The torch device of this process: 'cuda' becomes cuda:<local rank> in a group; others stay as given."""
    if device == "cuda" and group.is_distributed:
        return f"cuda:{group.local_rank}"
    return device


def setup(device: str) -> ProcessGroup:
    """Joins torchrun's process group (NCCL for CUDA, gloo for the CPU) and returns this process's place in it."""
    global _current
    group = process_group_from_environment()
    _current = group
    if not group.is_distributed or torch.distributed.is_initialized():
        return group
    if device.startswith("cuda"):
        if not torch.cuda.is_available():
            raise ConfigError(f"--device {device}: no CUDA device is available to this process")
        torch.cuda.set_device(group.local_rank)
        backend = "nccl"
    else:
        backend = "gloo"
    if "MASTER_ADDR" not in os.environ or "MASTER_PORT" not in os.environ:
        raise ConfigError("WORLD_SIZE > 1 without MASTER_ADDR and MASTER_PORT: start the processes with torchrun")
    torch.distributed.init_process_group(backend=backend, rank=group.rank, world_size=group.world_size)
    return group


def on_main_then_share(action):
    """action() on process 0 (e.g. writing the run folder), the others waiting for it; a ConfigError it raises is
    raised in every process, so that none waits for a process that has stopped. Returns its result (None in the
    other processes)."""
    group = current()
    result, message = None, None
    if group.is_main:
        try:
            result = action()
        except ConfigError as error:
            message = str(error)
    if group.is_distributed:
        box = [message]
        torch.distributed.broadcast_object_list(box, src=0)
        message = box[0]
    if message is not None:
        raise ConfigError(message)
    return result


def teardown() -> None:
    if torch.distributed.is_available() and torch.distributed.is_initialized():
        torch.distributed.destroy_process_group()
