"""Experiment 2: where the policies separate: a lateral impulse sweep in Drake."""

from __future__ import annotations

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

SR_THRESHOLD = 0.9
"""The sweep reports the first impulse at which a policy's SR drops below this."""


def sweep_cell(run: Run, policy: str, impulse: float, bar) -> list[dict]:
    """paloco_drake.evaluate's lateral_impulse protocol (run_trial) at `impulse` N s."""
    from paloco_drake.evaluate import Protocol, hit_times, run_trial_of_policy

    trials = run.sizes.sweep_trials
    protocol = Protocol("lateral_impulse", impulse=float(impulse))
    spec = {"experiment": "sweep", "policy": policy, "impulse": impulse, "trials": trials, "seed": run.seed}

    def compute():
        times = [float(hit_time) for hit_time in hit_times(protocol, trials, run.seed)]
        return run.map_trials(
            run_trial_of_policy,
            [(policy, protocol, hit_time) for hit_time in times],
            bar,
            lambda k: f"sweep trial {k + 1} of {trials} ({policy}, {impulse:g} N s, hit {times[k]:.3f} s)",
        )

    before = bar.n
    results = run.cached("sweep", spec, compute)
    if bar.n == before:
        bar.update(trials)
    return results


def first_failure(rows: list[dict], policy: str) -> float | None:
    """N s; the smallest impulse at which the policy's SR is below SR_THRESHOLD (None if none is)."""
    for row in sorted((r for r in rows if r["policy"] == policy), key=lambda r: r["impulse"]):
        if row["success_rate"] < SR_THRESHOLD:
            return row["impulse"]
    return None


def sweep(run: Run) -> Section:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    impulses = run.sizes.sweep_impulses
    with run.progress_bar(len(POLICIES) * len(impulses) * run.sizes.sweep_trials, "sweep") as bar:
        cells = {(p, j): sweep_cell(run, p, j, bar) for p in POLICIES for j in impulses}
    rows, summaries = [], {}
    for (policy, impulse), trials in cells.items():
        success = np.array([t["success"] for t in trials], dtype=bool)
        summary = {
            "success_rate": rate_with_interval(success),
            "lateral_offset": bootstrap_mean_interval(nan_if_none([t["lateral_offset"] for t in trials])[success]),
            "recovery_time": bootstrap_mean_interval(nan_if_none([t["recovery_time"] for t in trials])[success]),
        }
        summaries[(policy, impulse)] = summary
        row = {"policy": policy, "impulse": impulse}
        for name, interval in summary.items():
            row[name] = interval["rate" if name == "success_rate" else "mean"]
            row[f"{name}_low"], row[f"{name}_high"], row[f"{name}_n"] = interval["low"], interval["high"], interval["n"]
        rows.append(row)
    write_csv(run.out / "sweep.csv", rows)
    thresholds = [{"policy": p, "first_impulse_sr_below_90": first_failure(rows, p)} for p in POLICIES]
    write_csv(run.out / "sweep_thresholds.csv", thresholds)

    figure, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for policy in POLICIES:
        js = np.array(impulses)
        for axis, name, scale in zip(axes, ("success_rate", "lateral_offset", "recovery_time"), (100.0, 1.0, 1.0)):
            key = "rate" if name == "success_rate" else "mean"
            values = np.array([summaries[(policy, j)][name][key] for j in impulses]) * scale
            low = np.array([summaries[(policy, j)][name]["low"] for j in impulses]) * scale
            high = np.array([summaries[(policy, j)][name]["high"] for j in impulses]) * scale
            axis.errorbar(
                js,
                values,
                yerr=[values - low, high - values],
                marker="o",
                capsize=3,
                color=POLICY_COLOURS[policy],
                label=POLICY_LABELS[policy],
            )
    axes[0].axhline(100 * SR_THRESHOLD, color="k", lw=0.8, ls=":")
    for axis, label in zip(axes, ("success rate (%)", "lateral offset LO (m)", "recovery time RT (s)")):
        axis.set_xlabel("lateral impulse (N s)")
        axis.set_ylabel(label)
        axis.grid(alpha=0.3)
    axes[0].legend()
    figure.suptitle(
        f"Drake lateral impulse sweep, walking at 1 m/s ({run.sizes.sweep_trials} trials a point; "
        "Wilson / bootstrap 95 % intervals)"
    )
    save_figure(figure, run.out / "sweep.png")

    header = ["impulse (N s)", *(POLICY_LABELS[p] for p in POLICIES)]
    table = [[f"{j:g}", *(format_rate(summaries[(p, j)]["success_rate"]) for p in POLICIES)] for j in impulses]
    table_lo = [[f"{j:g}", *(format_mean(summaries[(p, j)]["lateral_offset"]) for p in POLICIES)] for j in impulses]
    table_rt = [[f"{j:g}", *(format_mean(summaries[(p, j)]["recovery_time"]) for p in POLICIES)] for j in impulses]
    threshold_text = ", ".join(
        f"{POLICY_LABELS[t['policy']]} "
        + (
            f"{t['first_impulse_sr_below_90']:g} N s"
            if t["first_impulse_sr_below_90"] is not None
            else f"none up to {max(impulses):g} N s"
        )
        for t in thresholds
    )
    values = {t["policy"]: (t["first_impulse_sr_below_90"] or np.inf) for t in thresholds}
    force_aware_later = all(values[p] >= values["robust"] for p in ("sefa", "mefa", "paloco"))
    residual_later = values["paloco"] >= values["mefa"]
    multi_later = min(values["mefa"], values["paloco"]) >= values["sefa"]
    held = [force_aware_later, multi_later, residual_later]
    word = "reproduced" if all(held) else ("not reproduced" if not any(held) else "partly reproduced")
    body = (
        "`paloco_drake.evaluate`'s lateral_impulse protocol (a 0.1 s pulse along the trunk's +y, hit 3-4 s into the "
        "walk at 1 m/s) at each impulse; SR with Wilson, LO and RT (successful trials) with bootstrap 95 % "
        "intervals.\n\n"
        "![sweep](sweep.png)\n\n**SR**\n\n"
        + markdown_table(header, table)
        + "\n\n**LO (m)**\n\n"
        + markdown_table(header, table_lo)
        + "\n\n**RT (s)**\n\n"
        + markdown_table(header, table_rt)
        + f"\n\nFirst impulse with SR below {SR_THRESHOLD:.0%}: {threshold_text}.\n\n"
        "The paper has no sweep; its claims imply the order Robust < SEFA < MEFA <= PA-LOCO in how hard a hit each "
        f"survives. Force-aware policies fail no earlier than Robust: {force_aware_later}; the multi-encoder students "
        f"no earlier than SEFA: {multi_later}; PA-LOCO no earlier than MEFA: {residual_later}. With "
        f"{run.sizes.sweep_trials} trials a point, one failure is {100 / run.sizes.sweep_trials:.0f} points of SR."
    )
    return Section(
        "sweep",
        "2. Where the policies separate: lateral impulse sweep (Drake)",
        body,
        word,
        ["sweep.png", "sweep.csv", "sweep_thresholds.csv"],
    )
