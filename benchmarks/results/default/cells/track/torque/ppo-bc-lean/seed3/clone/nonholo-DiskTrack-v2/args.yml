algo: ppo
env: nonholo/DiskTrack-v2
env_kwargs:
  action_mode: torque
  rotor_penalty:
  - 0.3
  - 0.5
gym_packages:
- nonholo_envs
n_timesteps: 231644
seed: 3
