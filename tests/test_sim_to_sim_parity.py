"""Same start and same q* sequence in MuJoCo and in the Drake evaluation Diagram.

In the air (no contact) the two simulators integrate the same rigid-body dynamics with
the same semi-implicit Euler step, so they must agree to round-off: this catches state
layout mix-ups, a wrong mass or armature, and a policy that reaches the plant a step late.
On the ground the contact models differ (MuJoCo's soft constraints, Drake's SAP), so the
agreement is looser, with bounds measured when they were set.
"""

from dataclasses import replace

import mujoco
import numpy as np
import pytest
import torch

from paloco_drake.action import joint_targets_from_action, pd_torque
from paloco_drake.evaluation import build_evaluation_diagram, initial_go1_state, run_scenario
from paloco_drake.go1_state import go1_state_from_mujoco, mujoco_qpos_qvel
from paloco_drake.models.go1.mujoco_spec import (
    actuator_indices,
    go1_on_flat_ground,
    joint_dof_indices,
    joint_qpos_indices,
)
from paloco_drake.scenarios import make_scenario
from paloco_drake.scene import PlantConfig

POLICY_STEPS = 50  # 1 s
RNG = np.random.default_rng(0)
ACTIONS = np.sin(2 * np.pi * 1.5 * 0.02 * np.arange(POLICY_STEPS)[:, None] + RNG.uniform(0, 2 * np.pi, (1, 12)))


class OpenLoopPolicy(torch.nn.Module):
    """Replays a fixed action sequence, one row per call (the Drake policy event)."""

    def __init__(self, actions: np.ndarray):
        super().__init__()
        self.actions = torch.as_tensor(actions, dtype=torch.float32)
        self.calls = 0

    def forward(self, history):
        action = self.actions[min(self.calls, len(self.actions) - 1)][None]
        self.calls += 1
        return action


def run_mujoco(scenario, actions):
    model = go1_on_flat_ground()
    data = mujoco.MjData(model)
    qpos_indices, dof_indices, actuators = joint_qpos_indices(model), joint_dof_indices(model), actuator_indices(model)
    state = initial_go1_state(scenario)
    data.qpos[:], data.qvel[:] = mujoco_qpos_qvel(state, model.nq, model.nv, qpos_indices, dof_indices)
    mujoco.mj_forward(model, data)
    states = []
    for action in actions:
        states.append(go1_state_from_mujoco(data.qpos, data.qvel, qpos_indices, dof_indices))
        q_desired = joint_targets_from_action(action)
        for _ in range(4):  # the 200 Hz PD, decimation 4
            data.ctrl[actuators] = pd_torque(q_desired, data.qpos[qpos_indices], data.qvel[dof_indices])
            mujoco.mj_step(model, data)
    states.append(go1_state_from_mujoco(data.qpos, data.qvel, qpos_indices, dof_indices))
    return np.array([s.joint_positions for s in states]), np.array([s.p_WB for s in states])


def run_drake(scenario, actions, policy_offset=None, plant_config=None):
    evaluation = build_evaluation_diagram(
        scenario, OpenLoopPolicy(actions), plant_config=plant_config, log_period=0.02, policy_offset=policy_offset
    )
    log = run_scenario(evaluation, scenario)
    return log.joint_positions, log.p_WB


@pytest.fixture(scope="module")
def airborne():
    scenario = replace(make_scenario("stand", duration=0.4), initial_trunk_height=3.0)
    actions = ACTIONS[:20]
    return scenario, actions, run_mujoco(scenario, actions)


def test_in_the_air_drake_and_mujoco_agree_to_round_off(airborne):
    scenario, actions, (mujoco_q, mujoco_p) = airborne
    drake_q, drake_p = run_drake(scenario, actions)
    assert len(drake_q) == len(mujoco_q) == 21
    assert mujoco_p[-1, 2] < 2.3  # it really fell through the air for 0.4 s
    np.testing.assert_allclose(drake_q, mujoco_q, atol=1e-8)
    np.testing.assert_allclose(drake_p, mujoco_p, atol=1e-8)


def test_a_policy_event_on_the_plant_step_would_be_caught(airborne):
    """With the policy event at the plant step's instant (offset 0), actions arrive 5 ms late."""
    scenario, actions, (mujoco_q, _) = airborne
    late_q, _ = run_drake(scenario, actions, policy_offset=0.0)
    assert np.abs(late_q - mujoco_q).max() > 0.01


def test_on_the_ground_drake_and_mujoco_stay_close():
    scenario = make_scenario("stand", duration=1.0)
    actions = 0.4 * ACTIONS  # joint targets swing by +-0.1 rad with all feet on the ground
    mujoco_q, mujoco_p = run_mujoco(scenario, actions)
    drake_q, drake_p = run_drake(scenario, actions)
    joint_error = np.abs(drake_q - mujoco_q)
    # Measured on 2026-12-13: max 0.066 rad, rms 0.023 rad, trunk within 8 mm.
    assert np.sqrt(np.mean(joint_error**2)) < 0.035
    assert joint_error.max() < 0.1
    assert np.abs(drake_p - mujoco_p).max() < 0.015


def test_the_pd_inside_the_plant_stays_within_its_stated_tolerance_of_the_training_pd(airborne):
    """PlantConfig(joint_pd="plant"): SAP's implicit PD (scene.plant_pd_gains) against the explicit training PD.

    In the air nothing else differs, so this is the PD's own error: the plant's law damps the end-of-step
    rate, the training PD the start-of-step rate. Measured on 2026-12-16 over these 0.4 s of +-0.25 rad
    target swings: joint max 0.021 rad, rms 0.0062 rad, trunk 0.13 mm; with the plain gains (Kd instead of
    Kd - h Kp) 0.043 rad, rms 0.0136 rad, which this test rejects.
    """
    scenario, actions, (mujoco_q, mujoco_p) = airborne
    drake_q, drake_p = run_drake(scenario, actions, plant_config=PlantConfig(joint_pd="plant"))
    joint_error = np.abs(drake_q - mujoco_q)
    assert np.abs(mujoco_q - mujoco_q[0]).max() > 0.2  # the joints really swing
    assert joint_error.max() < 0.03
    assert np.sqrt(np.mean(joint_error**2)) < 0.01
    assert np.abs(drake_p - mujoco_p).max() < 5e-4


def test_on_the_ground_the_pd_inside_the_plant_stays_as_close_as_the_pd_system():
    """The ground bounds of test_on_the_ground_drake_and_mujoco_stay_close hold for joint_pd "plant" too.

    Measured on 2026-12-16: max 0.067 rad, rms 0.023 rad, trunk within 7 mm (the PD system: 0.066, 0.023, 8 mm).
    """
    scenario = make_scenario("stand", duration=1.0)
    actions = 0.4 * ACTIONS
    mujoco_q, mujoco_p = run_mujoco(scenario, actions)
    drake_q, drake_p = run_drake(scenario, actions, plant_config=PlantConfig(joint_pd="plant"))
    joint_error = np.abs(drake_q - mujoco_q)
    assert np.sqrt(np.mean(joint_error**2)) < 0.035
    assert joint_error.max() < 0.1
    assert np.abs(drake_p - mujoco_p).max() < 0.015
