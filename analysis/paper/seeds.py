"""Experiment 8: the four lines over training seeds: each figure's mean and spread per line, the paper's claims as
orderings with a verdict from a test suited to few seeds, and how many seeds would resolve what is not resolved.

Input: a folder (SEED_EVALUATIONS, or any folder given to ``read_seed_figures``) with one folder per line, named
as the policy it ships (``robust``, ``sefa``, ``mefa``, ``paloco``; the MEFA line is the PA-LOCO line's student),
and in it one folder per seed, ``seed_<S>``, holding that seed's evaluation files as
``python -m training.evaluation.suite --policy POLICY --name LINE --out DIR/LINE/seed_S`` writes them
(``<name>_eval_<case>.json``), and where the Drake pendulum was run, the JSON line of ``python -m
paloco_drake.evaluate --protocol pendulum --pendulum-mass 2.2 --trials 50 --json`` saved beside them as
``<name>_eval_drake_pendulum_2_2.json`` (``_4_6`` for 4.6 kg). Every seed of a line must hold the same cases, and
every figure used must be a number: a NaN or null is refused with a one-line error naming the seed and figure, except
an impact mean over successful or recovered trials (LO, RT, HO) that is null because there were none: that figure is
undefined for that seed, left out of its means and tests, and named in the report (UNDEFINED_WITHOUT_TRIALS).

Statistics (scipy.stats), with the seed as the unit: per line, the mean over seeds with its Student t 95 %
interval; a claim "A better than B" is Welch's t-test across the two lines' seeds (no equal variances assumed), and
the residual's effect, PA-LOCO against MEFA, is the paired t-test over the seeds both have, since a seed's PA-LOCO is
that seed's MEFA with the residual added. A claim holds where the difference is in the claimed direction at p < 0.05,
is reversed where it is in the other at p < 0.05, and is not resolved otherwise. The seeds needed are the fewest
per line at which the same test, given the measured difference and spreads, would reach p < 0.05 with 80 % power
(the noncentral t).

The teachers' privileged channels: in the seed folders of the lines with a teacher of their own (robust, sefa,
paloco; the MEFA line's teacher is the paloco folder's), the line's teacher evaluated as
``experiments/controlled_replication/evaluate_line.sh`` does: ``<line>_teacher_eval_impact_16_6.json`` and
``_impact_25_5.json`` (``python -m training.evaluate --lateral-impulse I --trials 50 --json``) intact, and beside
each ``..._blind_<channel>.json`` (``--blind CHANNEL``, force, terrain, state; the robust teacher has no force), on
the same trials (their ``per_trial`` hit times must agree); for the teachers that sense forces,
``<line>_teacher_eval_side_force_40.json`` and ``..._side_force_40_blind_force.json`` (``--constant-force 0 40 0``).
The same rules hold: every seed of a line holds the same files, each figure is a number, and a blinded file needs
its intact one. Per line, channel, case and figure (SR, LO, RT; the side force's |vy|): the effect of blinding per
seed, blinded minus intact, its mean over seeds with the t interval, and the paired t-test over seeds of intact
against blinded: "the channel helps" where intact is better at p < 0.05, "the channel hurts" where blinded is,
"not resolved" otherwise (always with one seed).
"""

from __future__ import annotations

import json
import math
import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from analysis.paper.common import (
    POLICIES,
    POLICY_COLOURS,
    POLICY_LABELS,
    Run,
    Section,
    markdown_table,
    save_figure,
    write_csv,
)
from paloco_drake.models.go1.constants import LEG_NAMES

SEED_EVALUATIONS = Path("experiments/controlled_replication/evaluations")
"""Where the full run reads the per-seed evaluations (module docstring); --quick makes example ones instead."""
LINES = POLICIES
"""The four lines, in the paper's column order."""
SEED_FOLDER = re.compile(r"seed_(\d+)")
LEVEL = 0.95
"""Confidence level of the t intervals."""
ALPHA = 0.05
"""A claim is resolved (holds or reversed) at p below this."""
POWER = 0.8
"""The power the seeds-needed estimate asks for."""
MAX_SEEDS = 100
"""Seeds needed beyond this are reported as more than it."""

IMPACT_FIGURES = ("success_rate", "lateral_offset", "recovery_time", "height_offset")
PENDULUM_FIGURES = (
    *IMPACT_FIGURES,
    "first_strike_on_trunk_rate",
    *(f"{name}_first_strike_on_trunk" for name in IMPACT_FIGURES),
)
"""The Drake pendulum's: the impact figures over every trial, where the bob struck first, and the impact figures
over the trials whose first strike was on the trunk (paloco_drake.evaluate)."""
CASE_FIGURES: dict[str, tuple[str, ...]] = {
    "flat": (
        "survival_rate",
        "mean_forward_velocity",
        "mean_yaw_rate",
        "mean_trunk_height",
        "mean_foot_slip_speed",
        *(f"duty_factor_{leg}" for leg in LEG_NAMES),
    ),
    "flat_damping_2_friction_0_2": ("survival_rate", "mean_forward_velocity"),
    "impact_16_6": IMPACT_FIGURES,
    "impact_25_5": IMPACT_FIGURES,
    "impact_35": IMPACT_FIGURES,
    "drake_pendulum_2_2": PENDULUM_FIGURES,
    "drake_pendulum_4_6": PENDULUM_FIGURES,
    "command_range": ("commands_followed", "lowest_ratio"),
}
"""The figures read from each case's file (a case absent from every seed of a line is left out)."""
CASE_LABELS = {
    "flat": "flat, 1 m/s",
    "flat_damping_2_friction_0_2": "joints damping 2 + friction 0.2",
    "impact_16_6": "MuJoCo 16.6 N s",
    "impact_25_5": "MuJoCo 25.5 N s",
    "impact_35": "MuJoCo 35 N s",
    "drake_pendulum_2_2": "Drake pendulum 2.2 kg",
    "drake_pendulum_4_6": "Drake pendulum 4.6 kg",
    "side_force_40": "MuJoCo 40 N side force",
    "command_range": "joystick range (of 16 commands, each within 15 %)",
}
FIGURE_LABELS = {"success_rate": "SR", "lateral_offset": "LO (m)", "recovery_time": "RT (s)"}
HIGHER_IS_BETTER = {"success_rate": True, "lateral_offset": False, "recovery_time": False}
CLAIM_CASES = ("impact_16_6", "impact_25_5", "drake_pendulum_2_2", "drake_pendulum_4_6")
"""Where the paper's claims are checked: the MuJoCo impulses that stand for the bobs, and the Drake pendulum."""
ORDERINGS = (("paloco", "robust"), ("mefa", "robust"), ("mefa", "sefa"), ("paloco", "mefa"))
"""(better, worse): the paper's Table V orderings; PA-LOCO against MEFA is the residual's effect, paired by seed."""

