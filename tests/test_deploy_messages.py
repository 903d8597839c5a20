"""The Go1 bridge's messages: encoding per the field lists, the shipped lcm-gen classes, and the conventions."""

import filecmp
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest

from paloco_drake.deploy import messages
from paloco_drake.deploy.lcmtypes import (
    leg_control_data_lcmt,
    pd_tau_targets_lcmt,
    rc_command_lcmt,
    state_estimator_lcmt,
)
from paloco_drake.models.go1 import constants
from paloco_drake.observation import OBSERVATION_SLICES

LCMTYPES = Path(messages.__file__).parent / "lcmtypes"

# The bridge's field lists (name, LCM type, count), in order, written out here as the protocol states them.
FIELD_LISTS = {
    state_estimator_lcmt: [
        ("p", "f", 3), ("vWorld", "f", 3), ("vBody", "f", 3), ("rpy", "f", 3), ("omegaBody", "f", 3),
        ("omegaWorld", "f", 3), ("quat", "f", 4), ("contact_estimate", "f", 4), ("aBody", "f", 3),
        ("aWorld", "f", 3), ("timestamp_us", "q", 1), ("id", "q", 1), ("robot_id", "q", 1),
    ],
    leg_control_data_lcmt: [
        ("q", "f", 12), ("qd", "f", 12), ("p", "f", 12), ("v", "f", 12), ("tau_est", "f", 12),
        ("timestamp_us", "q", 1), ("id", "q", 1), ("robot_id", "q", 1),
    ],
    rc_command_lcmt: [
        ("mode", "h", 1), ("left_stick", "f", 2), ("right_stick", "f", 2), ("knobs", "f", 2),
        ("left_upper_switch", "h", 1), ("left_lower_left_switch", "h", 1), ("left_lower_right_switch", "h", 1),
        ("right_upper_switch", "h", 1), ("right_lower_left_switch", "h", 1), ("right_lower_right_switch", "h", 1),
    ],
    pd_tau_targets_lcmt: [
        ("q_des", "d", 12), ("qd_des", "d", 12), ("tau_ff", "d", 12), ("kp", "d", 12), ("kd", "d", 12),
        ("timestamp_us", "q", 1), ("id", "q", 1), ("robot_id", "q", 1), ("se_contactState", "d", 4),
    ],
}  # fmt: skip


def filled(message_type, rng):
    """A message with distinct values in every field (integers for integer fields, floats exact in float32)."""
    message = message_type()
    for name, code, count in FIELD_LISTS[message_type]:
        if code in "fd":
            values = (np.round(rng.uniform(-100.0, 100.0, count) * 64) / 64).tolist()
        else:
            values = rng.integers(-1000, 1000, count).tolist()
        setattr(message, name, values if count > 1 else values[0])
    return message


@pytest.mark.parametrize("message_type", list(FIELD_LISTS), ids=lambda kind: kind.__name__)
def test_messages_encode_and_decode_per_field_list(message_type):
    rng = np.random.default_rng(0)
    message = filled(message_type, rng)
    assert list(message.__slots__) == [name for name, _, _ in FIELD_LISTS[message_type]]
    # The field list's layout by hand: LCM's big-endian fields after the 8-byte fingerprint.
    expected = message_type._get_packed_fingerprint()
    for name, code, count in FIELD_LISTS[message_type]:
        value = getattr(message, name)
        expected += struct.pack(f">{count}{code}", *(value if count > 1 else [value]))
    assert message.encode() == expected
    assert (
        len(expected) == messages.MESSAGE_SIZES[next(c for c, t in messages.MESSAGE_TYPES.items() if t is message_type)]
    )
    decoded = message_type.decode(expected)
    for name, _, _ in FIELD_LISTS[message_type]:
        np.testing.assert_array_equal(getattr(decoded, name), getattr(message, name))


def test_shipped_classes_are_lcm_gen_output_of_the_lcm_files(tmp_path):
    lcm_gen = shutil.which("lcm-gen")
    if lcm_gen is None:
        pytest.skip("lcm-gen not on PATH")
    sources = sorted(LCMTYPES.glob("*.lcm"))
    subprocess.run([lcm_gen, "-p", "--ppath", str(tmp_path), *map(str, sources)], check=True, capture_output=True)
    generated = sorted(path.name for path in (tmp_path / "lcmtypes").glob("*.py"))
    assert generated == sorted(path.name for path in LCMTYPES.glob("*.py"))
    match, mismatch, errors = filecmp.cmpfiles(tmp_path / "lcmtypes", LCMTYPES, generated, shallow=False)
    assert mismatch == [] and errors == []


