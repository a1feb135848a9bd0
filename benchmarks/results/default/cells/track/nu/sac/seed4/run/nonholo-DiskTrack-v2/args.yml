algo: sac
env: nonholo/DiskTrack-v2
env_kwargs:
  action_mode: nu
  max_tracking_error: 5.0
gym_packages:
- nonholo_envs
n_timesteps: 500000
seed: 4
