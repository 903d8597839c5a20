"""What the experiments share: sizes, the output folder, the cache of finished cells, progress, tables."""

from __future__ import annotations

import csv
import hashlib
import json
import math
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

POLICIES = ("robust", "sefa", "mefa", "paloco")
"""The four deployable policies, in the paper's column order."""
POLICY_LABELS = {"robust": "Robust", "sefa": "SEFA", "mefa": "MEFA", "paloco": "PA-LOCO"}
POLICY_COLOURS = {"robust": "tab:grey", "sefa": "tab:orange", "mefa": "tab:blue", "paloco": "tab:red"}


@dataclass(frozen=True)
class Sizes:
    """How big each experiment is (trials, durations): FULL for the shipped results, QUICK for CI."""

    table5_trials: int
    """Drake pendulum trials per policy and mass (the issue asks for at least 50)."""
    mujoco_trials: int
    """MuJoCo impulse-protocol trials (worlds) per policy and impulse."""
    sweep_impulses: tuple[float, ...]
    """N s; lateral impulses of the sweep."""
    sweep_trials: int
    """Drake trials per policy and impulse."""
    kick_duration: float
    """s; the frontal-kick run (kick at 4 s)."""
    latent_trials: int
    """Constant-force runs per policy and force (t-SNE, heatmap), started at different gait phases."""
    force_duration: float
    """s of constant force per run; latents are sampled from 1 s after its start to its end."""
    outdoor_trials: int
    """Drake trials per outdoor scenario and policy."""
    tsne_iterations: int
    """Optimization iterations of each t-SNE embedding (scikit-learn's max_iter; 250 is its minimum)."""


FULL = Sizes(
    table5_trials=50,
    mujoco_trials=50,
    sweep_impulses=(10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0),
    sweep_trials=10,
    kick_duration=8.0,
    latent_trials=2,
    force_duration=6.0,
    outdoor_trials=10,
    tsne_iterations=1000,
)
QUICK = Sizes(
    table5_trials=2,
    mujoco_trials=2,
    sweep_impulses=(15.0, 35.0),
    sweep_trials=1,
    kick_duration=6.0,
    latent_trials=1,
    force_duration=2.0,
    outdoor_trials=1,
    tsne_iterations=250,
)


def code_version() -> str:
    """The git commit of this checkout ('+dirty' with uncommitted changes to the code), or 'unknown'."""
    root = Path(__file__).resolve().parents[2]
    try:
        commit = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--", "analysis", "paloco_drake", "training"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return commit + ("+dirty" if dirty else "")


@dataclass
class Run:
    """One invocation: where results go, how big, progress shown or not, and the cache of finished cells."""

    out: Path
    sizes: Sizes
    quick: bool
    progress: bool = True
    seed: int = 1
    use_cache: bool = True
    version: str = field(default_factory=code_version)
    jobs: int | None = 1
    """Worker processes for independent trials (None: one per available core; paloco_drake.parallel)."""
    _pool: object = field(default=None, init=False, repr=False)

    def map_trials(self, function: Callable, arguments: Sequence[tuple], bar, describe: Callable[[int], str]) -> list:
        """[function(*arguments[k])] run in run.jobs processes, the bar advanced as each trial finishes; a trial's
        failure is a paloco_drake.parallel.TrialFailed naming it. The per-trial results do not depend on jobs."""
        from paloco_drake.parallel import TrialPool

        if self._pool is None:
            self._pool = TrialPool(self.jobs)
        return self._pool.map(function, arguments, describe, on_result=lambda k, result: bar.update(1))

    def close(self) -> None:
        """Stops the trial workers, if any were started."""
        if self._pool is not None:
            self._pool.close()
            self._pool = None

    @property
    def cache_dir(self) -> Path:
        return self.out / "cache"

    def cached(self, kind: str, spec: dict, compute: Callable[[], object], encode=None, decode=None):
        """compute() for `spec`, or what an earlier run of the same spec and code stored (JSON).

        The cache file is keyed by the spec; it is reused only if it was made by the same code version
        (a '+dirty' version never reuses), so a result always comes from the code that reports it.
        """
        key = hashlib.sha1(json.dumps(spec, sort_keys=True).encode()).hexdigest()[:16]
        path = self.cache_dir / kind / f"{key}.json"
        reusable = self.use_cache and not self.version.endswith("+dirty") and self.version != "unknown"
        if reusable and path.is_file():
            stored = json.loads(path.read_text())
            if stored.get("spec") == spec and stored.get("version") == self.version:
                value = stored["value"]
                return decode(value) if decode is not None else value
        value = compute()
        path.parent.mkdir(parents=True, exist_ok=True)
        payload = {"spec": spec, "version": self.version, "value": encode(value) if encode is not None else value}
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(strict_json(payload)))
        tmp.replace(path)
        return value

    def progress_bar(self, total: int, description: str):
        from tqdm import tqdm

        return tqdm(total=total, desc=description, unit="trial", disable=not self.progress, file=sys.stderr)


def strict_json(value):
    """NaN and infinities as None, numpy scalars as Python numbers, recursively."""
    if isinstance(value, dict):
        return {key: strict_json(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json(item) for item in value]
    if isinstance(value, np.ndarray):
        return strict_json(value.tolist())
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def nan_if_none(values: Sequence) -> np.ndarray:
    return np.array([math.nan if value is None else value for value in values], dtype=float)


def write_csv(path: Path, rows: Sequence[dict]) -> None:
    """rows as a CSV with the keys of the first row as header (floats with 6 significant digits)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    columns = list(rows[0]) if rows else []
    for row in rows:
        columns += [key for key in row if key not in columns]
    with path.open("w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=columns)
        writer.writeheader()
        for row in rows:
            writer.writerow(
                {key: (f"{value:.6g}" if isinstance(value, float) else value) for key, value in row.items()}
            )


def read_csv(path: Path) -> list[dict]:
    with path.open() as file:
        return list(csv.DictReader(file))


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return "\n".join(lines)


@dataclass
class Section:
    """One experiment's part of RESULTS.md, and what made it."""

    name: str
    title: str
    body: str
    verdict: str
    files: list[str]
    wall_s: float = 0.0

    def markdown(self, run: Run) -> str:
        mode = "quick (reduced sizes)" if run.quick else "full"
        made = (
            f"_Made by `python -m analysis.paper {self.name}{' --quick' if run.quick else ''}` at code version "
            f"`{run.version}`, {mode} run, {self.wall_s:.0f} s; files: "
            + ", ".join(f"`{name}`" for name in self.files)
            + "._"
        )
        return f"## {self.title}\n\n{made}\n\n{self.body.strip()}\n\n**Verdict: {self.verdict}**\n"


class Timer:
    def __enter__(self):
        self.start = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.seconds = time.perf_counter() - self.start
        return False


def save_figure(figure, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=120, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(figure)


def asdict_sizes(sizes: Sizes) -> dict:
    return asdict(sizes)
