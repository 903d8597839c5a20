"""A DiagramBuilder composition with one extra free body: a ball dropped beside the Go1.

``python -m paloco_drake.examples.compose_with_extra_body [--duration S] [--policy NAME]``

The script owns the plant: it adds its own ball *first* (so the Go1 is not the first model in
the state vector), then the Go1 and the terrain, finalizes the plant itself, gathers the Go1's
handles, and wires the evaluation systems into the same builder. The run is a Simulator that it
advances in steps: it places the ball after the Go1's initial state is set, runs, and reads both.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.systems.framework import DiagramBuilder

from paloco_drake.evaluation import ScenarioRun, SimulationLog, build_evaluation_diagram
from paloco_drake.policies import load_policy
from paloco_drake.scenarios import make_scenario
from paloco_drake.scene import (
    ContactParameters,
    PlantConfig,
    add_go1,
    add_plant,
    add_terrain,
    contact_properties,
    make_go1_scene,
)

BALL_RADIUS = 0.1
"""m."""
BALL_MASS = 1.0
"""kg."""
BALL_SDF = f"""<?xml version="1.0"?>
<sdf version="1.7">
  <model name="ball">
    <link name="ball">
      <inertial>
        <mass>{BALL_MASS}</mass>
        <inertia>
          <ixx>{0.4 * BALL_MASS * BALL_RADIUS**2}</ixx><iyy>{0.4 * BALL_MASS * BALL_RADIUS**2}</iyy>
          <izz>{0.4 * BALL_MASS * BALL_RADIUS**2}</izz><ixy>0</ixy><ixz>0</ixz><iyz>0</iyz>
        </inertia>
      </inertial>
      <visual name="visual"><geometry><sphere><radius>{BALL_RADIUS}</radius></sphere></geometry></visual>
    </link>
  </model>
</sdf>
"""
BALL_START = np.array([0.6, 0.5, 1.0])
"""m; where the ball is released, ahead of the Go1 and to its left."""


@dataclass
class CompositionResult:
    go1_log: SimulationLog
    plant_state_size: int
    go1_state_size: int
    ball_position_W: np.ndarray
    """m; the ball's centre at the end."""
    system_names: list[str]


def run(duration: float = 2.0, policy: str = "default_pose") -> CompositionResult:
    builder = DiagramBuilder()
    plant_config = PlantConfig()
    plant, scene_graph = add_plant(builder, plant_config)
    (ball_instance,) = Parser(plant).AddModelsFromString(BALL_SDF, "sdf")
    ball = plant.GetBodyByName("ball", ball_instance)
    plant.RegisterCollisionGeometry(
        ball, RigidTransform(), Sphere(BALL_RADIUS), "ball_collision", contact_properties(ContactParameters(), 1.0)
    )
    go1 = add_go1(plant, scene_graph, plant_config.contact)
    scenario = make_scenario("stand", duration=duration)
    terrain = add_terrain(plant, scenario.terrain, plant_config.contact)
    plant.Finalize()
    scene = make_go1_scene(plant, scene_graph, go1, terrain)

    evaluation = build_evaluation_diagram(scenario, load_policy(policy), builder=builder, scene=scene)
    simulation = ScenarioRun(evaluation, scenario)
    plant.SetFreeBodyPose(simulation.plant_context, ball, RigidTransform(BALL_START))
    simulation.advance_to(scenario.duration)
    return CompositionResult(
        go1_log=simulation.log(),
        plant_state_size=plant.num_multibody_states(),
        go1_state_size=scene.indexing.state_size,
        ball_position_W=plant.EvalBodyPoseInWorld(simulation.plant_context, ball).translation(),
        system_names=[system.get_name() for system in evaluation.diagram.GetSystems()],
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=2.0)
    parser.add_argument("--policy", default="default_pose")
    arguments = parser.parse_args(argv)
    result = run(arguments.duration, arguments.policy)
    log = result.go1_log
    print(f"plant state: {result.plant_state_size} entries; the Go1's own state port: {result.go1_state_size}")
    print(f"systems: {', '.join(result.system_names)}")
    print(
        f"after {log.time[-1]:.2f} s: Go1 trunk at ({log.p_WB[-1, 0]:+.3f}, {log.p_WB[-1, 1]:+.3f}, "
        f"{log.p_WB[-1, 2]:.3f}) m, {'FELL' if log.fell else 'standing'}; ball at "
        f"({result.ball_position_W[0]:+.3f}, {result.ball_position_W[1]:+.3f}, {result.ball_position_W[2]:.3f}) m "
        f"(radius {BALL_RADIUS} m)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
