"""Experiments 4 and 5: latents under constant forces (t-SNE with k-NN accuracies; correlation heatmap)."""

from __future__ import annotations

import numpy as np

from analysis.paper.common import Run, Section, markdown_table, save_figure, write_csv
from analysis.paper.stats import rate_with_interval

COMMAND_VX = 0.5
"""m/s; forward command of the latent experiments (the paper's t-SNE)."""
FORCE_START_S = 1.0
"""s of walking before the constant force starts."""
SETTLE_S = 1.0
"""s after the force starts before latents are sampled."""
TSNE_FORCES = (0.0, 10.0, 20.0, 30.0, 40.0)
"""N; backward (along the trunk's heading -x)."""
HEATMAP_FORCE = 20.0
"""N."""
DIRECTIONS = {"forward": (1.0, 0.0), "backward": (-1.0, 0.0), "left": (0.0, 1.0), "right": (0.0, -1.0)}
"""Force directions in the trunk's heading frame (x forward, y left)."""
TSNE_POLICIES = ("paloco_teacher", "paloco", "mefa", "sefa_teacher", "sefa")
HEATMAP_POLICIES = ("paloco_teacher", "paloco", "mefa")
LABELS = {
    "paloco_teacher": "PA-LOCO teacher",
    "paloco": "PA-LOCO student",
    "mefa": "MEFA student",
    "sefa_teacher": "SEFA teacher",
    "sefa": "SEFA student",
}
KNN_NEIGHBOURS = 5
TSNE_MAX_POINTS = 1500
"""Points per embedding (evenly subsampled); the k-NN accuracies use every sample."""


def latent_slices() -> dict[str, slice]:
    """l^T, l^S, l^F in the PA-LOCO latent (the teacher's MultiEncoder's slices, which its students imitate)."""
    from paloco_drake.policies import load_policy

    return dict(load_policy("paloco_teacher").encoder.latent_slices)


def constant_force_latents(run: Run, policy: str, force_H: tuple[float, float], trial: int) -> dict:
    """Latents of one run under a constant force (N, heading frame) from FORCE_START_S into the walk.

    Returns the latent samples from SETTLE_S after the force starts to the end (or to a fall) and whether it fell.
    """
    from analysis.paper.trials import run_trial
    from paloco_drake.evaluate import Protocol, hit_times
    from paloco_drake.policies import load_policy
    from paloco_drake.scenarios import ForceWindow, Scenario

    duration_force = run.sizes.force_duration
    spec = {
        "experiment": "constant_force_latents",
        "policy": policy,
        "force_H": list(force_H),
        "trial": trial,
        "trials": run.sizes.latent_trials,
        "force_duration": duration_force,
        "seed": run.seed,
    }

    def compute():
        shift = float(hit_times(Protocol("walk"), run.sizes.latent_trials, run.seed)[trial])
        walk_start = 1.0 + shift
        force_start = walk_start + FORCE_START_S
        scenario = Scenario(
            "constant_force_latent",
            "walk at 0.5 m/s under a constant horizontal force",
            force_start + duration_force,
            command_schedule=((0.0, 0.0, 0.0, 0.0), (walk_start, COMMAND_VX, 0.0, 0.0)),
            force_windows=(ForceWindow(force_start, duration_force + 1.0, (force_H[0], force_H[1], 0.0), "heading"),)
            if any(force_H)
            else (),
        )
        record = run_trial(scenario, load_policy(policy), log_latent=True)
        time = record.log.time
        upright = ~record.log.fallen
        keep = (time >= force_start + SETTLE_S) & upright
        return {"latent": record.latent[keep], "fell": bool(record.log.fell)}

    def encode(value):
        return {"latent": value["latent"].tolist(), "dim": int(value["latent"].shape[1]), "fell": value["fell"]}

    def decode(value):
        latent = np.asarray(value["latent"], dtype=float).reshape(-1, value["dim"])
        return {"latent": latent, "fell": value["fell"]}

    return run.cached("constant_force_latents", spec, compute, encode, decode)


def knn_accuracy(groups: list[tuple[int, int, np.ndarray]]) -> dict:
    """k-NN accuracy of the class from the features, on held-out samples.

    groups: (class, trial, features (n, d)). With two or more trials per class, trials alternate between the two
    folds; with one, each run's first and second halves are the folds. Each fold is tested with a classifier
    fitted on the other; the accuracy pools both (Wilson interval over the test samples, which are correlated in
    time, so the interval is optimistic).
    """
    from sklearn.neighbors import KNeighborsClassifier

    trials = {trial for _, trial, _ in groups}
    folds = ([], [])
    for label, trial, features in groups:
        if len(trials) >= 2:
            folds[trial % 2].append((label, features))
        else:
            half = len(features) // 2
            folds[0].append((label, features[:half]))
            folds[1].append((label, features[half:]))
    correct = []
    for test, train in ((0, 1), (1, 0)):
        x_train = np.concatenate([f for _, f in folds[train] if len(f)])
        y_train = np.concatenate([np.full(len(f), c) for c, f in folds[train] if len(f)])
        x_test = np.concatenate([f for _, f in folds[test] if len(f)])
        y_test = np.concatenate([np.full(len(f), c) for c, f in folds[test] if len(f)])
        classifier = KNeighborsClassifier(n_neighbors=min(KNN_NEIGHBOURS, len(x_train))).fit(x_train, y_train)
        correct.append(classifier.predict(x_test) == y_test)
    return rate_with_interval(np.concatenate(correct))


