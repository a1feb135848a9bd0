algo: sac
env: nonholo/DiskPointToPoint-v1
env_kwargs:
  action_mode: torque
  guide: gramian
  max_tracking_error: 5.0
gym_packages:
- nonholo_envs
n_timesteps: 300000
seed: 4
