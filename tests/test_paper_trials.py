"""analysis.paper's Drake trials: its impact figures are paloco_drake.evaluate's, the kick trace logs latents."""

import numpy as np
import pytest

from analysis.paper.common import QUICK, Run


def test_impact_figures_equal_paloco_drake_evaluate(tmp_path):
    from analysis.paper.trials import impact_figures, run_trial
    from paloco_drake.evaluate import Protocol, trial_scenario
    from paloco_drake.evaluate import run_trial as evaluate_trial
    from paloco_drake.policies import load_policy

    policy = load_policy("paloco")
    protocol = Protocol("lateral_impulse", impulse=25.5)
    hit_time = 4.37
    expected = evaluate_trial(policy, protocol, hit_time)
    record = run_trial(trial_scenario(protocol, hit_time), policy)
    figures = impact_figures(record.log, hit_time)
    for name in ("success", "lateral_offset", "recovery_time", "height_offset", "mean_forward_velocity"):
        assert figures[name] == pytest.approx(expected[name], nan_ok=True), name
    # The lateral velocity jump of a 25.5 N s pulse on the 12.7 kg Go1 is about 2 m/s (less what the legs resist).
    assert 1.0 < figures["velocity_jump"] < 2.5
    assert 0.25 < figures["height_after"] < 0.45


@pytest.fixture(scope="module")
def kick_traces(tmp_path_factory):
    from analysis.paper.kick import kick_trace

    run = Run(out=tmp_path_factory.mktemp("kick"), sizes=QUICK, quick=True, progress=False, use_cache=False)
    return kick_trace(run, "paloco")


def test_kick_latent_traces_have_one_sample_per_policy_step(kick_traces):
    from paloco_drake.evaluate import SAMPLE_PERIOD

    samples = int(round(QUICK.kick_duration / SAMPLE_PERIOD)) + 1
    assert kick_traces["time"].shape == (samples,)
    assert kick_traces["teacher_force_latent"].shape == (samples, 3)
    assert kick_traces["student_force_latent"].shape == (samples, 3)
    assert kick_traces["contact"].shape == (samples, 4)


def test_kick_latents_change_at_the_kick(kick_traces):
    from analysis.paper.kick import KICK_PULSE, KICK_TIME

    time = kick_traces["time"]
    before = (time >= KICK_TIME - 1.0) & (time < KICK_TIME)
    during = (time > KICK_TIME) & (time <= KICK_TIME + KICK_PULSE + 0.02)
    after = (time > KICK_TIME) & (time <= KICK_TIME + 0.5)
    teacher, student = kick_traces["teacher_force_latent"], kick_traces["student_force_latent"]
    # The teacher's E^F reads the true force: flat before the kick, a large change while it lasts.
    assert np.ptp(teacher[before], axis=0).max() < 0.05
    assert np.abs(teacher[during] - teacher[before].mean(axis=0)).max() > 1.0
    # The student estimates it from the history: it changes after the kick by far more than it wanders before.
    wander = np.abs(student[before] - student[before].mean(axis=0)).max()
    assert np.abs(student[after] - student[before].mean(axis=0)).max() > 3 * wander
    # The kick from the front slows the robot.
    assert kick_traces["forward_velocity"][after].min() < kick_traces["forward_velocity"][before].mean() - 0.5
