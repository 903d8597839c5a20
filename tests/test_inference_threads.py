"""The network systems choose their own threads: one BLAS (and torch) thread inside each network call, whatever the
process's settings, in a Diagram a script composes itself (the README's "Composing a scene"), with no call to make."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import torch
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from threadpoolctl import threadpool_info, threadpool_limits

from paloco_drake.evaluation import ScenarioRun, build_evaluation_diagram
from paloco_drake.observation import HISTORY_LENGTH, OBSERVATION_SIZE
from paloco_drake.policies import load_policy
from paloco_drake.scenarios import make_scenario
from paloco_drake.scene import PlantConfig, SceneTerrain, add_go1, add_plant, add_terrain, make_go1_scene
from paloco_drake.systems.network import MatrixMlp, TorchNetwork
from paloco_drake.systems.torch_policy import TorchPolicy

PROCESS_THREADS = 2
"""The BLAS and torch threads the test gives the process (a 2-core machine's default; pytest may run with 1)."""


def numpy_blas_paths() -> set[str]:
    """The BLAS libraries numpy itself loads (found in a fresh interpreter: this one may have loaded others since,
    e.g. scipy's own, which the networks do not call)."""
    script = (
        "import numpy, threadpoolctl; "
        "print('\\n'.join(i['filepath'] for i in threadpoolctl.threadpool_info() if i['user_api'] == 'blas'))"
    )
    return set(
        subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True).stdout.split()
    )


NUMPY_BLAS = numpy_blas_paths()


def blas_threads() -> list[int]:
    """Threads of numpy's BLAS libraries (what MatrixMlp's products run on)."""
    return [library["num_threads"] for library in threadpool_info() if library["filepath"] in NUMPY_BLAS]


@pytest.fixture
def two_threads():
    torch_threads = torch.get_num_threads()
    torch.set_num_threads(PROCESS_THREADS)
    with threadpool_limits(PROCESS_THREADS, user_api="blas"):
        assert set(blas_threads()) == {PROCESS_THREADS}  # the test sees the process's setting
        yield
    torch.set_num_threads(torch_threads)


def test_a_composed_diagram_runs_its_networks_on_one_thread(two_threads, monkeypatch):
    in_force = []
    evaluate = MatrixMlp.evaluate

    def recording_evaluate(self, x):
        in_force.append((tuple(blas_threads()), torch.get_num_threads()))
        return evaluate(self, x)

    monkeypatch.setattr(MatrixMlp, "evaluate", recording_evaluate)
    builder = DiagramBuilder()
    plant, scene_graph = add_plant(builder, PlantConfig())
    go1 = add_go1(plant, scene_graph)
    terrain = add_terrain(plant, SceneTerrain())
    plant.Finalize()
    scene = make_go1_scene(plant, scene_graph, go1, terrain)
    scenario = make_scenario("walk", duration=0.3)
    run = ScenarioRun(build_evaluation_diagram(scenario, load_policy("paloco"), builder=builder, scene=scene), scenario)
    run.advance_to(scenario.duration)
    assert len(in_force) >= 3 * 15  # E^H, pi^S and R at 50 Hz
    assert {blas for blas, _ in in_force} == {(1,) * len(blas_threads())}
    assert set(blas_threads()) == {PROCESS_THREADS}  # restored after each call


def test_torch_networks_and_the_torch_policy_run_on_one_torch_thread(two_threads):
    seen = []

    class Recorder(torch.nn.Module):
        def forward(self, x):
            seen.append((tuple(blas_threads()), torch.get_num_threads()))
            return torch.zeros(1, 12)

    TorchNetwork(Recorder(), 4, 12)(np.zeros(4))
    policy = TorchPolicy(Recorder())
    context = policy.CreateDefaultContext()
    policy.get_observation_history_input_port().FixValue(context, np.zeros(HISTORY_LENGTH * OBSERVATION_SIZE))
    Simulator(policy, context).Initialize()  # the policy's initialization event runs the module
    assert seen == [((1,) * len(blas_threads()), 1)] * 2
    assert torch.get_num_threads() == PROCESS_THREADS and set(blas_threads()) == {PROCESS_THREADS}