TEACHER_LINES = ("robust", "sefa", "paloco")
"""The lines with a teacher of their own; the MEFA line's teacher is the PA-LOCO line's (the paloco folder's)."""
TEACHER_LABELS = {"robust": "Robust", "sefa": "SEFA", "paloco": "MEFA / PA-LOCO"}
CHANNELS = ("force", "terrain", "state")
"""The teachers' privileged channels, as training.evaluate --blind names them (the robust teacher has no force)."""
INTACT = "intact"
TEACHER_CASES: dict[str, tuple[str, ...]] = {
    "impact_16_6": IMPACT_FIGURES,
    "impact_25_5": IMPACT_FIGURES,
    "side_force_40": ("survival_rate", "mean_lateral_velocity", "mean_yaw_rate"),
}
"""The figures read from each teacher case's file, intact and blinded (every one must be a number)."""
ABLATION_FIGURES: dict[str, tuple[str, ...]] = {
    "impact_16_6": ("success_rate", "lateral_offset", "recovery_time"),
    "impact_25_5": ("success_rate", "lateral_offset", "recovery_time"),
    "side_force_40": ("mean_lateral_velocity",),
}
"""The figures each blinding is judged on; the side force's lateral velocity as its magnitude (less drift is
better whichever way it goes)."""
ABLATION_LABELS = {**FIGURE_LABELS, "mean_lateral_velocity": "abs(vy) (m/s)"}  # a "|" would split a table cell
ABLATION_HIGHER_IS_BETTER = {**HIGHER_IS_BETTER, "mean_lateral_velocity": False}
ABLATION_VERDICTS = {"holds": "the channel helps", "reversed": "the channel hurts", "not resolved": "not resolved"}
"""compare(intact, blinded)'s verdict in the words of an ablation: intact better is the channel helping."""


class SeedFiguresError(ValueError):
    """Per-seed evaluations that cannot be read as they are (a one-line message naming the seed and figure)."""


def case_figures(record: dict, case: str) -> dict[str, object]:
    """The figures CASE_FIGURES names, from one case's JSON (the flat walk's duty factors one per foot)."""
    values = dict(record)
    if "duty_factor" in values and isinstance(values["duty_factor"], list):
        values.update({f"duty_factor_{leg}": v for leg, v in zip(LEG_NAMES, values["duty_factor"])})
    return {name: values.get(name) for name in CASE_FIGURES[case]}


def read_record(path: Path) -> dict:
    try:
        record = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise SeedFiguresError(f"{path}: not a JSON evaluation ({error})") from None
    if not isinstance(record, dict):
        raise SeedFiguresError(f"{path}: not a JSON evaluation (not an object)")
    return record


UNDEFINED_WITHOUT_TRIALS = ("lateral_offset", "recovery_time", "height_offset")
"""Impact figures that are means over the successful trials (RT: the recovered ones): an evaluation with none writes
null for them. Such a figure is undefined for that seed, not an error: it is left out of that figure's means and
tests (which use the line's other seeds) and the report names it. Any other non-number is an error."""


def numbers(
    record: dict, named: dict[str, object], where: str, path: Path, undefined: list[str] | None = None
) -> dict[str, float]:
    """{figure: value} of `named`, each a finite number; a null UNDEFINED_WITHOUT_TRIALS figure is left out (and
    named in `undefined` as "<where> <figure>"); SeedFiguresError naming `where` (line, seed, case) and the figure
    for anything else that is not a finite number."""
    values = {}
    for name, value in named.items():
        if value is None and name in UNDEFINED_WITHOUT_TRIALS:
            if undefined is not None:
                undefined.append(f"{where} {name}")
            continue
        number = value if isinstance(value, (int, float)) and not isinstance(value, bool) else None
        if number is None or not math.isfinite(number):
            raise SeedFiguresError(f"{where} {name} is not a number ({value!r} in {path.name})")
        values[name] = float(number)
    return values


def teacher_file(line: str, case: str, condition: str) -> str:
    """The name evaluate_line.sh gives the line's teacher's evaluation of `case`, intact or blind_<channel>."""
    return f"{line}_teacher_eval_{case}{'' if condition == INTACT else '_' + condition}.json"


def trial_hit_times(record: dict) -> list | None:
    trials = record.get("per_trial")
    if not isinstance(trials, list):
        return None
    return [trial.get("hit_time") if isinstance(trial, dict) else None for trial in trials]


def read_teacher_figures(
    seed_folder: Path, line: str, files_present: set[str], undefined: list[str] | None = None
) -> dict[str, float]:
    """{"teacher.<case>.<condition>.<figure>": value} from the line's teacher's files in one seed folder (module
    docstring), the name of each file read added to `files_present`; SeedFiguresError for a figure that is not a
    number, a blinded file without its intact one, a file whose `blind` is not the channel its name says, or a
    blinded impact run on other trials than the intact one (the pairing by trial needs the same hits)."""
    values: dict[str, float] = {}
    for case, figures in TEACHER_CASES.items():
        intact_times = None
        for condition in (INTACT, *(f"blind_{channel}" for channel in CHANNELS)):
            path = seed_folder / teacher_file(line, case, condition)
            if not path.is_file():
                continue
            where = f"{line} {seed_folder.name}: teacher {case} {condition}"
            intact_path = seed_folder / teacher_file(line, case, INTACT)
            if condition != INTACT and not intact_path.is_file():
                raise SeedFiguresError(f"{where}: {path.name} has no intact {intact_path.name} beside it")
            record = read_record(path)
            channel = None if condition == INTACT else condition.removeprefix("blind_")
            if record.get("blind") != channel:
                raise SeedFiguresError(f"{where}: {path.name} says blind {record.get('blind')!r}, its name {channel!r}")
            files_present.add(path.name)
            named = {name: record.get(name) for name in figures}
            for name, value in numbers(record, named, where, path, undefined).items():
                values[f"teacher.{case}.{condition}.{name}"] = value
            times = trial_hit_times(record)
            if condition == INTACT:
                intact_times = times
            elif times is not None and intact_times is not None and times != intact_times:
                raise SeedFiguresError(
                    f"{where}: {path.name} has other trials than {intact_path.name} ({len(times)} against "
                    f"{len(intact_times)}, or other hit times): blinded and intact trials must pair up by index"
                )
    return values


