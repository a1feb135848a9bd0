"""Recording an episode of each task with Gymnasium's RecordVideo (the ``video`` extra), as
the install page shows (issue 19)."""

from __future__ import annotations

import gymnasium as gym
import pytest

import nonholo_envs  # noqa: F401

pytest.importorskip("moviepy")

SHORT = {"nonholo/DiskTrack-v1": {"episode_seconds": 0.6},
         "nonholo/DiskPointToPoint-v1": {"t_f": 0.6, "t_f_range": None},
         "nonholo/CraneTransport-v1": {"t_f": 1.0}}


@pytest.mark.parametrize("env_id", list(SHORT))
def test_record_video_writes_an_episode(env_id, tmp_path):
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(gym.make(env_id, render_mode="rgb_array", **SHORT[env_id]),
                      str(tmp_path), name_prefix="episode", episode_trigger=lambda e: True)
    env.reset(seed=7000)
    done, frames = False, 0
    while not done:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        done, frames = terminated or truncated, frames + 1
    env.close()
    video = tmp_path / "episode-episode-0.mp4"
    assert frames >= 10 and video.is_file() and video.stat().st_size > 1000
