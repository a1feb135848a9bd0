"""Compile (and cache) every env kernel in one process: ``python -m nonholo_envs._compile``.

numba's on-disk cache is not safe when two processes compile different overloads of one
function at the same time (each writes the index it read before the other's entry, so an
index can name the other's machine code: a segfault at the next load).  Run this once before
starting parallel processes on a cold cache (``make test`` does, before pytest's workers).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import nonholo_envs

#: options that compile task kernels of their own, made once per action mode on the id
OPTION_KERNELS = {"nonholo/DiskPointToPoint-v1": ({"guide": "gramian"},)}


def main() -> None:
    """Make, reset and step every registered id in every action mode, single and batched
    (and with the options of :data:`OPTION_KERNELS`)."""
    for env_id in nonholo_envs.ENV_IDS:
        for mode in nonholo_envs.env_class(env_id).ACTION_MODES:
            for kwargs in ({}, *OPTION_KERNELS.get(env_id, ())):
                env = gym.make(env_id, action_mode=mode, **kwargs)
                env.reset(seed=0)
                env.step(np.zeros(env.action_space.shape, dtype=np.float32))
                envs = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point",
                                    action_mode=mode, **kwargs)
                envs.reset(seed=0)
                envs.step(np.zeros(envs.action_space.shape, dtype=np.float32))


if __name__ == "__main__":
    main()
