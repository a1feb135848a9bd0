algo: ppo
env: nonholo/DiskTrack-v2
env_kwargs:
  action_mode: nu
  rotor_penalty:
  - 0.3
  - 0.5
gym_packages:
- nonholo_envs
n_timesteps: 217265
seed: 4
