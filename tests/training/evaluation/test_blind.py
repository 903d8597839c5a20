"""--blind: a teacher evaluation with exactly one privileged channel replaced by its nil value."""

import subprocess
import sys

import numpy as np
import pytest
import torch

from paloco_drake import privileged
from paloco_drake.models.go1 import constants
from paloco_drake.observation import OBSERVATION_SCALES, OBSERVATION_SIZE, OBSERVATION_SLICES
from training.evaluation.protocols import policy_runner, teacher_inputs

COMMAND = np.array([0.8, -0.3, 0.5])


def _observations(state_size: int) -> dict[str, torch.Tensor]:
    generator = torch.Generator().manual_seed(0)
    obs = {
        "policy": torch.randn(5, OBSERVATION_SIZE, generator=generator, dtype=torch.float64),
        "force": torch.randn(5, privileged.FORCE_OBSERVATION_SIZE, generator=generator, dtype=torch.float64),
        "terrain": torch.randn(5, privileged.TERRAIN_OBSERVATION_SIZE, generator=generator, dtype=torch.float64),
        "state": torch.randn(5, state_size, generator=generator, dtype=torch.float64),
    }
    commands = OBSERVATION_SLICES["command"]
    obs["policy"][:, commands] = torch.as_tensor(COMMAND * OBSERVATION_SCALES[commands])
    return obs


@pytest.mark.parametrize("state_size", privileged.STATE_INPUT_SIZES)
@pytest.mark.parametrize("blind", privileged.BLINDABLE_CHANNELS)
def test_blinding_changes_exactly_one_input_to_its_nil_value(blind, state_size):
    obs = _observations(state_size)
    intact = dict(zip(("policy", "force", "terrain", "state"), teacher_inputs(obs)))
    blinded = dict(zip(("policy", "force", "terrain", "state"), teacher_inputs(obs, blind)))
    for name in intact:
        assert torch.equal(intact[name], obs[name])
        if name != blind:
            assert torch.equal(blinded[name], obs[name]), f"--blind {blind} changed {name}"
    assert blinded[blind].shape == obs[blind].shape and not torch.equal(blinded[blind], obs[blind])
    if blind in ("force", "terrain"):
        assert torch.count_nonzero(blinded[blind]) == 0
    else:
        state = blinded["state"].numpy()
        raw = state[:, : privileged.STATE_OBSERVATION_SIZE] / privileged.STATE_SCALES
        velocity = privileged.STATE_SLICES["base_lin_vel"]
        np.testing.assert_allclose(raw[:, velocity], np.broadcast_to([COMMAND[0], COMMAND[1], 0.0], (5, 3)))
        np.testing.assert_allclose(raw[:, privileged.STATE_SLICES["friction"]], 1.0)
        assert np.all(raw[:, privileged.STATE_SLICES["added_mass"]] == 0.0)
        assert np.all(raw[:, privileged.STATE_SLICES["com_displacement"]] == 0.0)
        forces = raw[:, privileged.STATE_SLICES["foot_contact_forces"]].reshape(5, 4, 3)
        np.testing.assert_allclose(forces[..., 2], constants.TOTAL_MASS * 9.81 / 4)
        assert np.all(forces[..., :2] == 0.0)
        assert np.all(raw[:, privileged.STATE_SLICES["thigh_calf_contacts"]] == 0.0)
        assert np.all(state[:, privileged.STATE_OBSERVATION_SIZE :] == 0.0)  # A_t: the model's joints and motors


def test_a_blinded_teacher_sees_the_nil_channel_and_a_student_cannot_be_blinded():
    from paloco_drake.policies import load_policy

    teacher = load_policy("paloco_teacher")
    obs = _observations(teacher.state_size)
    obs = {name: value.float() for name, value in obs.items()}
    _, act = policy_runner(teacher, "force")
    expected = teacher(obs["policy"], torch.zeros_like(obs["force"]), obs["terrain"], obs["state"])
    assert torch.equal(act(obs), expected)
    assert not torch.equal(policy_runner(teacher)[1](obs), expected)
    with pytest.raises(ValueError, match="--blind is for a teacher"):
        policy_runner(load_policy("mefa"), "force")


def test_blind_on_a_student_is_a_one_line_error_before_any_work():
    result = subprocess.run(
        [sys.executable, "-m", "training.evaluate", "--policy", "mefa", "--blind", "terrain"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2
    assert result.stderr.strip() == "error: --blind terrain is for a teacher policy; 'mefa' reads only o_t's history"
