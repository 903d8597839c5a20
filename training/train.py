"""Train a PA-LOCO stage:

``python -m training.train teacher --variant {paloco,sefa,robust} --preset {paper,cpu,smoke}``
``python -m training.train student --variant {paloco,sefa,robust} --teacher TEACHER_RUN_OR_POLICY --preset ...``
    latent distillation: E^H(H_t) and pi^S (warm-started from pi^T) imitate the teacher's latent and action on
    trajectories that the student rolls out (training.algorithms.distillation).
``python -m training.train residual --student STUDENT_RUN_OR_POLICY [--teacher TEACHER_RUN] --preset ...``
    PPO on the residual R(o_t, l_t) over the frozen student, the critic starting from the teacher run's
    (by default the teacher that the student run was distilled from).

Each run lives in a folder (default runs/<stage>/<variant>_<preset>_<time>) holding config.yaml
(the full config the run was made from), TensorBoard event files, train.log (rsl_rl's per-iteration
report), atomic checkpoints checkpoint_<iteration>.pt and, at the end, policy.pt: the deterministic
policy (TeacherPolicy, StudentPolicy or ResidualPolicy) as a torch-only paloco_drake policy file.
``torchrun --nproc-per-node N python -m training.train STAGE ... --run-dir DIR`` trains one stage in N processes
(gloo on the CPU, NCCL with ``--device cuda``; training.stages.distributed). ``--backend warp`` steps the worlds in
MuJoCo Warp (``--device cuda`` for a GPU), ``mujoco`` (the default) in C MuJoCo on the CPU.
``--resume RUN`` continues a run from its newest readable checkpoint with its own config.yaml (optimizer,
learning rate and curricula) to the iteration target saved there (``--iterations N``: N more, the new
target). ``teacher --init-from SOURCE`` starts a new run under this run's
preset, a fine-tune with changed rewards or curricula, recorded as ``init_from`` in its config.yaml. SOURCE is
a teacher checkpoint file or run folder (its newest checkpoint: the same state as a resume), or a teacher
policy, shipped name or file: then only E and pi^T are taken, the action noise starts at
``--init-noise-std`` and the new critic learns alone for ``--critic-warmup`` iterations (actor frozen) before
PPO moves the actor on its advantages.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from paloco_drake.cli import OneLineErrorParser, finite_float
from paloco_drake.variants import TEACHER_VARIANTS


def _arguments(argv: list[str] | None) -> argparse.Namespace:
    parser = OneLineErrorParser(prog="python -m training.train", description="Train a PA-LOCO stage.")
    stages = parser.add_subparsers(dest="stage", required=True, parser_class=OneLineErrorParser)
    teacher = stages.add_parser("teacher", help="PPO teacher with privileged encoders")
    teacher.add_argument("--variant", choices=TEACHER_VARIANTS, default="paloco")
    teacher.add_argument(
        "--init-from",
        default=None,
        help="start this new run (a fine-tune under this run's preset) from a teacher checkpoint file or run "
        "folder, or from a teacher policy (shipped name or file: encoders and pi^T only)",
    )
    teacher.add_argument(
        "--critic-warmup",
        type=int,
        default=None,
        help="with --init-from a policy: iterations that train only the new critic (default 20)",
    )
    teacher.add_argument(
        "--init-noise-std",
        type=finite_float,
        default=None,
        help="with --init-from a policy: initial action noise std (default 0.3; the preset's is for a new actor)",
    )
    student = stages.add_parser("student", help="distil a teacher into the proprioceptive-history student")
    student.add_argument("--variant", choices=TEACHER_VARIANTS, default=None, help="must match the teacher's (checked)")
    student.add_argument(
        "--teacher",
        default=None,
        help="a teacher run folder (newest checkpoint), one of its checkpoint files, a shipped name or a policy file",
    )
    residual = stages.add_parser("residual", help="PPO on the residual over a frozen student")
    residual.add_argument("--student", default=None, help="a student run folder, shipped policy name or policy file")
    residual.add_argument(
        "--teacher",
        default=None,
        help="teacher run folder or checkpoint file whose critic starts the stage (default: the student's teacher)",
    )
    for stage in (teacher, student, residual):
        stage.add_argument("--preset", default="cpu", help="paper, cpu, smoke, or a YAML file")
        stage.add_argument("--resume", type=Path, default=None, help="a run folder to continue")
        stage.add_argument(
            "--iterations",
            type=int,
            default=None,
            help="iterations to run from here (default: the preset's; a resumed run: to its saved target)",
        )
        stage.add_argument("--run-dir", type=Path, default=None, help="folder of a new run")
        stage.add_argument("--seed", type=int, default=None, help="override the env and torch seed")
        stage.add_argument("--no-progress", action="store_true", help="no progress bar (e.g. in logs)")
        stage.add_argument(
            "--backend",
            choices=("mujoco", "warp"),
            default=None,
            help="physics of the env: C MuJoCo on the CPU, or MuJoCo Warp (default: the preset's, mujoco)",
        )
        stage.add_argument(
            "--arrays",
            choices=("auto", "numpy", "torch"),
            default=None,
            help="the env's own arithmetic: numpy on the host, or torch tensors over the simulator's arrays on its "
            "device (default: the preset's physics.arrays, auto: torch on a GPU)",
        )
        stage.add_argument(
            "--device",
            default="cpu",
            help="torch device of the networks, and of MuJoCo Warp with --backend warp: cpu, cuda or cuda:N "
            "(under torchrun, cuda is each process's cuda:LOCAL_RANK)",
        )
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    arguments = _arguments(argv)
    from paloco_drake.policies import PolicyLoadError
    from paloco_drake.typed_yaml import ConfigError
    from training.env.backends import BackendError
    from training.stages import distributed
    from training.stages.checkpoints import CheckpointError
    from training.stages.launch import StageOptions

    try:
        options = StageOptions(
            preset=arguments.preset,
            resume=arguments.resume,
            iterations=arguments.iterations,
            run_dir=arguments.run_dir,
            seed=arguments.seed,
            show_progress=not arguments.no_progress,
            backend=arguments.backend,
            device=arguments.device,
            arrays=arguments.arrays,
        )
        distributed.setup(options.device)
        return _train(arguments, options)
    except (ConfigError, CheckpointError, PolicyLoadError, BackendError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    finally:
        distributed.teardown()


def _train(arguments: argparse.Namespace, options) -> int:
    if arguments.stage == "teacher":
        from training.stages.teacher import train_teacher

        return train_teacher(
            options, arguments.variant, arguments.init_from, arguments.critic_warmup, arguments.init_noise_std
        )
    if arguments.stage == "student":
        from training.stages.student import train_student

        return train_student(options, arguments.teacher, arguments.variant)
    from training.stages.residual import train_residual

    return train_residual(options, arguments.student, arguments.teacher)


if __name__ == "__main__":
    sys.exit(main())