def read_seed_figures(folder: Path, undefined: list[str] | None = None) -> dict[str, dict[int, dict[str, float]]]:
    """{line: {seed: {"<case>.<figure>": value}}} from `folder` (module docstring); SeedFiguresError if anything
    is not as it should be, before any statistic is computed. A figure undefined for a seed (UNDEFINED_WITHOUT_TRIALS)
    is absent from that seed's values and named in `undefined`."""
    folder = Path(folder)
    if not folder.is_dir():
        raise SeedFiguresError(f"{folder}: no such folder of per-seed evaluations")
    figures: dict[str, dict[int, dict[str, float]]] = {}
    for line_folder in sorted(path for path in folder.iterdir() if path.is_dir()):
        line = line_folder.name
        if line not in LINES:
            raise SeedFiguresError(f"{line_folder}: not a line folder (one of {', '.join(LINES)})")
        seeds: dict[int, dict[str, float]] = {}
        cases_of_seed: dict[int, set[str]] = {}
        for seed_folder in sorted(path for path in line_folder.iterdir() if path.is_dir()):
            match = SEED_FOLDER.fullmatch(seed_folder.name)
            if match is None:
                raise SeedFiguresError(f"{seed_folder}: a seed folder is named seed_<S>")
            seed = int(match.group(1))
            values: dict[str, float] = {}
            cases_of_seed[seed] = set()
            for case in CASE_FIGURES:
                # The line's own file only: a teacher's suite beside it (LINE_teacher_eval_...) is another policy.
                path = seed_folder / f"{line}_eval_{case}.json"
                if not path.is_file():
                    continue
                cases_of_seed[seed].add(case)
                record = read_record(path)
                where = f"{line} {seed_folder.name}: {case}"
                for name, value in numbers(record, case_figures(record, case), where, path, undefined).items():
                    values[f"{case}.{name}"] = value
            if line in TEACHER_LINES:
                values.update(read_teacher_figures(seed_folder, line, cases_of_seed[seed], undefined))
            seeds[seed] = values
        if not seeds:
            continue
        every = set.union(*cases_of_seed.values())
        for seed, cases in cases_of_seed.items():
            if cases != every:
                missing = sorted(every - cases)
                raise SeedFiguresError(f"{line} seed_{seed}: no {', '.join(missing)} (other seeds of {line} have it)")
        figures[line] = seeds
    if not figures:
        raise SeedFiguresError(f"{folder}: no line folder with seed folders in it")
    return figures


@dataclass(frozen=True)
class Spread:
    """A figure's mean over seeds, its standard deviation and Student t interval (NaN with one seed)."""

    n: int
    mean: float
    sd: float
    low: float
    high: float


def spread(values: np.ndarray, level: float = LEVEL) -> Spread:
    from scipy import stats

    values = np.asarray(values, dtype=float)
    n, mean = values.size, float(values.mean())
    if n < 2:
        return Spread(n, mean, math.nan, math.nan, math.nan)
    sd = float(values.std(ddof=1))
    if sd == 0.0:
        return Spread(n, mean, 0.0, mean, mean)
    low, high = stats.t.interval(level, n - 1, loc=mean, scale=sd / math.sqrt(n))
    return Spread(n, mean, sd, float(low), float(high))


def seeds_needed(difference: float, sds: tuple[float, ...], paired: bool) -> int | None:
    """The fewest seeds per line (2..MAX_SEEDS) at which a two-sided t-test at ALPHA reaches POWER for a true
    `difference` of means: Welch's with the lines' standard deviations `sds` (two), or the paired one with the
    standard deviation of the per-seed differences (one). None: no difference to find, or more than MAX_SEEDS."""
    from scipy import stats

    if not math.isfinite(difference) or difference == 0.0 or not all(math.isfinite(sd) for sd in sds):
        return None
    if all(sd == 0.0 for sd in sds):
        return 2  # no spread: two seeds each already show the difference
    for n in range(2, MAX_SEEDS + 1):
        if paired:
            standard_error, dof = sds[0] / math.sqrt(n), n - 1
        else:
            variances = [sd * sd / n for sd in sds]
            standard_error = math.sqrt(sum(variances))
            dof = sum(variances) ** 2 / sum(v * v / (n - 1) for v in variances)
        critical = stats.t.ppf(1.0 - ALPHA / 2.0, dof)
        shift = abs(difference) / standard_error
        power = stats.nct.sf(critical, dof, shift) + stats.nct.cdf(-critical, dof, shift)
        if power >= POWER:
            return n
    return None


@dataclass(frozen=True)
class Comparison:
    """Two lines' per-seed values of one figure, tested: is the first better than the second?"""

    better_mean: float
    worse_mean: float
    n_better: int
    n_worse: int
    """Seeds behind each mean (for a paired test, the seeds both lines have)."""
    paired: bool
    p_value: float
    """Two-sided p of the t-test (NaN with fewer than two seeds, or no spread and no difference)."""
    verdict: str
    """'holds', 'reversed' or 'not resolved'."""
    seeds_needed: int | None
    """Per line, for the test to resolve the measured difference (seeds_needed); None: none or > MAX_SEEDS."""


