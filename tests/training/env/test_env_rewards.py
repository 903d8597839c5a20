"""Each reward term against a hand computation, and the registry's rules."""

import dataclasses

import numpy as np
import pytest

from training.env import rewards
from training.env.config import PAPER_REWARD_WEIGHTS


def test_tracking_terms_match_exp_of_squared_error():
    command_xy = np.array([[1.0, 0.0], [0.5, -0.5]])
    v_xy = np.array([[0.5, 0.0], [0.5, -0.5]])
    np.testing.assert_allclose(rewards.tracking_lin_vel(command_xy, v_xy, 0.25), [np.exp(-0.25 / 0.25), 1.0])
    np.testing.assert_allclose(rewards.tracking_ang_vel(np.array([1.0]), np.array([0.0]), 0.25), [np.exp(-4.0)])


def test_velocity_and_orientation_penalties():
    np.testing.assert_allclose(rewards.lin_vel_z(np.array([0.3, -2.0])), [0.09, 4.0])
    np.testing.assert_allclose(rewards.ang_vel_xy(np.array([[1.0, 2.0]])), [5.0])
    np.testing.assert_allclose(rewards.orientation(np.array([[0.1, -0.2]])), [0.05])
    np.testing.assert_allclose(rewards.base_height(np.array([0.25, 0.30]), 0.30), [0.0025, 0.0])


def test_joint_terms():
    velocities, last = np.zeros((1, 12)), np.zeros((1, 12))
    velocities[0, 3], last[0, 3] = 1.0, 3.0
    # ((3 - 1) / 0.02)^2 = 100^2
    np.testing.assert_allclose(rewards.dof_acc(velocities, last, 0.02), [1.0e4])
    np.testing.assert_allclose(rewards.torques(np.full((1, 12), 2.0)), [48.0])
    actions, last_actions = np.ones((1, 12)), np.zeros((1, 12))
    np.testing.assert_allclose(rewards.action_rate(actions, last_actions), [12.0])


def test_dof_pos_limits_is_distance_outside_the_soft_range():
    lower, upper = np.array([-1.0, 0.0]), np.array([1.0, 2.0])
    # soft range at 0.9: [-0.9, 0.9] and [0.1, 1.9]
    positions = np.array([[0.95, 0.05], [0.0, 1.0]])
    np.testing.assert_allclose(rewards.dof_pos_limits(positions, lower, upper, 0.9), [0.05 + 0.05, 0.0])


def test_collision_counts_touching_links():
    thigh = np.array([[0.0, 2.0, 0.0, 0.0]])
    calf = np.array([[1.0, 0.0, 0.0, 3.0]])
    np.testing.assert_allclose(rewards.collision(thigh, calf), [3.0])


def test_feet_air_time_rewards_touchdowns_and_not_standing_commands():
    air = np.array([[0.6, 0.0, 0.2, 0.0], [0.6, 0.0, 0.0, 0.0]])
    first = np.array([[1.0, 0.0, 1.0, 0.0], [1.0, 0.0, 0.0, 0.0]])
    command = np.array([[1.0, 0.0], [0.05, 0.0]])
    # (0.6 - 0.5) + (0.2 - 0.5) = -0.2 for a moving command; zero for a standing one
    np.testing.assert_allclose(rewards.feet_air_time(air, first, command, 0.5), [-0.2, 0.0])


def test_feet_air_time_pays_a_turn_in_place_only_when_asked_to():
    air = np.array([[0.6, 0.0, 0.2, 0.0]] * 3)
    first = np.array([[1.0, 0.0, 1.0, 0.0]] * 3)
    command_xy = np.zeros((3, 2))
    command_wz = np.array([0.5, -0.5, 0.05])  # two turns in place, one standing command
    np.testing.assert_allclose(rewards.feet_air_time(air, first, command_xy, 0.5), [0.0, 0.0, 0.0])
    np.testing.assert_allclose(rewards.feet_air_time(air, first, command_xy, 0.5, command_wz), [-0.2, -0.2, 0.0])


def test_foot_end_position_is_one_per_foot_at_the_offsets():
    at_offsets = rewards.FOOT_END_OFFSETS_H[None]
    np.testing.assert_allclose(rewards.foot_end_position(at_offsets, rewards.FOOT_END_OFFSETS_H, 0.02), [4.0])
    shifted = at_offsets + np.array([0.1, 0.0])
    np.testing.assert_allclose(
        rewards.foot_end_position(shifted, rewards.FOOT_END_OFFSETS_H, 0.02), [4.0 * np.exp(-0.01 / 0.02)]
    )
    np.testing.assert_allclose(rewards.FOOT_END_OFFSETS_H, [[0, -0.08], [0, 0.08], [0, -0.08], [0, 0.08]])


def test_foot_slip_counts_only_feet_in_contact():
    contact = np.array([[1.0, 0.0, 1.0, 0.0]])
    v_xy = np.array([[[0.1, 0.2], [5.0, 5.0], [0.0, 0.3], [1.0, 0.0]]])
    np.testing.assert_allclose(rewards.foot_slip(contact, v_xy), [0.05 + 0.09])


def test_duty_factor_floor_penalizes_only_feet_below_it():
    duty = np.array([[0.5, 0.3, 0.4, 0.1], [0.9, 0.9, 0.9, 0.9]])
    np.testing.assert_allclose(rewards.duty_factor_floor(duty, 0.4), [0.1 + 0.3, 0.0])


