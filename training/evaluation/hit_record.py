"""What a policy's inputs and latents do through a hit, step by step: ``training.evaluate --record FILE.npz``.

A record covers every trial (world) of a run from RECORD_BEFORE_S before its hit to the end of the protocol: the
impact protocol's 5 s outcome window, or for a walk under ``--constant-force`` the rest of the episode, the "hit"
being the start of the force window. Row k of a trial is policy step k of its window, time_from_hit_s[k] after
the hit (negative before it): the force that acted over that step, and the state, observation and latents at its
end, which is what the policy reads for its next action.

Arrays (K trials, S rows; N, m/s, rad/s; B the trunk frame, W the world frame):

==========================  ==========  ==========================================================================
name                        shape       content
==========================  ==========  ==========================================================================
time_from_hit_s             (S,)        s; the row's step start relative to the hit
hit_time_s                  (K,)        s; each trial's hit time in its episode
force_observation_B         (K, S, 3)   N; F_t's newest entry as the env observes it (the force of the row's step,
                                        trunk frame, with F_t's +-2 N noise, unscaled); a ``--blind force``
                                        teacher was given zeros instead
applied_force_W             (K, S, 3)   N; the force the env applied to the trunk over the row's step
v_WB_B                      (K, S, 3)   m/s; trunk velocity, trunk frame
yaw_rate                    (K, S)      rad/s; the trunk's angular velocity about its z
fallen                      (K, S)      the trial has fallen (its world was reset: rows from here are not the trial)
teacher_latent_GROUP        (K, S, n)   a teacher policy's own latents, one per encoder (GROUP: force, terrain,
                                        state; single for SEFA's one encoder), on the inputs it was given
                                        (``--blind`` included); with a student and ``--teacher``, that teacher's
                                        latents on the same states
student_latent_GROUP        (K, S, n)   a student's (or residual's) estimate of l_t, split by the teacher's
                                        encoder slices (GROUP ``all``, the whole latent, without ``--teacher``)
residual_correction         (K, S)      a residual policy only: |(RESIDUAL_ACTION_SCALE / ACTION_SCALE) R(o_t, l_t)|,
                                        the Euclidean norm over the joints of the residual's part of the action
==========================  ==========  ==========================================================================

Metadata (0-d or 1-d arrays in the same file): ``policy``, ``teacher`` (empty without), ``protocol``
(lateral_impulse or constant_force), ``impulse_ns`` (NaN for a walk), ``force_N`` (the pulse's or the constant
force's magnitude), ``pulse_duration_s`` (the force window's length for a walk), ``seed``, ``dt``, ``blind``
(empty without), ``latent_groups`` and ``latent_sources`` (which GROUPs and which of teacher / student are
present). Strings are stored as numpy unicode arrays, so a record loads with ``allow_pickle=False``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

RECORD_BEFORE_S = 0.5
"""s of each trial recorded before its hit (the pre-hit values the analysis measures changes from)."""
STUDENT_GROUP_WITHOUT_TEACHER = "all"
"""The one group of a student's latent when no teacher gives its encoder slices."""
METADATA_KEYS = (
    "policy",
    "teacher",
    "protocol",
    "impulse_ns",
    "force_N",
    "pulse_duration_s",
    "seed",
    "dt",
    "blind",
    "latent_groups",
    "latent_sources",
)
SIGNAL_KEYS = ("force_observation_B", "applied_force_W", "v_WB_B", "yaw_rate", "fallen")


def latent_reader(
    policy, teacher=None, blind: str | None = None
) -> tuple[list[str], list[str], Callable[[dict], dict]]:
    """(latent group names, latent sources, obs -> {array name: (N, ...) numpy array}) for the record's latents.

    policy: a teacher, student or residual policy module; teacher: with a student or residual, a teacher whose
    encoder slices split the student's estimate and whose own latents are read beside it; blind: a teacher policy's
    blinded channel (training.evaluation.protocols.teacher_inputs), so that its latents are of the inputs it is given.
    """
    import torch

    from paloco_drake.policy.student import ResidualPolicy, StudentPolicy
    from paloco_drake.policy.teacher import TeacherPolicy
    from training.evaluation.protocols import imitation_probe, teacher_inputs

    if isinstance(policy, TeacherPolicy):
        if teacher is not None:
            raise ValueError("--teacher goes with a student or residual --policy, not a teacher")
        groups, sources = list(policy.encoder.latent_slices), ["teacher"]

        def read(obs) -> dict:
            _, force, terrain, state = teacher_inputs(obs, blind)
            latents = policy.encoder_latents(force, terrain, state)
            return {f"teacher_latent_{group}": latent.numpy() for group, latent in latents.items()}
    else:
        if not isinstance(policy, (StudentPolicy, ResidualPolicy)):
            raise ValueError(f"a record needs a teacher, student or residual policy, not a {type(policy).__name__}")
        if blind is not None:
            raise ValueError("--blind is for a teacher policy: a student or residual reads only o_t's history")
        if teacher is not None:
            imitation_probe(policy, teacher)  # the same pairing checks as the imitation errors
        residual = policy if isinstance(policy, ResidualPolicy) else None
        student = policy.student if residual is not None else policy
        slices = (
            dict(teacher.encoder.latent_slices)
            if teacher is not None
            else {STUDENT_GROUP_WITHOUT_TEACHER: slice(0, student.latent_dim)}
        )
        groups, sources = list(slices), ["student", "teacher"] if teacher is not None else ["student"]

        def read(obs) -> dict:
            history = obs["history"]
            estimate = student.latent(history)
            arrays = {f"student_latent_{group}": estimate[:, part].numpy() for group, part in slices.items()}
            if teacher is not None:
                latents = teacher.encoder_latents(obs["force"], obs["terrain"], obs["state"])
                arrays |= {f"teacher_latent_{group}": latent.numpy() for group, latent in latents.items()}
            if residual is not None:
                correction = residual.residual_weight * residual.residual_action(history, estimate)
                arrays["residual_correction"] = torch.linalg.vector_norm(correction, dim=-1).numpy()
            return arrays

    def run(obs) -> dict:
        with torch.inference_mode():
            return read(obs)

    return groups, sources, run


