# PPO hyperparameters in rl-zoo3's format, keyed by env id.  Used by `nonholo train` and by
#   python -m rl_zoo3.train --algo ppo --env nonholo/DiskTrack-v0 --gym-packages nonholo_envs \
#       -conf agents/hyperparams/ppo.yml
# env_kwargs hold each task's natural action mode; override with --action-mode (nonholo) or
# --env-kwargs action_mode:"'torque'" (rl-zoo3).
nonholo/DiskTrack-v0: &disk_track
  # the rotor penalty makes rotor 1's wind-up (a lean held off the steady turn's) cost at
  # once; with it and lr 1e-3 PPO reaches the success bar in ~15 minutes on 2 cores
  env_kwargs:
    action_mode: nu
    max_tracking_error: 5.0
    rotor_penalty: [0.3, 0.5]
  n_envs: 64
  n_timesteps: !!float 12e6
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=False)"
  n_steps: 128
  batch_size: 2048
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 5
  ent_coef: 0.0
  learning_rate: lin_1e-3
  clip_range: 0.2
  policy_kwargs: "dict(log_std_init=-2.0, ortho_init=False, activation_fn=nn.Tanh, net_arch=dict(pi=[64, 64], vf=[64, 64]))"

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
  n_envs: 8
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=False)"
  n_steps: 256
  batch_size: 256
  gamma: 0.995
  gae_lambda: 0.95
  n_epochs: 10
  ent_coef: 0.0
  learning_rate: !!float 3e-4
  clip_range: 0.2
  policy_kwargs: "dict(log_std_init=-2.0, ortho_init=False, activation_fn=nn.Tanh, net_arch=dict(pi=[64, 64], vf=[64, 64]))"

# v1: random targets and horizons (target_range 4.0, t_f_range (8, 12))
nonholo/DiskPointToPoint-v1:
  <<: *disk_p2p

nonholo/CraneTransport-v0: &crane
  env_kwargs:
    action_mode: delta
  n_envs: 8
  n_timesteps: !!float 5e5
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=False)"
  n_steps: 200
  batch_size: 200
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  ent_coef: 0.0
  learning_rate: !!float 3e-4
  clip_range: 0.2
  policy_kwargs: "dict(log_std_init=-2.0, ortho_init=False, activation_fn=nn.Tanh, net_arch=dict(pi=[64, 64], vf=[64, 64]))"

# v1: random goals, starting swings and loads (x_f_range (10, 20), start_std
# (0.03, 0.015), randomize {M: 0.2})
nonholo/CraneTransport-v1:
  <<: *crane
