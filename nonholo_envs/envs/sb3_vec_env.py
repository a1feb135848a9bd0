"""The batched core as a Stable-Baselines3 ``VecEnv`` (SB3 cannot consume a Gymnasium
``VectorEnv``).  Only this module imports SB3.

    from nonholo_envs.envs.sb3_vec_env import make_sb3_vec_env
    venv = make_sb3_vec_env("nonholo/DiskTrack-v0", n_envs=64, seed=0)   # VecMonitor'd
    model = PPO("MlpPolicy", venv)

It follows SB3's contract: ``reset()`` returns observations only (``reset_infos`` holds the
infos, seeds from ``seed()`` are used once), an ended episode resets within the same step with
``terminal_observation`` and ``TimeLimit.truncated`` in its info (whose other entries are the
final step's, e.g. ``is_success``), and ``get_attr`` / ``set_attr`` / ``env_method`` reach the
per-env templates (attributes such as ``dt``, ``action_scale``, ``action_mode``).  ``set_attr``
sets, per env and from that env's next reset, only what the batch honours per env
(:meth:`~nonholo_envs.envs.vector._BatchedVectorEnv.settable_attrs`: the plant's parameters and
their randomisation, the reference, the point-to-point target); any other attribute is refused
with a ValueError rather than ignored.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env import VecEnv, VecMonitor


class SB3VecEnv(VecEnv):
    """SB3 ``VecEnv`` over a batched env of :mod:`nonholo_envs.envs.vector`.

    Parameters
    ----------
    env_id : str
        Registered id, e.g. ``"nonholo/DiskTrack-v0"``.
    n_envs : int
        Number of environments.
    **env_kwargs
        The kwargs of ``gym.make(env_id, ...)``.
    """

    def __init__(self, env_id: str, n_envs: int, **env_kwargs: Any) -> None:
        self.venv = gym.make_vec(env_id, num_envs=n_envs, vectorization_mode="vector_entry_point",
                                 autoreset_mode=AutoresetMode.SAME_STEP, **env_kwargs)
        self.env_id = env_id
        base = self.venv.unwrapped
        super().__init__(n_envs, base.single_observation_space, base.single_action_space)
        self.render_mode = None
        self._actions: np.ndarray | None = None

    def reset(self):
        options = self._options[0] if self._options and self._options[0] else None
        obs, infos = self.venv.reset(seed=list(self._seeds), options=options)
        self.reset_infos = _entries(infos, self.num_envs)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        obs, rewards, terms, truncs, infos = self.venv.step(self._actions)
        dones = terms | truncs
        out = _entries(infos, self.num_envs)
        timeouts = (truncs & ~terms).tolist()
        ended = np.nonzero(dones)[0]
        finals = _entries(infos["final_info"], self.num_envs) if len(ended) else []
        for i in ended:
            self.reset_infos[i] = out[i]
            out[i] = finals[i]
            out[i]["terminal_observation"] = infos["final_obs"][i]
        for i, info in enumerate(out):
            info["TimeLimit.truncated"] = timeouts[i]
        return obs, rewards.astype(np.float32), dones, out

    def close(self) -> None:
        self.venv.close()

    def _targets(self, indices) -> list[gym.Env]:
        return [self.venv.unwrapped.envs[i] for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        if attr_name == "spec":
            return [gym.spec(self.env_id) for _ in self._get_indices(indices)]
        if attr_name == "render_mode":
            return [None for _ in self._get_indices(indices)]
        return [getattr(env, attr_name) for env in self._targets(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        self.venv.unwrapped.set_template_attr(attr_name, value, self._get_indices(indices))

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
        self.venv.unwrapped.templates_changed()
        return [getattr(env, method_name)(*method_args, **method_kwargs)
                for env in self._targets(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self):
        return [None for _ in range(self.num_envs)]


def _entries(infos: dict[str, Any], n: int) -> list[dict[str, Any]]:
    """Each of the ``n`` envs' entries of a Gymnasium vector info dict (the values with their
    ``_key`` mask), built a column at a time: the numbers of a column become Python's in one
    ``tolist``, as a single env's info holds them."""
    columns = []
    for key, vals in infos.items():
        if key.startswith("_") or key in ("final_obs", "final_info"):
            continue
        mask = infos["_" + key]
        if not mask.any():
            continue
        if isinstance(vals, np.ndarray) and vals.ndim == 1:
            # numbers as Python's; an object column (the final infos') holds NumPy scalars
            vals = vals.tolist() if vals.dtype != object else [_plain(v) for v in vals]
        columns.append((key, vals, mask.tolist()))
    return [{key: vals[i] for key, vals, mask in columns if mask[i]} for i in range(n)]


def make_sb3_vec_env(env_id: str, n_envs: int = 1, seed: int | None = None,
                     env_kwargs: dict[str, Any] | None = None) -> VecMonitor:
    """:class:`SB3VecEnv` seeded ``seed, seed + 1, ...`` and wrapped in ``VecMonitor``."""
    venv = SB3VecEnv(env_id, n_envs, **(env_kwargs or {}))
    if seed is not None:
        venv.seed(seed)
    return VecMonitor(venv)


def _plain(value: Any) -> Any:
    """A NumPy scalar as Python's number (what ``tolist`` makes of a numeric column)."""
    return value.item() if isinstance(value, np.generic) else value
