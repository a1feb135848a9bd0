algo: ppo
env: nonholo/DiskPointToPoint-v1
env_kwargs:
  action_mode: nu
  guide: gramian
  max_tracking_error: 5.0
  observation_frame: heading
  rotor_penalty:
  - 0.3
  - 0.5
  tracking_scale: 0.15
gym_packages:
- nonholo_envs
n_timesteps: 12000000
seed: 4
