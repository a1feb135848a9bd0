algo: ppo
env: nonholo/DiskTrack-v0
env_kwargs:
  action_mode: torque
  max_tracking_error: 5.0
  randomize:
    L11: 0.2
    L12: 0.2
    L13: 0.2
    L_o1: 0.2
    L_o2: 0.2
    a: 0.1
    m_D: 0.2
    m_R1: 0.2
    m_R2: 0.2
    m_o1: 0.2
    m_o2: 0.2
gym_packages:
- nonholo_envs
n_timesteps: null
seed: 0
