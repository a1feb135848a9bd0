env_kwargs:
  action_mode: nu
normalize: true
policy: MlpPolicy
