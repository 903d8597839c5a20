"""The env's torch arrays path (physics.arrays 'torch', the GPU path) tested on the CPU.

- On C MuJoCo (float64) with numpy's draws replayed, the torch path is the numpy path: the same observations,
  rewards, resets and states, step after step, through resets, kicks, the terrain and the joint randomization.
  This holds the env's arithmetic to one code path over both kinds.
- On MuJoCo Warp the torch path steps like C MuJoCo as closely as the numpy path does (training.backend_parity).
- Its step loop makes the host wait for the device only for the worlds that ended an episode (one ``nonzero``) and
  moves no array between host and device: no tensor read as a number, no gather or scatter by a mask, no numpy
  array made a tensor (HostTraffic, at the level of torch's operations; on the CPU, so stream order on a GPU is
  not tested here).
"""

from __future__ import annotations

import collections
import traceback

import numpy as np
import pytest
import torch
from torch.utils._python_dispatch import TorchDispatchMode

from paloco_drake.arrays import TorchRandom, host_array
from paloco_drake.typed_yaml import ConfigError
from training.env.backends import BackendError
from training.env.config import load_env_config
from training.env.go1_env import Go1MujocoEnv

pytestmark = pytest.mark.slow

BUSY_OVERRIDES = {
    "num_envs": 12,
    "terrain": {"mode": "curriculum"},
    # Kicks every 0.3 s (angular and linear) and a force from the first step.
    "perturbation": {"kick_interval": 0.3, "kick_max_linear_velocity_xy": 0.5, "max_force_xy_start": 40.0},
    "episode_length": 1.0,
    # Half the commands hold a heading, a target drawn around it, redrawn every 0.4 s.
    "commands": {"heading_hold_probability": 0.5, "heading_target_range": 1.5, "resampling_time": 0.4},
    # The heading a kick leaves, penalized for 0.2 s after each.
    "rewards": {
        "weights": dict(load_env_config("cpu").rewards.weights) | {"hit_heading": -2.0},
        "hit_heading_window": 0.2,
    },
}


def twin_envs(overrides: dict, backend: str = "mujoco") -> tuple[Go1MujocoEnv, Go1MujocoEnv]:
    """(numpy env, torch env) of one config; the torch env replays numpy's draws of the same seed."""
    physics = {"backend": backend}
    numpy_config = load_env_config("cpu", {**overrides, "physics": {**physics, "arrays": "numpy"}})
    torch_config = load_env_config("cpu", {**overrides, "physics": {**physics, "arrays": "torch"}})
    dtype = torch.float64 if backend == "mujoco" else torch.float32
    stream = TorchRandom(torch_config.seed, "cpu", dtype, host=np.random.default_rng(torch_config.seed))
    return Go1MujocoEnv(numpy_config), Go1MujocoEnv(torch_config, random_stream=stream)


@pytest.mark.parametrize("terrain", ["curriculum", "flat_then_curriculum"])
def test_the_torch_path_is_the_numpy_path_on_c_mujoco(terrain):
    """From the first step on the tiles, or flat until the switch to the tiles at step 60; a curriculum check every
    0.6 s, and terrain levels promoted and demoted as episodes end."""
    numpy_env, torch_env = twin_envs({**BUSY_OVERRIDES, "terrain": {"mode": terrain}})
    assert torch_env.arrays == "torch" and isinstance(torch_env.qpos, torch.Tensor)
    assert torch_env.qpos.dtype == torch.float64
    for env in (numpy_env, torch_env):
        env.curricula.check_interval_steps = 30
    generator = torch.Generator().manual_seed(0)
    resets = kicks = level_changes = 0
    levels = np.array(numpy_env.terrain_levels)
    for step in range(120):
        if step == 60 and terrain == "flat_then_curriculum":
            for env in (numpy_env, torch_env):
                env.enable_terrain()
        actions = 0.6 * torch.randn(numpy_env.num_envs, 12, generator=generator)
        kicks += int(numpy_env.kick_clock.due().sum())
        steps = [env.step(actions) for env in (numpy_env, torch_env)]
        (observations_np, rewards_np, done_np, extras_np), (observations_t, rewards_t, done_t, extras_t) = steps
        for group in observations_np.keys():
            torch.testing.assert_close(observations_t[group], observations_np[group], rtol=0, atol=1e-6, msg=group)
        torch.testing.assert_close(rewards_t, rewards_np, rtol=0, atol=1e-6)
        assert torch.equal(done_t, done_np) and torch.equal(extras_t["time_outs"], extras_np["time_outs"])
        np.testing.assert_allclose(host_array(torch_env.qpos), numpy_env.qpos, rtol=0, atol=1e-9)
        for name, value in extras_np["log"].items():
            assert float(extras_t["log"][name]) == pytest.approx(value, rel=1e-6, abs=1e-9), name
        resets += int(done_np.sum())
        if numpy_env.terrain_active and step != 60:
            level_changes += int((numpy_env.terrain_levels != levels).sum())
        levels = np.array(numpy_env.terrain_levels)
    assert resets >= numpy_env.num_envs and kicks > 0 and level_changes > 0 and numpy_env.terrain_active
    np.testing.assert_array_equal(host_array(torch_env.terrain_levels), numpy_env.terrain_levels)
    assert torch_env.max_force_xy == numpy_env.max_force_xy
    assert torch.equal(torch_env.episode_length_buf, numpy_env.episode_length_buf)


