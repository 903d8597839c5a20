"""``python -m analysis.paper --quick`` end to end: every file written, every table with its policies and hits."""

import csv
import re
import subprocess
import sys
from pathlib import Path

import pytest

from analysis.paper import EXPERIMENTS

ROOT = Path(__file__).resolve().parents[1]
EXPECTED_FILES = [
    "RESULTS.md",
    "table5.md",
    "table5.csv",
    "table5_trials.csv",
    "sweep.png",
    "sweep.csv",
    "sweep_thresholds.csv",
    "kick.png",
    "kick_paloco.csv",
    "kick_mefa.csv",
    "kick_summary.csv",
    "tsne.png",
    "tsne_embedding.csv",
    "tsne_knn.csv",
    "tsne_runs.csv",
    "heatmap.png",
    "heatmap.csv",
    "heatmap_signs.csv",
    "outdoor.png",
    "outdoor.csv",
    "residual.png",
    "residual.csv",
    "seeds.png",
    "seeds.csv",
    "seeds_claims.csv",
]
POLICIES = {"robust", "sefa", "mefa", "paloco"}


def rows(path: Path) -> list[dict]:
    with path.open() as file:
        return list(csv.DictReader(file))


@pytest.fixture(scope="module")
def quick_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("results")
    from analysis.paper.__main__ import main

    assert main(["--quick", "--no-progress", "--out", str(out)]) == 0
    return out


@pytest.mark.slow
def test_quick_writes_every_file(quick_out):
    missing = [name for name in EXPECTED_FILES if not (quick_out / name).is_file()]
    assert not missing
    for name in EXPECTED_FILES:
        assert (quick_out / name).stat().st_size > 0, name
    for name in EXPECTED_FILES:
        if name.endswith(".png"):
            assert (quick_out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name


@pytest.mark.slow
def test_results_has_a_section_and_a_verdict_per_experiment(quick_out):
    text = (quick_out / "RESULTS.md").read_text()
    assert "Not run into this folder yet" not in text
    assert text.count("**Verdict: ") == len(EXPERIMENTS)
    assert "not run" not in text.split("## Verdicts", 1)[1].split("## 1.", 1)[0]
    for verdict in text.split("**Verdict: ")[1:]:
        assert re.match(r"(reproduced|partly reproduced|not reproduced)\b", verdict), verdict[:80]


@pytest.mark.slow
def test_table5_has_the_four_policies_and_both_masses(quick_out):
    table = rows(quick_out / "table5.csv")
    drake = {(r["policy"], r["hit"]) for r in table if r["simulator"] == "drake"}
    assert drake == {(p, f"pendulum {m} kg") for p in POLICIES for m in (2.2, 4.6)}
    mujoco = {(r["policy"], r["hit"]) for r in table if r["simulator"] == "mujoco"}
    assert mujoco == {(p, f"impulse {j} N s") for p in POLICIES for j in (16.6, 25.5)}
    for row in table:
        assert 0.0 <= float(row["success_rate_low"]) <= float(row["success_rate"]) <= float(row["success_rate_high"])
    markdown = (quick_out / "table5.md").read_text()
    for heading in ("pendulum 2.2 kg", "pendulum 4.6 kg", "16.6 N s", "25.5 N s"):
        assert heading in markdown
    for label in ("Robust", "SEFA", "MEFA", "PA-LOCO"):
        assert label in markdown
    # The pendulum delivered an impulse in every Drake cell.
    assert all(float(r["delivered_impulse"]) > 5.0 for r in table if r["simulator"] == "drake")


@pytest.mark.slow
def test_the_other_tables_have_the_four_policies(quick_out):
    assert {r["policy"] for r in rows(quick_out / "sweep.csv")} == POLICIES
    assert {r["policy"] for r in rows(quick_out / "sweep_thresholds.csv")} == POLICIES
    outdoor = rows(quick_out / "outdoor.csv")
    assert {r["policy"] for r in outdoor} == POLICIES
    assert len({r["scenario"] for r in outdoor}) == 6
    knn = {(r["policy"], r["latent"]) for r in rows(quick_out / "tsne_knn.csv")}
    assert {("paloco_teacher", name) for name in ("l^F", "l^T", "l^S")} <= knn
    assert {("paloco", "l"), ("sefa", "l"), ("sefa_teacher", "l"), ("mefa", "l")} <= knn
    assert {r["component"] for r in rows(quick_out / "heatmap_signs.csv")} == {"l^F_1", "l^F_2", "l^F_3"}


@pytest.mark.slow
def test_one_experiment_alone_keeps_the_others_sections(quick_out):
    from analysis.paper.__main__ import main

    assert main(["residual", "--quick", "--no-progress", "--out", str(quick_out)]) == 0
    text = (quick_out / "RESULTS.md").read_text()
    assert text.count("**Verdict: ") == len(EXPERIMENTS)


@pytest.mark.parametrize(
    "arguments, message",
    [(["nonsense"], "unknown experiment 'nonsense'"), (["--out", "pyproject.toml"], "is not a folder")],
)
def test_bad_input_is_a_one_line_error(arguments, message):
    result = subprocess.run(
        [sys.executable, "-m", "analysis.paper", *arguments], cwd=ROOT, capture_output=True, text=True
    )
    assert result.returncode == 2
    assert message in result.stderr and len(result.stderr.strip().splitlines()) == 1
