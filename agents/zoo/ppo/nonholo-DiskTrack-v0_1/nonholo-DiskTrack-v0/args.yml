algo: ppo
env: nonholo/DiskTrack-v0
env_kwargs:
  action_mode: nu
gym_packages:
- nonholo_envs
n_timesteps: null
seed: 0