def compare(better: dict[int, float], worse: dict[int, float], higher_is_better: bool, paired: bool) -> Comparison:
    """Whether the line with per-seed values `better` ({seed: value}) beats the one with `worse`: Welch's t-test
    across seeds, or with `paired` the paired t-test over the seeds both have."""
    from scipy import stats

    if paired:
        common = sorted(set(better) & set(worse))
        a, b = np.array([better[s] for s in common]), np.array([worse[s] for s in common])
    else:
        a, b = np.array(list(better.values()), dtype=float), np.array(list(worse.values()), dtype=float)
    difference = float(a.mean() - b.mean()) if a.size and b.size else math.nan
    p_value, needed = math.nan, None
    if min(a.size, b.size) >= 2:
        with np.errstate(all="ignore"), warnings.catch_warnings():
            # Identical values (every seed at 100 %) make scipy warn of precision loss; their p is NaN or exact.
            warnings.simplefilter("ignore", RuntimeWarning)
            result = stats.ttest_rel(a, b) if paired else stats.ttest_ind(a, b, equal_var=False)
        p_value = float(result.pvalue)
        sds = (float((a - b).std(ddof=1)),) if paired else (float(a.std(ddof=1)), float(b.std(ddof=1)))
        needed = seeds_needed(difference, sds, paired)
    if math.isfinite(p_value) and p_value < ALPHA:
        right_way = difference > 0.0 if higher_is_better else difference < 0.0
        verdict = "holds" if right_way else "reversed"
    else:
        verdict = "not resolved"
    mean_a = float(a.mean()) if a.size else math.nan
    mean_b = float(b.mean()) if b.size else math.nan
    return Comparison(mean_a, mean_b, int(a.size), int(b.size), paired, p_value, verdict, needed)


@dataclass(frozen=True)
class Judgement:
    """One of the paper's claims, "better beats worse on figure in case", over seeds."""

    case: str
    figure: str
    better: str
    worse: str
    comparison: Comparison


def claims(figures: dict[str, dict[int, dict[str, float]]]) -> list[Judgement]:
    """Every ORDERINGS claim on SR, LO and RT in every CLAIM_CASES case both lines have; PA-LOCO against MEFA
    paired by seed."""
    judgements = []
    for case in CLAIM_CASES:
        for figure in FIGURE_LABELS:
            key = f"{case}.{figure}"
            for better, worse in ORDERINGS:
                if better not in figures or worse not in figures:
                    continue
                a = {seed: values[key] for seed, values in figures[better].items() if key in values}
                b = {seed: values[key] for seed, values in figures[worse].items() if key in values}
                if not a or not b:
                    continue
                paired = (better, worse) == ("paloco", "mefa")
                comparison = compare(a, b, HIGHER_IS_BETTER[figure], paired)
                judgements.append(Judgement(case, figure, better, worse, comparison))
    return judgements


def claim_text(judgement: Judgement) -> str:
    relation = ">" if HIGHER_IS_BETTER[judgement.figure] else "<"
    label = FIGURE_LABELS[judgement.figure].split(" ")[0]
    return f"{label} {POLICY_LABELS[judgement.better]} {relation} {POLICY_LABELS[judgement.worse]}"


@dataclass(frozen=True)
class Ablation:
    """One teacher with one privileged channel blinded, against itself intact, on one figure of one case, over the
    line's seeds."""

    line: str
    channel: str
    case: str
    figure: str
    effects: dict[int, float]
    """Per seed: blinded minus intact (the side force's |vy| blinded minus |vy| intact)."""
    effect: Spread
    """The effects' mean over seeds with its t interval."""
    comparison: Comparison
    """Intact (compare's `better`) against blinded, the paired t-test over seeds."""

    @property
    def verdict(self) -> str:
        return ABLATION_VERDICTS[self.comparison.verdict]


def ablations(figures: dict[str, dict[int, dict[str, float]]]) -> list[Ablation]:
    """Per teacher line, case, channel and ABLATION_FIGURES figure that its seeds were evaluated on intact and
    blinded: the effect of blinding and its paired t-test over seeds (a seed's blinded teacher is that seed's
    teacher, on the same trials)."""
    found = []
    for line in (line for line in TEACHER_LINES if line in figures):
        for case, judged in ABLATION_FIGURES.items():
            for channel in CHANNELS:
                for figure in judged:
                    intact_key = f"teacher.{case}.{INTACT}.{figure}"
                    blinded_key = f"teacher.{case}.blind_{channel}.{figure}"
                    pairs = {
                        seed: (values[intact_key], values[blinded_key])
                        for seed, values in sorted(figures[line].items())
                        if intact_key in values and blinded_key in values
                    }
                    if not pairs:
                        continue
                    measure = abs if figure == "mean_lateral_velocity" else float
                    intact = {seed: measure(pair[0]) for seed, pair in pairs.items()}
                    blinded = {seed: measure(pair[1]) for seed, pair in pairs.items()}
                    effects = {seed: blinded[seed] - intact[seed] for seed in pairs}
                    comparison = compare(intact, blinded, ABLATION_HIGHER_IS_BETTER[figure], paired=True)
                    effect = spread(np.array(list(effects.values())))
                    found.append(Ablation(line, channel, case, figure, effects, effect, comparison))
    return found


def ablation_rows(found: list[Ablation]) -> list[dict]:
    """seeds_teachers.csv: per ablation, the means, the effect's spread, the test, and each seed's effect."""
    return [
        {
            "line": a.line,
            "teacher": TEACHER_LABELS[a.line],
            "channel": a.channel,
            "case": a.case,
            "figure": "abs_mean_lateral_velocity" if a.figure == "mean_lateral_velocity" else a.figure,
            "n": a.effect.n,
            "intact_mean": a.comparison.better_mean,
            "blinded_mean": a.comparison.worse_mean,
            "effect_mean": a.effect.mean,
            "effect_sd": a.effect.sd,
            "effect_low": a.effect.low,
            "effect_high": a.effect.high,
            "test": "paired t",
            "p_value": a.comparison.p_value,
            "verdict": a.verdict,
            "seeds_needed": a.comparison.seeds_needed,
            **{f"effect_seed_{seed}": value for seed, value in a.effects.items()},
        }
        for a in found
    ]


EXAMPLE_WOBBLE = {
    "robust": (0.6, -1.0, 0.4),
    "sefa": (-0.5, 0.8, -0.3),
    "mefa": (1.0, -0.4, -0.6),
    "paloco": (-0.7, 0.1, 0.6),
}
"""Each line's small per-seed departures (times a scale) in the example figures, so that no spread is zero."""


