algo: ppo
env: nonholo/CraneTransport-v0
env_kwargs:
  action_mode: delta
gym_packages:
- nonholo_envs
n_timesteps: null
seed: 0
