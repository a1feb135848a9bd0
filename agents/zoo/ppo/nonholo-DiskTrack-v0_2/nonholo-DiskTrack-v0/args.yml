algo: ppo
env: nonholo/DiskTrack-v0
env_kwargs:
  action_mode: nu
  max_tracking_error: 5.0
  rotor_penalty:
  - 0.3
  - 0.5
gym_packages:
- nonholo_envs
n_timesteps: null
seed: 1