class HitRecorder:
    """Collects a record (module docstring) during an evaluation loop.

    The protocol calls ``start`` once it knows each world's hit step, then ``record`` after every env step with the
    observation the step returned.
    """

    def __init__(self, policy, teacher=None, blind: str | None = None):
        self.groups, self.sources, self._read_latents = latent_reader(policy, teacher, blind)
        self._arrays: dict[str, np.ndarray] | None = None

    def start(self, hit_step: np.ndarray, dt: float, steps_after: int) -> None:
        """hit_step: (K,) each world's hit as a policy step index; rows run from before the hit (RECORD_BEFORE_S, or
        as much as the episode has) to steps_after steps after it."""
        self.hit_step = np.asarray(hit_step, dtype=int)
        self.dt = float(dt)
        self.steps_before = min(int(round(RECORD_BEFORE_S / dt)), int(self.hit_step.min()))
        self.rows = self.steps_before + int(steps_after)
        self._arrays = None

    def record(self, step: int, obs, env, fallen: np.ndarray) -> None:
        """The rows of policy step `step` (obs: what env.step returned for it; fallen: (K,) after it)."""
        row = step - self.hit_step + self.steps_before
        inside = (row >= 0) & (row < self.rows)
        if not inside.any():
            return
        from paloco_drake.arrays import host_array
        from paloco_drake.privileged import FORCE_SCALE

        quantities = env.robot_quantities()
        values = {
            "force_observation_B": obs["force"][:, -3:].numpy() / FORCE_SCALE,
            "applied_force_W": host_array(env.applied_force_W),
            "v_WB_B": host_array(quantities.v_WB_B),
            "yaw_rate": host_array(quantities.w_WB_B[:, 2]),
            "fallen": fallen,
            **self._read_latents(obs),
        }
        if self._arrays is None:
            K = self.hit_step.shape[0]
            self._arrays = {
                name: np.zeros((K, self.rows, *np.shape(value)[1:]), dtype=bool if name == "fallen" else np.float32)
                for name, value in values.items()
            }
        worlds = np.flatnonzero(inside)
        for name, value in values.items():
            self._arrays[name][worlds, row[worlds]] = np.asarray(value)[worlds]

    def arrays(self) -> dict[str, np.ndarray]:
        if self._arrays is None:
            raise RuntimeError("nothing was recorded: the run ended before any trial's window")
        return {
            "time_from_hit_s": (np.arange(self.rows) - self.steps_before) * self.dt,
            "hit_time_s": self.hit_step * self.dt,
            **self._arrays,
        }

    def save(self, path: Path, metadata: dict) -> None:
        save_hit_record(
            path,
            self.arrays(),
            {**metadata, "dt": self.dt, "latent_groups": self.groups, "latent_sources": self.sources},
        )


def save_hit_record(path: Path, arrays: dict[str, np.ndarray], metadata: dict) -> None:
    """Writes a record (module docstring) to path (.npz, compressed); strings as unicode arrays, so that it loads
    without pickle."""
    missing = [key for key in METADATA_KEYS if key not in metadata]
    if missing:
        raise ValueError(f"a hit record needs the metadata {', '.join(missing)}")
    stored = {key: np.asarray("" if value is None else value) for key, value in metadata.items()}
    np.savez_compressed(path, **arrays, **stored)


class HitRecordError(ValueError):
    """A file that is not a readable hit record."""


def load_hit_record(path: Path) -> dict:
    """A record as a dict of arrays, strings as str and 0-d numbers as float; HitRecordError if path is not one."""
    path = Path(path)
    if not path.is_file():
        raise HitRecordError(f"no hit record at {str(path)!r}")
    try:
        with np.load(path, allow_pickle=False) as data:
            record = {name: data[name] for name in data.files}
    except (OSError, ValueError) as error:
        raise HitRecordError(f"{str(path)!r} is not a readable .npz file ({error})") from None
    missing = [key for key in (*METADATA_KEYS, *SIGNAL_KEYS, "time_from_hit_s") if key not in record]
    if missing:
        raise HitRecordError(f"{str(path)!r} is not a hit record: it lacks {', '.join(missing)}")
    for key in METADATA_KEYS:
        value = record[key]
        if value.ndim == 0:
            kind = value.dtype.kind
            record[key] = str(value) if kind == "U" else (int(value) if kind in "iu" else float(value))
        else:
            record[key] = [str(item) for item in value] if value.dtype.kind == "U" else value
    return record
