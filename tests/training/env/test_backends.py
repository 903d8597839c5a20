"""The training env's physics backends: C MuJoCo (mujoco.batch) and MuJoCo Warp on warp's CPU device.

Tolerances: MuJoCo Warp computes in float32. From the same state, one policy step of walking differs by about
1e-7 m on flat ground (the float32 rounding of positions of order 1 m); on the height field, where MuJoCo Warp
collides the terrain's prisms with its general convex routine rather than C MuJoCo's height-field routine, the
median world differs by about 1e-5 m and a few contacts differ by millimetres, so the terrain checks take the
median over the worlds.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch

pytest.importorskip("mujoco_warp", reason="MuJoCo Warp is in the test extras: pip install -e '.[test]'")

from paloco_drake.policies import load_policy  # noqa: E402
from training.backend_parity import parity_envs, run_parity, summarize  # noqa: E402
from training.env.backends import BackendError, WarpPhysics  # noqa: E402
from training.env.config import load_env_config  # noqa: E402
from training.env.go1_env import Go1MujocoEnv  # noqa: E402
from training.env.model import build_training_model  # noqa: E402

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def teacher():
    return load_policy("paloco_teacher")


@pytest.fixture(scope="module")
def flat_parity(teacher):
    reference, candidate = parity_envs("flat", num_envs=8, policy=teacher)
    records = run_parity(reference, candidate, teacher, steps=60, resync=False)
    return summarize(*records, checkpoints=[0, 49])


def test_flat_free_running_trajectories_agree_for_a_second(flat_parity):
    quantities = flat_parity["quantities"]
    assert flat_parity["episode_end_disagreements"] == 0
    assert quantities["trunk_position"]["at_step"]["50"]["max"] < 1.0e-4
    assert quantities["joint_positions"]["at_step"]["50"]["max"] < 1.0e-4
    assert quantities["observation"]["at_step"]["50"]["max"] < 1.0e-3
    assert quantities["reward"]["at_step"]["50"]["max"] < 1.0e-5


def test_terrain_one_step_physics_agrees_in_the_median_world(teacher):
    reference, candidate = parity_envs("curriculum", num_envs=8, policy=teacher)
    records = run_parity(reference, candidate, teacher, steps=30, resync=True)
    summary = summarize(*records, checkpoints=[0, 29])
    trunk = summary["quantities"]["trunk_position"]
    assert trunk["at_step"]["1"]["max"] < 1.0e-4
    assert trunk["max_over_steps_median_world"] < 1.0e-3
    assert summary["quantities"]["reward"]["max_over_steps_median_world"] < 1.0e-3


def test_the_parity_figures_see_a_different_physics(teacher):
    """The checks above can fail: a heavier trunk in the warp worlds is caught within a second."""
    reference, candidate = parity_envs("flat", num_envs=4, policy=teacher)
    candidate.world_parameters.trunk_mass[:] += 1.0
    candidate._apply_world_parameters(np.arange(candidate.num_envs))
    records = run_parity(reference, candidate, teacher, steps=50, resync=False)
    summary = summarize(*records, checkpoints=[49])
    assert summary["quantities"]["trunk_position"]["at_step"]["50"]["max"] > 1.0e-3


def test_randomized_joint_values_reach_the_warp_physics():
    """A per-world damping set through the env is MuJoCo Warp's, and a damped joint swings slower."""
    overrides = {
        "num_envs": 2,
        "terrain": {"mode": "flat"},
        "perturbation": {"kick_interval": 0.0, "max_force_xy_start": 0.0, "force_z": 0.0},
        "domain_randomization": {"actuators": {"joint_damping": [0.0, 2.5]}},
        "physics": {"backend": "warp"},
    }
    config = load_env_config("smoke", overrides)
    env = Go1MujocoEnv(config)
    env.actuator_parameters.joint_damping[0] = 0.0
    env.actuator_parameters.joint_damping[1] = 2.5
    env.apply_actuator_parameters(np.arange(2))
    damping = env.batch.model.dof_damping.numpy()[:, env.training_model.joint_dof]
    np.testing.assert_allclose(damping[:, 1], [0.0, 2.5], rtol=1e-6)
    env.qpos[:, 2] = 2.0  # in the air, far from the ground
    env.qvel[:] = 0.0
    env.qvel[:, env.training_model.joint_dof[1]] = 10.0
    env.step(torch.zeros(2, 12))
    speed = np.abs(env.qvel[:, env.training_model.joint_dof[1]])
    assert speed[1] < speed[0]


def test_bad_warp_requests_are_clear_errors():
    model = build_training_model(load_env_config("smoke").physics).model
    with pytest.raises(BackendError, match="not a warp device"):
        WarpPhysics(model, 2, device="cuda:7")
    physics = WarpPhysics(model, 2)
    with pytest.raises(BackendError, match="hfield_data"):
        physics.expand("hfield_data")
    with pytest.raises(BackendError, match="no Data field 'nonsense'"):
        physics.bind("nonsense")


def test_resets_and_fresh_draws_agree_across_episodes(teacher):
    """2 s episodes: every world ends one and respawns with new draws (masses, COMs, friction: set_const) and its
    first sensors from forward(); the two backends end the same episodes and start the next ones alike."""
    reference, candidate = parity_envs("flat", num_envs=8, preset="smoke", policy=teacher)
    records = run_parity(reference, candidate, teacher, steps=150, resync=False)
    summary = summarize(*records, checkpoints=[149])
    assert sum(int(record.done.sum()) for record in records[0]) >= 8
    assert summary["episode_end_disagreements"] == 0
    assert summary["quantities"]["trunk_position"]["at_step"]["150"]["max"] < 1.0e-4
    assert summary["quantities"]["observation"]["at_step"]["150"]["max"] < 1.0e-3


def test_host_mirrors_stay_in_step_with_the_device():
    """The GPU's way (host copies written before and read after each call), run on the CPU beside the zero-copy
    views: writes to state, controls and a per-world model field, set_const, a reset and forward all reach the
    physics, and the two step alike."""
    training_model = build_training_model(load_env_config("smoke").physics)
    model = training_model.model
    views, mirrors = WarpPhysics(model, 2), WarpPhysics(model, 2, host_mirrors=True)
    state = np.empty(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_INTEGRATION))
    data = mujoco.MjData(model)
    data.qpos[2] = 0.4
    mujoco.mj_getState(model, data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
    results = []
    for physics in (views, mirrors):
        physics.reset_state(np.arange(2), state)
        physics.bind("ctrl")[:, training_model.actuators] = [0.1, 0.9, -1.6] * 4
        physics.expand("dof_damping")[1, training_model.joint_dof] = 2.0
        physics.set_const(np.arange(2))
        physics.forward(np.array([0]))
        physics.bind("qvel")[:, training_model.joint_dof[2]] = 3.0
        physics.step(4)
        results.append(np.array(physics.bind("qpos")))
    np.testing.assert_array_equal(results[0], results[1])
    assert not np.allclose(results[1][0], results[1][1])  # the damped world moved otherwise
    assert abs(results[1][0, 2] - 0.4) > 1.0e-4  # the reset's height, then physics
