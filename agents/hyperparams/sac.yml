# SAC hyperparameters in rl-zoo3's format, keyed by env id (see ppo.yml).
nonholo/DiskTrack-v0: &disk_track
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

# v1: the same recipe on random references (v1 defaults to reference "random_turns" and
# max_tracking_error 5.0)
nonholo/DiskTrack-v1:
  <<: *disk_track

# v2: the same recipe on moderate turns (v2 defaults to reference "moderate_turns")
nonholo/DiskTrack-v2:
  <<: *disk_track

nonholo/DiskPointToPoint-v0: &disk_p2p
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

# v1: random targets and horizons (target_range 4.0, t_f_range (8, 12))
nonholo/DiskPointToPoint-v1:
  <<: *disk_p2p

nonholo/CraneTransport-v0: &crane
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

# v1: random goals, starting swings and loads (x_f_range (10, 20), start_std
# (0.03, 0.015), randomize {M: 0.2})
nonholo/CraneTransport-v1:
  <<: *crane
