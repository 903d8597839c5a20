"""The README's set-up commands are the ones CI runs."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def readme_commands() -> list[str]:
    blocks = re.findall(r"```bash\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)
    return [line.strip() for block in blocks for line in block.splitlines() if "python3 -m venv" in line]


def test_readme_has_the_two_set_up_commands():
    install_and_run, install_and_test = readme_commands()
    assert "torch==2.13.0" in install_and_run and install_and_run.endswith("python -m paloco_drake.simulate")
    assert "torch==2.13.0" in install_and_test and "pytest" in install_and_test


def test_ci_runs_the_readme_test_command():
    _, install_and_test = readme_commands()
    assert install_and_test in (ROOT / ".ci" / "run").read_text().splitlines()
