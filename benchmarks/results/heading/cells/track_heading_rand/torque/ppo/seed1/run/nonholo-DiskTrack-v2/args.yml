algo: ppo
env: nonholo/DiskTrack-v2
env_kwargs:
  action_mode: torque
  max_tracking_error: 5.0
  observation_frame: heading
  randomize:
    a: 0.12
  rotor_penalty:
  - 0.3
  - 0.5
gym_packages:
- nonholo_envs
n_timesteps: 12000000
seed: 1
