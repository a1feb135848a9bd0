# SAC hyperparameters in rl-zoo3's format, keyed by env id (see ppo.yml).
nonholo/DiskTrack-v0:
  env_kwargs:
    action_mode: nu
    max_tracking_error: 5.0
  n_envs: 1
  n_timesteps: !!float 3e5
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_rate: !!float 7.3e-4
  buffer_size: 300000
  batch_size: 256
  gamma: 0.98
  tau: 0.02
  train_freq: 8
  gradient_steps: 8
  learning_starts: 10000
  use_sde: true
  policy_kwargs: "dict(log_std_init=-3, net_arch=[256, 256])"

nonholo/DiskPointToPoint-v0:
  env_kwargs:
    action_mode: nu
  n_envs: 1
  n_timesteps: !!float 3e5
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_rate: !!float 7.3e-4
  buffer_size: 300000
  batch_size: 256
  gamma: 0.995
  tau: 0.02
  train_freq: 8
  gradient_steps: 8
  learning_starts: 10000
  use_sde: true
  policy_kwargs: "dict(log_std_init=-3, net_arch=[256, 256])"

nonholo/CraneTransport-v0:
  env_kwargs:
    action_mode: delta
  n_envs: 1
  n_timesteps: !!float 2e5
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_rate: !!float 7.3e-4
  buffer_size: 200000
  batch_size: 256
  gamma: 0.99
  tau: 0.02
  train_freq: 8
  gradient_steps: 8
  learning_starts: 5000
  use_sde: true
  policy_kwargs: "dict(log_std_init=-3, net_arch=[256, 256])"
