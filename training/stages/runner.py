"""The training loop: rsl_rl's OnPolicyRunner with a progress bar, atomic checkpoints and exact resume.

rsl_rl provides PPO, the rollout storage and its Logger (TensorBoard scalars); this class
replaces only the outer loop so that it can (1) show a progress bar with the figures a
locomotion run is watched by, (2) write checkpoints atomically, with the environment's
curriculum state beside the networks and the optimizer, and (3) resume from one with
the iteration count, optimizer, learning rate and curricula as they were. rsl_rl's
per-iteration console report goes to ``train.log`` in the run folder.
"""

from __future__ import annotations

import contextlib
import os
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch
from rsl_rl.runners import OnPolicyRunner
from tqdm import tqdm

from training.stages import distributed
from training.stages.checkpoints import CheckpointError, load_checkpoint, save_checkpoint

ProgressFields = Callable[[dict[str, float]], dict[str, str]]


def _mean_log(extras_logs: list[dict]) -> dict[str, float]:
    """Mean of each env log value over the steps of an iteration."""
    sums: dict[str, float] = {}
    counts: dict[str, int] = {}
    for log in extras_logs:
        for key, value in log.items():
            value = float(value.float().mean()) if isinstance(value, torch.Tensor) else float(value)
            sums[key] = sums.get(key, 0.0) + value
            counts[key] = counts.get(key, 0) + 1
    return {key: sums[key] / counts[key] for key in sums}


