algo: ppo
env: nonholo/DiskPointToPoint-v1
env_kwargs:
  action_mode: nu
gym_packages:
- nonholo_envs
n_timesteps: 56636
seed: 4
