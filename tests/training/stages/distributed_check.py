"""Run under torchrun by test_distributed.py: two processes train a smoke teacher for two PPO iterations, then
compare their actors. ``synchronized`` is training as the stages run it; ``unsynchronized`` switches off rsl_rl's
parameter broadcast and gradient averaging, the broken case the check must catch.

    torchrun --nproc-per-node 2 tests/training/stages/distributed_check.py {synchronized,unsynchronized} OUT_DIR
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import torch
import torch.distributed

from training.stages import distributed
from training.stages.config import load_stage_config, rsl_rl_teacher_config
from training.stages.launch import StageOptions, make_stage_env
from training.stages.runner import TrainingRunner
from training.stages.teacher import TEACHER_OBSERVATION_GROUPS


def main(mode: str, out: Path) -> None:
    torch.set_num_threads(1)
    group = distributed.setup("cpu")
    env_config, stage = load_stage_config("teacher", "smoke")
    env = make_stage_env(env_config, StageOptions(preset="smoke"), TEACHER_OBSERVATION_GROUPS)
    runner = TrainingRunner(env, rsl_rl_teacher_config("paloco", stage), out / f"rank_{group.rank}")
    if mode == "unsynchronized":
        runner.is_distributed = False
        runner.alg.is_multi_gpu = False
    runner.learn(2, checkpoint_interval=100, show_progress=False)
    actor = torch.nn.utils.parameters_to_vector(runner.alg.actor.parameters()).detach()
    gathered = [torch.zeros_like(actor) for _ in range(group.world_size)]
    torch.distributed.all_gather(gathered, actor)
    # Each process its own worlds: the seeds differ, so do the commands the worlds follow.
    commands = torch.from_numpy(env.commands.copy())
    gathered_commands = [torch.zeros_like(commands) for _ in range(group.world_size)]
    torch.distributed.all_gather(gathered_commands, commands)
    if group.is_main:
        difference = max(float((other - gathered[0]).abs().max()) for other in gathered)
        command_difference = max(float((other - gathered_commands[0]).abs().max()) for other in gathered_commands)
        figures = {
            "max_actor_difference": difference,
            "max_command_difference": command_difference,
            "world_size": group.world_size,
        }
        (out / f"{mode}.json").write_text(json.dumps(figures))
    distributed.teardown()


if __name__ == "__main__":
    main(sys.argv[1], Path(sys.argv[2]))