def test_each_channel_refuses_another_type_or_size():
    state = state_estimator_lcmt().encode()
    leg = leg_control_data_lcmt().encode()
    assert messages.message_problem(messages.STATE_CHANNEL, state) is None
    assert "272 bytes" in messages.message_problem(messages.STATE_CHANNEL, leg)
    assert "156 bytes" in messages.message_problem(messages.STATE_CHANNEL, state[:-4])
    foreign = bytes(8) + state[8:]
    assert "fingerprint" in messages.message_problem(messages.STATE_CHANNEL, foreign)
    # A serializer gives the reason, not an exception, and counts the message.
    serializer = messages.CheckedMessageSerializer(messages.STATE_CHANNEL)
    value = serializer.CreateDefaultValue()
    serializer.Deserialize(leg, value)
    received = value.get_value()
    assert received.message is None and "272 bytes" in received.error
    assert received.sequence == 1
    serializer.Deserialize(state, value)
    assert value.get_value().error is None and isinstance(value.get_value().message, state_estimator_lcmt)


def test_motor_order_maps_to_the_joint_order_by_name():
    # A hand-made leg message: motor i (Unitree's order FR, FL, RR, RL x hip, thigh, calf) reads 10 * i + kind.
    leg = leg_control_data_lcmt()
    leg.q = [float(10 * (i // 3) + i % 3) for i in range(12)]
    joints = messages.joints_from_motors(leg.q)
    for k, name in enumerate(constants.JOINT_NAMES):
        leg_index = ("FR", "FL", "RR", "RL").index(name[:2])
        kind_index = ("hip", "thigh", "calf").index(name.split("_")[1])
        assert joints[k] == 10 * leg_index + kind_index, name
    np.testing.assert_array_equal(messages.motors_from_joints(joints), leg.q)


def test_quaternion_and_gyroscope_reach_o_t_in_the_project_conventions():
    from paloco_drake.deploy.controller import BridgeObservation

    # The trunk rolled 30 deg about its x axis (left side up): Unitree's w, x, y, z is (cos 15, sin 15, 0, 0), and
    # gravity in the trunk frame is (0, -sin 30, -cos 30). Read as x, y, z, w it would be a half turn instead.
    angle = np.radians(30.0)
    state = state_estimator_lcmt()
    state.quat = [float(np.cos(angle / 2)), float(np.sin(angle / 2)), 0.0, 0.0]
    state.omegaBody = [0.4, -0.8, 1.2]
    leg = leg_control_data_lcmt()
    leg.q = messages.motors_from_joints(constants.DEFAULT_JOINT_ANGLES + 0.01 * np.arange(12)).tolist()
    measured = messages.measured_state(state, leg)
    system = BridgeObservation()
    context = system.CreateDefaultContext()
    system.get_measured_state_input_port().FixValue(context, messages.encode_measured_state(measured))
    system.get_command_input_port().FixValue(context, np.zeros(3))
    system.get_last_action_input_port().FixValue(context, np.zeros(12))
    o_t = system.get_observation_output_port().Eval(context)
    np.testing.assert_allclose(o_t[OBSERVATION_SLICES["projected_gravity"]], [0.0, -0.5, -np.sqrt(3) / 2], atol=1e-6)
    np.testing.assert_allclose(o_t[OBSERVATION_SLICES["base_ang_vel"]], 0.25 * np.array([0.4, -0.8, 1.2]), atol=1e-6)
    np.testing.assert_allclose(o_t[OBSERVATION_SLICES["joint_pos"]], 0.01 * np.arange(12), atol=1e-6)


def test_the_simulated_robot_publishes_the_plant_in_the_bridge_conventions():
    from paloco_drake.deploy.sim_robot import state_estimator_message
    from paloco_drake.rotations import express_in_body

    # Yawed 90 deg and spinning about world z: the gyroscope reads w_WB_B, rpy the yaw, aBody +g at rest.
    quaternion = np.array([np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)])
    w_WB_W = np.array([0.3, 0.0, 0.5])
    message = state_estimator_message(quaternion, w_WB_W, np.zeros(3), np.arange(4.0), 0)
    np.testing.assert_allclose(message.quat, quaternion, atol=1e-7)
    np.testing.assert_allclose(message.omegaBody, express_in_body(quaternion, w_WB_W), atol=1e-7)
    np.testing.assert_allclose(message.omegaBody, [0.0, -0.3, 0.5], atol=1e-7)
    np.testing.assert_allclose(message.rpy, [0.0, 0.0, np.pi / 2], atol=1e-7)
    np.testing.assert_allclose(message.aBody, [0.0, 0.0, 9.81], atol=1e-7)