def feature_sets(policy: str, slices: dict[str, slice]) -> dict[str, slice]:
    if policy == "paloco_teacher":
        return {"l^F": slices["force"], "l^T": slices["terrain"], "l^S": slices["state"], "l": slice(None)}
    if policy in ("paloco", "mefa"):
        return {"l": slice(None), "l^F estimate": slices["force"]}
    return {"l": slice(None)}


def tsne(run: Run) -> Section:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from sklearn.manifold import TSNE

    slices = latent_slices()
    trials = run.sizes.latent_trials
    runs = {}
    with run.progress_bar(len(TSNE_POLICIES) * len(TSNE_FORCES) * trials, "tsne") as bar:
        for policy in TSNE_POLICIES:
            for force in TSNE_FORCES:
                for trial in range(trials):
                    runs[(policy, force, trial)] = constant_force_latents(run, policy, (-force, 0.0), trial)
                    bar.update(1)
    knn_rows, embedding_rows = [], []
    panels = [
        ("paloco_teacher", "l^F"),
        ("paloco_teacher", "l"),
        ("paloco", "l"),
        ("mefa", "l"),
        ("sefa_teacher", "l"),
        ("sefa", "l"),
    ]
    embeddings = {}
    for policy in TSNE_POLICIES:
        for name, columns in feature_sets(policy, slices).items():
            groups = [
                (k, trial, runs[(policy, force, trial)]["latent"][:, columns])
                for k, force in enumerate(TSNE_FORCES)
                for trial in range(trials)
            ]
            accuracy = knn_accuracy(groups)
            knn_rows.append(
                {
                    "policy": policy,
                    "latent": name,
                    "knn_accuracy": accuracy["rate"],
                    "low": accuracy["low"],
                    "high": accuracy["high"],
                    "n_test": accuracy["n"],
                    "chance": 1.0 / len(TSNE_FORCES),
                }
            )
            if (policy, name) in panels:
                features = np.concatenate([g[2] for g in groups])
                forces = np.concatenate([np.full(len(g[2]), TSNE_FORCES[g[0]]) for g in groups])
                step = max(1, int(np.ceil(len(features) / TSNE_MAX_POINTS)))
                features, forces = features[::step], forces[::step]
                perplexity = float(min(30.0, max(2.0, (len(features) - 1) / 3.0)))
                xy = TSNE(
                    n_components=2,
                    perplexity=perplexity,
                    init="pca",
                    random_state=0,
                    max_iter=run.sizes.tsne_iterations,
                ).fit_transform(features)
                embeddings[(policy, name)] = (xy, forces)
                embedding_rows += [
                    {"policy": policy, "latent": name, "force_N": float(f), "x": float(p[0]), "y": float(p[1])}
                    for p, f in zip(xy, forces)
                ]
    write_csv(run.out / "tsne_knn.csv", knn_rows)
    write_csv(run.out / "tsne_embedding.csv", embedding_rows)
    falls = [
        {"policy": p, "force_N": f, "trial": t, "fell": r["fell"], "samples": len(r["latent"])}
        for (p, f, t), r in runs.items()
    ]
    write_csv(run.out / "tsne_runs.csv", falls)

    figure, axes = plt.subplots(2, 3, figsize=(15, 9.5))
    for axis, key in zip(axes.ravel(), panels):
        xy, forces = embeddings[key]
        scatter = axis.scatter(xy[:, 0], xy[:, 1], c=forces, cmap="viridis", s=5, vmin=0, vmax=max(TSNE_FORCES))
        accuracy = next(r for r in knn_rows if r["policy"] == key[0] and r["latent"] == key[1])
        axis.set_title(f"{LABELS[key[0]]}: {key[1]} (k-NN acc. {accuracy['knn_accuracy']:.0%})")
        axis.set_xlabel("t-SNE 1 (-)")
        axis.set_ylabel("t-SNE 2 (-)")
    figure.colorbar(scatter, ax=axes, label="constant backward force (N)")
    save_figure(figure, run.out / "tsne.png")

    def acc(policy, name):
        return next(r for r in knn_rows if r["policy"] == policy and r["latent"] == name)

    table = [
        [LABELS[r["policy"]], r["latent"], f"{r['knn_accuracy']:.0%} [{r['low']:.0%}, {r['high']:.0%}]", r["n_test"]]
        for r in knn_rows
    ]
    claims = [
        acc("paloco_teacher", "l^F")["low"] > 0.5,
        acc("paloco_teacher", "l^F")["knn_accuracy"] > max(acc("paloco_teacher", "l^T")["knn_accuracy"], 0.2),
        acc("paloco", "l")["low"] > 0.5,
        acc("paloco", "l")["knn_accuracy"] >= acc("sefa", "l")["knn_accuracy"],
    ]
    word = "reproduced" if all(claims) else ("not reproduced" if not any(claims) else "partly reproduced")
    fell = [f"{LABELS[r['policy']]} at {r['force_N']:g} N (trial {r['trial']})" for r in falls if r["fell"]]
    body = (
        f"Walking at {COMMAND_VX} m/s in Drake under a constant backward force of "
        f"{', '.join(f'{f:g}' for f in TSNE_FORCES)} N (heading frame, from {FORCE_START_S} s into the walk for "
        f"{run.sizes.force_duration:g} s; {trials} run(s) a force at different gait phases); latents sampled at 50 Hz "
        f"from {SETTLE_S} s after the force starts. Teachers run in Drake with F_t, T_t, S_t from the plant. "
        f"k-NN accuracy ({KNN_NEIGHBOURS} neighbours) of the force class on held-out "
        + ("runs" if trials >= 2 else "halves of each run")
        + f"; chance {1 / len(TSNE_FORCES):.0%}.\n\n"
        "![t-SNE](tsne.png)\n\n"
        + markdown_table(["policy", "latent", "k-NN accuracy [Wilson 95 %]", "test samples"], table)
        + "\n\nFalls (samples after a fall are dropped): "
        + (", ".join(fell) if fell else "none")
        + ".\n\n"
        "The paper: the latents of different force magnitudes form distinct clusters (the student is "
        "perturbation-aware through the force encoder). Checked: the teacher's l^F separates the forces (k-NN lower "
        f"bound > 50 %): {claims[0]}; better than l^T: {claims[1]}; the PA-LOCO student's l does (lower bound > 50 %): "
        f"{claims[2]}; at least as well as SEFA's: {claims[3]}."
    )
    return Section(
        "tsne",
        "4. t-SNE of the latents under constant backward forces",
        body,
        word,
        ["tsne.png", "tsne_embedding.csv", "tsne_knn.csv", "tsne_runs.csv"],
    )


