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
        [--duration 10] [--width 4] [--layout flight|rings]

--run-up, --risers, --tread and --width vary the scene: the first riser that far ahead of the start, the number of
steps (the top platform at their height), their depth and the flight's width. --layout rings builds the same steps
as MuJoCo's stairs pit has them instead: square rings round a platform of half-size --run-up, then a flat ring at
the top, all boxes on the plane (no side to walk off; the top is 0.5 m past the last ring along x, as the pit's).

One JSON line per policy: the worlds upright at the end, those at the top (reached_stairs_top: upright, 0.5 m
past the last step, within the flight's width), those that left the flight over its side, where the others
fell (beside the flight, or on it at which x), and where those upright on it but short of the top stopped.

The boxes enter through a wrapper around training.env.model.build_training_model that this script installs in
training.env.go1_env (the env has no setting for a script's own boxes).
"""

from __future__ import annotations

import json
import sys

import numpy as np


def flight_boxes(step_height: float, run_up: float, risers: int, tread: float, width: float = 4.0):
    """Drake's flight (paloco_drake.evaluate.stairs_terrain's layout) with its first riser run_up m ahead of the
    start, `risers` steps of `tread` m, `width` m wide, and the top platform at their height: (boxes, x of the last
    step's back edge). Drake's own: run_up 2.5, risers 10, tread 0.30, width 4 (STAIR_WIDTH)."""
    from paloco_drake.terrain import stairs
    from training.env.terrain import TerrainBox

    steps = stairs(step_height, tread, risers, start_x=run_up, width=width)
    end_x = run_up + risers * tread
    top = risers * step_height
    boxes = [TerrainBox(center_W=tuple(box.position), half_size=tuple(0.5 * np.asarray(box.size))) for box in steps]
    boxes.append(TerrainBox(center_W=(end_x + 15.0, 0.0, 0.5 * top), half_size=(15.0, 0.5 * width, 0.5 * top)))
    return boxes, end_x


def ring_boxes(step_height: float, run_up: float, risers: int, tread: float, border: float = 15.0):
    """The pit's layout from boxes on the plane: around a square platform of half-size run_up at the start,
    `risers` square rings of `tread` m, ring k (k + 1) * step_height high, then a flat ring `border` m wide at the
    top (MuJoCo's stairs_up tile without its height field): (boxes, x of the last ring's outer edge). Each ring is
    four boxes: two across the walk (x = +-, spanning the ring's whole outer width) and two along it."""
    from training.env.terrain import TerrainBox

    boxes = []
    widths = [tread] * risers + [border]
    inner = run_up
    for k, ring_width in enumerate(widths):
        height = min(k + 1, risers) * step_height
        outer = inner + ring_width
        middle, half_z = 0.5 * (inner + outer), 0.5 * height
        for sign in (-1.0, 1.0):
            boxes.append(TerrainBox(center_W=(sign * middle, 0.0, half_z), half_size=(0.5 * ring_width, outer, half_z)))
            boxes.append(TerrainBox(center_W=(0.0, sign * middle, half_z), half_size=(inner, 0.5 * ring_width, half_z)))
        inner = outer
    return boxes, run_up + risers * tread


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
    width: float | None = None,
    layout: str = "flight",
    worlds: int = 32,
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
    width = STAIR_WIDTH if width is None else width
    if layout == "rings":  # no side to walk off: the rings go all the way round
        boxes, end_x = ring_boxes(step_height, run_up, risers, tread)
        half_width = np.inf
    else:
        boxes, end_x = flight_boxes(step_height, run_up, risers, tread, width)
        half_width = 0.5 * width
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
            load_env_config(preset), num_envs=worlds, duration=duration, command=(1, 0, 0), seed=1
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
    top = alive & (p_WB[:, 0] > end_x + REACHED_TOP_MARGIN) & (np.abs(p_WB[:, 1]) < half_width)
    off_side = alive & (np.abs(p_WB[:, 1]) >= half_width)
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
        "layout": layout,
        "width_m": width if layout == "flight" else None,
        "worlds": int(env.num_envs),
        "upright": int(alive.sum()),
        "reached_top": int(np.sum(top)),
        "off_the_side": int(off_side.sum()),
        # Falls beside the flight (walked off its side) and, for those on it, where along it (m).
        "falls_beside_the_flight": int(np.sum(np.abs(fall_xy[:, 1]) >= half_width - 0.1)),
        "falls_on_the_flight_x": [
            round(float(x), 2) for x, y in fall_xy if np.isfinite(x) and abs(y) < half_width - 0.1
        ],
        # Upright on the steps at the end but short of the top: where each stopped (m; stalls, not falls).
        "stopped_short_x": sorted(round(float(x), 2) for x in p_WB[alive & ~top & ~off_side, 0]),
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
    parser.add_argument(
        "--width", type=float, default=None, help="m; the flight's width (Drake's STAIR_WIDTH, 4 m, if not given)"
    )
    parser.add_argument(
        "--layout",
        choices=("flight", "rings"),
        default="flight",
        help="Drake's straight flight, or the pit's square rings of the same steps round a platform of half-size"
        " --run-up (MuJoCo's stairs_up tile built from boxes on the plane)",
    )
    parser.add_argument(
        "--worlds", type=int, default=32, help="worlds walked (32 in the files made before it was a setting)"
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
    if not 1 <= arguments.worlds <= 1024:
        parser.error(f"--worlds must be in [1, 1024], got {arguments.worlds}")
    if arguments.width is not None and not 1.0 <= arguments.width <= 100.0:
        parser.error(f"--width must be in [1, 100] m, got {arguments.width}")
    if arguments.width is not None and arguments.layout == "rings":
        parser.error("--width is the flight's; the rings go all the way round")
    if arguments.layout == "rings" and arguments.ground == "heightfield":
        parser.error("--layout rings is built on the plane (--ground plane)")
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
                    arguments.width,
                    arguments.layout,
                    arguments.worlds,
                )
            ),
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
