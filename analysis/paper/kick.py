"""Experiment 3: the frontal kick figure (velocity, height, gait, force latents of teacher and student)."""

from __future__ import annotations

import numpy as np

from analysis.paper.common import POLICY_LABELS, Run, Section, markdown_table, save_figure, write_csv

KICK_TIME = 4.0
"""s; 3 s into the walk at 1 m/s."""
KICK_IMPULSE = 16.6
"""N s; along the trunk's heading -x (a kick from the front). The paper does not give its kick's size."""
KICK_PULSE = 0.1
"""s."""
KICK_POLICIES = ("paloco", "mefa")
TEACHER = "paloco_teacher"


def kick_scenario(duration: float):
    from paloco_drake.scenarios import ForceWindow, Scenario

    return Scenario(
        "frontal_kick",
        f"walk at 1 m/s, a {KICK_IMPULSE} N s kick from the front at {KICK_TIME} s",
        duration,
        command_schedule=((0.0, 0.0, 0.0, 0.0), (1.0, 1.0, 0.0, 0.0)),
        force_windows=(ForceWindow.from_impulse(KICK_TIME, KICK_PULSE, (-KICK_IMPULSE, 0.0, 0.0), "heading"),),
    )


def kick_trace(run: Run, policy: str) -> dict[str, np.ndarray]:
    """Time series of one kick run: time, vx, height, contacts (4), the teacher's E^F and the student's estimate."""
    from analysis.paper.trials import run_trial
    from paloco_drake.policies import load_policy

    spec = {"experiment": "kick", "policy": policy, "duration": run.sizes.kick_duration}

    def compute():
        teacher = load_policy(TEACHER)
        force_slice = teacher.encoder.latent_slices["force"]
        record = run_trial(
            kick_scenario(run.sizes.kick_duration),
            load_policy(policy),
            log_latent=True,
            teacher_force_encoder=teacher.encoder.force_encoder,
        )
        log = record.log
        return {
            "time": log.time,
            "forward_velocity": log.v_WB_B[:, 0],
            "trunk_height": log.trunk_height_above_ground,
            "contact": log.foot_contact,
            "force_W_x": log.force_W[:, 0],
            "teacher_force_latent": record.teacher_force_latent,
            "student_force_latent": record.latent[:, force_slice],
            "fell": bool(log.fell),
        }

    def encode(value):
        return {key: (item.tolist() if isinstance(item, np.ndarray) else item) for key, item in value.items()}

    def decode(value):
        return {key: (np.asarray(item, dtype=float) if isinstance(item, list) else item) for key, item in value.items()}

    return run.cached("kick", spec, compute, encode, decode)


def kick_figures(trace: dict) -> dict:
    """Numbers of a kick trace: before (1 s) and after (1.5 s) the kick."""
    time = trace["time"]
    before = (time >= KICK_TIME - 1.0) & (time < KICK_TIME)
    after = (time >= KICK_TIME) & (time < KICK_TIME + 1.5)
    teacher, student = trace["teacher_force_latent"], trace["student_force_latent"]
    settled = time >= KICK_TIME + 2.0
    return {
        "vx_before": float(trace["forward_velocity"][before].mean()),
        "vx_min_after": float(trace["forward_velocity"][after].min()),
        "height_before": float(trace["trunk_height"][before].mean()),
        "height_min_after": float(trace["trunk_height"][after].min()),
        "teacher_lF_peak_change": float(np.abs(teacher[after] - teacher[before].mean(axis=0)).max()),
        "student_lF_peak_change": float(np.abs(student[after] - student[before].mean(axis=0)).max()),
        "teacher_lF_std_before": float(teacher[before].std(axis=0).max()),
        "student_lF_std_before": float(student[before].std(axis=0).max()),
        "teacher_lF_back_after_2s": float(np.abs(teacher[settled] - teacher[before].mean(axis=0)).max())
        if settled.any()
        else float("nan"),
        "student_teacher_lF_rmse": float(np.sqrt(np.mean((student - teacher) ** 2))),
        "student_teacher_lF_corr_after": float(
            np.mean([np.corrcoef(student[after, k], teacher[after, k])[0, 1] for k in range(teacher.shape[1])])
        ),
        "fell": trace["fell"],
    }


