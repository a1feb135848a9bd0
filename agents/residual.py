"""Residual learning: the agent's action is added to an analytic controller's, same mode."""

from __future__ import annotations

import gymnasium as gym
import numpy as np


class ResidualAction(gym.Wrapper):
    """Action = clip(controller action + ``scale`` * agent action, -1, 1).

    The controller (:func:`agents.policies.analytic_policy` ``controller``: "thesis" or
    "lean") sees the same observation the agent does, in the env's action mode, so training
    starts from the analytic controller (a zero residual reproduces it exactly).  ``info``
    gains ``base_action``.
    """

    def __init__(self, env: gym.Env, controller: str = "lean", scale: float = 0.3) -> None:
        from agents.policies import analytic_policy

        super().__init__(env)
        if not (np.isfinite(scale) and scale > 0):
            raise ValueError(f"residual scale must be > 0, got {scale!r}")
        self.controller_name = controller
        self.controller = analytic_policy(controller, env)
        self.scale = float(scale)
        self._obs = None
        self._state = None
        self._start = True

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._obs, self._state, self._start = obs, None, True
        return obs, info

    def step(self, action):
        base, self._state = self.controller.predict(self._obs, self._state,
                                                    np.array([self._start]))
        self._start = False
        a = np.asarray(action, dtype=np.float64)
        if a.shape != base.shape:
            raise ValueError(f"action must have shape {base.shape}, got {a.shape}")
        total = np.clip(base + self.scale * a, -1.0, 1.0).astype(np.float32)
        obs, reward, terminated, truncated, info = self.env.step(total)
        self._obs = obs
        info["base_action"] = base
        return obs, reward, terminated, truncated, info
