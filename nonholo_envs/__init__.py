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

__version__ = "0.1.0"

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
