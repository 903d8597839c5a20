"""Drake's stairs in MuJoCo: the flight of ``paloco_drake.evaluate --terrain stairs`` (its layout, as
``paloco_drake.evaluate.stairs_terrain`` makes it: 10 steps of 0.3 m, 4 m wide, from x = 2.5 m, and the top
platform) as box geoms on MuJoCo's flat plane, so that the scene is Drake's and the simulator MuJoCo's. The
worlds (32, the `cpu` preset's noise and randomization, the model's joints) start at the origin facing +x, as
Drake's trials do, and walk at 1 m/s for 10 s (--duration): open loop (compare Drake's ``drake_stairs_5cm``, whose
failures are falls and walks off the flight's side) or, with --hold-heading, with Drake's heading hold
(paloco_drake.systems.heading_hold's wz = clip(0.5 wrap(0 - yaw), +-1) at every policy step; compare
``drake_stairs_5cm_heading``).

    PYTHONPATH=. python experiments/stairs_sim_to_sim/mujoco_drake_flight.py POLICY [POLICY ...] [--step-height 0.05]
        [--hold-heading] [--run-up 2.5] [--risers 10] [--tread 0.30] [--preset cpu] [--ground plane|heightfield]
        [--duration 10]

--run-up, --risers and --tread vary the scene: the first riser that far ahead of the start, the number of steps
(the top platform at their height), and their depth.

One JSON line per policy: the worlds upright at the end, those at the top (reached_stairs_top: upright, 0.5 m
past the last step, within the flight's width), those that left the flight over its side, and where the others
fell: beside the flight, or on it at which x.

The boxes enter through a wrapper around training.env.model.build_training_model that this script installs in
training.env.go1_env (the env has no setting for a script's own boxes).
"""

from __future__ import annotations

import json
import sys

import numpy as np


def flight_boxes(step_height: float, run_up: float, risers: int, tread: float):
    """Drake's flight (paloco_drake.evaluate.stairs_terrain's layout) with its first riser run_up m ahead of the
    start, `risers` steps of `tread` m, and the top platform at their height: (boxes, x of the last step's back
    edge). Drake's own: run_up 2.5, risers 10, tread 0.30."""
    from paloco_drake.evaluate import STAIR_WIDTH
    from paloco_drake.terrain import stairs
    from training.env.terrain import TerrainBox

    steps = stairs(step_height, tread, risers, start_x=run_up, width=STAIR_WIDTH)
    end_x = run_up + risers * tread
    top = risers * step_height
    boxes = [TerrainBox(center_W=tuple(box.position), half_size=tuple(0.5 * np.asarray(box.size))) for box in steps]
    boxes.append(TerrainBox(center_W=(end_x + 15.0, 0.0, 0.5 * top), half_size=(15.0, 0.5 * STAIR_WIDTH, 0.5 * top)))
    return boxes, end_x