def test_trot_symmetry_counts_diagonal_pairs_that_agree_while_walking():
    # Leg order FR, FL, RR, RL: a trot phase (FR+RL down, FL+RR up), a pace (FR+RR down), all down, a limp.
    contact = np.array([[1.0, 0.0, 0.0, 1.0], [1.0, 0.0, 1.0, 0.0], [1.0, 1.0, 1.0, 1.0], [0.0, 1.0, 1.0, 1.0]])
    walking = np.tile([1.0, 0.0], (4, 1))
    np.testing.assert_allclose(rewards.trot_symmetry(contact, walking), [2.0, 0.0, 2.0, 1.0])
    np.testing.assert_allclose(rewards.trot_symmetry(contact, np.zeros((4, 2))), 0.0)  # standing command


def test_foot_clearance_penalizes_moving_swing_feet_below_the_target_only():
    # Leg order FR, FL, RR, RL: low and moving in the air; low but standing (in contact); high in the air; low, still.
    clearance = np.array([[0.02, 0.0, 0.10, 0.03]])
    contact = np.array([[0.0, 1.0, 0.0, 0.0]])
    v_xy = np.array([[[2.0, 0.0], [1.0, 0.0], [3.0, 4.0], [0.0, 0.0]]])
    np.testing.assert_allclose(rewards.foot_clearance(clearance, contact, v_xy, 0.07), [0.05**2 * 2.0])


def test_hit_heading_is_the_squared_heading_error_either_way():
    np.testing.assert_allclose(rewards.hit_heading(np.array([0.0, 0.3, -0.3, 3.0])), [0.0, 0.09, 0.09, 9.0])


def _inputs(num_worlds: int = 2) -> rewards.RewardInputs:
    zeros3, zeros12, zeros4 = np.zeros((num_worlds, 3)), np.zeros((num_worlds, 12)), np.zeros((num_worlds, 4))
    return rewards.RewardInputs(
        command=zeros3,
        v_WB_B=zeros3,
        w_WB_B=zeros3,
        projected_gravity=np.tile([0.0, 0.0, -1.0], (num_worlds, 1)),
        trunk_height_above_terrain=np.full(num_worlds, 0.3),
        joint_positions=zeros12,
        joint_velocities=zeros12,
        last_joint_velocities=zeros12,
        joint_torques=zeros12,
        actions=zeros12,
        last_actions=zeros12,
        thigh_contact=zeros4,
        calf_contact=zeros4,
        foot_contact=zeros4,
        air_time_at_touchdown=zeros4,
        first_contact=zeros4,
        p_HipFoot_H_xy=np.zeros((num_worlds, 4, 2)),
        v_foot_W_xy=np.zeros((num_worlds, 4, 2)),
        foot_duty_average=np.full((num_worlds, 4), 0.5),
        foot_clearance_above_ground=zeros4,
        heading_error_since_hit=np.zeros(num_worlds),
    )


PARAMETERS = rewards.RewardParameters(
    policy_time_step=0.02,
    tracking_sigma=0.25,
    yaw_rate_tracking_sigma=0.1,
    base_height_target=0.28,
    feet_air_time_target=0.5,
    foot_end_sigma=0.02,
    soft_dof_pos_limit=0.95,
    duty_factor_floor=0.4,
    foot_clearance_target=0.07,
)


def test_every_configured_term_is_registered_and_evaluates():
    assert set(PAPER_REWARD_WEIGHTS) <= set(rewards.REWARD_TERMS)
    assert len(PAPER_REWARD_WEIGHTS) == 13  # the paper's 12 plus dof_pos_limits
    weights = dict.fromkeys(rewards.REWARD_TERMS, 1.0)
    total, terms = rewards.compute_rewards(_inputs(), PARAMETERS, weights, only_positive_total=False)
    assert set(terms) == set(rewards.REWARD_TERMS)
    for values in terms.values():
        assert values.shape == (2,) and np.all(np.isfinite(values))
    np.testing.assert_allclose(total, sum(terms.values()))


def test_weights_times_dt_and_negative_totals_clipped():
    inputs = _inputs()
    # At rest with zero commands: tracking terms are 1; base height (0.3 - 0.28)^2.
    total, terms = rewards.compute_rewards(
        inputs, PARAMETERS, {"tracking_lin_vel": 1.0, "base_height": -5.0}, only_positive_total=False
    )
    np.testing.assert_allclose(terms["tracking_lin_vel"], 0.02)
    np.testing.assert_allclose(terms["base_height"], -5.0 * 0.02 * 0.02**2)
    total, _ = rewards.compute_rewards(inputs, PARAMETERS, {"base_height": -5.0}, only_positive_total=True)
    np.testing.assert_allclose(total, 0.0)
    total, _ = rewards.compute_rewards(inputs, PARAMETERS, {"base_height": -5.0}, only_positive_total=False)
    assert np.all(total < 0.0)


def test_unknown_weight_is_an_error():
    with pytest.raises(ValueError, match="tracking_lin_vell"):
        rewards.check_reward_weights({"tracking_lin_vell": 1.0})


def test_the_yaw_rate_term_uses_its_own_sigma_and_the_linear_term_the_shared_one():
    inputs = dataclasses.replace(
        _inputs(1), command=np.array([[1.0, 0.0, 0.5]]), v_WB_B=np.zeros((1, 3)), w_WB_B=np.zeros((1, 3))
    )
    np.testing.assert_allclose(rewards.REWARD_TERMS["tracking_ang_vel"](inputs, PARAMETERS), [np.exp(-0.25 / 0.1)])
    np.testing.assert_allclose(rewards.REWARD_TERMS["tracking_lin_vel"](inputs, PARAMETERS), [np.exp(-1.0 / 0.25)])
