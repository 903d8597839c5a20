"""The deployable policies as a chain of systems give the torch modules' latent, actions and q*."""

import numpy as np
import pytest
import torch
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import PassThrough

from paloco_drake.action import DEFAULT_ACTION_CLIP, combined_action, joint_targets_from_action
from paloco_drake.controller import add_policy_controller
from paloco_drake.observation import HISTORY_LENGTH, OBSERVATION_SIZE
from paloco_drake.policies import DEPLOYABLE_POLICIES, load_policy
from paloco_drake.policy.student import ResidualPolicy
from paloco_drake.systems import TorchPolicy

RNG = np.random.default_rng(11)


def controller_outputs(policy: str | torch.nn.Module, history: np.ndarray, backend: str) -> dict[str, np.ndarray]:
    """The controller's ports after its initialization event, with H_t = `history` (oldest first)."""
    builder = DiagramBuilder()
    observation = builder.AddSystem(PassThrough(OBSERVATION_SIZE))
    builder.ExportInput(observation.get_input_port(), "observation")
    controller = add_policy_controller(builder, policy, observation.get_output_port(), offset=0.015, backend=backend)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    diagram.get_input_port(0).FixValue(context, history[-1])
    # The history system's state holds H_{t-1}; its output pushes o_t onto it, giving H_t.
    history_context = controller.history.GetMyMutableContextFromRoot(context)
    stored = np.vstack([history[:1], history[:-1]])
    history_context.SetDiscreteState(0, stored.reshape(-1))
    history_context.SetDiscreteState(1, [1.0])

    def evaluate(ports):
        return {name: port.Eval(port.get_system().GetMyContextFromRoot(context)).copy() for name, port in ports.items()}

    # The networks have no state: read them on H_t, before the initialization event stores H_t in the history.
    feedthrough = {
        "history": controller.history.get_history_output_port(),
        "latent": controller.get_latent_output_port(),
        "student_action": controller.get_student_action_output_port(),
    }
    if controller.residual is not None:
        feedthrough["residual_action"] = controller.get_residual_action_output_port()
    outputs = evaluate(feedthrough)
    # The mixer's hold takes its value from the same H_t in that event.
    Simulator(diagram, context).Initialize()
    held = {"joint_target": controller.get_joint_target_output_port(), "action": controller.get_action_output_port()}
    return outputs | evaluate(held)


def torch_outputs(policy: str | torch.nn.Module, history: np.ndarray) -> dict[str, np.ndarray]:
    module = load_policy(policy) if isinstance(policy, str) else policy
    student = module.student if isinstance(module, ResidualPolicy) else module
    H = torch.as_tensor(history, dtype=torch.float32)[None]
    with torch.inference_mode():
        latent = student.latent(H)
        outputs = {"latent": latent, "student_action": student.act(H, latent), "action": module(H)}
        if isinstance(module, ResidualPolicy):
            outputs["residual_action"] = module.residual_action(H, latent)
    outputs = {name: value[0].double().numpy() for name, value in outputs.items()}
    outputs["joint_target"] = joint_targets_from_action(outputs["action"])
    return outputs


@pytest.mark.parametrize("policy", DEPLOYABLE_POLICIES)
@pytest.mark.parametrize("backend", ["torch", "matrix"])
def test_the_systems_chain_equals_the_torch_module(policy, backend):
    history = RNG.normal(size=(HISTORY_LENGTH, OBSERVATION_SIZE))
    drake = controller_outputs(policy, history, backend)
    expected = torch_outputs(policy, history)
    np.testing.assert_array_equal(drake["history"], history.reshape(-1))
    assert set(drake) - {"history"} == set(expected)
    assert ("residual_action" in drake) == (policy == "paloco")  # MEFA, SEFA and Robust have no residual
    for name, value in expected.items():
        if backend == "torch":
            # The same torch layers on the same float32 input: the same numbers, up to the float32 -> float64 copy
            # of q* and of the mixed action (computed in float64 by paloco_drake.action, in float32 by the module).
            tolerance = 0.0 if name in ("latent", "student_action", "residual_action") else 1e-6
        else:
            tolerance = 1e-5  # numpy's float32 matrix products sum in another order than torch's
        np.testing.assert_allclose(drake[name], value, rtol=0, atol=tolerance, err_msg=f"{policy} {name}")
    # A real check: the actions are not all near zero.
    assert np.abs(expected["student_action"]).max() > 0.1


def test_other_history_policies_run_as_one_torch_system():
    builder = DiagramBuilder()
    observation = builder.AddSystem(PassThrough(OBSERVATION_SIZE))
    controller = add_policy_controller(builder, "default_pose", observation.get_output_port(), offset=0.015)
    assert isinstance(controller.mixer, TorchPolicy)
    with pytest.raises(RuntimeError, match="no latent port"):
        controller.get_latent_output_port()
    mefa = add_policy_controller(builder, "mefa", observation.get_output_port(), offset=0.015, name_prefix="mefa_")
    with pytest.raises(RuntimeError, match="no residual"):
        mefa.get_residual_action_output_port()


@pytest.mark.parametrize("policy", ["mefa", "paloco"])
def test_the_mixer_clips_the_action_at_the_policy_files_clip_as_the_module_does(policy):
    """A policy trained in an env that clips at c is run in Drake clipped at c: both the held action (the next
    o_t's last action) and q*, as the env maps the clipped action."""
    module = load_policy(policy)
    history = RNG.normal(size=(HISTORY_LENGTH, OBSERVATION_SIZE))
    # The median of the actions at the file's clip (100, which these do not reach): half of them are clipped.
    clip = float(np.median(np.abs(torch_outputs(module, history)["action"])))
    module.action_clip = clip
    drake = controller_outputs(module, history, "matrix")
    expected = torch_outputs(module, history)
    unclipped = combined_action(drake["student_action"], drake.get("residual_action"))
    assert np.abs(unclipped).max() > clip and np.abs(unclipped).min() < clip
    np.testing.assert_allclose(drake["action"], np.clip(unclipped, -clip, clip), rtol=0, atol=1e-12)
    np.testing.assert_allclose(drake["action"], expected["action"], rtol=0, atol=1e-5)
    np.testing.assert_allclose(drake["joint_target"], joint_targets_from_action(drake["action"]), rtol=0, atol=1e-12)


def test_a_policy_file_without_a_clip_was_trained_at_the_authors_clip_and_a_bad_clip_is_refused(tmp_path):
    from paloco_drake.policies import PolicyLoadError, load_policy_file, read_policy_payload, save_policy

    module = load_policy("mefa")
    kwargs = {name: value for name, value in module.policy_kwargs().items() if name != "action_clip"}
    save_policy(module, "student", kwargs, tmp_path / "unclipped.pt")  # as files written before the clip was kept
    assert "action_clip" not in read_policy_payload(tmp_path / "unclipped.pt")["kwargs"]
    assert load_policy_file(tmp_path / "unclipped.pt").action_clip == DEFAULT_ACTION_CLIP == 100.0
    save_policy(module, "student", kwargs | {"action_clip": 10.0}, tmp_path / "clipped.pt")
    assert load_policy_file(tmp_path / "clipped.pt").action_clip == 10.0
    save_policy(module, "student", kwargs | {"action_clip": -1.0}, tmp_path / "negative.pt")
    with pytest.raises(PolicyLoadError, match="action_clip must be a finite number > 0, got -1.0"):
        load_policy_file(tmp_path / "negative.pt")
