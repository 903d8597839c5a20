"""analysis.paper's seeds experiment on hand-made per-seed figures whose answers are known."""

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


def set_figure(folder, line, seed, case, name, value):
    path = folder / line / f"seed_{seed}" / f"{line}_eval_{case}.json"
    record = json.loads(path.read_text())
    record[name] = value
    path.write_text(json.dumps(record))


@pytest.mark.parametrize("value", [None, math.nan, "0.5"])
def test_a_figure_that_is_not_a_number_is_refused_naming_the_seed_and_figure(tmp_path, value):
    folder = figures_folder(tmp_path)
    set_figure(folder, "paloco", 1, "impact_16_6", "lateral_offset", value)
    with pytest.raises(SeedFiguresError, match=r"^paloco seed_1: impact_16_6 lateral_offset is not a number"):
        read_seed_figures(folder)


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
    set_figure(folder, "robust", 2, "impact_25_5", "recovery_time", None)
    monkeypatch.setattr(seeds_module, "SEED_EVALUATIONS", folder)
    out = tmp_path / "results"
    with pytest.raises(SystemExit) as exit_:
        main(["seeds", "--out", str(out), "--no-progress"])
    assert exit_.value.code == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1
    assert (
        "error: robust seed_2: impact_25_5 recovery_time is not a number (None in robust_eval_impact_25_5.json)"
        in (error[-1])
    )
    assert not out.exists()
