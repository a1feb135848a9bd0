"""`nonholo compare`'s honesty on constructed episodes: an early fall does not flatter the
errors, a runaway is reported as one, intervals and pairing are what they claim, and a model
evaluated away from its training kwargs is named."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from agents.compare import (
    EVAL_DEFAULTS,
    EpisodeRecord,
    _metrics,
    _summary,
    evaluation_kwargs,
    kwargs_notice,
    median_ci,
    paired,
    wilson,
)


def _env(env_id: str, **attrs):
    return SimpleNamespace(unwrapped=SimpleNamespace(spec=SimpleNamespace(id=env_id), **attrs))


def _infos(errors, **extra):
    return [{"tracking_error": e, "torque": np.zeros(3), **extra} for e in errors]


def test_an_early_fall_counts_its_remaining_steps_at_the_lost_bound():
    env = _env("nonholo/DiskTrack-v0", episode_seconds=1.0, dt=0.1, max_tracking_error=5.0)
    fell = _metrics(env, _infos([0.1, 0.1, 0.1]), [1.0], True, math.nan)
    assert fell["tracking_rmse"] == pytest.approx(math.sqrt((3 * 0.01 + 7 * 25.0) / 10))
    assert fell["tracking_rmse_run"] == pytest.approx(0.1)  # what the old metric reported
    assert fell["final_error"] == 5.0
    ran = _metrics(env, _infos([0.1] * 10), [1.0], False, math.nan)
    assert ran["tracking_rmse"] == pytest.approx(0.1) and ran["final_error"] == 0.1
    # without a bound the episode's own largest error stands for the lost steps
    free = _env("nonholo/DiskTrack-v0", episode_seconds=1.0, dt=0.1, max_tracking_error=None)
    m = _metrics(free, _infos([0.1, 2.0]), [1.0], True, math.nan)
    assert m["tracking_rmse"] == pytest.approx(math.sqrt((0.01 + 4.0 + 8 * 4.0) / 10))


def test_an_ended_point_to_point_episode_gets_no_progress_credited():
    env = _env("nonholo/DiskPointToPoint-v0")
    infos = [{"distance": 0.5, "torque": np.zeros(3)}]
    assert _metrics(env, infos, [], True, 3.0)["final_error"] == 3.0
    assert _metrics(env, infos, [], False, 3.0)["final_error"] == 0.5


def test_cost_is_summed_where_the_env_reports_it():
    env = _env("nonholo/CraneTransport-v0")
    infos = [{"torque": np.zeros(2), "violations": 0, "cost": c} for c in (0.0, 1.0, 0.5)]
    assert _metrics(env, infos, [], False, math.nan)["cost"] == 1.5


def _rec(seed, success, err, termination=None):
    return EpisodeRecord(seed, 1.0, success, 10, termination, {"tracking_rmse": err})


def test_summary_reports_medians_intervals_and_runaways():
    recs = [_rec(0, True, 0.1), _rec(1, True, 0.2), _rec(2, False, 4.0, "lost_reference"),
            _rec(3, False, 3.0, "fallen")]
    row = _summary("p", "nu", recs)
    assert row["success_rate"] == 0.5 and row["success_ci"] == list(wilson(2, 4))
    assert row["tracking_rmse"] == pytest.approx(np.median([0.1, 0.2, 4.0, 3.0]))
    assert row["tracking_rmse_mean"] == pytest.approx(np.mean([0.1, 0.2, 4.0, 3.0]))
    lo, hi = row["tracking_rmse_ci"]
    assert 0.1 <= lo <= row["tracking_rmse"] <= hi <= 4.0
    assert row["runaways"] == 1 and row["terminations"] == {"lost_reference": 1, "fallen": 1}


def test_median_interval_and_wilson():
    med, lo, hi = median_ci(np.arange(101.0))
    assert med == 50.0 and 35 < lo < 50 < hi < 65
    assert math.isnan(median_ci([math.nan])[0])
    assert wilson(10, 10)[1] == 1.0 and wilson(0, 10)[0] == 0.0
    lo, hi = wilson(5, 10)
    assert lo < 0.5 < hi and lo == pytest.approx(1 - hi)


def test_pairing_is_episode_by_episode():
    ref = [_rec(s, True, 1.0) for s in range(4)]
    other = [_rec(0, True, 0.5), _rec(1, False, 2.0), _rec(2, True, 0.5), _rec(9, True, 0.0)]
    pr = paired(ref, other, "tracking_rmse")
    assert pr["episodes"] == 3  # seed 9 has no partner
    assert pr["median_difference"] == -0.5 and pr["lower_fraction"] == pytest.approx(2 / 3)
    assert (pr["both"], pr["reference_only"], pr["other_only"], pr["neither"]) == (2, 1, 0, 0)


def test_a_model_evaluated_away_from_its_training_kwargs_is_named():
    assert kwargs_notice("m.zip", {"reference": "circle"}, {"reference": "circle"}) is None
    text = kwargs_notice("m.zip", {"rotor_penalty": [0.3, 0.5]}, {"reference": "line"})
    assert text.startswith("notice: m.zip is evaluated away from its training env kwargs")
    assert "reference: evaluated 'line', trained default" in text
    assert "rotor_penalty: evaluated default, trained [0.3, 0.5]" in text


def test_evaluations_bound_runaways_unless_the_caller_says_otherwise():
    assert EVAL_DEFAULTS["DiskTrack"]["max_tracking_error"] == 5.0
    assert evaluation_kwargs("nonholo/DiskTrack-v0")["max_tracking_error"] == 5.0
    assert evaluation_kwargs("nonholo/DiskTrack-v0", "nominal",
                             {"max_tracking_error": 1.0})["max_tracking_error"] == 1.0
    assert "max_tracking_error" not in evaluation_kwargs("nonholo/CraneTransport-v0")


def test_a_runaway_ends_as_lost_reference_in_a_real_evaluation():
    import gymnasium as gym

    import nonholo_envs  # noqa: F401
    from agents.compare import evaluate

    class Spin:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.array([1.0, 0.0, 0.0], dtype=np.float32), state

    env = gym.make("nonholo/DiskTrack-v0", action_mode="torque",
                   **evaluation_kwargs("nonholo/DiskTrack-v0", "nominal",
                                       {"max_tracking_error": 0.3}))
    (rec,) = evaluate(Spin(), env, [7000], record_traces=False)
    assert rec.termination == "lost_reference" and not rec.success
    assert rec.metrics["final_error"] == 0.3
    assert rec.metrics["tracking_rmse"] > rec.metrics["tracking_rmse_run"]


def test_policy_colours_are_fixed_across_runs():
    from agents._io import POLICY_COLORS, policy_color

    assert policy_color("lean") == POLICY_COLORS["lean"] != policy_color("thesis")
    learned = policy_color("zoo:disktrack-nu-ppo")
    assert learned == policy_color("zoo:disktrack-nu-ppo")  # a checksum, not the order
    assert learned not in POLICY_COLORS.values()
