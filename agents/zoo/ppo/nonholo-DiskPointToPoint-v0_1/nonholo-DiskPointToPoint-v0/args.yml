algo: ppo
env: nonholo/DiskPointToPoint-v0
env_kwargs:
  action_mode: nu
gym_packages:
- nonholo_envs
n_timesteps: null
seed: 0