def kick(run: Run) -> Section:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with run.progress_bar(len(KICK_POLICIES), "kick") as bar:
        traces = {}
        for policy in KICK_POLICIES:
            traces[policy] = kick_trace(run, policy)
            bar.update(1)
    files = ["kick.png"]
    for policy, trace in traces.items():
        row_names = ["time", "forward_velocity", "trunk_height", "force_W_x"]
        rows = []
        for k in range(len(trace["time"])):
            row = {name: float(trace[name][k]) for name in row_names}
            for leg, name in enumerate(("FR", "FL", "RR", "RL")):
                row[f"contact_{name}"] = int(trace["contact"][k, leg] > 0.5)
            for j in range(trace["teacher_force_latent"].shape[1]):
                row[f"teacher_lF_{j + 1}"] = float(trace["teacher_force_latent"][k, j])
                row[f"student_lF_{j + 1}"] = float(trace["student_force_latent"][k, j])
            rows.append(row)
        write_csv(run.out / f"kick_{policy}.csv", rows)
        files.append(f"kick_{policy}.csv")

    figure, axes = plt.subplots(4, len(KICK_POLICIES), figsize=(7 * len(KICK_POLICIES), 11), sharex=True)
    for column, (policy, trace) in enumerate(traces.items()):
        time = trace["time"]
        axes[0, column].plot(time, trace["forward_velocity"], color="k")
        axes[0, column].axhline(1.0, color="k", ls=":", lw=0.8)
        axes[0, column].set_ylabel("forward velocity v_x (m/s)")
        axes[0, column].set_title(f"{POLICY_LABELS[policy]}: {KICK_IMPULSE} N s kick from the front at {KICK_TIME} s")
        axes[1, column].plot(time, trace["trunk_height"], color="k")
        axes[1, column].set_ylabel("trunk height above ground (m)")
        for leg in range(4):
            contact = trace["contact"][:, leg] > 0.5
            axes[2, column].fill_between(time, leg + 0.1, leg + 0.9, where=contact, step="mid", color="tab:blue")
        axes[2, column].set_yticks([0.5, 1.5, 2.5, 3.5], ["FR", "FL", "RR", "RL"])
        axes[2, column].set_ylabel("foot contact (gait)")
        for j, colour in enumerate(("tab:red", "tab:green", "tab:blue")):
            axes[3, column].plot(
                time, trace["teacher_force_latent"][:, j], color=colour, label=f"teacher E^F l^F_{j + 1}"
            )
            axes[3, column].plot(
                time, trace["student_force_latent"][:, j], color=colour, ls="--", label=f"student estimate l^F_{j + 1}"
            )
        axes[3, column].set_ylabel("force latent l^F (-)")
        axes[3, column].set_xlabel("time (s)")
        axes[3, column].legend(fontsize=7, ncol=2)
        for axis in axes[:, column]:
            axis.axvspan(KICK_TIME, KICK_TIME + KICK_PULSE, color="tab:orange", alpha=0.3)
            axis.grid(alpha=0.3)
    save_figure(figure, run.out / "kick.png")

    figures = {policy: kick_figures(trace) for policy, trace in traces.items()}
    write_csv(run.out / "kick_summary.csv", [{"policy": p, **f} for p, f in figures.items()])
    files.append("kick_summary.csv")
    labels = {
        "vx_before": "v_x, 1 s before (m/s)",
        "vx_min_after": "lowest v_x within 1.5 s after (m/s)",
        "height_before": "trunk height before (m)",
        "height_min_after": "lowest trunk height after (m)",
        "teacher_lF_std_before": "teacher l^F std before (max over components)",
        "teacher_lF_peak_change": "teacher l^F peak change after the kick",
        "teacher_lF_back_after_2s": "teacher l^F from 2 s after: largest distance from before",
        "student_lF_std_before": "student l^F std before",
        "student_lF_peak_change": "student l^F peak change after the kick",
        "student_teacher_lF_rmse": "student vs teacher l^F RMS difference (whole run)",
        "student_teacher_lF_corr_after": "student vs teacher l^F correlation, 1.5 s after (mean of components)",
        "fell": "fell",
    }
    table = [
        [
            label,
            *(
                f"{figures[p][key]:.3f}" if isinstance(figures[p][key], float) else str(figures[p][key])
                for p in KICK_POLICIES
            ),
        ]
        for key, label in labels.items()
    ]
    paloco = figures["paloco"]
    claims = [
        paloco["vx_min_after"] < paloco["vx_before"] - 0.5,
        paloco["height_min_after"] < paloco["height_before"] - 0.02,
        paloco["teacher_lF_peak_change"] > 5 * max(paloco["teacher_lF_std_before"], 1e-3),
        paloco["student_lF_peak_change"] > 5 * max(paloco["student_lF_std_before"], 1e-3),
        paloco["student_teacher_lF_corr_after"] > 0.5,
        not paloco["fell"],
    ]
    word = "reproduced" if all(claims) else ("not reproduced" if not any(claims) else "partly reproduced")
    body = (
        f"Walking at 1 m/s in Drake, a {KICK_IMPULSE} N s, {KICK_PULSE} s push along the trunk's -x (from the front) "
        f"at {KICK_TIME} s. The teacher's E^F is the PA-LOCO teacher's force encoder on F_t made from the same run "
        "by `ForceHistory` (the true force); the student's estimate is the l^F slice of its E^H(H_t). One run per "
        "policy (Drake is deterministic), so no interval: the figure is a single trajectory as in the paper.\n\n"
        "![kick](kick.png)\n\n"
        + markdown_table(["", *(POLICY_LABELS[p] for p in KICK_POLICIES)], table)
        + "\n\nThe paper (real robot): before the kick v_x is steady at 1 m/s and E^F is nil; the kick slows the robot "
        "(to about -1.5 m/s within 0.5 s), the trunk drops from 0.29 to 0.22 m, the gait loses its structure, E^F "
        "responds, and everything returns (velocity first, height later, E^F back to 0). Checked on PA-LOCO: v_x drops "
        f"by more than 0.5 m/s: {claims[0]}; trunk drops by more than 2 cm: {claims[1]}; teacher l^F responds (peak "
        f"change > 5x its pre-kick spread): {claims[2]}; the student's estimate too: {claims[3]}; "
        f"and follows the teacher "
        f"(correlation > 0.5 after the kick): {claims[4]}; no fall: {claims[5]}."
    )
    return Section("kick", "3. Frontal kick", body, word, files)
