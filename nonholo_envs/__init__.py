"""nonholo-envs: Gymnasium environments for the nonholonomic systems of the dissertation
"Control of the motion of nonholonomic systems" (disk-rod-rotors, articulated crane).

Importing the package registers the environments::

    import gymnasium as gym
    import nonholo_envs  # noqa: F401
    env = gym.make("nonholo/DiskTrack-v0", action_mode="nu")
    envs = gym.make_vec("nonholo/DiskTrack-v0", num_envs=64)   # batched, one compiled call

The plant layer (:mod:`nonholo_envs.plants`, :mod:`nonholo_envs.sim`) does not need Gymnasium;
registration is skipped if Gymnasium is not installed.
"""

import os
import sys
from pathlib import Path

__version__ = "0.1.0"


def numba_cache_dir(package_dir: Path | None = None) -> str | None:
    """Where numba caches the compiled kernels, chosen before they compile.

    ``NUMBA_CACHE_DIR`` if set; else, when the installed package directory is writable (a
    source checkout or a user's venv), numba's default, beside the sources; else a user
    cache directory, ``$XDG_CACHE_HOME/nonholo_envs/numba`` (default ``~/.cache``), set as
    ``NUMBA_CACHE_DIR`` (and as numba's config if numba is already imported).  Returns the
    directory it set or found, None for numba's default.
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return os.environ["NUMBA_CACHE_DIR"]
    package_dir = Path(__file__).resolve().parent if package_dir is None else package_dir
    if os.access(package_dir, os.W_OK):
        return None
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    path = os.path.join(base, "nonholo_envs", "numba")
    os.environ["NUMBA_CACHE_DIR"] = path
    if "numba" in sys.modules:
        from numba.core import config

        config.CACHE_DIR = path
    return path


numba_cache_dir()

#: Registered ids with their entry points, batched vector entry points and default episode
#: lengths (steps).
ENV_IDS = {
    "nonholo/DiskTrack-v0": ("nonholo_envs.envs.disk:DiskTrackEnv",
                             "nonholo_envs.envs.vector:DiskTrackVectorEnv", 1000),
    "nonholo/DiskPointToPoint-v0": ("nonholo_envs.envs.disk:DiskPointToPointEnv",
                                    "nonholo_envs.envs.vector:DiskPointToPointVectorEnv", 500),
    "nonholo/CraneTransport-v0": ("nonholo_envs.envs.crane:CraneTransportEnv",
                                  "nonholo_envs.envs.vector:CraneTransportVectorEnv", 200),
}


def _register() -> None:
    try:
        from gymnasium.envs.registration import register, registry
    except ImportError:  # pragma: no cover - the plant layer works without Gymnasium
        return
    for env_id, (entry_point, vector_entry_point, steps) in ENV_IDS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point, vector_entry_point=vector_entry_point,
                     max_episode_steps=steps)


_register()