def component_names(slices: dict[str, slice], dim: int) -> list[str]:
    names = []
    for group, label in (("terrain", "l^T"), ("state", "l^S"), ("force", "l^F")):
        part = slices[group]
        names += [f"{label}_{k + 1}" for k in range(part.stop - part.start)]
    return names[:dim]


def correlations(samples: dict[str, np.ndarray]) -> np.ndarray:
    """(directions, components) Pearson correlation of each component with each direction's indicator, pooled."""
    latent = np.concatenate(list(samples.values()))
    result = np.zeros((len(samples), latent.shape[1]))
    for d, direction in enumerate(samples):
        indicator = np.concatenate([np.full(len(s), float(name == direction)) for name, s in samples.items()])
        for j in range(latent.shape[1]):
            column = latent[:, j]
            result[d, j] = np.corrcoef(column, indicator)[0, 1] if column.std() > 0 else 0.0
    return result


def heatmap(run: Run) -> Section:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    slices = latent_slices()
    trials = run.sizes.latent_trials
    runs = {}
    with run.progress_bar(len(HEATMAP_POLICIES) * len(DIRECTIONS) * trials, "heatmap") as bar:
        for policy in HEATMAP_POLICIES:
            for direction, (x, y) in DIRECTIONS.items():
                for trial in range(trials):
                    force = (HEATMAP_FORCE * x, HEATMAP_FORCE * y)
                    runs[(policy, direction, trial)] = constant_force_latents(run, policy, force, trial)
                    bar.update(1)
    rows, sign_rows, matrices = [], [], {}
    force = slices["force"]
    for policy in HEATMAP_POLICIES:
        pooled = {d: np.concatenate([runs[(policy, d, t)]["latent"] for t in range(trials)]) for d in DIRECTIONS}
        matrix = correlations(pooled)
        matrices[policy] = matrix
        names = component_names(slices, matrix.shape[1])
        for d, direction in enumerate(DIRECTIONS):
            rows.append(
                {
                    "policy": policy,
                    "direction": direction,
                    **{name: float(matrix[d, j]) for j, name in enumerate(names)},
                }
            )
        per_trial = [correlations({d: runs[(policy, d, t)]["latent"] for d in DIRECTIONS}) for t in range(trials)]
        directions = list(DIRECTIONS)
        for j in range(force.start, force.stop):
            row = {"policy": policy, "component": names[j]}
            for a, b in (("forward", "backward"), ("left", "right")):
                ia, ib = directions.index(a), directions.index(b)
                row[f"corr_{a}"], row[f"corr_{b}"] = float(matrix[ia, j]), float(matrix[ib, j])
                row[f"{a}_{b}_opposite"] = bool(np.sign(matrix[ia, j]) == -np.sign(matrix[ib, j]) != 0)
                row[f"{a}_{b}_opposite_in_runs"] = (
                    f"{sum(bool(np.sign(m[ia, j]) == -np.sign(m[ib, j]) != 0) for m in per_trial)}/{trials}"
                )
            sign_rows.append(row)
    write_csv(run.out / "heatmap.csv", rows)
    write_csv(run.out / "heatmap_signs.csv", sign_rows)

    figure, axes = plt.subplots(
        len(HEATMAP_POLICIES), 1, figsize=(14, 3.4 * len(HEATMAP_POLICIES) + 1), layout="constrained"
    )
    for axis, policy in zip(np.atleast_1d(axes), HEATMAP_POLICIES):
        matrix = matrices[policy]
        image = axis.imshow(matrix, cmap="RdBu_r", vmin=-1, vmax=1, aspect="auto")
        axis.set_yticks(range(len(DIRECTIONS)), [f"{d} {HEATMAP_FORCE:g} N" for d in DIRECTIONS])
        axis.set_xticks(range(matrix.shape[1]), component_names(slices, matrix.shape[1]), rotation=90, fontsize=7)
        axis.set_title(f"{LABELS[policy]}: Pearson correlation of latent components with the force direction")
        axis.set_xlabel("latent component (-)")
        for j in range(matrix.shape[1]):
            for d in range(len(DIRECTIONS)):
                axis.text(j, d, f"{matrix[d, j]:.1f}", ha="center", va="center", fontsize=5)
    figure.colorbar(image, ax=axes, label="correlation (-)")
    save_figure(figure, run.out / "heatmap.png")

    table = [
        [
            LABELS[r["policy"]],
            r["component"],
            f"{r['corr_forward']:+.2f} / {r['corr_backward']:+.2f}",
            f"{r['forward_backward_opposite']} ({r['forward_backward_opposite_in_runs']} runs)",
            f"{r['corr_left']:+.2f} / {r['corr_right']:+.2f}",
            f"{r['left_right_opposite']} ({r['left_right_opposite_in_runs']} runs)",
        ]
        for r in sign_rows
    ]
    teacher = [r for r in sign_rows if r["policy"] == "paloco_teacher"]
    opposite = [r["forward_backward_opposite"] and r["left_right_opposite"] for r in teacher]
    forward_positive = all(r["corr_forward"] > 0 for r in teacher)
    teacher_matrix = matrices["paloco_teacher"]
    force_strength = float(np.abs(teacher_matrix[:, force]).mean())
    terrain_strength = float(np.abs(teacher_matrix[:, slices["terrain"]]).mean())
    state_strength = float(np.abs(teacher_matrix[:, slices["state"]]).mean())
    claims = [all(opposite), force_strength > terrain_strength]
    word = "reproduced" if all(claims) else ("not reproduced" if not any(claims) else "partly reproduced")
    body = (
        f"A constant {HEATMAP_FORCE:g} N force forward, backward, left and right (heading frame) while walking at "
        f"{COMMAND_VX} m/s in Drake ({trials} run(s) a direction), latents sampled as for the t-SNE. Each cell is "
        "the Pearson correlation, over the pooled samples of the four runs, of a latent component with the indicator "
        "of one direction. The sign check is also made on each set of runs alone (column 'runs').\n\n"
        "![heatmap](heatmap.png)\n\n"
        + markdown_table(["policy", "component", "corr fwd / back", "opposite", "corr left / right", "opposite"], table)
        + f"\n\nMean |correlation| of the PA-LOCO teacher's l^F {force_strength:.2f}, l^S {state_strength:.2f}, "
        f"l^T {terrain_strength:.2f}.\n\nThe paper: every l^F component is positively correlated with the "
        "forward force "
        "and negatively with the backward one, and lateral forces give opposite correlations; some l^S components "
        f"correlate slightly. Checked on the teacher: opposite signs front/back and left/right on every l^F component: "
        f"{all(opposite)} ({sum(opposite)} of {len(opposite)}); forward positive on all l^F components: "
        f"{forward_positive} (the sign of a latent is arbitrary, so this one is not counted); l^F correlates more "
        f"than l^T: {claims[1]}."
    )
    return Section(
        "heatmap",
        "5. Correlation of the latents with the force direction",
        body,
        word,
        ["heatmap.png", "heatmap.csv", "heatmap_signs.csv"],
    )