def test_the_twin_check_sees_a_difference():
    """The check above can fail: one world's command changed in the torch env shows in o_t at once."""
    numpy_env, torch_env = twin_envs({**BUSY_OVERRIDES, "num_envs": 2})
    torch_env.commands[1, 0] += 0.1
    observations_np, *_ = numpy_env.step(torch.zeros(2, 12))
    observations_t, *_ = torch_env.step(torch.zeros(2, 12))
    assert not torch.allclose(observations_t["policy"], observations_np["policy"], atol=1e-6)


@pytest.fixture(scope="module")
def teacher():
    from paloco_drake.policies import load_policy

    return load_policy("paloco_teacher")


def test_the_warp_env_on_torch_arrays_steps_like_c_mujoco(teacher):
    pytest.importorskip("mujoco_warp")
    from training.backend_parity import parity_envs, run_parity, summarize

    reference, candidate = parity_envs("flat", num_envs=8, policy=teacher, arrays="torch")
    assert candidate.arrays == "torch" and candidate.qpos.dtype == torch.float32
    records = run_parity(reference, candidate, teacher, steps=60, resync=False)
    quantities = summarize(*records, checkpoints=[0, 49])["quantities"]
    # The numpy path's bounds (test_backends.test_flat_free_running_trajectories_agree_for_a_second).
    assert quantities["trunk_position"]["at_step"]["50"]["max"] < 1.0e-4
    assert quantities["joint_positions"]["at_step"]["50"]["max"] < 1.0e-4
    assert quantities["observation"]["at_step"]["50"]["max"] < 1.0e-3
    assert quantities["reward"]["at_step"]["50"]["max"] < 1.0e-5


class HostTraffic(TorchDispatchMode):
    """Records, with where they happen, the operations that on a GPU would make the host wait for the device or
    move values between them, while in the context: a tensor read as a number (``item``, ``float``), ``nonzero``
    and the gathers and scatters by a boolean mask (their result's size depends on the mask's values), and a
    numpy array made a tensor or a tensor made a numpy array."""

    MASK_OPERATIONS = (
        torch.ops.aten.index.Tensor,
        torch.ops.aten.index_put.default,
        torch.ops.aten.index_put_.default,
        torch.ops.aten._index_put_impl_.default,
    )
    WAITING_OPERATIONS = (
        torch.ops.aten.nonzero.default,
        torch.ops.aten._local_scalar_dense.default,
        torch.ops.aten.masked_select.default,
    )

    def __init__(self):
        super().__init__()
        self.calls: collections.Counter = collections.Counter()

    def _record(self, name: str) -> None:
        # The innermost line of the env's own code (not of the array helpers) that led to it.
        where = [line for line in traceback.format_stack()[:-3] if "/training/env/" in line]
        self.calls[(name, where[-1].strip().splitlines()[-1].strip() if where else "?")] += 1

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        kwargs = kwargs or {}
        if func in self.WAITING_OPERATIONS:
            self._record(str(func))
        elif func in self.MASK_OPERATIONS:
            indices = args[1] if len(args) > 1 else kwargs.get("indices", ())
            if any(index is not None and index.dtype == torch.bool for index in indices):
                self._record(f"{func} by a mask")
        return func(*args, **kwargs)

    def __enter__(self):
        self._saved = {name: getattr(torch, name) for name in ("as_tensor", "asarray", "from_numpy", "tensor")}
        for name, original in self._saved.items():

            def counted(data, *args, _name=name, _original=original, **kwargs):
                if not isinstance(data, torch.Tensor):
                    self._record(f"torch.{_name} of host data")
                return _original(data, *args, **kwargs)

            setattr(torch, name, counted)
        self._saved_numpy = torch.Tensor.numpy

        def numpy_counted(tensor, *args, **kwargs):
            self._record("Tensor.numpy")
            return self._saved_numpy(tensor, *args, **kwargs)

        torch.Tensor.numpy = numpy_counted
        return super().__enter__()

    def __exit__(self, *exception):
        for name, original in self._saved.items():
            setattr(torch, name, original)
        torch.Tensor.numpy = self._saved_numpy
        return super().__exit__(*exception)


