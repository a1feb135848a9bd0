batch_size: 200
clip_range: 0.2
ent_coef: 0.0
env_kwargs:
  action_mode: delta
gae_lambda: 0.95
gamma: 0.99
learning_rate: 0.0003
n_envs: 1
n_epochs: 10
n_steps: 200
n_timesteps: 500000.0
normalize: dict(norm_obs=True, norm_reward=False)
policy: MlpPolicy
policy_kwargs: dict(log_std_init=-2.0, ortho_init=False, activation_fn=nn.Tanh, net_arch=dict(pi=[256,
  256], vf=[256, 256]))
