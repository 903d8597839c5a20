"""Closed-loop Drake trials for the paper's experiments, built from paloco_drake's own pieces.

A trial is a ``paloco_drake.scenarios.Scenario`` run by ``paloco_drake.evaluation`` (the Diagram of
``build_evaluation_diagram``, or the same systems wired into a builder of ours when a latent is logged),
sampled at the policy rate. Its impact figures are those of ``paloco_drake.evaluate.run_trial``, through
``paloco_drake.metrics.impact_trial_metrics``; ``tests/test_paper_trials.py`` holds the two equal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from paloco_drake.evaluate import PULSE_S, SAMPLE_PERIOD, STAND_S, VELOCITY_FROM_S

VELOCITY_JUMP_WINDOW_S = 0.5
"""s after the hit within which the lateral velocity jump (its peak against the pre-hit mean) is taken."""
HEIGHT_AFTER_WINDOW_S = 2.0
"""s after the hit over which the trunk height after the kick is averaged (HO's window)."""


@dataclass
class TrialRecord:
    """What one run recorded: the log, and the latents sampled at the log's times (None if not logged)."""

    log: object
    """paloco_drake.evaluation.SimulationLog."""
    latent: np.ndarray | None = None
    """(T, latent_dim) the policy's latent port: E^H(H_t) for a student, (l^T, l^S[, l^F]) for a teacher."""
    teacher_force_latent: np.ndarray | None = None
    """(T, 3) the PA-LOCO teacher's E^F(F_t) on this run's F_t (a student's run), or None."""


def run_trial(
    scenario,
    policy_module,
    plant_config=None,
    log_latent: bool = False,
    teacher_force_encoder=None,
) -> TrialRecord:
    """Runs `scenario` with `policy_module` in Drake, logging at SAMPLE_PERIOD.

    With `log_latent`, the controller's latent port is logged; with `teacher_force_encoder` (a torch
    Sequential, e.g. the PA-LOCO teacher's ``encoder.force_encoder``), F_t is made from the plant by
    paloco_drake's ForceHistory system and that encoder's output logged beside the policy's own latent.
    """
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import LogVectorOutput

    from paloco_drake import privileged
    from paloco_drake.evaluation import (
        EvaluationDiagram,
        ScenarioRun,
        add_evaluation_systems,
        build_evaluation_diagram,
        needs_sampled_output_ports,
        policy_event_offset,
    )
    from paloco_drake.scene import PlantConfig, add_go1_scene
    from paloco_drake.systems.network import MatrixMlp, NetworkSystem
    from paloco_drake.systems.privileged_observation import ForceHistory

    if not log_latent and teacher_force_encoder is None:
        evaluation = build_evaluation_diagram(scenario, policy_module, plant_config, log_period=SAMPLE_PERIOD)
    else:
        if scenario.pendulum is not None:
            raise ValueError("latents are logged on scenarios without a pendulum")
        builder = DiagramBuilder()
        if plant_config is None:
            # A teacher's latents (the t-SNE's l^T, l^S) come from its S_t: the last step's contact forces.
            plant_config = PlantConfig(sampled_output_ports=needs_sampled_output_ports(policy_module))
        scene = add_go1_scene(builder, plant_config, scenario.terrain)
        systems = add_evaluation_systems(builder, scene, scenario, policy_module, log_period=SAMPLE_PERIOD)
        if log_latent:
            systems.loggers["latent"] = LogVectorOutput(
                systems.controller.get_latent_output_port(), builder, SAMPLE_PERIOD
            )
        if teacher_force_encoder is not None:
            offset = policy_event_offset(scene.plant.time_step())
            history = builder.AddNamedSystem("teacher_force_history", ForceHistory(scene.indexing, offset=offset))
            builder.Connect(systems.disturbance.get_force_W_output_port(), history.get_force_W_input_port())
            builder.Connect(scene.get_go1_state_output_port(), history.get_plant_state_input_port())
            encoder = builder.AddNamedSystem(
                "teacher_force_encoder",
                NetworkSystem(
                    MatrixMlp(teacher_force_encoder),
                    [("force_observation", privileged.FORCE_OBSERVATION_SIZE)],
                    "force_latent",
                ),
            )
            builder.Connect(history.get_force_observation_output_port(), encoder.input_port("force_observation"))
            systems.loggers["teacher_force_latent"] = LogVectorOutput(encoder.output_port(), builder, SAMPLE_PERIOD)
        diagram = builder.Build()
        evaluation = EvaluationDiagram(**vars(systems), diagram=diagram)
    run = ScenarioRun(evaluation, scenario)
    run.advance_to(0.0)
    for event_time, action in run.pendulum_events():
        run.advance_to(event_time)
        action(run)
    run.advance_to(scenario.duration)
    log = run.log()
    if not (np.all(np.isfinite(log.p_WB)) and np.all(np.isfinite(log.quaternion_WB))):
        raise RuntimeError(f"the {scenario.name} trial produced a non-finite robot state")
    record = TrialRecord(log)
    for name in ("latent", "teacher_force_latent"):
        if name in evaluation.loggers:
            setattr(record, name, evaluation.loggers[name].FindLog(run.context).data().T.copy())
    return record


def impact_figures(log, hit_time: float, pulse: float = PULSE_S, walk_start: float = STAND_S) -> dict:
    """The figures of paloco_drake.evaluate.run_trial for a hit at `hit_time` (s) lasting `pulse` (s),
    plus the lateral velocity jump and the trunk height after the hit.

    success, lateral_offset (m), recovery_time (s), height_offset (m) as paloco_drake.metrics defines them;
    mean_forward_velocity (m/s) over the upright samples from VELOCITY_FROM_S after walk_start;
    velocity_jump (m/s): peak v_WB_B y within VELOCITY_JUMP_WINDOW_S of the hit minus its mean over the second
    before; height_after (m): mean trunk height above the ground over HEIGHT_AFTER_WINDOW_S after the hit
    (NaN after a fall in it); for a pendulum run, delivered_impulse and first_strike_impulse (N s, along the push
    direction), the first strike's part on the trunk along it and its vertical part (the rest went into the legs).
    """
    from paloco_drake.evaluate import hit_figures

    fallen = log.fallen
    upright_walking = (log.time >= walk_start + VELOCITY_FROM_S) & ~fallen
    hit_index = int(round(hit_time / SAMPLE_PERIOD))
    trial, push_direction_W = hit_figures(log, hit_time, pulse)
    trial["hit_time"] = float(hit_time)
    trial["mean_forward_velocity"] = float(log.v_WB_B[upright_walking, 0].mean()) if upright_walking.any() else math.nan
    reference = slice(max(hit_index - int(round(1.0 / SAMPLE_PERIOD)), 0), hit_index)
    jump_window = slice(hit_index, hit_index + int(round(VELOCITY_JUMP_WINDOW_S / SAMPLE_PERIOD)) + 1)
    trial["velocity_jump"] = float(log.v_WB_B[jump_window, 1].max() - log.v_WB_B[reference, 1].mean())
    after = slice(hit_index, hit_index + int(round(HEIGHT_AFTER_WINDOW_S / SAMPLE_PERIOD)))
    trial["height_after"] = float(log.trunk_height_above_ground[after].mean()) if not fallen[after].any() else math.nan
    if log.pendulum is not None:
        trial["delivered_impulse"] = float(log.pendulum.delivered_impulse_W[:2] @ push_direction_W)
        trial["first_strike_impulse"] = float(log.pendulum.first_strike_impulse_W[:2] @ push_direction_W)
        trial["first_strike_trunk_impulse"] = float(log.pendulum.first_strike_trunk_impulse_W[:2] @ push_direction_W)
        trial["first_strike_vertical_impulse"] = float(log.pendulum.first_strike_impulse_W[2])
    return trial


__all__ = ["TrialRecord", "impact_figures", "run_trial"]