def _warp_torch_env(num_envs: int, **overrides) -> Go1MujocoEnv:
    pytest.importorskip("mujoco_warp")
    overrides = {**BUSY_OVERRIDES, "num_envs": num_envs, "episode_length": 20.0, **overrides}
    return Go1MujocoEnv(load_env_config("cpu", {**overrides, "physics": {"backend": "warp", "arrays": "torch"}}))


WHICH_WORLDS_ENDED = ("aten.nonzero.default", "reset_ids = flatnonzero(done)")
"""The one wait of a step: which worlds ended an episode (they are reset by index, as in legged_gym)."""


def test_the_torch_step_loop_waits_only_for_the_ended_worlds_and_moves_nothing_between_host_and_device():
    """On MuJoCo Warp (C MuJoCo's own flags are host arrays, which the mujoco backend wraps without a copy): twelve
    steps with kicks, the force, the joint randomization and the action delay, and no episode end."""
    env = _warp_torch_env(4, perturbation={"kick_interval": 0.1, "max_force_xy_start": 40.0})
    env.step(torch.zeros(4, 12))  # the first step copies the constants to the device, once
    with HostTraffic() as traffic:
        for _ in range(12):
            _, _, done, _ = env.step(torch.zeros(4, 12))
    assert not bool(done.any())
    assert dict(traffic.calls) == {WHICH_WORLDS_ENDED: 12}


def test_a_step_with_resets_waits_for_nothing_more():
    env = _warp_torch_env(4)
    env.step(torch.zeros(4, 12))
    env.episode_length_buf[:2] = env.max_episode_length - 1  # two worlds time out at the next step
    with HostTraffic() as traffic:
        _, _, done, _ = env.step(torch.zeros(4, 12))
    assert done.tolist() == [True, True, False, False]
    assert dict(traffic.calls) == {WHICH_WORLDS_ENDED: 1}


def test_the_traffic_check_sees_a_log_figure_read_back_and_a_mask_index():
    """The checks above can fail: log figures made floats on the torch path (as the numpy path makes them), and
    kicks applied to the worlds a mask picks, are seen."""
    env = _warp_torch_env(2, perturbation={"kick_interval": 0.02})
    env.step(torch.zeros(2, 12))
    env._log_value = float
    with HostTraffic() as traffic:
        env.step(torch.zeros(2, 12))
    assert "aten._local_scalar_dense.default" in {name for name, _ in traffic.calls}
    env._log_value = type(env)._log_value.__get__(env)
    env._qvel_kicked_by_mask = lambda: env.qvel.__setitem__((env.kick_clock.due(), slice(3, 6)), 0.0)
    with HostTraffic() as traffic:
        env._qvel_kicked_by_mask()
    assert {name for name, _ in traffic.calls} == {"aten.index_put_.default by a mask"}


def test_curricula_and_random_stream_resume_on_the_torch_path_and_not_across_paths():
    overrides = {"num_envs": 4, "terrain": {"mode": "curriculum"}, "physics": {"arrays": "torch"}}
    env = Go1MujocoEnv(load_env_config("cpu", overrides))
    for _ in range(5):
        env.step(torch.zeros(4, 12))
    state = env.curriculum_state()
    resumed = Go1MujocoEnv(load_env_config("cpu", {**overrides, "seed": 99}))
    resumed.load_curriculum_state(state)
    assert torch.equal(resumed.terrain_levels, env.terrain_levels)
    env.load_curriculum_state(state)  # both reset from the same random state: the same draws
    torch.testing.assert_close(resumed.commands, env.commands, rtol=0, atol=0)
    numpy_env = Go1MujocoEnv(load_env_config("cpu", {**overrides, "physics": {"arrays": "numpy"}}))
    with pytest.raises(BackendError, match="saved by the torch arrays path"):
        numpy_env.load_curriculum_state(state)


def test_physics_arrays_is_checked_by_name():
    with pytest.raises(ConfigError, match="arrays: must be one of auto, numpy, torch, got 'jax'"):
        load_env_config("smoke", {"physics": {"arrays": "jax"}})
    assert Go1MujocoEnv(load_env_config("smoke", {"num_envs": 2})).arrays == "numpy"  # auto on the CPU
