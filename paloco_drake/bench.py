"""``python -m paloco_drake.bench [--before] [--json]``: real-time factors of the plant and the loop, inference time.

Figures (this machine, one process, wall clock; the best of --repeats runs, so that another job on the
machine inflates them less; compare figures of one run, not across runs):

- ``plant_only_rtf``: the Go1 plant standing for --duration s, held at q_default by the project's PD (C++
  primitives, ``PrimitivePdController``), with live output ports as the evaluation's student plant has them
  (no policy, observation or other systems): the cost of the physics plus the 200 Hz PD.
- ``full_loop_rtf``: the evaluation Diagram of ``evaluate`` (PA-LOCO as encoder, actor, residual and mixer
  systems; PD, disturbance, observation and history systems; state and signals logged at 50 Hz)
  walking at 1 m/s for --duration s.
- ``plant_walk_rtf``: the plant alone along a PA-LOCO walk: the walk of ``full_loop_rtf`` recorded (the Go1's
  state and the PD's joint torque at every 5 ms step), then the plant stepped from each recorded state under its
  recorded torque, with no other system (``replay_walk``; tests/test_bench_walk.py holds the replay to the
  recorded states). ``loop_overhead`` = ``full_loop_rtf / plant_walk_rtf`` (1: the loop costs what its physics
  costs), and ``loop_profile`` says where the loop's time goes (cProfile, per Python callback and the rest).
- ``composed_script_rtf``: the same walk in a Diagram a script composes itself (README, "Composing a scene"),
  with no thread setting made by anyone but the network calls themselves: within a few per cent of
  ``full_loop_rtf`` when the library's speed does not depend on its caller.
- ``inference_ms``: one policy step of PA-LOCO's networks (E^H, pi^S, R) as the systems evaluate them
  (``MatrixMlp``: numpy float32 matrices).
- ``plant_pd_plant_only_rtf``, ``plant_pd_full_loop_rtf``: the same with the PD inside the plant
  (``PlantConfig(joint_pd="plant")``: Drake's PD-controlled actuators, ``JointActuator.set_controller_gains``,
  effort limits = torque limits). They hold the Go1 and walk it (tests/test_sim_to_sim_parity.py bounds
  their PD against the training PD) but measured here they are slower than the PD system, so the default
  path (simulate, evaluate, this bench's first figures) keeps the PD system.

``--before`` adds the figures of the path as it was before the speed work: the plant with sampled output
ports (Drake's default), the controller as one TorchPolicy system on the torch module, every signal logged
at the 200 Hz plant step, and inference through the torch module. (The observation, history and command
systems it shares with the default path are today's.)
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass

import numpy as np

from paloco_drake.cli import OneLineErrorParser


def plant_only_rtf(duration: float, joint_pd: str = "system", sampled_output_ports: bool = False) -> float:
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from paloco_drake.evaluation import initial_go1_state
    from paloco_drake.models.go1 import constants
    from paloco_drake.scenarios import make_scenario
    from paloco_drake.scene import PlantConfig, add_go1_scene, encode_state
    from paloco_drake.systems import PlantPdTarget, PrimitivePdController

    builder = DiagramBuilder()
    scene = add_go1_scene(builder, PlantConfig(joint_pd=joint_pd, sampled_output_ports=sampled_output_ports))
    plant = scene.plant
    target = builder.AddNamedSystem("q_default", ConstantVectorSource(constants.DEFAULT_JOINT_ANGLES))
    if joint_pd == "plant":
        pd_target = builder.AddNamedSystem("pd_target", PlantPdTarget())
        builder.Connect(target.get_output_port(), pd_target.get_q_desired_input_port())
        builder.Connect(pd_target.get_desired_state_output_port(), scene.get_desired_state_input_port())
    else:
        pd = builder.AddNamedSystem("pd_controller", PrimitivePdController(scene.indexing))
        builder.Connect(target.get_output_port(), pd.get_q_desired_input_port())
        builder.Connect(scene.get_go1_state_output_port(), pd.get_plant_state_input_port())
        builder.Connect(pd.get_joint_torque_output_port(), scene.get_actuation_input_port())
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


def full_loop_rtf(duration: float, before: bool = False, joint_pd: str = "system") -> float:
    import torch

    from paloco_drake.evaluation import build_evaluation_diagram, run_scenario
    from paloco_drake.policies import load_policy
    from paloco_drake.scenarios import make_scenario
    from paloco_drake.scene import PlantConfig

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
        # Sampled output ports, one TorchPolicy system, logs at the plant step.
        evaluation = build_evaluation_diagram(
            scenario, OneSystemPolicy(module), plant_config=PlantConfig(sampled_output_ports=True)
        )
    else:
        evaluation = build_evaluation_diagram(
            scenario, module, plant_config=PlantConfig(joint_pd=joint_pd), log_period=0.02
        )
    log = run_scenario(evaluation, scenario)
    if log.fell:
        raise RuntimeError("the benchmark walk fell")
    return log.real_time_factor


def composed_script_rtf(duration: float) -> float:
    """The walk of full_loop_rtf in a Diagram composed as the README's "Composing a scene" does (the script owns
    the builder and plant, finalizes it, wires the evaluation systems in, advances a ScenarioRun): what a script
    gets with no thread setting of its own (the network calls choose theirs, paloco_drake.systems.network)."""
    from pydrake.systems.framework import DiagramBuilder

    from paloco_drake.evaluation import ScenarioRun, build_evaluation_diagram
    from paloco_drake.policies import load_policy
    from paloco_drake.scenarios import make_scenario
    from paloco_drake.scene import PlantConfig, SceneTerrain, add_go1, add_plant, add_terrain, make_go1_scene

    builder = DiagramBuilder()
    plant, scene_graph = add_plant(builder, PlantConfig())
    go1 = add_go1(plant, scene_graph)
    terrain = add_terrain(plant, SceneTerrain())
    plant.Finalize()
    scene = make_go1_scene(plant, scene_graph, go1, terrain)
    scenario = make_scenario("walk", duration=duration)
    evaluation = build_evaluation_diagram(
        scenario, load_policy("paloco"), builder=builder, scene=scene, log_period=0.02
    )
    run = ScenarioRun(evaluation, scenario)
    run.advance_to(scenario.duration)
    log = run.log()
    if log.fell:
        raise RuntimeError("the composed benchmark walk fell")
    return log.real_time_factor


@dataclass
class WalkRecording:
    """A PA-LOCO walk as the plant saw it: the Go1's state at each plant step and the joint torque it stepped under."""

    states: np.ndarray
    """(N + 1, 37) the Go1's [q, v] at t_1 ... t_{N+1} (instance order, paloco_drake.scene.go1_state_indexing)."""
    torques: np.ndarray
    """(N, 12) N m; the PD's torque at t_1 ... t_N: the plant's step from states[k] under torques[k] is states[k+1]."""
    time_step: float


