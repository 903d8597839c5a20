"""analysis.paper's seeds experiment on hand-made per-seed figures whose answers are known."""

import csv
import json
import math

import numpy as np
import pytest
from scipy import stats

from analysis.paper import seeds as seeds_module
from analysis.paper.common import QUICK, Run
from analysis.paper.seeds import (
    SeedFiguresError,
    claims,
    compare,
    read_seed_figures,
    seeds,
    seeds_needed,
    spread,
    write_example_seed_evaluations,
)


def test_the_interval_of_three_seeds_is_students_t_from_the_table():
    # 1, 2, 3: mean 2, sd 1; t(0.975, 2 degrees of freedom) = 4.303 in every table, against the normal's 1.96.
    s = spread(np.array([1.0, 2.0, 3.0]))
    assert (s.n, s.mean, s.sd) == (3, 2.0, pytest.approx(1.0))
    assert (s.low, s.high) == pytest.approx((2.0 - 4.303 / math.sqrt(3), 2.0 + 4.303 / math.sqrt(3)), abs=1e-3)
    one = spread(np.array([0.4]))
    assert one.mean == 0.4 and math.isnan(one.low) and math.isnan(one.sd)
    flat = spread(np.array([1.0, 1.0, 1.0]))
    assert (flat.low, flat.high, flat.sd) == (1.0, 1.0, 0.0)


def test_lines_are_compared_by_welchs_test_with_the_satterthwaite_degrees_of_freedom():
    # Unequal spreads and counts, where Welch's and the pooled test differ.
    robust, paloco = {0: 4.0, 1: 8.0, 2: 12.0, 3: 16.0, 4: 20.0}, {0: 1.0, 1: 2.0, 2: 3.0}
    a, b = np.array(list(paloco.values())), np.array(list(robust.values()))
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    t = (a.mean() - b.mean()) / math.sqrt(va + vb)
    dof = (va + vb) ** 2 / (va**2 / (a.size - 1) + vb**2 / (b.size - 1))
    welch_p = 2.0 * stats.t.sf(abs(t), dof)
    pooled_p = stats.ttest_ind(a, b).pvalue
    assert abs(welch_p - pooled_p) > 0.01  # so the check below tells the two apart
    comparison = compare(paloco, robust, higher_is_better=False, paired=False)
    assert comparison.p_value == pytest.approx(welch_p, rel=1e-9)
    assert (comparison.better_mean, comparison.worse_mean, comparison.n_better, comparison.n_worse) == (2, 12, 3, 5)
    assert comparison.verdict == "holds"  # lower LO, p = 0.023 (pooled: 0.038)
    assert compare(robust, paloco, higher_is_better=False, paired=False).verdict == "reversed"
    assert compare(robust, paloco, higher_is_better=True, paired=False).verdict == "holds"


def test_the_residuals_effect_is_paired_by_seed_and_pairing_resolves_what_welch_cannot():
    # Each seed's PA-LOCO is its MEFA less 0.1 m (+-0.01), while the seeds differ by 0.4 m.
    mefa = {0: 0.8, 1: 1.2, 2: 1.6}
    paloco = {2: 1.50, 0: 0.71, 1: 1.09}  # another order: pairs are matched by seed, not by position
    # Differences -0.09, -0.11, -0.10: mean -0.1, sd 0.01, t = -0.1 / (0.01 / sqrt 3) = -17.3 on 2 degrees of freedom.
    paired = compare(paloco, mefa, higher_is_better=False, paired=True)
    assert paired.p_value == pytest.approx(2.0 * stats.t.sf(0.1 / (0.01 / math.sqrt(3)), 2), rel=1e-6)
    assert paired.verdict == "holds" and paired.n_better == paired.n_worse == 3
    assert compare(paloco, mefa, higher_is_better=False, paired=False).verdict == "not resolved"
    # Only the seeds both lines have are paired.
    assert compare({**paloco, 7: 0.1}, mefa, higher_is_better=False, paired=True).n_better == 3


