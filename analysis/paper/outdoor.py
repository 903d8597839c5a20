"""Experiment 6: outdoor-like scenarios in Drake (grass, stairs, slopes), each with a lateral kick."""

from __future__ import annotations

import math

import numpy as np

from analysis.paper.common import (
    POLICIES,
    POLICY_COLOURS,
    POLICY_LABELS,
    Run,
    Section,
    markdown_table,
    nan_if_none,
    save_figure,
    write_csv,
)
from analysis.paper.stats import bootstrap_mean_interval, format_mean, format_rate, rate_with_interval

COMMAND_VX = 0.75
"""m/s; within the paper's joystick range of 0-1 m/s."""
KICK_IMPULSE = 16.6
"""N s; lateral (the trunk's heading +y), 0.1 s, hit 3-4 s into the walk."""
GRASS_FRICTION = 0.4
GRASS_STIFFNESS = 2.5e4
"""N/m; point-contact stiffness of the robot and the ground on grass (default 2e5: about 8x softer)."""
GRASS_RELAXATION_TIME = 0.05
"""s; SAP dissipation time scale on grass (default 0.02 s: a more damped ground)."""
STAIR_HEIGHTS = (0.03, 0.05, 0.08)
"""m; 10 steps each."""
STAIR_COUNT = 10
STAIR_TREAD = 0.30
"""m."""
STAIR_START_X = 1.5
"""m; the robot reaches the first step about 2 s into the walk and is kicked on the stairs."""
SLOPE_DEGREES = 20.0


def outdoor_scenarios() -> dict[str, tuple]:
    """name -> (SceneTerrain, PlantConfig or None)."""
    from paloco_drake.scene import ContactParameters, PlantConfig, SceneTerrain, TerrainBox, stairs

    scenarios = {
        "grass": (
            SceneTerrain(ground_friction=GRASS_FRICTION),
            PlantConfig(
                contact=ContactParameters(
                    point_contact_stiffness=GRASS_STIFFNESS, relaxation_time=GRASS_RELAXATION_TIME
                )
            ),
        )
    }
    for height in STAIR_HEIGHTS:
        steps = stairs(height, STAIR_TREAD, STAIR_COUNT, start_x=STAIR_START_X, width=4.0)
        top = STAIR_COUNT * height
        platform_start = STAIR_START_X + STAIR_COUNT * STAIR_TREAD
        platform = TerrainBox("platform", (30.0, 4.0, top), (platform_start + 15.0, 0.0, top / 2.0))
        scenarios[f"stairs_{round(100 * height)}cm"] = (SceneTerrain(boxes=(*steps, platform)), None)
    pitch = math.radians(SLOPE_DEGREES)
    scenarios["slope_up_20deg"] = (SceneTerrain(ground_pitch=pitch), None)
    scenarios["slope_down_20deg"] = (SceneTerrain(ground_pitch=-pitch), None)
    return scenarios


def outdoor_trial(name: str, policy: str, hit_time: float) -> dict:
    """One trial of outdoor scenario `name`: walk, a lateral kick at `hit_time` s (what a worker process runs)."""
    from analysis.paper.trials import impact_figures, run_trial
    from paloco_drake.evaluate import OUTCOME_S, PULSE_S, cached_policy
    from paloco_drake.scenarios import ForceWindow, Scenario

    terrain, plant_config = outdoor_scenarios()[name]
    scenario = Scenario(
        name,
        f"{name}: walk at {COMMAND_VX} m/s, a {KICK_IMPULSE} N s lateral kick",
        hit_time + OUTCOME_S + 0.1,
        command_schedule=((0.0, 0.0, 0.0, 0.0), (1.0, COMMAND_VX, 0.0, 0.0)),
        force_windows=(ForceWindow.from_impulse(hit_time, PULSE_S, (0.0, KICK_IMPULSE, 0.0), "heading"),),
        terrain=terrain,
    )
    record = run_trial(scenario, cached_policy(policy), plant_config=plant_config)
    figures = impact_figures(record.log, hit_time)
    figures["fell_before_hit"] = bool(record.log.fallen[int(round(hit_time / 0.02))])
    return figures


def outdoor_cell(run: Run, name: str, policy: str, bar) -> list[dict]:
    from paloco_drake.evaluate import Protocol, hit_times

    trials = run.sizes.outdoor_trials
    spec = {"experiment": "outdoor", "scenario": name, "policy": policy, "trials": trials, "seed": run.seed}

    def compute():
        protocol = Protocol("lateral_impulse", impulse=KICK_IMPULSE)
        times = [float(hit_time) for hit_time in hit_times(protocol, trials, run.seed)]
        return run.map_trials(
            outdoor_trial,
            [(name, policy, hit_time) for hit_time in times],
            bar,
            lambda k: f"outdoor trial {k + 1} of {trials} ({name}, {policy}, hit {times[k]:.3f} s)",
        )

    before = bar.n
    results = run.cached("outdoor", spec, compute)
    if bar.n == before:
        bar.update(trials)
    return results