def record_walk(duration: float) -> WalkRecording:
    """Runs the full loop's walk, stopping at every plant step to read the state and the PD's output (the torque
    the next step uses). (The plant takes no step at t = 0: its first discrete update is at the first step's end,
    so the pairs start at t_1.)"""
    from paloco_drake.evaluation import ScenarioRun, build_evaluation_diagram
    from paloco_drake.policies import load_policy
    from paloco_drake.scenarios import make_scenario

    scenario = make_scenario("walk", duration=duration)
    evaluation = build_evaluation_diagram(scenario, load_policy("paloco"), log_period=0.02)
    run = ScenarioRun(evaluation, scenario)
    plant, instance = evaluation.scene.plant, evaluation.scene.model_instance
    time_step = plant.time_step()
    torque_port = evaluation.pd_controller.get_joint_torque_output_port()
    pd_context = evaluation.pd_controller.GetMyContextFromRoot(run.context)
    steps = int(round(duration / time_step))
    states, torques = [], []
    for k in range(1, steps + 1):
        run.advance_to(k * time_step)
        states.append(plant.GetPositionsAndVelocities(run.plant_context, instance).copy())
        torques.append(np.array(torque_port.Eval(pd_context)))
    if run.log().fell:
        raise RuntimeError("the recorded walk fell")
    return WalkRecording(np.array(states), np.array(torques[:-1]), time_step)


def replay_walk(recording: WalkRecording) -> tuple[np.ndarray, float]:
    """Steps the plant alone (no controller, observation or logging systems: the plant with its SceneGraph) from
    each recorded state under its recorded torque. Returns the next states (N, 37) and the wall time (s)."""
    from pydrake.systems.framework import DiagramBuilder

    from paloco_drake.scene import PlantConfig, add_go1_scene

    builder = DiagramBuilder()
    scene = add_go1_scene(builder, PlantConfig(sampled_output_ports=False))
    diagram = builder.Build()
    plant, instance = scene.plant, scene.model_instance
    plant_context = plant.GetMyMutableContextFromRoot(diagram.CreateDefaultContext())
    next_state = plant.AllocateDiscreteVariables()
    actuation = plant.get_actuation_input_port(instance)
    replayed = np.empty((len(recording.torques), recording.states.shape[1]))
    start = time.perf_counter()
    for k, torque in enumerate(recording.torques):
        plant.SetPositionsAndVelocities(plant_context, instance, recording.states[k])
        actuation.FixValue(plant_context, torque)
        plant.CalcForcedDiscreteVariableUpdate(plant_context, next_state)
        replayed[k] = next_state.get_vector(0).value()
    wall = time.perf_counter() - start
    return replayed, wall


