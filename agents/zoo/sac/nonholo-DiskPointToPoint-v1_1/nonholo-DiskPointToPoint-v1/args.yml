algo: sac
env: nonholo/DiskPointToPoint-v1
env_kwargs:
  action_mode: torque
gym_packages:
- nonholo_envs
n_timesteps: 300000
seed: 0
