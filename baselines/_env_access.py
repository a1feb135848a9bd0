"""How the reference policies read an environment's settings once, at construction."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


def env_attribute_getter(env) -> Callable[[str], Any]:
    """``get(name)`` reading an attribute of the base env behind ``env``.

    Works for an env made with ``gym.make`` (through any wrappers, via ``env.unwrapped``) and
    for an SB3 ``VecEnv`` (via ``get_attr``; the first env's value, all envs sharing the task).
    """
    if hasattr(env, "get_attr"):
        return lambda name: env.get_attr(name)[0]
    base = env.unwrapped
    return lambda name: getattr(base, name)