SHIP_SCORE_CASES = ("impact_16_6", "impact_25_5", "impact_35")
"""The MuJoCo impacts the ship rule scores (experiments/controlled_replication/README.md)."""
SHIPPED_FROM_LINE = {"robust": ("robust",), "sefa": ("sefa",), "paloco": ("paloco", "mefa")}
"""Per pipeline line, the policies that ship from its picked seed, the one whose score picks it first: the paloco line
ships its residual (PA-LOCO) and, from the same seed, its student (MEFA), since the shipped PA-LOCO's student is the
shipped MEFA."""
SHIP_LINES = {line: policies[0] for line, policies in SHIPPED_FROM_LINE.items()}
"""Per pipeline line, the policy whose score picks its seed."""


def ship_score(values: dict[str, float]) -> float | None:
    """One seed's score under the ship rule: the mean over SHIP_SCORE_CASES of SR - LO / 2 m - RT / 2 s; None where
    a figure is missing or undefined (the seed cannot be ranked)."""
    terms = []
    for case in SHIP_SCORE_CASES:
        figures = [values.get(f"{case}.{name}") for name in ("success_rate", "lateral_offset", "recovery_time")]
        if any(value is None or not math.isfinite(value) for value in figures):
            return None
        success_rate, lateral_offset, recovery_time = figures
        terms.append(success_rate - lateral_offset / 2.0 - recovery_time / 2.0)
    return float(np.mean(terms))


def ship_ranking(figures: dict[str, dict[int, dict[str, float]]]) -> dict[str, list[tuple[int, float, float]]]:
    """Per pipeline line (SHIP_LINES), its rankable seeds as (seed, score, |vx - 1| on flat ground), best first:
    the higher score, ties to the smaller |vx - 1|. The regressions the rule also asks for are run on the pick."""
    ranking = {}
    for line, policy in SHIP_LINES.items():
        rows = []
        for seed, values in figures.get(policy, {}).items():
            score = ship_score(values)
            if score is not None:
                rows.append((seed, score, abs(values.get("flat.mean_forward_velocity", math.nan) - 1.0)))
        if rows:
            ranking[line] = sorted(rows, key=lambda row: (-row[1], row[2]))
    return ranking


SHIP_CHECK_FILE = "{policy}_ship_check.json"
"""In a policy's seed folder: the JSON line of ``python -m training.evaluation.ship_check --name POLICY --json``."""


def read_ship_checks(folder: Path) -> dict[str, dict[int, bool]]:
    """{policy: {seed: passed}} from the ship-check files in `folder`'s seed folders (SHIP_CHECK_FILE); a seed without
    one is absent. SeedFiguresError for a file that is not a ship check of that policy."""
    checks: dict[str, dict[int, bool]] = {}
    for line_folder in sorted(path for path in Path(folder).iterdir() if path.is_dir() and path.name in LINES):
        for seed_folder in sorted(line_folder.iterdir()):
            match = SEED_FOLDER.fullmatch(seed_folder.name)
            path = seed_folder / SHIP_CHECK_FILE.format(policy=line_folder.name)
            if match is None or not path.is_file():
                continue
            record = read_record(path)
            if record.get("name") != line_folder.name or not isinstance(record.get("passed"), bool):
                raise SeedFiguresError(
                    f"{path}: not a ship check of {line_folder.name} (its 'name' must be {line_folder.name!r} and "
                    "'passed' true or false)"
                )
            checks.setdefault(line_folder.name, {})[int(match.group(1))] = record["passed"]
    return checks


def ship_pick(
    ranking: dict[str, list[tuple[int, float, float]]], checks: dict[str, dict[int, bool]]
) -> dict[str, tuple[int | None, str]]:
    """Per line of `ranking`, the seed that ships and why: down the ranking, the first seed at which every policy of
    SHIPPED_FROM_LINE passed its ship check. A seed not yet checked stops the walk (nothing is picked past it), and
    a line none of whose seeds passes keeps its shipped policies."""
    picks = {}
    for line, seeds in ranking.items():
        picks[line] = (None, "no seed passes its ship check: the line's shipped policies stay")
        for seed, _, _ in seeds:
            results = [checks.get(policy, {}).get(seed) for policy in SHIPPED_FROM_LINE[line]]
            if any(result is None for result in results):
                picks[line] = (None, f"seed {seed} is not ship-checked yet")
                break
            if all(results):
                picks[line] = (seed, f"seed {seed} ships")
                break
    return picks


def ship_check_cell(line: str, seed: int, checks: dict[str, dict[int, bool]]) -> str:
    words = {True: "passed", False: "failed", None: "not run"}
    return ", ".join(
        f"{POLICY_LABELS[policy]} {words[checks.get(policy, {}).get(seed)]}" for policy in SHIPPED_FROM_LINE[line]
    )


def ship_table(ranking: dict[str, list[tuple[int, float, float]]], checks: dict[str, dict[int, bool]]) -> str:
    rows = [
        [
            POLICY_LABELS[SHIP_LINES[line]],
            str(rank + 1),
            f"seed {seed}",
            f"{score:.3f}",
            f"{speed_error:.3f}",
            ship_check_cell(line, seed, checks),
        ]
        for line, seeds in ranking.items()
        for rank, (seed, score, speed_error) in enumerate(seeds)
    ]
    table = markdown_table(["line (scored policy)", "rank", "seed", "score", "abs(vx - 1) flat", "ship check"], rows)
    picks = ship_pick(ranking, checks)
    picked = (
        f"{POLICY_LABELS[SHIP_LINES[line]]} (of the {len(ranking[line])} seed(s) ranked so far): {why}"
        for line, (_, why) in picks.items()
    )
    return table + "\n\n" + "; ".join(picked)


