"""Experiment 7: the residual's effect, MEFA against PA-LOCO on every figure above (from their CSVs)."""

from __future__ import annotations

import math

import numpy as np

from analysis.paper.common import Run, Section, markdown_table, read_csv, save_figure, write_csv

HIGHER_IS_BETTER = {"success_rate": True, "lateral_offset": False, "recovery_time": False, "knn_accuracy": True}
SOURCES = {
    "table5.csv": "Table V",
    "sweep.csv": "sweep",
    "outdoor.csv": "outdoor",
    "tsne_knn.csv": "t-SNE",
    "kick_summary.csv": "kick",
}


def _float(value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def comparisons(out) -> list[dict]:
    """One row per (condition, figure) with MEFA's and PA-LOCO's value and interval, from the other experiments."""
    rows = []

    def add(source, condition, figure, mefa, paloco, low_high=True):
        row = {"source": source, "condition": condition, "figure": figure}
        for name, values in (("mefa", mefa), ("paloco", paloco)):
            row[name] = _float(values.get(figure))
            row[f"{name}_low"] = _float(values.get(f"{figure}_low")) if low_high else math.nan
            row[f"{name}_high"] = _float(values.get(f"{figure}_high")) if low_high else math.nan
            row[f"{name}_n"] = _float(values.get(f"{figure}_n"))
        rows.append(row)

    def pairs(path, keys):
        table = read_csv(path)
        grouped = {}
        for entry in table:
            grouped.setdefault(tuple(entry[k] for k in keys), {})[entry["policy"]] = entry
        return {key: value for key, value in grouped.items() if "mefa" in value and "paloco" in value}

    if (out / "table5.csv").is_file():
        for (simulator, hit), policies in pairs(out / "table5.csv", ("simulator", "hit")).items():
            for figure in ("success_rate", "lateral_offset", "recovery_time"):
                add("Table V", f"{simulator} {hit}", figure, policies["mefa"], policies["paloco"])
    if (out / "sweep.csv").is_file():
        for (impulse,), policies in pairs(out / "sweep.csv", ("impulse",)).items():
            for figure in ("success_rate", "lateral_offset", "recovery_time"):
                add("sweep", f"drake lateral {float(impulse):g} N s", figure, policies["mefa"], policies["paloco"])
    if (out / "outdoor.csv").is_file():
        for (scenario,), policies in pairs(out / "outdoor.csv", ("scenario",)).items():
            for figure in ("success_rate", "recovery_time"):
                add("outdoor", scenario, figure, policies["mefa"], policies["paloco"])
    if (out / "tsne_knn.csv").is_file():
        table = {(r["policy"], r["latent"]): r for r in read_csv(out / "tsne_knn.csv")}
        for latent in ("l", "l^F estimate"):
            if ("mefa", latent) in table and ("paloco", latent) in table:
                mefa, paloco = table[("mefa", latent)], table[("paloco", latent)]
                rename = {
                    "knn_accuracy": "knn_accuracy",
                    "knn_accuracy_low": "low",
                    "knn_accuracy_high": "high",
                    "knn_accuracy_n": "n_test",
                }
                add(
                    "t-SNE",
                    f"student {latent}",
                    "knn_accuracy",
                    {k: mefa[v] for k, v in rename.items()},
                    {k: paloco[v] for k, v in rename.items()},
                )
    return rows


MIN_VALUES = 3
"""Fewer values than this behind either interval (a bootstrap of one or two values is degenerate): not judged."""


def judge(row: dict) -> str:
    """'helps' / 'hurts' (intervals apart), 'no difference' (they overlap), 'n/a' (no value, or too few behind it)."""
    if not (math.isfinite(row["mefa"]) and math.isfinite(row["paloco"])):
        return "n/a"
    if min(row.get("mefa_n", math.inf), row.get("paloco_n", math.inf)) < MIN_VALUES:
        return "n/a"
    higher = HIGHER_IS_BETTER[row["figure"]]
    better = row["paloco"] > row["mefa"] if higher else row["paloco"] < row["mefa"]
    apart = row["paloco_low"] > row["mefa_high"] or row["mefa_low"] > row["paloco_high"]
    if not apart:
        return "no difference"
    return "helps" if better else "hurts"


def residual(run: Run) -> Section:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = comparisons(run.out)
    for row in rows:
        row["residual"] = judge(row)
    write_csv(run.out / "residual.csv", rows)
    labels = {"success_rate": "SR", "lateral_offset": "LO (m)", "recovery_time": "RT (s)", "knn_accuracy": "k-NN acc."}

    def shown(row, name):
        if not math.isfinite(row[name]):
            return "-"
        if row["figure"] in ("success_rate", "knn_accuracy"):
            return f"{100 * row[name]:.0f} % [{100 * row[name + '_low']:.0f}, {100 * row[name + '_high']:.0f}]"
        return f"{row[name]:.2f} [{row[name + '_low']:.2f}, {row[name + '_high']:.2f}]"

    table = [
        [r["source"], r["condition"], labels[r["figure"]], shown(r, "mefa"), shown(r, "paloco"), r["residual"]]
        for r in rows
    ]
    figures = [f for f in ("success_rate", "lateral_offset", "recovery_time") if any(r["figure"] == f for r in rows)]
    if figures:
        most = max(sum(r["figure"] == f for r in rows) for f in figures)
        figure, axes = plt.subplots(
            1, len(figures), figsize=(7.5 * len(figures), 0.3 * most + 2.0), layout="constrained"
        )
        for axis, name in zip(np.atleast_1d(axes), figures):
            selected = [r for r in rows if r["figure"] == name]
            y = np.arange(len(selected))
            scale = 100.0 if name == "success_rate" else 1.0
            for offset, policy, colour in ((-0.15, "mefa", "tab:blue"), (0.15, "paloco", "tab:red")):
                values = np.array([r[policy] for r in selected]) * scale
                low = np.array([r[f"{policy}_low"] for r in selected]) * scale
                high = np.array([r[f"{policy}_high"] for r in selected]) * scale
                axis.errorbar(
                    values,
                    y + offset,
                    xerr=np.nan_to_num([values - low, high - values]),
                    fmt="o",
                    color=colour,
                    capsize=2,
                    label={"mefa": "MEFA", "paloco": "PA-LOCO"}[policy],
                )
            axis.set_yticks(y, [f"{r['source']}: {r['condition']}" for r in selected], fontsize=7)
            axis.set_xlabel(
                {
                    "success_rate": "success rate (%)",
                    "lateral_offset": "lateral offset LO (m)",
                    "recovery_time": "recovery time RT (s)",
                }[name]
            )
            axis.grid(alpha=0.3)
        np.atleast_1d(axes)[0].legend()
        figure.suptitle("MEFA (no residual) against PA-LOCO (MEFA + residual), 95 % intervals")
        save_figure(figure, run.out / "residual.png")
    counts = {word: sum(r["residual"] == word for r in rows) for word in ("helps", "hurts", "no difference", "n/a")}
    point_better = sum(
        1
        for r in rows
        if r["residual"] != "n/a"
        and ((r["paloco"] > r["mefa"]) if HIGHER_IS_BETTER[r["figure"]] else (r["paloco"] < r["mefa"]))
    )
    judged = len(rows) - counts["n/a"]
    if not rows:
        word = "not reproduced (no results of the other experiments in this folder)"
    elif counts["helps"] > counts["hurts"] and counts["helps"] >= judged / 2:
        word = "reproduced"
    elif counts["helps"] > 0 or point_better > judged / 2:
        word = "partly reproduced"
    else:
        word = "not reproduced"
    word += (
        f" (the residual helps with intervals apart in {counts['helps']}, hurts in {counts['hurts']}, no "
        f"resolvable difference in {counts['no difference']} of {judged} comparisons; PA-LOCO's point estimate "
        f"is the better one in {point_better})"
    )
    missing = [name for name in SOURCES if not (run.out / name).is_file()]
    body = (
        "PA-LOCO is the MEFA student with the residual R added (the student frozen), so every figure above that has "
        "both is compared here: 'helps' / 'hurts' where the two 95 % intervals are apart, 'no difference' where they "
        f"overlap, 'n/a' where either has no value or fewer than {MIN_VALUES} values behind it. "
        "The kick figure (section 3) shows both side by side (one run each, no interval).\n\n"
        + ("![residual](residual.png)\n\n" if figures else "")
        + markdown_table(["experiment", "condition", "figure", "MEFA", "PA-LOCO", "residual"], table)
        + ("\n\nMissing inputs (run those experiments first): " + ", ".join(missing) if missing else "")
        + "\n\nThe paper: the residual lowers LO and RT (Table V: 0.17 -> 0.16 m and 0.50 -> 0.45 s at 2.2 kg, "
        "0.64 -> 0.59 m and 0.89 -> 0.75 s at 4.6 kg) and raises SR at 4.6 kg (80 -> 90 %)."
    )
    files = ["residual.csv"] + (["residual.png"] if figures else [])
    return Section("residual", "7. The residual's effect: MEFA against PA-LOCO", body, word, files)
