"""How the reference policies read an environment's settings once, at construction, and the
inputs of their SB3-style ``predict``."""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import numpy as np


def env_attribute_getter(env) -> Callable[[str], Any]:
    """``get(name)`` reading an attribute of the base env behind ``env``.

    Works for an env made with ``gym.make`` (through any wrappers, via ``env.unwrapped``) and
    for an SB3 ``VecEnv`` (via ``get_attr``; the first env's value, all envs sharing the task).
    """
    if hasattr(env, "get_attr"):
        return lambda name: env.get_attr(name)[0]
    base = env.unwrapped
    return lambda name: getattr(base, name)


def predict_batch(observation, state, episode_start, size: int | tuple[int, ...],
                  env_id: str):
    """(observations (N, size) as float64, single?, episode starts (N,)) of an SB3-style
    ``predict`` call; every env starts when there is no recurrent ``state`` yet.  ValueError
    naming ``env_id`` unless each observation has ``size`` entries (or one of the sizes)."""
    obs = np.atleast_2d(np.asarray(observation, dtype=np.float64))
    single = np.ndim(observation) == 1
    sizes = (size,) if isinstance(size, int) else size
    if obs.shape[1] not in sizes:
        raise ValueError(f"observation must have {' or '.join(map(str, sizes))} entries "
                         f"({env_id}), got {obs.shape[1]}")
    n = obs.shape[0]
    starts = np.ones(n, bool) if state is None else np.asarray(
        episode_start if episode_start is not None else np.zeros(n), bool).reshape(n)
    return obs, single, starts


_BLAS: list = []  # the threadpoolctl controller, made at the first call (once SciPy's BLAS
# is loaded)


def one_blas_thread(predict: Callable) -> Callable:
    """``predict`` with NumPy's and SciPy's BLAS on one thread while it runs.

    The controllers' linear algebra is small (the steady-turn LQR's Riccati solve and matrix
    exponential, the crane planner's solves): OpenBLAS's threads do not speed it up, and when
    other processes hold the cores they wait on each other, so that under load the lean
    controller's predict over 64 envs took 320-420 ms instead of 30-40 ms."""

    @functools.wraps(predict)
    def wrapper(*args, **kwargs):
        if not _BLAS:
            from threadpoolctl import ThreadpoolController

            _BLAS.append(ThreadpoolController())
        with _BLAS[0].limit(limits=1, user_api="blas"):
            return predict(*args, **kwargs)

    return wrapper
