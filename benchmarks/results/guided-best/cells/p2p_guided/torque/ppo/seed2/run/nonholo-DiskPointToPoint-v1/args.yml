algo: ppo
env: nonholo/DiskPointToPoint-v1
env_kwargs:
  action_mode: torque
  guide: gramian
  max_tracking_error: 5.0
  rotor_penalty:
  - 0.3
  - 0.5
gym_packages:
- nonholo_envs
n_timesteps: 6000000
seed: 2
