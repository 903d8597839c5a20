"""Experiment 1: Table V, the pendulum impacts, in Drake (and the MuJoCo impulse protocol beside it)."""

from __future__ import annotations

import math

import numpy as np

from analysis.paper.common import POLICIES, POLICY_LABELS, Run, Section, markdown_table, nan_if_none, write_csv
from analysis.paper.stats import bootstrap_mean_interval, format_mean, format_rate, rate_with_interval

MASSES = (2.2, 4.6)
"""kg; the paper's two pendulum bobs."""
MUJOCO_IMPULSES = (16.6, 25.5)
"""N s; the impulses of the MuJoCo protocol (training.evaluate) that stand for the two bobs."""
MUJOCO_PRESET = "cpu"
"""The env preset whose randomization and noise the MuJoCo protocol uses (as the shipped evaluations)."""

PAPER_TABLE5 = {
    2.2: {
        "success_rate": {"robust": 0.90, "sefa": 0.0, "mefa": 1.00, "paloco": 1.00},
        "lateral_offset": {"robust": 0.33, "sefa": None, "mefa": 0.17, "paloco": 0.16},
        "recovery_time": {"robust": 1.06, "sefa": None, "mefa": 0.50, "paloco": 0.45},
        "height_offset": {"robust": 0.00, "sefa": None, "mefa": -0.01, "paloco": -0.02},
    },
    4.6: {
        "success_rate": {"robust": 0.43, "sefa": 0.0, "mefa": 0.80, "paloco": 0.90},
        "lateral_offset": {"robust": 1.46, "sefa": None, "mefa": 0.64, "paloco": 0.59},
        "recovery_time": {"robust": 1.98, "sefa": None, "mefa": 0.89, "paloco": 0.75},
        "height_offset": {"robust": 0.00, "sefa": None, "mefa": -0.06, "paloco": -0.05},
    },
}
"""The paper's Table V (real Go1, pendulum impacts): SR, LO (m), RT (s), HO (m) per bob mass (kg)."""


def pendulum_trial(policy: str, mass: float, hit_time: float) -> dict:
    """One Drake trial of `policy` hit by the `mass` kg pendulum at `hit_time` s (what a worker process runs)."""
    from analysis.paper.trials import impact_figures, run_trial
    from paloco_drake.evaluate import Protocol, cached_policy, trial_scenario

    record = run_trial(trial_scenario(Protocol("pendulum", pendulum_mass=mass), hit_time), cached_policy(policy))
    return impact_figures(record.log, hit_time)


def drake_cell(run: Run, policy: str, mass: float, bar) -> list[dict]:
    """Per-trial figures of `policy` hit by the `mass` kg pendulum, run.sizes.table5_trials trials."""
    from paloco_drake.evaluate import Protocol, hit_times

    protocol = Protocol("pendulum", pendulum_mass=mass)
    trials = run.sizes.table5_trials
    spec = {"experiment": "table5", "policy": policy, "mass": mass, "trials": trials, "seed": run.seed}

    def compute():
        times = [float(hit_time) for hit_time in hit_times(protocol, trials, run.seed)]
        return run.map_trials(
            pendulum_trial,
            [(policy, mass, hit_time) for hit_time in times],
            bar,
            lambda k: f"table5 trial {k + 1} of {trials} ({policy}, {mass:g} kg bob, hit {times[k]:.3f} s)",
        )

    before = bar.n
    results = run.cached("table5_drake", spec, compute)
    if bar.n == before:
        bar.update(trials)
    return results


def mujoco_cell(run: Run, policy: str, impulse: float, bar) -> list[dict]:
    """Per-trial figures of training.evaluate's impact protocol (MuJoCo, one world a trial)."""
    trials = run.sizes.mujoco_trials
    spec = {"experiment": "table5_mujoco", "policy": policy, "impulse": impulse, "trials": trials, "seed": run.seed}

    def compute():
        from paloco_drake.policies import load_policy
        from training.env.config import load_env_config
        from training.evaluation.protocols import evaluate_impacts, impact_env_config

        config = impact_env_config(load_env_config(MUJOCO_PRESET), trials, (1.0, 0.0, 0.0), run.seed)
        return evaluate_impacts(load_policy(policy), config, impulse, run.seed, show_progress=False)["per_trial"]

    results = run.cached("table5_mujoco", spec, compute)
    bar.update(1)
    return results


