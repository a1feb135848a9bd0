algo: ppo
env: nonholo/DiskTrack-v2
env_kwargs:
  action_mode: torque
  max_tracking_error: 5.0
  rotor_penalty:
  - 0.3
  - 0.5
  torque_disturbance:
  - 2.0
  - 0.5
  - 0.5
  tracking_scale: 0.05
gym_packages:
- nonholo_envs
n_timesteps: 1000000
seed: 0