def write_example_seed_evaluations(folder: Path) -> None:
    """Example per-seed evaluation files (not results), three seeds a line, whose claims' answers are known; for
    the --quick run.

    The 35 N s impact (no claim case) repeats 16.6 N s's figures at twice the scale, so that the ship rule ranks
    (ship_ranking): Robust seed 1 first (score -0.4175), SEFA seed 1, PA-LOCO seed 0. Every Robust, MEFA and PA-LOCO
    seed has a ship check that passed but MEFA seed 0's, which failed, and no SEFA seed has one, so that ship_pick
    picks Robust seed 1, PA-LOCO's second-ranked seed, and for SEFA nothing yet.

    In both MuJoCo impact claim cases: SR MEFA > SEFA holds (SEFA 60 +- 4 %, the others 100 %); LO and RT PA-LOCO < MEFA
    hold, paired by seed (a seed's PA-LOCO is its MEFA less 0.1 m and 0.1 s, while the seeds' LO spread over
    +-0.4 m, which hides the 0.1 m from a test across seeds); RT PA-LOCO < Robust, MEFA < Robust and MEFA < SEFA are
    reversed (Robust recovers in 0.4 s, SEFA in 1.0 s, MEFA in 1.2 s); every other claim is not resolved.

    The teachers (write_example_teacher_evaluations): in each impact case, blinding force (SEFA's and PA-LOCO's
    teachers) and state help (LO longer by 0.25 m and RT by 0.2 s, times 1.5 at 25.5 N s), blinding terrain hurts (LO
    shorter by 0.1 m, times 1.5), at 25.5 N s blinding force costs 10 % SR, the side force's |vy| is 0.19 m/s more
    with force blinded (it helps); every other effect is zero on average and not resolved: of the 50 ablations, 14
    "the channel helps", 6 "the channel hurts", 30 "not resolved".
    """
    seed_level = (-0.4, 0.0, 0.4)  # a seed's own LO level, shared by its MEFA and PA-LOCO
    for line in LINES:
        for seed, (level, wobble) in enumerate(zip(seed_level, EXAMPLE_WOBBLE[line])):
            seed_folder = Path(folder) / line / f"seed_{seed}"
            seed_folder.mkdir(parents=True, exist_ok=True)
            flat = {
                "survival_rate": 1.0,
                "mean_forward_velocity": 1.0 + 0.02 * wobble,
                "mean_yaw_rate": 0.01 * wobble,
                "mean_trunk_height": 0.32 + 0.01 * wobble,
                "mean_foot_slip_speed": 0.04,
                "duty_factor": [0.5, 0.5, 0.5, 0.5],
                "example": "made by analysis.paper.seeds.write_example_seed_evaluations, not a result",
            }
            damped = {"survival_rate": 1.0, "mean_forward_velocity": 0.9 + 0.02 * wobble}
            (seed_folder / f"{line}_eval_flat.json").write_text(json.dumps(flat))
            (seed_folder / f"{line}_eval_flat_damping_2_friction_0_2.json").write_text(json.dumps(damped))
            joystick = {"commands_followed": 16 - seed, "lowest_ratio": 0.85 + 0.01 * wobble}
            (seed_folder / f"{line}_eval_command_range.json").write_text(json.dumps(joystick))
            lateral_offset = {"robust": 1.5, "sefa": 1.8, "mefa": 1.2 + level, "paloco": 1.1 + level}[line]
            recovery_time = {"robust": 0.4, "sefa": 1.0, "mefa": 1.2, "paloco": 1.1}[line]
            success_rate = 0.6 + 0.04 * wobble if line == "sefa" else 1.0
            for case, scale in (("impact_16_6", 1.0), ("impact_25_5", 1.5), ("impact_35", 2.0)):
                impact = {
                    "success_rate": success_rate,
                    "lateral_offset": scale * lateral_offset + 0.005 * wobble,
                    "recovery_time": scale * recovery_time + 0.01 * wobble,
                    "height_offset": -0.01,
                }
                (seed_folder / f"{line}_eval_{case}.json").write_text(json.dumps(impact))
            if line in TEACHER_LINES:
                write_example_teacher_evaluations(seed_folder, line, level, wobble)
            if line != "sefa":
                check = {"name": line, "passed": not (line == "mefa" and seed == 0), "example": flat["example"]}
                (seed_folder / SHIP_CHECK_FILE.format(policy=line)).write_text(json.dumps(check))


EXAMPLE_BLINDING = {
    "force": {"lateral_offset": 0.25, "recovery_time": 0.0},
    "terrain": {"lateral_offset": -0.1, "recovery_time": 0.0},
    "state": {"lateral_offset": 0.0, "recovery_time": 0.2},
}
"""Each channel's effect of blinding in the example teacher files (blinded minus intact, times the impulse's scale;
each seed departs from it by its wobble times 0.02 m or 0.02 s, so every effect has a spread)."""


def write_example_teacher_evaluations(seed_folder: Path, line: str, level: float, wobble: float) -> None:
    """One seed's example teacher files, intact and blinded (write_example_seed_evaluations' docstring), with a
    short per_trial list whose hits the blinded files share."""

    def impact(success_rate: float, lateral_offset: float, recovery_time: float, blind: str | None) -> dict:
        # Two trials around the mean, at the same hit times in every file of the seed, as paired trials are.
        trials = [
            {
                "hit_time": 3.0 + 0.5 * index,
                "success": True,
                "lateral_offset": lateral_offset + departure_m,
                "recovery_time": recovery_time,
                "height_offset": -0.01,
            }
            for index, departure_m in enumerate((-0.05, 0.05))
        ]
        record = {
            "trials": len(trials),
            "success_rate": success_rate,
            "lateral_offset": lateral_offset,
            "recovery_time": recovery_time,
            "height_offset": -0.01,
            "per_trial": trials,
            "example": "made by analysis.paper.seeds.write_example_seed_evaluations, not a result",
        }
        return record if blind is None else {**record, "blind": blind}

    channels = CHANNELS if line != "robust" else ("terrain", "state")
    for case, scale in (("impact_16_6", 1.0), ("impact_25_5", 1.5)):
        lateral_offset, recovery_time = scale * 1.0 + 0.5 * level + 0.005 * wobble, scale * 0.5 + 0.01 * wobble
        path = seed_folder / teacher_file(line, case, INTACT)
        path.write_text(json.dumps(impact(1.0, lateral_offset, recovery_time, None)))
        for channel in channels:
            effect = EXAMPLE_BLINDING[channel]
            success_rate = 0.9 + 0.02 * wobble if (channel, case) == ("force", "impact_25_5") else 1.0
            blinded = impact(
                success_rate,
                lateral_offset + scale * effect["lateral_offset"] + 0.02 * wobble,
                recovery_time + scale * effect["recovery_time"] + 0.02 * wobble,
                channel,
            )
            (seed_folder / teacher_file(line, case, f"blind_{channel}")).write_text(json.dumps(blinded))
    if "force" in channels:
        for condition, vy in ((INTACT, 0.12 + 0.01 * wobble), ("blind_force", 0.31 + 0.02 * wobble)):
            record = {"survival_rate": 1.0, "mean_lateral_velocity": vy, "mean_yaw_rate": 0.07 + 0.01 * wobble}
            if condition != INTACT:
                record["blind"] = "force"
            (seed_folder / teacher_file(line, "side_force_40", condition)).write_text(json.dumps(record))