def summarize(trials: list[dict]) -> dict:
    """SR (Wilson), LO, RT, HO (bootstrap, over the successful trials as paloco_drake.metrics.impact_summary),
    delivered impulse and lateral velocity jump (bootstrap, all trials) of one cell."""
    success = np.array([trial["success"] for trial in trials], dtype=bool)
    summary = {"success_rate": rate_with_interval(success)}
    for name in ("lateral_offset", "recovery_time", "height_offset"):
        values = nan_if_none([trial.get(name) for trial in trials])
        summary[name] = bootstrap_mean_interval(values[success])
    for name in ("delivered_impulse", "velocity_jump"):
        values = nan_if_none([trial.get(name) for trial in trials])
        summary[name] = bootstrap_mean_interval(values)
    if trials and "first_strike_trunk_impulse" in trials[0]:  # a pendulum cell: where the bob struck first
        on_trunk = [trial["first_strike_trunk_impulse"] >= 0.5 * trial["first_strike_impulse"] for trial in trials]
        summary["first_strike_on_trunk"] = rate_with_interval(np.array(on_trunk, dtype=bool))
    return summary


def flat_row(simulator: str, policy: str, hit: str, summary: dict) -> dict:
    row = {"simulator": simulator, "policy": policy, "hit": hit}
    for name, interval in summary.items():
        value_key = "rate" if "rate" in interval else "mean"  # a Wilson interval, or a bootstrapped mean
        row[name] = interval[value_key]
        row[f"{name}_low"], row[f"{name}_high"], row[f"{name}_n"] = interval["low"], interval["high"], interval["n"]
    return row


def paper_value(mass: float, name: str, policy: str) -> str:
    value = PAPER_TABLE5[mass][name][policy]
    if value is None:
        return "-"
    return f"{100 * value:.0f} %" if name == "success_rate" else f"{value:.2f}"


def verdict(drake: dict) -> tuple[str, list[str]]:
    """The paper's Table V claims checked on the Drake cells: (verdict, one line per claim)."""
    claims = []

    def sr(policy, mass):
        return drake[(policy, mass)]["success_rate"]

    def mean(policy, mass, name):
        return drake[(policy, mass)][name]

    for mass in MASSES:
        for policy in ("mefa", "paloco"):
            a, b = sr(policy, mass), sr("robust", mass)
            holds = a["rate"] >= b["rate"]
            significant = a["low"] > b["high"]
            claims.append(
                (
                    holds,
                    f"{mass} kg: SR {POLICY_LABELS[policy]} >= Robust: {a['rate']:.0%} vs {b['rate']:.0%} "
                    f"({'holds' if holds else 'does not hold'}{', intervals apart' if significant else ''})",
                )
            )
        sefa = sr("sefa", mass)
        claims.append(
            (
                sefa["high"] < 0.5,
                f"{mass} kg: SEFA fails (paper: SR 0 %, unstable): SR {sefa['rate']:.0%} "
                f"({'holds' if sefa['high'] < 0.5 else 'does not hold'})",
            )
        )
        for name, label in (("lateral_offset", "LO"), ("recovery_time", "RT")):
            a, b = mean("paloco", mass, name), mean("mefa", mass, name)
            holds = a["n"] > 0 and b["n"] > 0 and a["mean"] < b["mean"]
            significant = holds and a["high"] < b["low"]
            claims.append(
                (
                    holds,
                    f"{mass} kg: {label} PA-LOCO < MEFA: {a['mean']:.2f} vs {b['mean']:.2f} "
                    f"({'holds' if holds else 'does not hold'}{', intervals apart' if significant else ''})",
                )
            )
            c = mean("robust", mass, name)
            holds = a["n"] > 0 and c["n"] > 0 and a["mean"] < c["mean"]
            claims.append(
                (
                    holds,
                    f"{mass} kg: {label} PA-LOCO < Robust: {a['mean']:.2f} vs {c['mean']:.2f} "
                    f"({'holds' if holds else 'does not hold'})",
                )
            )
    held = sum(holds for holds, _ in claims)
    if held == len(claims):
        word = "reproduced"
    elif held == 0:
        word = "not reproduced"
    else:
        word = "partly reproduced"
    return f"{word} ({held} of {len(claims)} of the paper's orderings hold in Drake)", [line for _, line in claims]


