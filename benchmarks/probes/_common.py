"""What the probe scripts of this folder share (experiments, not part of the package)."""

from __future__ import annotations

from stable_baselines3.common.vec_env import VecNormalize


class NormalisedPolicy:
    """A model acting on observations normalised with its training statistics, in the
    ``predict`` interface that ``agents.compare.evaluate`` calls."""

    def __init__(self, model, venv: VecNormalize) -> None:
        self.model, self.venv = model, venv

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        action, state = self.model.predict(self.venv.normalize_obs(observation[None]),
                                           deterministic=deterministic)
        return action[0], state