def test_seeds_needed_are_those_of_the_power_tables():
    # Two-sided, alpha 0.05, power 0.8: an effect of one standard deviation needs 17 per group in two groups (Cohen's
    # tables; G*Power gives 17) and 10 pairs for a paired test of one standard deviation of the differences.
    assert seeds_needed(1.0, (1.0, 1.0), paired=False) == 17
    assert seeds_needed(-1.0, (1.0,), paired=True) == 10
    assert seeds_needed(0.5, (1.0, 1.0), paired=False) == 64  # d = 0.5: 64 per group
    assert seeds_needed(0.0, (1.0, 1.0), paired=False) is None
    assert seeds_needed(0.01, (1.0, 1.0), paired=False) is None  # beyond MAX_SEEDS
    assert seeds_needed(0.3, (0.0, 0.0), paired=False) == 2


def figures_folder(tmp_path):
    folder = tmp_path / "evaluations"
    write_example_seed_evaluations(folder)
    return folder


def test_the_example_figures_give_their_documented_answers(tmp_path):
    figures = read_seed_figures(figures_folder(tmp_path))
    assert set(figures) == {"robust", "sefa", "mefa", "paloco"} and all(len(s) == 3 for s in figures.values())
    assert figures["paloco"][1]["impact_16_6.lateral_offset"] == pytest.approx(1.1 + 0.005 * 0.1)
    assert figures["robust"][0]["flat.duty_factor_RL"] == 0.5
    assert [figures["sefa"][seed]["command_range.commands_followed"] for seed in range(3)] == [16, 15, 14]
    verdicts = {(j.case, j.figure, j.better, j.worse): j.comparison.verdict for j in claims(figures)}
    assert len(verdicts) == 24  # 2 cases x 3 figures x 4 orderings
    expected_holds = {("success_rate", "mefa", "sefa"), ("lateral_offset", "paloco", "mefa")}
    expected_holds.add(("recovery_time", "paloco", "mefa"))
    expected_reversed = {
        ("recovery_time", b, w) for b, w in (("paloco", "robust"), ("mefa", "robust"), ("mefa", "sefa"))
    }
    for (case, figure, better, worse), verdict in verdicts.items():
        if (figure, better, worse) in expected_holds:
            assert verdict == "holds", (case, figure, better, worse)
        elif (figure, better, worse) in expected_reversed:
            assert verdict == "reversed", (case, figure, better, worse)
        else:
            assert verdict == "not resolved", (case, figure, better, worse)