def table5(run: Run) -> Section:
    drake_cells = [(policy, mass) for policy in POLICIES for mass in MASSES]
    mujoco_cells = [(policy, impulse) for policy in POLICIES for impulse in MUJOCO_IMPULSES]
    with run.progress_bar(len(drake_cells) * run.sizes.table5_trials + len(mujoco_cells), "table5") as bar:
        drake_trials = {cell: drake_cell(run, *cell, bar) for cell in drake_cells}
        mujoco_trials = {cell: mujoco_cell(run, *cell, bar) for cell in mujoco_cells}
    drake = {cell: summarize(trials) for cell, trials in drake_trials.items()}
    mujoco = {cell: summarize(trials) for cell, trials in mujoco_trials.items()}

    rows = [flat_row("drake", policy, f"pendulum {mass} kg", drake[(policy, mass)]) for policy, mass in drake_cells]
    rows += [
        flat_row("mujoco", policy, f"impulse {impulse} N s", mujoco[(policy, impulse)])
        for policy, impulse in mujoco_cells
    ]
    for row in rows:
        simulator, policy, hit = row["simulator"], row["policy"], row["hit"]
        if simulator == "drake":
            mass = float(hit.split()[1])
            for name in ("success_rate", "lateral_offset", "recovery_time", "height_offset"):
                value = PAPER_TABLE5[mass][name][policy]
                row[f"paper_{name}"] = math.nan if value is None else value
    run.out.mkdir(parents=True, exist_ok=True)
    write_csv(run.out / "table5.csv", rows)
    trial_rows = []
    for (policy, mass), trials in drake_trials.items():
        trial_rows += [{"simulator": "drake", "policy": policy, "hit": f"pendulum {mass} kg", **t} for t in trials]
    for (policy, impulse), trials in mujoco_trials.items():
        trial_rows += [{"simulator": "mujoco", "policy": policy, "hit": f"impulse {impulse} N s", **t} for t in trials]
    write_csv(run.out / "table5_trials.csv", trial_rows)

    figure_names = (
        ("success_rate", "SR", format_rate),
        ("lateral_offset", "LO (m)", format_mean),
        ("recovery_time", "RT (s)", format_mean),
        ("height_offset", "HO (m)", lambda interval: format_mean(interval, 3)),
    )
    blocks = []
    for mass in MASSES:
        header = ["figure", *(POLICY_LABELS[p] for p in POLICIES), *(f"paper {POLICY_LABELS[p]}" for p in POLICIES)]
        table_rows = []
        for name, label, formatter in figure_names:
            table_rows.append(
                [
                    label,
                    *(formatter(drake[(p, mass)][name]) for p in POLICIES),
                    *(paper_value(mass, name, p) for p in POLICIES),
                ]
            )
        for name, label in (
            ("delivered_impulse", "delivered impulse (N s)"),
            ("velocity_jump", "lateral velocity jump (m/s)"),
        ):
            table_rows.append(
                [label, *(format_mean(drake[(p, mass)][name]) for p in POLICIES), *("-" for _ in POLICIES)]
            )
        # A robot that stands low can have a thigh in the bob's path (paloco_drake.pendulum): the strike differs.
        table_rows.append(
            [
                "first strike on the trunk (not a thigh)",
                *(format_rate(drake[(p, mass)]["first_strike_on_trunk"]) for p in POLICIES),
                *("-" for _ in POLICIES),
            ]
        )
        blocks.append(
            f"**Drake, pendulum {mass} kg** (measured [95 % interval]; the paper's real-Go1 numbers at right)\n\n"
            + markdown_table(header, table_rows)
        )
    for impulse in MUJOCO_IMPULSES:
        header = ["figure", *(POLICY_LABELS[p] for p in POLICIES)]
        table_rows = [
            [label, *(formatter(mujoco[(p, impulse)][name]) for p in POLICIES)]
            for name, label, formatter in figure_names
        ]
        blocks.append(
            f"**MuJoCo impulse protocol, {impulse} N s** (`training.evaluate`, `{MUJOCO_PRESET}` preset "
            "randomization and noise)\n\n" + markdown_table(header, table_rows)
        )
    word, claims = verdict(drake)
    markdown = "\n\n".join(blocks)
    (run.out / "table5.md").write_text(markdown + "\n")
    body = (
        "Robust, SEFA, MEFA and PA-LOCO walk at 1 m/s in Drake and are struck on the trunk's right by the physical "
        "pendulum of `paloco_drake.pendulum` (`paloco_drake.evaluate --protocol pendulum`), the hit time uniform in "
        "3-4 s of walking (every gait phase). SR: no fall within 5 s of the hit (Wilson 95 % interval); LO, RT, HO "
        "as `paloco_drake.metrics` defines them, means over the successful trials (RT over those that recovered) "
        "with bootstrap 95 % intervals; the delivered impulse is measured from the bob's contact forces, the lateral "
        "velocity jump is the peak trunk v_y within 0.5 s of the hit against its mean in the second before. "
        "Beside it the MuJoCo impulse protocol (a 0.1 s lateral pulse; MuJoCo because that is the protocol the "
        "policies were trained and selected with, and the issue asks for it beside the Drake table).\n\n"
        + markdown
        + "\n\nThe paper's claims, checked on the Drake cells:\n\n"
        + "\n".join(f"- {line}" for line in claims)
        + "\n\nThe paper's numbers are from the real robot with its 6000-iteration policies; these policies were "
        "trained on a 2-core CPU (their stages and budgets: `paloco_drake/policies/README.md`), so absolute values "
        "are not expected to match; the orderings are what is compared."
    )
    return Section(
        "table5",
        "1. Table V: pendulum impacts (Drake) and the MuJoCo impulse protocol",
        body,
        word,
        ["table5.md", "table5.csv", "table5_trials.csv"],
    )
