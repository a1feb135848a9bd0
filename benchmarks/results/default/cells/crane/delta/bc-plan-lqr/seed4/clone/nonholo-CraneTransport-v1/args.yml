algo: ppo
env: nonholo/CraneTransport-v1
env_kwargs:
  action_mode: delta
gym_packages:
- nonholo_envs
n_timesteps: 7877
seed: 4