def measure(
    policy_name: str,
    step_height: float,
    hold_heading: bool,
    run_up: float,
    risers: int,
    tread: float,
    preset: str = "cpu",
    ground: str = "plane",
    duration: float = 10.0,
) -> dict:
    from dataclasses import replace

    from stairs_trials import hold_the_heading

    import training.env.go1_env as go1_env
    from paloco_drake.evaluate import REACHED_TOP_MARGIN, STAIR_WIDTH
    from paloco_drake.policies import load_policy
    from training.env.config import load_env_config
    from training.env.terrain import TerrainBox
    from training.evaluation.protocols import env_config_for_policy, evaluation_env_config, policy_runner

    original = go1_env.build_training_model
    boxes, end_x = flight_boxes(step_height, run_up, risers, tread)
    origin_W = np.zeros(2)  # where the flight's start is: the plane's origin, or the flat tile's centre

    def with_the_flight(physics, terrain=None, _boxes=None):
        if terrain is not None:
            origin_W[:] = terrain.tile_centers_W[0, 0]
        moved = [
            TerrainBox((box.center_W[0] + origin_W[0], box.center_W[1] + origin_W[1], box.center_W[2]), box.half_size)
            for box in boxes
        ]
        return original(physics, terrain, moved)

    go1_env.build_training_model = with_the_flight
    try:
        policy = load_policy(policy_name)
        config = evaluation_env_config(
            load_env_config(preset), num_envs=32, duration=duration, command=(1, 0, 0), seed=1
        )
        if ground == "heightfield":  # one flat tile: the pit's ground and spawn (its spread), without the pit
            terrain = replace(
                config.terrain,
                mode="curriculum",
                num_levels=1,
                num_columns=1,
                max_initial_level=0,
                proportions={"rough_flat": 1.0},
                roughness=(0.0, 0.0),
            )
            config = replace(config, terrain=terrain)
        groups, act = policy_runner(policy, None)
        env = go1_env.Go1MujocoEnv(env_config_for_policy(config, policy), observation_groups=groups)
    finally:
        go1_env.build_training_model = original
    if env.training_model.terrain_box_geoms.size != len(boxes):
        raise RuntimeError("the flight's boxes did not reach the model")
    obs = env.get_observations()
    alive = np.ones(env.num_envs, dtype=bool)
    fall_xy = np.full((env.num_envs, 2), np.nan)  # where each world was at the step before it fell
    last_xy = np.asarray(env.robot_quantities().p_WB)[:, :2] - origin_W
    for _ in range(env.max_episode_length - 1):  # the last step resets every world
        if hold_heading:
            hold_the_heading(env)
        obs, _, dones, extras = env.step(act(obs))
        fell = dones.numpy() & ~extras["time_outs"].numpy() & alive
        fall_xy[fell] = last_xy[fell]  # a fallen world is reset at once: its place is the step before's
        alive &= ~fell
        last_xy = np.asarray(env.robot_quantities().p_WB)[:, :2] - origin_W
    p_WB = np.asarray(env.robot_quantities().p_WB).copy()
    p_WB[:, :2] -= origin_W
    env.close()
    # paloco_drake.evaluate.reached_stairs_top's rule, at this flight's end.
    top = alive & (p_WB[:, 0] > end_x + REACHED_TOP_MARGIN) & (np.abs(p_WB[:, 1]) < 0.5 * STAIR_WIDTH)
    off_side = alive & (np.abs(p_WB[:, 1]) >= 0.5 * STAIR_WIDTH)
    return {
        "policy": policy_name,
        "step_height": step_height,
        "hold_heading": hold_heading,
        "run_up_m": run_up,
        "risers": risers,
        "tread_m": tread,
        "preset": preset,
        "ground": ground,
        "duration_s": duration,
        "worlds": int(env.num_envs),
        "upright": int(alive.sum()),
        "reached_top": int(np.sum(top)),
        "off_the_side": int(off_side.sum()),
        # Falls beside the flight (walked off its side) and, for those on it, where along it (m).
        "falls_beside_the_flight": int(np.sum(np.abs(fall_xy[:, 1]) >= 0.5 * STAIR_WIDTH - 0.1)),
        "falls_on_the_flight_x": [
            round(float(x), 2) for x, y in fall_xy if np.isfinite(x) and abs(y) < 0.5 * STAIR_WIDTH - 0.1
        ],
        "mean_final_x": float(p_WB[alive, 0].mean()) if alive.any() else float("nan"),
        "stairs_end_x": end_x,
    }


def main(argv: list[str] | None = None) -> int:
    from paloco_drake.cli import OneLineErrorParser

    parser = OneLineErrorParser(description=__doc__.splitlines()[0])
    parser.add_argument("policies", nargs="+")
    parser.add_argument("--step-height", type=float, default=0.05, help="m")
    parser.add_argument("--hold-heading", action="store_true", help="Drake's heading hold (the module docstring)")
    parser.add_argument("--run-up", type=float, default=2.5, help="m from the start to the first riser (Drake's 2.5)")
    parser.add_argument("--risers", type=int, default=10, help="the flight's steps (Drake's 10)")
    parser.add_argument("--tread", type=float, default=0.30, help="m; the steps' depth (Drake's 0.30)")
    parser.add_argument(
        "--ground",
        choices=("plane", "heightfield"),
        default="plane",
        help="under the flight: MuJoCo's plane with every world at the origin (Drake's start), or a flat height-field"
        " tile whose worlds spawn spread over the preset's spawn_jitter around its centre (the pit's start)",
    )
    parser.add_argument("--duration", type=float, default=10.0, help="s of walking (10: as Drake's trials)")
    parser.add_argument(
        "--preset", default="cpu", help="the env preset (a name or a YAML file) whose noise and randomization are used"
    )
    arguments = parser.parse_args(argv)
    if not 0.0 < arguments.step_height <= 0.25:
        parser.error(f"--step-height must be in (0, 0.25] m, got {arguments.step_height}")
    if not 3.0 <= arguments.duration <= 60.0:
        parser.error(f"--duration must be in [3, 60] s, got {arguments.duration}")
    if not 0.5 <= arguments.run_up <= 5.0:
        parser.error(f"--run-up must be in [0.5, 5] m (the robot stands at the origin), got {arguments.run_up}")
    if not 1 <= arguments.risers <= 20:
        parser.error(f"--risers must be in [1, 20], got {arguments.risers}")
    if not 0.15 <= arguments.tread <= 1.0:
        parser.error(f"--tread must be in [0.15, 1] m, got {arguments.tread}")
    from stairs_trials import load_policies

    load_policies(parser, arguments.policies)
    for name in arguments.policies:
        print(
            json.dumps(
                measure(
                    name,
                    arguments.step_height,
                    arguments.hold_heading,
                    arguments.run_up,
                    arguments.risers,
                    arguments.tread,
                    arguments.preset,
                    arguments.ground,
                    arguments.duration,
                )
            ),
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