def plant_walk_rtf(recording: WalkRecording) -> float:
    """Real-time factor of the plant alone along the recorded walk (replay_walk)."""
    _, wall = replay_walk(recording)
    return len(recording.torques) * recording.time_step / wall


PROFILED_GROUPS = {
    "paloco_drake/systems/": "systems/",
    "paloco_drake/controller.py": "controller",
    "paloco_drake/evaluation.py": "evaluation",
}


def loop_profile(duration: float) -> dict[str, float]:
    """Where the full loop's wall time goes, from cProfile: per Python system module (the callbacks Drake calls,
    with what they call), and the rest inside the Simulator (the plant's C++ step and Drake's framework). Fractions
    of the profiled run (the profiler slows Python callbacks, so the Python share is somewhat overstated)."""
    import cProfile
    import pstats

    from paloco_drake.evaluation import ScenarioRun, build_evaluation_diagram
    from paloco_drake.policies import load_policy
    from paloco_drake.scenarios import make_scenario

    scenario = make_scenario("walk", duration=duration)
    evaluation = build_evaluation_diagram(scenario, load_policy("paloco"), log_period=0.02)
    run = ScenarioRun(evaluation, scenario)
    run.advance_to(0.0)
    profiler = cProfile.Profile()
    profiler.enable()
    run.advance_to(duration)
    profiler.disable()
    stats = pstats.Stats(profiler).stats
    advance = [key for key in stats if key[2].endswith("AdvanceTo") or "AdvanceTo" in key[2]]
    total = sum(stats[key][3] for key in advance)
    shares: dict[str, float] = {}
    for (file, _, function), (_, _, _, cumulative, callers) in stats.items():
        if not any(caller in advance for caller in callers):
            continue  # only the callbacks Drake's C++ calls (their callees are in their cumulative time)
        path = file.replace("\\", "/")
        module = next(
            (
                path.split(prefix, 1)[1] if prefix.endswith("/") else name
                for prefix, name in PROFILED_GROUPS.items()
                if prefix in path
            ),
            None,
        )
        label = f"{module or path.rsplit('/', 1)[-1]}:{function}"
        shares[label] = shares.get(label, 0.0) + cumulative / total
    shares["simulator and plant (C++)"] = 1.0 - sum(shares.values())
    return dict(sorted(shares.items(), key=lambda item: -item[1]))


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

    def best(figure) -> float:
        return max(figure() for _ in range(arguments.repeats))

    duration = arguments.duration
    recording = record_walk(duration)
    figures = {
        "plant_only_rtf": best(lambda: plant_only_rtf(duration)),
        "plant_walk_rtf": best(lambda: plant_walk_rtf(recording)),
        "full_loop_rtf": best(lambda: full_loop_rtf(duration)),
        "composed_script_rtf": best(lambda: composed_script_rtf(duration)),
        "inference_ms": inference_ms(),
        "plant_pd_plant_only_rtf": best(lambda: plant_only_rtf(duration, joint_pd="plant")),
        "plant_pd_full_loop_rtf": best(lambda: full_loop_rtf(duration, joint_pd="plant")),
    }
    figures["loop_overhead"] = figures["full_loop_rtf"] / figures["plant_walk_rtf"]
    figures["loop_profile"] = {name: round(share, 4) for name, share in loop_profile(duration).items() if share > 0.005}
    if arguments.before:
        figures["before_plant_only_rtf"] = best(lambda: plant_only_rtf(duration, sampled_output_ports=True))
        figures["before_full_loop_rtf"] = best(lambda: full_loop_rtf(duration, before=True))
        figures["before_inference_ms"] = inference_ms(before=True)
    if arguments.json:
        print(json.dumps(figures))
    else:
        for name, value in figures.items():
            if isinstance(value, dict):
                print(f"{name:>22}: share of the profiled loop's wall time")
                for part, share in value.items():
                    print(f"{'':>24}{100 * share:5.1f} %  {part}")
            else:
                print(f"{name:>22}: {value:.3f}" if isinstance(value, float) else f"{name:>22}: {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