def outdoor(run: Run) -> Section:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(outdoor_scenarios())
    with run.progress_bar(len(names) * len(POLICIES) * run.sizes.outdoor_trials, "outdoor") as bar:
        cells = {(n, p): outdoor_cell(run, n, p, bar) for n in names for p in POLICIES}
    summaries, rows = {}, []
    for (name, policy), trials in cells.items():
        success = np.array([t["success"] for t in trials], dtype=bool)
        summary = {
            "success_rate": rate_with_interval(success),
            "mean_forward_velocity": bootstrap_mean_interval(nan_if_none([t["mean_forward_velocity"] for t in trials])),
            "height_after": bootstrap_mean_interval(nan_if_none([t["height_after"] for t in trials])[success]),
            "recovery_time": bootstrap_mean_interval(nan_if_none([t["recovery_time"] for t in trials])[success]),
            "lateral_offset": bootstrap_mean_interval(nan_if_none([t["lateral_offset"] for t in trials])[success]),
        }
        summaries[(name, policy)] = summary
        row = {"scenario": name, "policy": policy, "fell_before_kick": sum(t["fell_before_hit"] for t in trials)}
        for key, interval in summary.items():
            row[key] = interval["rate" if key == "success_rate" else "mean"]
            row[f"{key}_low"], row[f"{key}_high"], row[f"{key}_n"] = interval["low"], interval["high"], interval["n"]
        rows.append(row)
    write_csv(run.out / "outdoor.csv", rows)

    figure, axes = plt.subplots(1, 3, figsize=(16, 4.5))
    width = 0.2
    x = np.arange(len(names))
    for k, policy in enumerate(POLICIES):
        for axis, key, scale in zip(axes, ("success_rate", "mean_forward_velocity", "recovery_time"), (100, 1, 1)):
            value_key = "rate" if key == "success_rate" else "mean"
            values = np.array([summaries[(n, policy)][key][value_key] for n in names], dtype=float) * scale
            low = np.array([summaries[(n, policy)][key]["low"] for n in names], dtype=float) * scale
            high = np.array([summaries[(n, policy)][key]["high"] for n in names], dtype=float) * scale
            error = np.nan_to_num(np.array([values - low, high - values]))
            axis.bar(
                x + (k - 1.5) * width,
                np.nan_to_num(values),
                width,
                yerr=error,
                capsize=2,
                color=POLICY_COLOURS[policy],
                label=POLICY_LABELS[policy],
            )
    for axis, label in zip(axes, ("survival (%)", "mean forward velocity (m/s)", "recovery time RT (s)")):
        axis.set_xticks(x, names, rotation=30, ha="right")
        axis.set_ylabel(label)
        axis.set_xlabel("scenario")
        axis.grid(alpha=0.3, axis="y")
    axes[0].legend(fontsize=8)
    figure.suptitle(
        f"Outdoor-like scenarios in Drake, {COMMAND_VX} m/s, {KICK_IMPULSE} N s lateral kick "
        f"({run.sizes.outdoor_trials} trials a cell; 95 % intervals)"
    )
    save_figure(figure, run.out / "outdoor.png")

    header = ["scenario", "figure", *(POLICY_LABELS[p] for p in POLICIES)]
    table = []
    for name in names:
        table.append([name, "survival", *(format_rate(summaries[(name, p)]["success_rate"]) for p in POLICIES)])
        table.append(["", "v_x (m/s)", *(format_mean(summaries[(name, p)]["mean_forward_velocity"]) for p in POLICIES)])
        table.append(
            ["", "height after kick (m)", *(format_mean(summaries[(name, p)]["height_after"], 3) for p in POLICIES)]
        )
        table.append(["", "RT (s)", *(format_mean(summaries[(name, p)]["recovery_time"]) for p in POLICIES)])
    paloco_survival = [summaries[(n, "paloco")]["success_rate"]["rate"] for n in names]
    survives_all = all(rate >= 0.9 for rate in paloco_survival)
    survives_some = any(rate >= 0.9 for rate in paloco_survival)
    sefa_worse = np.mean([summaries[(n, "sefa")]["success_rate"]["rate"] for n in names]) < np.mean(paloco_survival)
    word = "reproduced" if survives_all and sefa_worse else "partly reproduced" if survives_some else "not reproduced"
    before = [
        f"{r['scenario']} / {POLICY_LABELS[r['policy']]}: {r['fell_before_kick']}"
        for r in rows
        if r["fell_before_kick"]
    ]
    body = (
        f"Each scenario walked at {COMMAND_VX} m/s with a {KICK_IMPULSE} N s lateral kick (0.1 s, heading +y) 3-4 s "
        f"into the walk. Grass: friction {GRASS_FRICTION}, contact stiffness {GRASS_STIFFNESS:g} N/m and relaxation "
        f"time {GRASS_RELAXATION_TIME} s on the robot and the ground (default 2e5 N/m, 0.02 s); stairs: "
        f"{STAIR_COUNT} steps of {', '.join(f'{100 * h:g}' for h in STAIR_HEIGHTS)} cm, {100 * STAIR_TREAD:g} cm "
        f"tread, from x = {STAIR_START_X} m (the kick lands on the stairs), then a platform; slopes: "
        f"{SLOPE_DEGREES:g} degrees up and down from the start. Survival: no fall within 5 s of the kick (falls "
        "judged against the local ground); v_x over the upright walk; trunk height above the ground over 2 s after "
        "the kick; RT as in Table V.\n\n![outdoor](outdoor.png)\n\n"
        + markdown_table(header, table)
        + "\n\nFalls before the kick (counted as failures): "
        + (", ".join(before) if before else "none")
        + ".\n\n"
        "The paper (real robot, grass / stairs / 20 degree slope, qualitative): PA-LOCO recovers from a lateral kick "
        "on every terrain, with a lower trunk after the kick uphill; the SEFA controller struggled to keep stable "
        f"locomotion. Checked: PA-LOCO survives >= 90 % in every scenario: {survives_all}; SEFA survives less on "
        f"average than PA-LOCO: {sefa_worse}."
    )
    return Section("outdoor", "6. Outdoor-like scenarios (Drake)", body, word, ["outdoor.png", "outdoor.csv"])