class TrainingRunner(OnPolicyRunner):
    """OnPolicyRunner whose env may carry curriculum state (``curriculum_state`` / ``load_curriculum_state``)."""

    def __init__(self, env, train_cfg: dict, run_dir: str | Path, device: str = "cpu") -> None:
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        super().__init__(env, train_cfg, log_dir=str(self.run_dir), device=device)
        self.completed_iterations = 0
        self.last_env_log: dict[str, float] = {}
        self.actor_frozen_iterations = 0
        """Iterations (counted from 0) whose update trains only the critic: a critic warm-up for an actor
        taken from a trained policy, whose advantages would otherwise come from an untrained value function."""

    def _configure_multi_gpu(self) -> None:
        """rsl_rl's multi-GPU settings from the process group that training.stages.distributed set up (gloo on
        CPUs, NCCL on GPUs); rsl_rl's own would start NCCL on a CUDA device whatever the run's device."""
        group = distributed.current()
        self.gpu_world_size = group.world_size
        self.is_distributed = group.is_distributed
        self.gpu_local_rank = group.local_rank
        self.gpu_global_rank = group.rank
        self.cfg["multi_gpu"] = (
            {"global_rank": group.rank, "local_rank": group.local_rank, "world_size": group.world_size}
            if group.is_distributed
            else None
        )
        if group.is_distributed and not torch.distributed.is_initialized():
            raise RuntimeError("a distributed run needs training.stages.distributed.setup() before its runner")

    # Checkpoints --------------------------------------------------------------------------------

    def checkpoint_payload(self) -> dict[str, Any]:
        payload: dict[str, Any] = {
            "completed_iterations": self.completed_iterations,
            "algorithm": self.alg.save(),
            "learning_rate": float(self.alg.learning_rate),
            "total_timesteps": int(self.logger.tot_timesteps),
            "total_time": float(self.logger.tot_time),
            "torch_rng_state": torch.get_rng_state(),
        }
        if hasattr(self.env, "curriculum_state"):
            payload["env_curriculum"] = self.env.curriculum_state()
        return payload

    def save_checkpoint(self, path: str | Path | None = None) -> Path:
        """Process 0 writes it (the others of a group hold the same networks and would write the same)."""
        path = Path(path) if path is not None else self.run_dir / f"checkpoint_{self.completed_iterations:06d}.pt"
        if distributed.current().is_main:
            save_checkpoint(self.checkpoint_payload(), path)
        return path

    def load_checkpoint(self, path: str | Path) -> None:
        payload = load_checkpoint(path)
        try:
            self.alg.load(payload["algorithm"], load_cfg=None, strict=True)
        except (KeyError, RuntimeError) as error:
            raise CheckpointError(
                f"{str(path)!r} does not fit this run's networks ({type(error).__name__}: {error}); "
                "resume with the configuration that made it"
            ) from None
        self.alg.learning_rate = payload["learning_rate"]
        for group in self.alg.optimizer.param_groups:
            group["lr"] = payload["learning_rate"]
        self.completed_iterations = int(payload["completed_iterations"])
        self.current_learning_iteration = self.completed_iterations
        self.logger.tot_timesteps = int(payload["total_timesteps"])
        self.logger.tot_time = float(payload["total_time"])
        torch.set_rng_state(payload["torch_rng_state"])
        if "env_curriculum" in payload and hasattr(self.env, "load_curriculum_state"):
            self.env.load_curriculum_state(payload["env_curriculum"])
            group = distributed.current()
            if group.rank > 0:
                # The checkpoint holds process 0's random stream; the others go on with streams of their own.
                self.env.reseed_random_stream((self.env.cfg.seed, group.rank, self.completed_iterations))

    # The loop -----------------------------------------------------------------------------------

    def _update(self) -> dict:
        if self.completed_iterations >= self.actor_frozen_iterations:
            return self.alg.update()
        actor_parameters = [parameter for parameter in self.alg.actor.parameters() if parameter.requires_grad]
        learning_rate = self.alg.learning_rate
        for parameter in actor_parameters:
            parameter.requires_grad_(False)
        try:
            return self.alg.update()
        finally:
            for parameter in actor_parameters:
                parameter.requires_grad_(True)
            # The actor's first step after the warm-up starts from the configured learning rate, whatever the
            # adaptive schedule made of the frozen-actor updates.
            self.alg.learning_rate = learning_rate
            for group in self.alg.optimizer.param_groups:
                group["lr"] = learning_rate

    def learn(
        self,
        num_learning_iterations: int,
        init_at_random_ep_len: bool = False,
        checkpoint_interval: int = 50,
        progress_fields: ProgressFields | None = None,
        show_progress: bool = True,
    ) -> None:
        """Runs num_learning_iterations more PPO iterations, checkpointing every checkpoint_interval."""
        if init_at_random_ep_len and self.completed_iterations == 0:
            self.env.episode_length_buf = torch.randint_like(
                self.env.episode_length_buf, high=int(self.env.max_episode_length)
            )
        obs = self.env.get_observations().to(self.device)
        self.alg.train_mode()
        if self.is_distributed:
            # Every process starts from process 0's networks (a fresh init differs by seed).
            self.alg.broadcast_parameters()
        console_log = (self.run_dir / "train.log").open("a") if distributed.current().is_main else open(os.devnull, "w")
        with contextlib.redirect_stdout(console_log):
            self.logger.init_logging_writer()
        start_iteration = self.completed_iterations
        final_iteration = start_iteration + num_learning_iterations
        steps_per_iteration = self.cfg["num_steps_per_env"] * self.env.num_envs
        bar = tqdm(
            total=final_iteration,
            initial=start_iteration,
            desc="iteration",
            unit="it",
            dynamic_ncols=True,
            disable=not show_progress,
        )
        try:
            for iteration in range(start_iteration, final_iteration):
                start = time.time()
                env_logs: list[dict] = []
                with torch.inference_mode():
                    for _ in range(self.cfg["num_steps_per_env"]):
                        actions = self.alg.act(obs)
                        obs, rewards, dones, extras = self.env.step(actions.to(self.env.device))
                        obs, rewards, dones = obs.to(self.device), rewards.to(self.device), dones.to(self.device)
                        self.alg.process_env_step(obs, rewards, dones, extras)
                        self.logger.process_env_step(rewards, dones, extras, None)
                        if "log" in extras:
                            env_logs.append(extras["log"])
                    collect_time = time.time() - start
                    start = time.time()
                    self.alg.compute_returns(obs)
                loss_dict = self._update()
                learn_time = time.time() - start
                self.current_learning_iteration = iteration
                self.completed_iterations = iteration + 1
                self.last_env_log = _mean_log(env_logs)
                with contextlib.redirect_stdout(console_log):
                    self.logger.log(
                        it=iteration,
                        start_it=start_iteration,
                        total_it=final_iteration,
                        collect_time=collect_time,
                        learn_time=learn_time,
                        loss_dict=loss_dict,
                        learning_rate=self.alg.learning_rate,
                        action_std=self.alg.get_policy().output_std,
                        rnd_weight=None,
                    )
                console_log.flush()
                postfix = {"steps/s": f"{steps_per_iteration / (collect_time + learn_time):.0f}"}
                if self.logger.rewbuffer:
                    postfix["reward"] = f"{statistics.mean(self.logger.rewbuffer):.2f}"
                if progress_fields is not None:
                    postfix.update(progress_fields(self.last_env_log))
                bar.set_postfix(postfix, refresh=False)
                bar.update(1)
                if self.completed_iterations % checkpoint_interval == 0:
                    self.save_checkpoint()
        finally:
            bar.close()
            if self.completed_iterations > start_iteration:
                self.save_checkpoint()
            if self.logger.writer is not None:
                self.logger.writer.flush()
            console_log.close()
