"""``python -m training.evaluate --policy NAME_OR_PATH``: a deterministic evaluation in the MuJoCo env.

Every world walks one episode of --duration seconds on flat ground with the training-time domain
randomization and observation noise (seeded, so a run is repeatable), a fixed command, no angular
kicks and no curriculum force. The joints and motors are the model's unless ``--actuators`` says otherwise
(``training.evaluation.protocols.ACTUATOR_MODES``: the preset's random ranges, their ends, or the weakest
corner). ``--constant-force FX FY FZ --force-window T0 T1`` adds a constant
force (N, world frame; worlds spawn facing +x, so FY > 0 pushes a robot walking forward to its left)
on the trunk for T0 <= t < T1. Figures are taken after --settle seconds, over the worlds that
have not fallen yet; a world survives if its trunk never touched the ground.

``--stairs M`` walks up instead: every world spawns on the platform of a stairs pit (one ``stairs_up`` tile of the
preset's terrain, at its map resolution, whose riser ramps are one sample wide: in ``cpu`` 8 steps of M m on 0.31 m
treads) and
climbs out onto the flat border; the figures add ``reached_top_rate``, the worlds upright at the end with the trunk
0.5 m past the last riser (``protocols.stairs_top_x``). Drake's stairs (``paloco_drake.evaluate --terrain stairs``)
have vertical risers; ``--stair-risers box`` gives MuJoCo's pit those too (a box geom on every step,
``training.env.terrain.stair_boxes``).

``--blind force|terrain|state`` evaluates a teacher with that privileged channel's input replaced by its nil value
(``training.evaluation.protocols.teacher_inputs``: a zero force history, flat ground at the nominal trunk height, the
nominal state), all else unchanged, so that what each channel contributes is one command against the intact run.

``--record FILE.npz`` also writes what the policy's inputs and latents do through the hit, per trial and policy
step, from 0.5 s before it to the end (``training.evaluation.hit_record`` lists the arrays: the force observation
F_t's newest entry and the applied force, the trunk velocity and yaw rate, each encoder's latent of a teacher, a
student's estimate split by ``--teacher``'s encoder slices beside that teacher's latents, a residual's correction);
with ``--lateral-impulse``, or on a walk with ``--constant-force``, whose window's start is then the hit.
``python -m analysis.hit_record FILE.npz --out DIR`` draws it.

``--lateral-impulse NS --trials K`` runs the paper's impact protocol instead: K worlds (one trial each) walk at
the command; each is hit once, at its own random time uniform in [3 s, 4 s) (after a 3 s settling period; the
1 s spread covers more than a stride, so hits land at every gait phase), by a 0.1 s force pulse of the given
impulse (F = NS / 0.1 s) on the trunk, horizontal, along the trunk's +y axis at the hit: from the robot's right,
pushing it left. LO is measured along that direction, fixed in the world at the hit (so a heading change after
it, walking off the line, adds to LO); RT watches the trunk-frame lateral velocity. Per trial and overall it reports
success (no fall within 5 s after the hit), LO, RT and HO as ``paloco_drake.metrics.impact_trial_metrics``
defines them (RT's tolerances: ``RecoveryTolerances``), and LO's two parts: ``lateral_slide`` (m, the sideways
drift in the trunk's own frame, which a turn does not make) and ``heading_change`` (rad, + toward the push, at the
end of the 5 s); LO is about the slide plus the distance walked times the heading change.

Besides its means, a walk reports figures of its whole window, so that a late stop, a crouch or a turn shows:
``final_second_forward_velocity``, ``lowest_trunk_height`` (m above the ground at spawn, over every sample after
--settle) and ``max_lateral_drift`` (m, the largest |y| from spawn of a world still up at the end; spawns face +x);
and ``mean_abs_world_yaw_rate`` (rad/s), the mean over the worlds of |a world's mean yaw rate|, which
``mean_yaw_rate`` hides when some robots turn left and others right.

Every number given is checked before any work: finite, counts and durations within the MAX_* limits below,
commands within the trained range (paloco_drake.observation.TRAINED_COMMAND_LIMITS), seeds in [0, 2^32). A policy file
with NaN or infinite weights is refused; a non-finite action or simulation state during the run stops it with
an error naming the worlds and the time, never a figure made of it.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from paloco_drake.cli import (
    MAX_JOINT_DAMPING,
    OneLineErrorParser,
    check_command,
    check_range,
    check_seed,
    finite_float,
    output_file_problem,
)
from training.env.config import STAIR_RISERS
from training.evaluation.protocols import ACTUATOR_MODES, STAIRS_MAX_STEP_HEIGHT_M

MAX_WORLDS = 65536
"""Worlds (or trials) of one evaluation at most."""
MAX_DURATION_S = 3600.0
"""s; an evaluation episode at most."""
MAX_IMPULSE_NS = 100.0
"""N s; a lateral impulse at most (it would throw the 12.7 kg Go1 sideways at 7.9 m/s)."""
MAX_JOINT_FRICTION = 5.0
"""N m; joint dry friction at most (published Go1 models: 0.2)."""
MAX_FORCE_N = 500.0
"""N; per component of a constant force at most (about four times the Go1's weight)."""


def _arguments(argv: list[str] | None) -> argparse.Namespace:
    parser = OneLineErrorParser(prog="python -m training.evaluate", description=__doc__.splitlines()[0])
    parser.add_argument("--policy", required=True, help="a shipped policy name or a policy .pt file")
    parser.add_argument("--preset", default="cpu", help="env preset whose randomization and noise are used")
    parser.add_argument("--num-envs", type=int, default=256)
    parser.add_argument("--duration", type=finite_float, default=20.0, help="s; episode length")
    parser.add_argument("--settle", type=finite_float, default=2.0, help="s after spawn before figures are taken")
    parser.add_argument("--command", type=finite_float, nargs=3, metavar=("VX", "VY", "WZ"), default=(1.0, 0.0, 0.0))
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--constant-force", type=finite_float, nargs=3, metavar=("FX", "FY", "FZ"), default=None)
    parser.add_argument("--force-window", type=finite_float, nargs=2, metavar=("T0", "T1"), default=None)
    parser.add_argument("--json", action="store_true", help="print one JSON line instead of a table")
    parser.add_argument(
        "--teacher",
        default=None,
        help="with a student or residual --policy: also its latent and action imitation errors against this teacher",
    )
    parser.add_argument(
        "--lateral-impulse", type=finite_float, default=None, metavar="NS", help="N s; the impact protocol"
    )
    parser.add_argument("--trials", type=int, default=50, help="with --lateral-impulse: trials (one world each)")
    parser.add_argument(
        "--stairs",
        type=finite_float,
        default=None,
        metavar="M",
        help="walk up out of a stairs pit of steps this high (m; the preset's map resolution) instead of flat ground",
    )
    parser.add_argument(
        "--stair-risers",
        choices=STAIR_RISERS,
        default=None,
        help="with --stairs: the height field's ramp risers (ramp, the preset's) or boxes with vertical risers (box),"
        " as Drake's stairs",
    )
    parser.add_argument(
        "--joint-damping",
        type=finite_float,
        default=None,
        metavar="NMS",
        help="N m s/rad on every thigh and calf joint (abduction: half), instead of the model's 0",
    )
    parser.add_argument(
        "--joint-friction", type=finite_float, default=None, metavar="NM", help="N m of dry friction on every joint"
    )
    parser.add_argument(
        "--blind",
        choices=("force", "terrain", "state"),
        default=None,
        help="a teacher --policy with one privileged channel's input replaced by its nil value (zero force history, "
        "flat ground at the nominal trunk height, the nominal state), to measure what the channel contributes",
    )
    parser.add_argument(
        "--record",
        type=Path,
        default=None,
        metavar="FILE.npz",
        help="also write the inputs and latents of every trial through its hit (training.evaluation.hit_record), "
        "with --lateral-impulse or --constant-force (the force window's start is the hit)",
    )
    parser.add_argument(
        "--actuators",
        choices=ACTUATOR_MODES,
        default="nominal",
        help="joints and motors: the model's (default), the preset's random ranges, or their low / high ends, or "
        "the weakest corner (most damping, friction, armature; lowest gains and strength; delayed); "
        "--joint-damping / --joint-friction then override those two",
    )
    arguments = parser.parse_args(argv)
    check_range(parser, "--num-envs", arguments.num_envs, 1, MAX_WORLDS)
    check_range(parser, "--trials", arguments.trials, 1, MAX_WORLDS)
    check_range(parser, "--duration", arguments.duration, 0.0, MAX_DURATION_S, low_open=True)
    check_range(parser, "--settle", arguments.settle, 0.0, arguments.duration)
    if not arguments.settle < arguments.duration:
        parser.error(f"need --duration > --settle, got {arguments.duration:g} and {arguments.settle:g}")
    check_command(parser, arguments.command)
    check_seed(parser, "--seed", arguments.seed)
    check_range(parser, "--lateral-impulse", arguments.lateral_impulse, 0.0, MAX_IMPULSE_NS)
    check_range(parser, "--joint-damping", arguments.joint_damping, 0.0, MAX_JOINT_DAMPING)
    check_range(parser, "--joint-friction", arguments.joint_friction, 0.0, MAX_JOINT_FRICTION)
    for component in arguments.constant_force or ():
        check_range(parser, "--constant-force", component, -MAX_FORCE_N, MAX_FORCE_N)
    check_range(parser, "--stairs", arguments.stairs, 0.0, STAIRS_MAX_STEP_HEIGHT_M, low_open=True)
    if arguments.stairs is not None and arguments.lateral_impulse is not None:
        parser.error("--stairs is a walk; it does not go with --lateral-impulse")
    if arguments.stair_risers is not None and arguments.stairs is None:
        parser.error("--stair-risers goes with --stairs")
    if (arguments.constant_force is None) != (arguments.force_window is None):
        parser.error("--constant-force and --force-window go together")
    if arguments.force_window is not None:
        t0, t1 = arguments.force_window
        if not 0.0 <= t0 < t1 <= arguments.duration:
            parser.error(f"--force-window needs 0 <= T0 < T1 <= duration, got {t0:g} {t1:g}")
    if arguments.teacher is not None and arguments.lateral_impulse is not None and arguments.record is None:
        parser.error("--teacher with --lateral-impulse goes with --record (the protocol gives no imitation errors)")
    if arguments.record is not None:
        _check_record(parser, arguments)
    return arguments


def _check_record(parser: argparse.ArgumentParser, arguments: argparse.Namespace) -> None:
    record = arguments.record
    if record.suffix != ".npz":
        parser.error(f"--record needs a .npz file name, got {str(record)!r}")
    if not record.parent.is_dir():
        parser.error(f"--record {str(record)!r}: the folder {str(record.parent)!r} does not exist")
    problem = output_file_problem(record)
    if problem is not None:
        parser.error(f"--record: {problem}")
    if arguments.lateral_impulse is None:
        if arguments.constant_force is None:
            parser.error("--record needs a hit: --lateral-impulse NS, or --constant-force with --force-window")
        if arguments.force_window[0] <= 0.0:
            parser.error("--record on a walk needs --force-window T0 > 0 (rows before the force starts)")


def _joint_record(arguments: argparse.Namespace) -> dict:
    record = {} if arguments.actuators == "nominal" else {"actuators": arguments.actuators}
    return record | {
        name: value
        for name, value in (("joint_damping", arguments.joint_damping), ("joint_friction", arguments.joint_friction))
        if value is not None
    }


def main(argv: list[str] | None = None) -> int:
    arguments = _arguments(argv)

    def fail(message: str) -> int:
        print(f"error: {message}", file=sys.stderr)
        return 2

    from paloco_drake.policies import PolicyLoadError, load_policy
    from paloco_drake.policy.teacher import TeacherPolicy
    from paloco_drake.typed_yaml import ConfigError
    from training.env.config import load_env_config
    from training.evaluation.protocols import (
        NonFiniteError,
        env_config_for_policy,
        evaluate,
        evaluate_impacts,
        evaluation_env_config,
        imitation_probe,
        impact_env_config,
        json_line,
        stairs_env_config,
        with_joint_losses,
    )

    try:
        policy = load_policy(arguments.policy)
        base = load_env_config(arguments.preset)
    except (PolicyLoadError, ConfigError) as error:
        return fail(str(error))
    if arguments.blind is not None and not isinstance(policy, TeacherPolicy):
        return fail(f"--blind {arguments.blind} is for a teacher policy; {arguments.policy!r} reads only o_t's history")
    teacher = None
    if arguments.teacher is not None:
        try:
            teacher = load_policy(arguments.teacher)
            imitation_probe(policy, teacher)
        except (PolicyLoadError, ValueError) as error:
            return fail(str(error))
    recorder = None
    if arguments.record is not None:
        from training.evaluation.hit_record import HitRecorder

        try:
            recorder = HitRecorder(policy, teacher, arguments.blind)
        except ValueError as error:
            return fail(str(error))
    record_metadata = {
        "policy": arguments.policy,
        "teacher": arguments.teacher,
        "seed": arguments.seed,
        "blind": arguments.blind,
    }
    if arguments.lateral_impulse is not None:
        env_config = impact_env_config(base, arguments.trials, arguments.command, arguments.seed, arguments.actuators)
        env_config = with_joint_losses(env_config, arguments.joint_damping, arguments.joint_friction)
        try:
            figures = evaluate_impacts(
                policy, env_config, arguments.lateral_impulse, arguments.seed, blind=arguments.blind, recorder=recorder
            )
        except NonFiniteError as error:
            return fail(str(error))
        if recorder is not None:
            recorder.save(
                arguments.record,
                record_metadata
                | {
                    "protocol": "lateral_impulse",
                    "impulse_ns": arguments.lateral_impulse,
                    "force_N": figures["pulse_force"],
                    "pulse_duration_s": figures["pulse_duration_s"],
                },
            )
            figures["record"] = str(arguments.record)
            if teacher is not None:
                figures["teacher"] = arguments.teacher
        figures["policy"] = arguments.policy
        figures["action_clip"] = env_config_for_policy(env_config, policy).action_clip
        figures.update(_joint_record(arguments))
        if arguments.blind is not None:
            figures["blind"] = arguments.blind
        if arguments.json:
            print(json_line(figures))
            return 0
        per_trial = figures.pop("per_trial")
        for name, value in figures.items():
            print(f"{name:<20}  {value:.3f}" if isinstance(value, float) else f"{name:<20}  {value}")
        print("trial  hit_time  success  LO (m)  RT (s)  HO (m)")
        for k, trial in enumerate(per_trial):
            print(
                f"{k:>5}  {trial['hit_time']:>8.2f}  {trial['success']!s:>7}  {trial['lateral_offset']:>6.3f}  "
                f"{trial['recovery_time']:>6.2f}  {trial['height_offset']:>6.3f}"
            )
        return 0
    env_config = evaluation_env_config(
        base,
        arguments.num_envs,
        arguments.duration,
        arguments.command,
        arguments.seed,
        arguments.force_window,
        arguments.actuators,
    )
    env_config = with_joint_losses(env_config, arguments.joint_damping, arguments.joint_friction)
    if arguments.stairs is not None:
        env_config = stairs_env_config(env_config, arguments.stairs, arguments.stair_risers)
    try:
        figures = evaluate(
            policy,
            env_config,
            arguments.settle,
            arguments.constant_force,
            teacher,
            stairs=arguments.stairs is not None,
            blind=arguments.blind,
            recorder=recorder,
        )
    except NonFiniteError as error:
        return fail(str(error))
    if recorder is not None:
        t0, t1 = arguments.force_window
        recorder.save(
            arguments.record,
            record_metadata
            | {
                "protocol": "constant_force",
                "impulse_ns": math.nan,
                "force_N": math.hypot(*arguments.constant_force),
                "pulse_duration_s": t1 - t0,
            },
        )
        figures["record"] = str(arguments.record)
    figures["policy"] = arguments.policy
    figures["action_clip"] = env_config_for_policy(env_config, policy).action_clip
    figures.update(_joint_record(arguments))
    if arguments.blind is not None:
        figures["blind"] = arguments.blind
    if teacher is not None:
        figures["teacher"] = arguments.teacher
    if arguments.constant_force is not None:
        figures["constant_force"] = list(arguments.constant_force)
        figures["force_window"] = list(arguments.force_window)
    if arguments.json:
        print(json_line(figures))
    else:
        width = max(len(name) for name in figures)
        for name, value in figures.items():
            shown = (
                ", ".join(f"{v:.3f}" for v in value)
                if isinstance(value, list)
                else (f"{value:.3f}" if isinstance(value, float) else str(value))
            )
            print(f"{name:<{width}}  {shown}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
