algo: ppo
env: nonholo/DiskPointToPoint-v1
env_kwargs:
  action_mode: nu
gym_packages:
- nonholo_envs
n_timesteps: 1000000
seed: 4