def test_the_quick_section_writes_its_files_and_says_the_figures_are_examples(tmp_path):
    run = Run(out=tmp_path / "results", sizes=QUICK, quick=True, progress=False, use_cache=False, version="test")
    section = seeds(run)
    assert section.verdict.startswith("partly reproduced (6 of 24 orderings hold at p < 0.05, 6 reversed, 12 not")
    assert "example figures, not results" in section.verdict and "not results" in section.body
    for name in section.files:
        assert (run.out / name).stat().st_size > 0
    assert (run.out / "seeds.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "| MuJoCo 16.6 N s | LO PA-LOCO < MEFA |" in section.body
    assert "| joystick range (of 16 commands, each within 15 %) | commands_followed | 15 [" in section.body
    assert "teachers' channels: 14 help, 6 hurt, 30 not resolved" in section.verdict
    assert "seeds_teachers.csv" in section.files
    assert "| SEFA | force | MuJoCo 40 N side force | abs(vy) (m/s) | 0.12 / 0.31 |" in section.body
    assert len(list(csv.DictReader((run.out / "seeds_teachers.csv").open()))) == 50


def set_figure(folder, line, seed, case, name, value):
    path = folder / line / f"seed_{seed}" / f"{line}_eval_{case}.json"
    record = json.loads(path.read_text())
    record[name] = value
    path.write_text(json.dumps(record))


@pytest.mark.parametrize(
    ("name", "value"), [("lateral_offset", math.nan), ("lateral_offset", "0.5"), ("success_rate", None)]
)
def test_a_figure_that_is_not_a_number_is_refused_naming_the_seed_and_figure(tmp_path, name, value):
    folder = figures_folder(tmp_path)
    set_figure(folder, "paloco", 1, "impact_16_6", name, value)
    with pytest.raises(SeedFiguresError, match=rf"^paloco seed_1: impact_16_6 {name} is not a number"):
        read_seed_figures(folder)


def test_a_mean_over_no_successful_trial_is_undefined_for_that_seed_and_left_out(tmp_path, monkeypatch):
    folder = figures_folder(tmp_path)
    set_figure(folder, "robust", 2, "impact_25_5", "recovery_time", None)  # no trial recovered: the JSON's null
    undefined: list[str] = []
    figures = read_seed_figures(folder, undefined)
    assert undefined == ["robust seed_2: impact_25_5 recovery_time"]
    assert "impact_25_5.recovery_time" not in figures["robust"][2]
    assert "impact_25_5.lateral_offset" in figures["robust"][2]
    kept = [figures["robust"][seed]["impact_25_5.recovery_time"] for seed in (0, 1)]
    (judgement,) = [
        j
        for j in claims(figures)
        if (j.case, j.figure, j.better, j.worse) == ("impact_25_5", "recovery_time", "paloco", "robust")
    ]
    assert judgement.comparison.n_worse == 2
    assert judgement.comparison.worse_mean == pytest.approx(np.mean(kept))
    monkeypatch.setattr(seeds_module, "SEED_EVALUATIONS", folder)
    run = Run(out=tmp_path / "results", sizes=QUICK, quick=False, progress=False, use_cache=False, version="test")
    run.out.mkdir()
    body = seeds_module.seeds(run).body
    assert "**Undefined for a seed**" in body and "robust seed_2: impact_25_5 recovery_time" in body


def test_uneven_seeds_and_stray_folders_are_refused(tmp_path):
    folder = figures_folder(tmp_path)
    (folder / "mefa" / "seed_2" / "mefa_eval_impact_25_5.json").unlink()
    with pytest.raises(SeedFiguresError, match=r"^mefa seed_2: no impact_25_5 \(other seeds of mefa have it\)"):
        read_seed_figures(folder)
    folder = figures_folder(tmp_path / "second")
    (folder / "paloco" / "best").mkdir()
    with pytest.raises(SeedFiguresError, match="a seed folder is named seed_<S>"):
        read_seed_figures(folder)
    (folder / "paloco" / "best").rmdir()
    (folder / "mefa_old").mkdir()
    with pytest.raises(SeedFiguresError, match="not a line folder"):
        read_seed_figures(folder)
    with pytest.raises(SeedFiguresError, match="no such folder"):
        read_seed_figures(tmp_path / "absent")


def test_the_command_refuses_a_bad_seed_folder_in_one_line_before_any_work(tmp_path, monkeypatch, capsys):
    from analysis.paper.__main__ import main

    folder = figures_folder(tmp_path)
    set_figure(folder, "robust", 2, "impact_25_5", "success_rate", None)
    monkeypatch.setattr(seeds_module, "SEED_EVALUATIONS", folder)
    out = tmp_path / "results"
    with pytest.raises(SystemExit) as exit_:
        main(["seeds", "--out", str(out), "--no-progress"])
    assert exit_.value.code == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1
    assert (
        "error: robust seed_2: impact_25_5 success_rate is not a number (None in robust_eval_impact_25_5.json)"
        in (error[-1])
    )
    assert not out.exists()


# The teachers' blind ablations.


def write_teacher(folder, line, seed, case, condition="intact", hit_times=(3.0, 3.5), **figures):
    """One teacher evaluation file as evaluate_line.sh names it, with the given figures over defaults."""
    seed_folder = folder / line / f"seed_{seed}"
    seed_folder.mkdir(parents=True, exist_ok=True)
    if case == "side_force_40":
        record = {"survival_rate": 1.0, "mean_lateral_velocity": 0.1, "mean_yaw_rate": 0.05}
    else:
        record = {"success_rate": 1.0, "lateral_offset": 1.0, "recovery_time": 0.5, "height_offset": -0.01}
        record["per_trial"] = [{"hit_time": t, "success": True} for t in hit_times]
    if condition != "intact":
        record["blind"] = condition.removeprefix("blind_")
    record.update(figures)
    suffix = "" if condition == "intact" else f"_{condition}"
    (seed_folder / f"{line}_teacher_eval_{case}{suffix}.json").write_text(json.dumps(record))


def the_ablation(found, line, channel, case, figure):
    (match,) = [a for a in found if (a.line, a.channel, a.case, a.figure) == (line, channel, case, figure)]
    return match


def paloco_teacher_folder(tmp_path):
    """Three seeds of the PA-LOCO line's teacher at 16.6 N s: blinding force lengthens LO by 0.2, 0.3 and 0.25 m
    and lowers SR by 10, 12 and 11 points, blinding terrain shortens LO by 0.1, 0.15 and 0.12 m; RT never moves."""
    folder = tmp_path / "evaluations"
    intact_lo, intact_sr = (1.0, 1.4, 0.8), (1.0, 0.98, 0.96)
    for seed, (lo, sr, force, sr_drop, terrain) in enumerate(
        zip(intact_lo, intact_sr, (0.2, 0.3, 0.25), (0.10, 0.12, 0.11), (0.1, 0.15, 0.12))
    ):
        write_teacher(folder, "paloco", seed, "impact_16_6", lateral_offset=lo, success_rate=sr)
        write_teacher(
            folder, "paloco", seed, "impact_16_6", "blind_force", lateral_offset=lo + force, success_rate=sr - sr_drop
        )
        write_teacher(folder, "paloco", seed, "impact_16_6", "blind_terrain", lateral_offset=lo - terrain)
    return folder


def test_blinding_a_channel_that_lengthens_the_offset_on_every_seed_is_the_channel_helping(tmp_path):
    found = seeds_module.ablations(read_seed_figures(paloco_teacher_folder(tmp_path)))
    assert {(a.channel, a.figure) for a in found} == {
        (channel, figure) for channel in ("force", "terrain") for figure in ("success_rate", "lateral_offset")
    } | {(channel, "recovery_time") for channel in ("force", "terrain")}
    force = the_ablation(found, "paloco", "force", "impact_16_6", "lateral_offset")
    assert force.effects == pytest.approx({0: 0.2, 1: 0.3, 2: 0.25})
    # Effects 0.2, 0.3, 0.25: mean 0.25, sd 0.05, t = 0.25 / (0.05 / sqrt 3) = 8.66 on 2 degrees of freedom.
    assert (force.effect.n, force.effect.mean, force.effect.sd) == (3, pytest.approx(0.25), pytest.approx(0.05))
    half_width = 4.303 * 0.05 / math.sqrt(3)
    assert (force.effect.low, force.effect.high) == pytest.approx((0.25 - half_width, 0.25 + half_width), abs=1e-3)
    assert force.comparison.p_value == pytest.approx(2.0 * stats.t.sf(0.25 / (0.05 / math.sqrt(3)), 2), rel=1e-6)
    assert force.comparison.paired and force.verdict == "the channel helps"
    assert (force.comparison.better_mean, force.comparison.worse_mean) == pytest.approx((3.2 / 3, 3.95 / 3))
    # Reversed: blinding terrain shortens LO on every seed (mean -0.123 m), the channel hurts.
    terrain = the_ablation(found, "paloco", "terrain", "impact_16_6", "lateral_offset")
    assert terrain.effect.mean == pytest.approx(-0.37 / 3) and terrain.verdict == "the channel hurts"
    # SR is higher the better: blinding force costs 10-12 points, the channel helps.
    success = the_ablation(found, "paloco", "force", "impact_16_6", "success_rate")
    assert success.effect.mean == pytest.approx(-0.11) and success.verdict == "the channel helps"
    # RT the same intact and blinded on every seed: nothing to test.
    still = the_ablation(found, "paloco", "force", "impact_16_6", "recovery_time")
    assert still.effect.mean == 0.0 and math.isnan(still.comparison.p_value) and still.verdict == "not resolved"


def test_the_section_reports_the_ablations_per_seed_with_their_verdicts(tmp_path, monkeypatch):
    monkeypatch.setattr(seeds_module, "SEED_EVALUATIONS", paloco_teacher_folder(tmp_path))
    run = Run(out=tmp_path / "results", sizes=QUICK, quick=False, progress=False, use_cache=False, version="test")
    section = seeds(run)
    assert "**The teachers' privileged channels**" in section.body
    row = "| MEFA / PA-LOCO | force | MuJoCo 16.6 N s | LO (m) | 1.07 / 1.32 | +0.2, +0.3, +0.25 | +0.25 ["
    assert row in section.body
    assert "| MEFA / PA-LOCO | terrain | MuJoCo 16.6 N s | LO (m) |" in section.body
    assert "teachers' channels: 2 help, 1 hurt, 3 not resolved" in section.verdict
    table = list(csv.DictReader((run.out / "seeds_teachers.csv").open()))
    assert "seeds_teachers.csv" in section.files and len(table) == 6
    (force,) = [r for r in table if (r["channel"], r["figure"]) == ("force", "lateral_offset")]
    assert (force["verdict"], float(force["effect_mean"]), float(force["effect_seed_1"])) == (
        "the channel helps",
        pytest.approx(0.25),
        pytest.approx(0.3),
    )
    assert (force["n"], force["test"], force["teacher"]) == ("3", "paired t", "MEFA / PA-LOCO")


def test_the_side_forces_drift_is_judged_by_its_magnitude(tmp_path):
    # Blinded, the teacher drifts the other way and three times as fast: a signed "lower is better" would call that
    # the channel hurting.
    folder = tmp_path / "evaluations"
    for seed, (intact, blinded) in enumerate(((0.10, -0.30), (0.12, -0.33), (0.11, -0.29))):
        write_teacher(folder, "sefa", seed, "side_force_40", mean_lateral_velocity=intact)
        write_teacher(folder, "sefa", seed, "side_force_40", "blind_force", mean_lateral_velocity=blinded)
    (drift,) = seeds_module.ablations(read_seed_figures(folder))
    assert (drift.line, drift.channel, drift.case, drift.figure) == (
        "sefa",
        "force",
        "side_force_40",
        "mean_lateral_velocity",
    )
    assert drift.effects == pytest.approx({0: 0.20, 1: 0.21, 2: 0.18})
    assert drift.verdict == "the channel helps"


def test_one_seed_is_reported_with_n_1_and_not_resolved(tmp_path, monkeypatch):
    folder = tmp_path / "evaluations"
    write_teacher(folder, "robust", 4, "impact_25_5", lateral_offset=1.0)
    write_teacher(folder, "robust", 4, "impact_25_5", "blind_state", lateral_offset=1.25)
    found = seeds_module.ablations(read_seed_figures(folder))
    lo = the_ablation(found, "robust", "state", "impact_25_5", "lateral_offset")
    assert (lo.effect.n, lo.effect.mean, lo.effects) == (1, pytest.approx(0.25), {4: pytest.approx(0.25)})
    assert math.isnan(lo.effect.low) and math.isnan(lo.comparison.p_value) and lo.verdict == "not resolved"
    monkeypatch.setattr(seeds_module, "SEED_EVALUATIONS", folder)
    run = Run(out=tmp_path / "results", sizes=QUICK, quick=False, progress=False, use_cache=False, version="test")
    body = seeds(run).body
    row = (
        "| Robust | state | MuJoCo 25.5 N s | LO (m) | 1 / 1.25 | +0.25 | +0.25 (n=1) | - | not resolved | unknown (one"
    )
    assert row in body


def test_a_missing_or_bad_teacher_file_is_refused_naming_it(tmp_path):
    folder = paloco_teacher_folder(tmp_path)
    (folder / "paloco" / "seed_1" / "paloco_teacher_eval_impact_16_6_blind_force.json").unlink()
    message = r"^paloco seed_1: no paloco_teacher_eval_impact_16_6_blind_force.json \(other seeds of paloco have it\)$"
    with pytest.raises(SeedFiguresError, match=message):
        read_seed_figures(folder)
    folder = paloco_teacher_folder(tmp_path / "nan")
    write_teacher(folder, "paloco", 2, "impact_16_6", "blind_terrain", success_rate=None)
    with pytest.raises(
        SeedFiguresError,
        match=r"^paloco seed_2: teacher impact_16_6 blind_terrain success_rate is not a number \(None in "
        r"paloco_teacher_eval_impact_16_6_blind_terrain.json\)$",
    ):
        read_seed_figures(folder)
    folder = paloco_teacher_folder(tmp_path / "unpaired")
    write_teacher(folder, "paloco", 0, "impact_16_6", "blind_force", hit_times=(3.0, 3.7))
    with pytest.raises(SeedFiguresError, match=r"^paloco seed_0: teacher impact_16_6 blind_force: .* other trials"):
        read_seed_figures(folder)
    folder = paloco_teacher_folder(tmp_path / "misnamed")
    write_teacher(folder, "paloco", 0, "impact_16_6", "blind_force", blind="state")
    with pytest.raises(SeedFiguresError, match=r"says blind 'state', its name 'force'"):
        read_seed_figures(folder)
    folder = tmp_path / "no_intact"
    write_teacher(folder, "sefa", 0, "impact_25_5", "blind_force")
    with pytest.raises(SeedFiguresError, match=r"^sefa seed_0: teacher impact_25_5 blind_force: .* has no intact"):
        read_seed_figures(folder)


def test_the_command_refuses_a_missing_teacher_file_in_one_line(tmp_path, monkeypatch, capsys):
    from analysis.paper.__main__ import main

    folder = figures_folder(tmp_path)
    (folder / "robust" / "seed_0" / "robust_teacher_eval_impact_25_5_blind_terrain.json").unlink()
    monkeypatch.setattr(seeds_module, "SEED_EVALUATIONS", folder)
    with pytest.raises(SystemExit) as exit_:
        main(["seeds", "--out", str(tmp_path / "results"), "--no-progress"])
    error = capsys.readouterr().err.strip().splitlines()
    assert exit_.value.code == 2 and len(error) == 1
    assert "robust seed_0: no robust_teacher_eval_impact_25_5_blind_terrain.json (other seeds of robust" in error[0]


def test_the_example_teachers_give_their_documented_answers(tmp_path):
    found = seeds_module.ablations(read_seed_figures(figures_folder(tmp_path)))
    assert {a.line for a in found} == {"robust", "sefa", "paloco"}  # the MEFA line has no teacher of its own
    assert not any(a.line == "robust" and a.channel == "force" for a in found)
    verdicts = [a.verdict for a in found]
    counts = [verdicts.count(word) for word in ("the channel helps", "the channel hurts", "not resolved")]
    assert (len(found), counts) == (50, [14, 6, 30])
    for line in ("sefa", "paloco"):
        for case, scale in (("impact_16_6", 1.0), ("impact_25_5", 1.5)):
            force = the_ablation(found, line, "force", case, "lateral_offset")
            assert force.effect.mean == pytest.approx(0.25 * scale) and force.verdict == "the channel helps"
        assert the_ablation(found, line, "force", "side_force_40", "mean_lateral_velocity").effect.mean == (
            pytest.approx(0.19)
        )
    assert the_ablation(found, "robust", "terrain", "impact_16_6", "lateral_offset").verdict == "the channel hurts"
    assert the_ablation(found, "robust", "state", "impact_25_5", "recovery_time").verdict == "the channel helps"


def test_the_ship_rule_ranks_the_example_seeds_by_their_impact_score(tmp_path):
    from analysis.paper.seeds import ship_ranking

    ranking = ship_ranking(read_seed_figures(figures_folder(tmp_path)))
    assert [seeds[0][0] for seeds in (ranking["robust"], ranking["sefa"], ranking["paloco"])] == [1, 1, 0]
    # Robust seed 1 by hand: SR 1, LO 1.5 s - 0.005, RT 0.4 s - 0.01 at the scales s = 1, 1.5, 2.
    assert ranking["robust"][0][1] == pytest.approx(
        np.mean([1 - (1.5 * s - 0.005) / 2 - (0.4 * s - 0.01) / 2 for s in (1, 1.5, 2)])
    )
    assert "mefa" not in ranking  # the paloco line is scored by PA-LOCO and ships MEFA from the same seed


def test_the_ship_rule_breaks_a_tie_by_the_flat_speed_and_skips_a_seed_without_every_impact():
    from analysis.paper.seeds import ship_ranking

    impacts = {
        f"{case}.{name}": value
        for case in ("impact_16_6", "impact_25_5", "impact_35")
        for name, value in (("success_rate", 1.0), ("lateral_offset", 1.0), ("recovery_time", 1.0))
    }
    figures = {
        "sefa": {
            0: {**impacts, "flat.mean_forward_velocity": 0.90},
            1: {**impacts, "flat.mean_forward_velocity": 1.02},
            2: {k: v for k, v in impacts.items() if not k.startswith("impact_35")},
        }
    }
    assert [seed for seed, _, _ in ship_ranking(figures)["sefa"]] == [1, 0]


def test_the_example_seeds_ship_the_first_ranked_seed_whose_policies_all_pass_their_ship_check(tmp_path):
    from analysis.paper.seeds import read_ship_checks, ship_pick, ship_ranking

    folder = figures_folder(tmp_path)
    ranking = ship_ranking(read_seed_figures(folder))
    picks = ship_pick(ranking, read_ship_checks(folder))
    assert picks["robust"] == (1, "seed 1 ships")
    # PA-LOCO seed 0 ranks first and passed, but its MEFA (which ships with it) failed: the next seed ships.
    second = ranking["paloco"][1][0]
    assert picks["paloco"] == (second, f"seed {second} ships")
    assert picks["sefa"] == (None, "seed 1 is not ship-checked yet")


def test_the_pick_stops_at_an_unchecked_seed_and_keeps_the_shipped_policy_when_none_passes():
    from analysis.paper.seeds import ship_pick

    ranking = {"sefa": [(2, 0.5, 0.0), (0, 0.4, 0.0), (1, 0.3, 0.0)]}
    assert ship_pick(ranking, {"sefa": {2: False, 0: True, 1: True}})["sefa"] == (0, "seed 0 ships")
    # Seed 1 passed, but seed 0 above it is not checked: nothing is picked past it.
    assert ship_pick(ranking, {"sefa": {2: False, 1: True}})["sefa"] == (None, "seed 0 is not ship-checked yet")
    none = ship_pick(ranking, {"sefa": {2: False, 0: False, 1: False}})["sefa"]
    assert none == (None, "no seed passes its ship check: the line's shipped policies stay")


def test_a_ship_check_file_of_another_policy_is_refused(tmp_path):
    from analysis.paper.seeds import SeedFiguresError, read_ship_checks

    seed_folder = tmp_path / "robust" / "seed_0"
    seed_folder.mkdir(parents=True)
    (seed_folder / "robust_ship_check.json").write_text(json.dumps({"name": "sefa", "passed": True}))
    with pytest.raises(SeedFiguresError, match="not a ship check of robust"):
        read_ship_checks(tmp_path)
    (seed_folder / "robust_ship_check.json").write_text(json.dumps({"name": "robust", "passed": True}))
    assert read_ship_checks(tmp_path) == {"robust": {0: True}}
