"""One line from scratch, teacher -> student (-> residual), in one resumable folder tree:

``python -m training.pipeline --variant {paloco,sefa,robust} --seed S --preset cpu --out DIR``

DIR holds ``line.yaml`` (the line's variant, seed and preset) and a run folder per stage (``DIR/teacher``,
``DIR/student`` and, for PA-LOCO's line, ``DIR/residual``; the paloco line's student is MEFA, its residual over the
student PA-LOCO). Every stage takes the preset's config and budget; only the encoder structure differs between the
variants. The same command continues a stopped line: a finished stage (its policy.pt written at its target) is
skipped, an unfinished one resumes from its newest checkpoint, the next one starts from the stage before it.
Ctrl-C or SIGTERM stops the running stage with a checkpoint (exit status 130).
"""

from __future__ import annotations

import argparse
import shutil
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import yaml

from paloco_drake.cli import SEED_LIMIT, OneLineErrorParser
from paloco_drake.typed_yaml import ConfigError
from paloco_drake.variants import TEACHER_VARIANTS

LINE_FILE = "line.yaml"
STAGES_OF_LINE = {
    "paloco": ("teacher", "student", "residual"),
    "sefa": ("teacher", "student"),
    "robust": ("teacher", "student"),
}
"""The stages each line trains, in order (the residual is PA-LOCO's alone)."""


@dataclass(frozen=True)
class Line:
    """What a pipeline folder trains; written to DIR/line.yaml by the first run, checked by every later one."""

    variant: str
    seed: int
    preset: str

    @property
    def stages(self) -> tuple[str, ...]:
        return STAGES_OF_LINE[self.variant]


def check_line_folder(out: Path, line: Line) -> None:
    """Refuses (one-line ConfigError) an --out that holds another line's or seed's runs, or anything that is not a
    pipeline folder; a folder of this same line is continued."""
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {str(out)!r} is a file, not a folder")
    line_file = out / LINE_FILE
    if line_file.is_file():
        try:
            recorded = yaml.safe_load(line_file.read_text())
        except yaml.YAMLError:
            recorded = None
        if not isinstance(recorded, dict) or set(recorded) != {"variant", "seed", "preset"}:
            raise ConfigError(f"--out {str(out)!r}: {LINE_FILE} is not a pipeline line's (variant, seed, preset)")
        for name in ("variant", "seed", "preset"):
            if recorded[name] != getattr(line, name):
                raise ConfigError(
                    f"--out {str(out)!r} holds the {recorded['variant']} line of seed {recorded['seed']} under preset "
                    f"{recorded['preset']!r}, not --variant {line.variant} --seed {line.seed} --preset {line.preset}; "
                    "give another --out"
                )
        return
    if out.is_dir() and any(out.iterdir()):
        raise ConfigError(f"--out {str(out)!r} is not empty and holds no {LINE_FILE}: not a pipeline folder")


def stage_is_finished(run_dir: Path) -> bool:
    """Whether a stage's run folder has written its policy at its iteration target."""
    from training.stages.run_folder import POLICY_FILE, checkpoint_iteration, newest_checkpoint, open_run

    if not (run_dir / POLICY_FILE).is_file():
        return False
    newest = newest_checkpoint(run_dir)
    return newest is not None and checkpoint_iteration(newest) >= open_run(run_dir).target_iterations


def _stage_options(line: Line, run_dir: Path, resume: bool, show_progress: bool):
    from training.stages.launch import StageOptions

    if resume:
        return StageOptions(preset=line.preset, resume=run_dir, show_progress=show_progress)
    return StageOptions(preset=line.preset, run_dir=run_dir, seed=line.seed, show_progress=show_progress)


def _run_stage(stage: str, line: Line, out: Path, show_progress: bool) -> int:
    from training.stages.run_folder import CONFIG_FILE, checkpoint_files

    run_dir = out / stage
    started = (run_dir / CONFIG_FILE).is_file()
    if started and not checkpoint_files(run_dir):
        # A run stopped before its first checkpoint holds no training state: it starts again.
        shutil.rmtree(run_dir)
        started = False
    options = _stage_options(line, run_dir, resume=started, show_progress=show_progress)
    print(f"pipeline: {line.variant} seed {line.seed}, {stage} ({'continued' if started else 'new'}) in {run_dir}")
    if stage == "teacher":
        from training.stages.teacher import train_teacher

        return train_teacher(options, line.variant, None, None, None)
    if stage == "student":
        from training.stages.student import train_student

        return train_student(options, None if started else str(out / "teacher"), None if started else line.variant)
    from training.stages.residual import train_residual

    return train_residual(options, None if started else str(out / "student"), None)


def run_line(line: Line, out: Path, show_progress: bool = True) -> int:
    """Trains the line's stages that are not finished, in order; 0 when all are, 130 when a signal stopped one."""
    from training.stages.config import load_stage_config

    check_line_folder(out, line)
    for stage in line.stages:
        load_stage_config(stage, line.preset)  # a bad preset is an error before any folder is written
    out.mkdir(parents=True, exist_ok=True)
    if not (out / LINE_FILE).is_file():
        (out / LINE_FILE).write_text(yaml.safe_dump(asdict(line), sort_keys=False))
    for stage in line.stages:
        if stage_is_finished(out / stage):
            print(f"pipeline: {stage} finished in {out / stage}")
            continue
        status = _run_stage(stage, line, out, show_progress)
        if status != 0:
            return status
    print(f"pipeline: the {line.variant} line of seed {line.seed} is complete in {out}")
    return 0


def _arguments(argv: list[str] | None) -> argparse.Namespace:
    parser = OneLineErrorParser(
        prog="python -m training.pipeline", description="Train a line (teacher, student, residual) from scratch."
    )
    parser.add_argument("--variant", choices=TEACHER_VARIANTS, required=True)
    parser.add_argument("--seed", type=int, required=True, help="seeds the env and torch of every stage")
    parser.add_argument("--preset", default="cpu", help="paper, cpu, smoke, or a YAML file")
    parser.add_argument("--out", type=Path, required=True, help="the line's folder (made, or continued)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar (e.g. in logs)")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    arguments = _arguments(argv)
    from paloco_drake.policies import PolicyLoadError
    from training.env.backends import BackendError
    from training.stages.checkpoints import CheckpointError

    try:
        if not 0 <= arguments.seed < SEED_LIMIT:
            raise ConfigError(f"--seed must be in [0, 2^32), got {arguments.seed}")
        line = Line(variant=arguments.variant, seed=arguments.seed, preset=arguments.preset)
        return run_line(line, arguments.out, show_progress=not arguments.no_progress)
    except (ConfigError, CheckpointError, PolicyLoadError, BackendError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
