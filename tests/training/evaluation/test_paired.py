"""training.evaluation.paired: trial-by-trial differences of two impact evaluations, on hand-made figures."""

import json

import numpy as np
import pytest
from scipy import stats

from training.evaluation.paired import PairingError, main, paired_differences


def _evaluation(offsets, times, successes, hit_times=None) -> dict:
    hit_times = hit_times or [3.0 + 0.1 * k for k in range(len(offsets))]
    trials = [
        {"hit_time": h, "success": s, "lateral_offset": lo, "recovery_time": rt, "height_offset": 0.0}
        for h, s, lo, rt in zip(hit_times, successes, offsets, times)
    ]
    return {
        "trials": len(trials),
        "lateral_impulse": 16.6,
        "command": [1.0, 0.0, 0.0],
        "success_rate": float(np.mean(successes)),
        "per_trial": trials,
    }


def test_differences_are_over_the_trials_both_survived_with_the_paired_t_interval():
    intact = _evaluation([1.0, 1.2, 0.8, 5.0, 1.1], [0.5, 0.6, 0.4, 2.0, 0.5], [True, True, True, False, True])
    blind = _evaluation([1.5, 1.6, 1.4, 1.0, 1.4], [0.6, 0.75, 0.5, 0.5, 0.65], [True, True, True, True, True])
    result = paired_differences(intact, blind)
    assert result["both_succeeded"] == 4 and result["success_rate"] == [0.8, 1.0]
    offsets = result["lateral_offset"]
    difference = np.array([0.5, 0.4, 0.6, 0.3])  # trial 3 left out: the intact run fell there
    assert offsets["difference"] == pytest.approx(difference.mean()) and offsets["n"] == 4
    half_width = stats.t.ppf(0.975, 3) * difference.std(ddof=1) / 2
    assert offsets["interval"] == pytest.approx([difference.mean() - half_width, difference.mean() + half_width])
    assert offsets["p"] == pytest.approx(stats.ttest_1samp(difference, 0.0).pvalue)
    assert result["recovery_time"]["difference"] == pytest.approx((0.1 + 0.15 + 0.1 + 0.15) / 4)


def test_evaluations_of_other_trials_are_refused():
    a = _evaluation([1.0, 1.1], [0.5, 0.5], [True, True])
    with pytest.raises(PairingError, match="lateral_impulse"):
        paired_differences(a, {**a, "lateral_impulse": 25.5})
    with pytest.raises(PairingError, match="different times"):
        paired_differences(a, _evaluation([1.0, 1.1], [0.5, 0.5], [True, True], hit_times=[3.0, 3.7]))


def test_the_command_line_prints_one_line_errors(tmp_path, capsys):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text(json.dumps(_evaluation([1.0, 1.1, 0.9], [0.5, 0.5, 0.6], [True] * 3)))
    b.write_text(json.dumps({"survival_rate": 1.0}))
    assert main([str(a), str(b)]) == 2
    assert "not an impact evaluation" in capsys.readouterr().err
    b.write_text(json.dumps(_evaluation([1.2, 1.4, 1.0], [0.6, 0.6, 0.6], [True] * 3)))
    assert main([str(a), str(b), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["lateral_offset"]["difference"] == pytest.approx(0.2)


def test_an_evaluation_whose_trials_are_not_impact_trials_is_a_one_line_error(tmp_path, capsys):
    a = tmp_path / "a.json"
    good = _evaluation([1.0, 1.1], [0.5, 0.5], [True, True])
    broken_trials = (
        {**good, "per_trial": [{"success": True}, {"success": True}]},
        {**good, "per_trial": [1, 2]},
        {key: value for key, value in good.items() if key != "success_rate"},
    )
    for broken in broken_trials:
        a.write_text(json.dumps(broken))
        assert main([str(a), str(a)]) == 2
        error = capsys.readouterr().err
        assert error.startswith(f"error: {str(a)!r}: ") and error.count("\n") == 1, error


def test_a_difference_without_spread_has_no_p_and_a_point_interval():
    a = _evaluation([1.0, 1.1, 0.9], [0.5, 0.5, 0.6], [True] * 3)
    b = _evaluation([1.2, 1.3, 1.1], [0.5, 0.5, 0.6], [True] * 3)
    result = paired_differences(a, b)
    assert result["lateral_offset"]["interval"] == pytest.approx([0.2, 0.2]) and result["lateral_offset"]["p"] is None
    assert result["recovery_time"]["interval"] == [0.0, 0.0] and result["recovery_time"]["p"] is None


def test_the_offsets_parts_are_compared_where_both_evaluations_hold_them(capsys, tmp_path):
    a = _evaluation([1.0, 1.1, 0.9], [0.5, 0.5, 0.6], [True] * 3)
    b = _evaluation([1.2, 1.4, 1.0], [0.6, 0.6, 0.6], [True] * 3)
    assert "lateral_slide" not in paired_differences(a, b)  # files written before the parts were measured
    for trial, slide, turn in zip(a["per_trial"], [0.30, 0.32, 0.28], [0.05, 0.10, 0.00]):
        trial.update(lateral_slide=slide, heading_change=turn)
    assert "heading_change" not in paired_differences(a, b)  # only one of the two holds them
    for trial, slide, turn in zip(b["per_trial"], [0.25, 0.30, 0.26], [0.15, 0.22, 0.08]):
        trial.update(lateral_slide=slide, heading_change=turn)
    result = paired_differences(a, b)
    assert result["lateral_slide"]["difference"] == pytest.approx(np.mean([-0.05, -0.02, -0.02]))
    assert result["heading_change"]["difference"] == pytest.approx(np.mean([0.10, 0.12, 0.08]))
    (tmp_path / "a.json").write_text(json.dumps(a))
    (tmp_path / "b.json").write_text(json.dumps(b))
    assert main([str(tmp_path / "a.json"), str(tmp_path / "b.json")]) == 0
    assert "heading_change: 0.050 -> 0.150" in capsys.readouterr().out
