batch_size: 256
clip_range: 0.2
ent_coef: 0.0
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
env_wrapper:
- agents.residual.ResidualAction:
    controller: lean
    scale: 0.3
gae_lambda: 0.95
gamma: 0.98
learning_rate: 0.0003
n_envs: 8
n_epochs: 10
n_steps: 256
n_timesteps: 1000000.0
normalize: dict(norm_obs=True, norm_reward=False)
policy: MlpPolicy
policy_kwargs: dict(log_std_init=-2.0, ortho_init=False, activation_fn=nn.Tanh, net_arch=dict(pi=[64,
  64], vf=[64, 64]))
