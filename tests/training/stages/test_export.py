"""TorchScript and ONNX exports of deployable policies give the module's actions (within 1e-5)."""

import numpy as np
import onnxruntime  # in the test extra: the parity test must run, never skip
import pytest
import torch

from paloco_drake.policies import load_policy, load_policy_file, save_policy
from paloco_drake.policy.student import ResidualPolicy, StudentPolicy
from training import export
from training.stages.export import export_inputs

pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit.load` is deprecated:DeprecationWarning")


def _policy_files(tmp_path):
    torch.manual_seed(0)
    student = StudentPolicy(history_hidden=(64, 32), actor_hidden=(32, 16))
    save_policy(student, "student", student.policy_kwargs(), tmp_path / "student.pt")
    residual = ResidualPolicy(student, residual_hidden=(16, 8))
    save_policy(residual, "residual", residual.policy_kwargs(), tmp_path / "residual.pt")
    return {"student": tmp_path / "student.pt", "residual": tmp_path / "residual.pt"}


@pytest.mark.parametrize("kind", ["student", "residual"])
def test_torchscript_and_onnx_give_the_module_actions(kind, tmp_path):
    path = _policy_files(tmp_path)[kind]
    assert export.main(["--policy", str(path), "--out", str(tmp_path / "out")]) == 0
    module = load_policy_file(path)
    history = torch.randn(5, 50, 45, generator=torch.Generator().manual_seed(1))  # batch 5: not the export's 2
    with torch.no_grad():
        expected = module(history).numpy()
    scripted = torch.jit.load(str(tmp_path / "out" / f"{kind}.torchscript.pt"))
    np.testing.assert_allclose(scripted(history).detach().numpy(), expected, rtol=0, atol=1e-5)
    session = onnxruntime.InferenceSession(str(tmp_path / "out" / f"{kind}.onnx"))
    assert [i.name for i in session.get_inputs()] == ["observation_history"]
    (onnx_actions,) = session.run(["action"], {"observation_history": history.numpy()})
    np.testing.assert_allclose(onnx_actions, expected, rtol=0, atol=1e-5)


def test_the_shipped_teacher_exports_with_its_encoders(tmp_path):
    assert export.main(["--policy", "paloco_teacher", "--out", str(tmp_path)]) == 0
    session = onnxruntime.InferenceSession(str(tmp_path / "paloco_teacher.onnx"))
    assert [i.name for i in session.get_inputs()] == ["observation", "force", "terrain", "state"]
    inputs, names = export_inputs(load_policy_file_teacher())
    (actions,) = session.run(["action"], {name: value.numpy() for name, value in zip(names, inputs)})
    with torch.no_grad():
        np.testing.assert_allclose(actions, load_policy_file_teacher()(*inputs).numpy(), rtol=0, atol=1e-5)


def load_policy_file_teacher():
    return load_policy("paloco_teacher")


def test_the_shipped_paloco_policy_exports_by_name(tmp_path):
    assert export.main(["--policy", "paloco", "--out", str(tmp_path)]) == 0
    session = onnxruntime.InferenceSession(str(tmp_path / "paloco.onnx"))
    history = torch.randn(3, 50, 45, generator=torch.Generator().manual_seed(2))
    (onnx_actions,) = session.run(["action"], {"observation_history": history.numpy()})
    with torch.no_grad():
        expected = load_policy("paloco")(history).numpy()
    np.testing.assert_allclose(onnx_actions, expected, rtol=0, atol=1e-5)


def test_an_unknown_policy_name_says_what_to_give(capsys):
    assert export.main(["--policy", "nonesuch", "--out", "unused"]) == 2
    assert "give a shipped policy name" in capsys.readouterr().err
