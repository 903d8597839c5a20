"""``python -m paloco_drake.bench [--json]``: real-time factors of the Drake plant and the loop, and inference time.

Figures (this machine, one process, wall clock; the best of --repeats runs, so that another job on the
machine inflates them less):

- ``plant_only_rtf``: the Go1 plant standing for --duration s, held at q_default by the project's PD (C++ primitives)
  (no policy, observation or other systems): the cost of the physics plus the 200 Hz PD. (Drake's own
  PD-controlled actuators, ``JointActuator.set_controller_gains``, did not hold the Go1 in pydrake 1.51 here:
  the net actuation stayed zero and the robot sagged to the ground, so they are not used.)
- ``full_loop_rtf``: the evaluation Diagram of ``evaluate`` (PA-LOCO as encoder, actor, residual and mixer
  systems; Python PD, disturbance, observation and history systems; state and signals logged at 50 Hz)
  walking at 1 m/s for --duration s.
- ``inference_ms``: one policy step of PA-LOCO's networks (E^H, pi^S, R) as the systems evaluate them.

``--before`` adds the same figures for the Diagram as it was built before the controller became systems
(one TorchPolicy system on the torch module, every signal logged at the 200 Hz plant step).
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

from paloco_drake.cli import OneLineErrorParser


def plant_only_rtf(duration: float) -> float:
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from paloco_drake.evaluation import initial_go1_state
    from paloco_drake.models.go1 import constants
    from paloco_drake.scenarios import make_scenario
    from paloco_drake.scene import add_go1_scene, encode_state
    from paloco_drake.systems import PrimitivePdController

    builder = DiagramBuilder()
    scene = add_go1_scene(builder)
    plant = scene.plant
    pd = builder.AddNamedSystem("pd_controller", PrimitivePdController(scene.indexing))
    target = builder.AddNamedSystem("q_default", ConstantVectorSource(constants.DEFAULT_JOINT_ANGLES))
    builder.Connect(target.get_output_port(), pd.get_q_desired_input_port())
    builder.Connect(scene.get_go1_state_output_port(), pd.get_plant_state_input_port())
    builder.Connect(pd.get_joint_torque_output_port(), plant.get_actuation_input_port(scene.model_instance))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    state = encode_state(initial_go1_state(make_scenario("stand")), scene.indexing)
    plant.SetPositionsAndVelocities(plant_context, scene.model_instance, state)
    simulator = Simulator(diagram, context)
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(duration)
    wall = time.perf_counter() - start
    height = plant.GetPositions(plant_context, scene.model_instance)[scene.indexing.position[2]]
    if not height > 0.2:
        raise RuntimeError(f"the PD-held Go1 did not stand (trunk at {height:.3f} m)")
    return duration / wall


def full_loop_rtf(duration: float, before: bool = False) -> float:
    import torch

    from paloco_drake.evaluation import build_evaluation_diagram, run_scenario
    from paloco_drake.policies import load_policy
    from paloco_drake.scenarios import make_scenario

    class OneSystemPolicy(torch.nn.Module):
        """The torch module behind one opaque TorchPolicy system (how the Diagram ran it before)."""

        def __init__(self, module: torch.nn.Module):
            super().__init__()
            self.module = module

        def forward(self, history: torch.Tensor) -> torch.Tensor:
            return self.module(history)

    module = load_policy("paloco")
    scenario = make_scenario("walk", duration=duration)
    if before:
        evaluation = build_evaluation_diagram(scenario, OneSystemPolicy(module))  # logs at the plant step
    else:
        evaluation = build_evaluation_diagram(scenario, module, log_period=0.02)
    log = run_scenario(evaluation, scenario)
    if log.fell:
        raise RuntimeError("the benchmark walk fell")
    return log.real_time_factor


def inference_ms(repeats: int = 200, before: bool = False) -> float:
    import torch

    from paloco_drake.observation import HISTORY_LENGTH, OBSERVATION_SIZE
    from paloco_drake.policies import load_policy
    from paloco_drake.systems.network import MatrixMlp

    module = load_policy("paloco")
    rng = np.random.default_rng(0)
    history = rng.normal(size=HISTORY_LENGTH * OBSERVATION_SIZE)
    if before:
        tensor = torch.as_tensor(history, dtype=torch.float32).reshape(1, HISTORY_LENGTH, OBSERVATION_SIZE)

        def step():
            with torch.inference_mode():
                module(tensor).reshape(-1).double().numpy()

    else:
        encoder, actor, residual = (
            MatrixMlp(module.student.history_encoder),
            MatrixMlp(module.student.actor),
            MatrixMlp(module.residual),
        )

        def step():
            latent = encoder(history)
            actor_input = np.concatenate([history[-OBSERVATION_SIZE:], latent])
            actor(actor_input)
            residual(actor_input)

    best = np.inf
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(repeats):
            step()
        best = min(best, (time.perf_counter() - start) / repeats)
    return best * 1e3


def main(argv: list[str] | None = None) -> int:
    parser = OneLineErrorParser(prog="python -m paloco_drake.bench", description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=6.0, help="simulated s per run")
    parser.add_argument("--repeats", type=int, default=3, help="runs per figure (the best is kept)")
    parser.add_argument("--before", action="store_true", help="also the figures of the earlier one-system Diagram")
    parser.add_argument("--json", action="store_true")
    arguments = parser.parse_args(argv)
    if not (np.isfinite(arguments.duration) and 1.0 < arguments.duration <= 600.0):
        print(f"error: --duration must be in (1, 600] s, got {arguments.duration}", file=sys.stderr)
        return 2
    if not 1 <= arguments.repeats <= 100:
        print(f"error: --repeats must be in [1, 100], got {arguments.repeats}", file=sys.stderr)
        return 2
    from paloco_drake.systems.network import limit_blas_threads

    blas_limited = limit_blas_threads()
    figures = {
        "plant_only_rtf": max(plant_only_rtf(arguments.duration) for _ in range(arguments.repeats)),
        "full_loop_rtf": max(full_loop_rtf(arguments.duration) for _ in range(arguments.repeats)),
        "inference_ms": inference_ms(),
        "single_blas_thread": blas_limited,
    }
    if arguments.before:
        figures["before_full_loop_rtf"] = max(
            full_loop_rtf(arguments.duration, before=True) for _ in range(arguments.repeats)
        )
        figures["before_inference_ms"] = inference_ms(before=True)
    if arguments.json:
        print(json.dumps(figures))
    else:
        for name, value in figures.items():
            print(f"{name:>22}: {value:.3f}" if isinstance(value, float) else f"{name:>22}: {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