def seed_table(figures: dict[str, dict[int, dict[str, float]]]) -> tuple[list[dict], str]:
    """Per line and figure: seeds, mean, sd and t interval (rows for seeds.csv, and the markdown table)."""
    rows, table = [], []
    lines = [line for line in LINES if line in figures]
    keys = [f"{case}.{name}" for case, names in CASE_FIGURES.items() for name in names]
    for key in keys:
        cells = []
        for line in lines:
            values = [v[key] for v in figures[line].values() if key in v]
            if not values:
                cells.append("-")
                continue
            s = spread(np.array(values))
            rows.append({"line": line, "figure": key, **s.__dict__})
            interval = f" [{s.low:.3g}, {s.high:.3g}]" if math.isfinite(s.low) else ""
            sd = f" sd {s.sd:.2g}" if math.isfinite(s.sd) else ""
            cells.append(f"{s.mean:.3g}{interval}{sd} (n={s.n})")
        if any(cell != "-" for cell in cells):
            case, name = key.split(".")
            table.append([CASE_LABELS[case], name, *cells])
    header = ["case", "figure", *(POLICY_LABELS[line] for line in lines)]
    return rows, markdown_table(header, table)


def seeds_figure(figures: dict[str, dict[int, dict[str, float]]], path: Path) -> bool:
    """Per claim case (rows) and SR, LO, RT (columns): each seed a dot, the mean a bar with its t interval."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = [c for c in CLAIM_CASES if any(f"{c}.success_rate" in v for s in figures.values() for v in s.values())]
    if not cases:
        return False
    lines = [line for line in LINES if line in figures]
    figure, axes = plt.subplots(len(cases), 3, figsize=(12, 3.0 * len(cases)), layout="constrained", squeeze=False)
    for row, case in enumerate(cases):
        for column, name in enumerate(FIGURE_LABELS):
            axis, key = axes[row, column], f"{case}.{name}"
            scale = 100.0 if name == "success_rate" else 1.0
            for x, line in enumerate(lines):
                values = np.array([v[key] for v in figures[line].values() if key in v]) * scale
                if values.size == 0:
                    continue
                s = spread(values)
                error = [[s.mean - s.low], [s.high - s.mean]] if math.isfinite(s.low) else None
                axis.bar(x, s.mean, width=0.6, color=POLICY_COLOURS[line], alpha=0.35)
                axis.errorbar(x, s.mean, yerr=error, color="black", capsize=4, fmt="none")
                jitter = np.linspace(-0.12, 0.12, values.size) if values.size > 1 else np.zeros(1)
                axis.scatter(x + jitter, values, color=POLICY_COLOURS[line], edgecolor="black", zorder=3, s=22)
            axis.set_xticks(range(len(lines)), [POLICY_LABELS[line] for line in lines])
            axis.set_title(f"{CASE_LABELS[case]}: {FIGURE_LABELS[name].replace('SR', 'SR (%)')}", fontsize=9)
            axis.grid(alpha=0.3, axis="y")
    figure.suptitle("Per seed (dots), mean over seeds and its t 95 % interval (bar)")
    save_figure(figure, path)
    return True


def seeds_needed_cell(comparison: Comparison) -> str:
    """The "seeds needed" cell: '-' for a resolved test, else the seeds per line that would resolve it."""
    if comparison.verdict != "not resolved":
        return "-"
    if min(comparison.n_better, comparison.n_worse) < 2:
        return "unknown (one seed: no spread)"  # not "> MAX_SEEDS": seeds_needed has no spread to work from
    if comparison.seeds_needed is None:
        return "no difference" if comparison.better_mean == comparison.worse_mean else f"> {MAX_SEEDS}"
    return str(comparison.seeds_needed)


def ablation_counts(found: list[Ablation]) -> str:
    words = {"help": "the channel helps", "hurt": "the channel hurts", "not resolved": "not resolved"}
    return ", ".join(f"{sum(a.verdict == verdict for a in found)} {word}" for word, verdict in words.items())


def teacher_table(found: list[Ablation]) -> str:
    """The section's "privileged channels" part: what it tests, and per teacher, channel, case and figure the
    effect of blinding per seed and over seeds with its verdict."""
    if not found:
        return (
            "No teacher evaluations in the seed folders (`LINE_teacher_eval_<case>.json` and `..._blind_<channel>.json`"
            ", as `experiments/controlled_replication/evaluate_line.sh` writes them)."
        )

    def signed(value: float) -> str:
        # A mean of effects that cancel is 1e-17, not 0, in floating point; the table shows 3 digits anyway.
        return f"{round(value, 12) + 0.0:+.3g}"

    rows = []
    for a in found:
        k, e = (100.0 if a.figure == "success_rate" else 1.0), a.effect
        interval = f" [{signed(k * e.low)}, {signed(k * e.high)}]" if math.isfinite(e.low) else ""
        rows.append(
            [
                TEACHER_LABELS[a.line],
                a.channel,
                CASE_LABELS[a.case],
                ABLATION_LABELS[a.figure].replace("SR", "SR (%)"),
                f"{k * a.comparison.better_mean:.3g} / {k * a.comparison.worse_mean:.3g}",
                ", ".join(signed(k * value) for value in a.effects.values()),
                f"{signed(k * e.mean)}{interval} (n={e.n})",
                f"{a.comparison.p_value:.3g}" if math.isfinite(a.comparison.p_value) else "-",
                a.verdict,
                seeds_needed_cell(a.comparison),
            ]
        )
    lines = sorted({a.line for a in found}, key=TEACHER_LINES.index)
    seeds_of = ", ".join(f"{TEACHER_LABELS[line]} {max(a.effect.n for a in found if a.line == line)}" for line in lines)
    return (
        "Each line's teacher evaluated intact and with one privileged channel's input blinded (`training.evaluate "
        "--blind`), on the same trials; the MEFA line's teacher is PA-LOCO's, the Robust teacher has no force "
        "channel. Per seed the effect of blinding, blinded minus intact (SR in points, the 40 N side force's lateral "
        "velocity as its magnitude), its mean over seeds with the t 95 % interval, and the paired t-test of intact "
        "against blinded over seeds: 'the channel helps' / 'the channel hurts' where intact / blinded is better at "
        f"p < {ALPHA}, 'not resolved' otherwise (one seed: always). Seeds: {seeds_of}.\n\n"
        + markdown_table(
            [
                "teacher",
                "blinded",
                "case",
                "figure",
                "intact / blinded",
                "effect per seed",
                "mean effect [t 95 %]",
                "p",
                "verdict",
                "seeds needed",
            ],
            rows,
        )
    )


def seeds(run: Run) -> Section:
    if run.quick:
        source = run.out / "seeds_example"
        write_example_seed_evaluations(source)
        origin = (
            f"**Quick run: example per-seed figures made by `write_example_seed_evaluations` into `{source.name}/`, "
            "not results**; their answers are known (its docstring)."
        )
    else:
        source = SEED_EVALUATIONS
        origin = f"Per-seed evaluations from `{source}`."
        if not source.is_dir():
            body = (
                f"No per-seed evaluations in `{source}` yet. Each line's seeds go to `{source}/LINE/seed_S/`, written "
                "by `python -m training.evaluation.suite --policy POLICY --name LINE --out ...` (and the Drake "
                "pendulum's `python -m paloco_drake.evaluate ... --json` as `LINE_eval_drake_pendulum_2_2.json`; the "
                "teachers' blind ablations as `LINE_teacher_eval_...json`): "
                "`experiments/controlled_replication/evaluate_line.sh` writes them all."
            )
            return Section("seeds", "8. The lines over seeds", body, f"not run (no {source} yet)", [])
    undefined: list[str] = []
    figures = read_seed_figures(source, undefined)
    rows, table = seed_table(figures)
    write_csv(run.out / "seeds.csv", rows)
    judgements = claims(figures)
    claim_rows = [
        {
            "case": j.case,
            "figure": j.figure,
            "better": j.better,
            "worse": j.worse,
            "claim": claim_text(j),
            "test": "paired t" if j.comparison.paired else "Welch t",
            **{k: v for k, v in j.comparison.__dict__.items() if k != "paired"},
        }
        for j in judgements
    ]
    write_csv(run.out / "seeds_claims.csv", claim_rows)
    found = ablations(figures)
    if found:
        write_csv(run.out / "seeds_teachers.csv", ablation_rows(found))
    has_figure = seeds_figure(figures, run.out / "seeds.png")
    ranking = ship_ranking(figures)
    checks = read_ship_checks(source)

    scale = {"success_rate": 100.0, "lateral_offset": 1.0, "recovery_time": 1.0}
    claim_table = markdown_table(
        ["case", "claim", "means", "test", "p", "verdict", "seeds needed"],
        [
            [
                CASE_LABELS[j.case],
                claim_text(j),
                f"{scale[j.figure] * c.better_mean:.3g} vs {scale[j.figure] * c.worse_mean:.3g} (n={c.n_better}, "
                f"{c.n_worse})",
                "paired t" if c.paired else "Welch t",
                f"{c.p_value:.3g}" if math.isfinite(c.p_value) else "-",
                c.verdict,
                seeds_needed_cell(c),
            ]
            for j, c in ((j, j.comparison) for j in judgements)
        ],
    )
    ablation_table = teacher_table(found)
    counts = {
        word: sum(j.comparison.verdict == word for j in judgements) for word in ("holds", "reversed", "not resolved")
    }
    if judgements and counts["holds"] == len(judgements):
        word = "reproduced"
    elif counts["holds"] == 0:
        word = "not reproduced"
    else:
        word = "partly reproduced"
    seeds_per_line = ", ".join(f"{POLICY_LABELS[line]} {len(figures[line])}" for line in LINES if line in figures)
    word += (
        f" ({counts['holds']} of {len(judgements)} orderings hold at p < {ALPHA}, {counts['reversed']} reversed, "
        f"{counts['not resolved']} not resolved; seeds: {seeds_per_line}"
        + (f"; teachers' channels: {ablation_counts(found)}" if found else "")
        + ("; example figures, not results)" if run.quick else ")")
    )
    body = (
        origin + " The seed is the unit: per line the mean over seeds with its Student t 95 % interval and standard "
        "deviation; a claim is Welch's t-test across seeds, PA-LOCO against MEFA (the residual's effect) the paired "
        f"t-test by seed. 'holds' / 'reversed': the difference lies in / against the claimed direction at p < {ALPHA}; "
        f"'not resolved' otherwise, with the seeds per line that would resolve it at {POWER:.0%} power given the "
        "measured difference and spread (`analysis/paper/seeds.py`).\n\n"
        + ("![seeds](seeds.png)\n\n" if has_figure else "")
        + "**The paper's claims over seeds**\n\n"
        + claim_table
        + "\n\n**The teachers' privileged channels**\n\n"
        + ablation_table
        + "\n\n**The ship rule's ranking** (`experiments/controlled_replication/README.md`: per line the seeds by the "
        "mean over 16.6 / 25.5 / 35 N s of SR - LO / 2 m - RT / 2 s, ties to the smaller abs(vx - 1) on flat ground; "
        "the first whose policies pass `python -m training.evaluation.ship_check` ships; the paloco line is "
        "scored by PA-LOCO and ships MEFA from the same seed)\n\n"
        + (ship_table(ranking, checks) if ranking else "No seed has all three impacts yet.")
        + "\n\n**Per line: mean [t 95 % interval] sd (seeds)**\n\n"
        + table
        + (
            "\n\n**Undefined for a seed** (no successful trial, or for RT none recovered: the evaluation wrote "
            "null; each is left out of that figure's mean and tests, which use the line's other seeds): "
            + "; ".join(undefined)
            if undefined
            else ""
        )
    )
    files = ["seeds.csv", "seeds_claims.csv"] + (["seeds_teachers.csv"] if found else [])
    files += ["seeds.png"] if has_figure else []
    return Section("seeds", "8. The lines over seeds: the paper's claims with intervals", body, word, files)
