batch_size: 2048
clip_range: 0.2
ent_coef: 0.0
env_kwargs:
  action_mode: nu
  guide: gramian
  max_tracking_error: 5.0
  observation_frame: heading
  rotor_penalty:
  - 0.3
  - 0.5
  tracking_scale: 0.15
gae_lambda: 0.95
gamma: 0.99
learning_rate: lin_1e-3
n_envs: 8
n_epochs: 5
n_steps: 128
n_timesteps: 1000000.0
normalize: dict(norm_obs=True, norm_reward=False)
policy: MlpPolicy
policy_kwargs: dict(log_std_init=-2.0, ortho_init=False, activation_fn=nn.Tanh, net_arch=dict(pi=[64,
  64], vf=[64, 64]))
