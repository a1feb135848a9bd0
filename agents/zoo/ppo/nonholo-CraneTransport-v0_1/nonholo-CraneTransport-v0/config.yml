env_kwargs:
  action_mode: delta
normalize: true
policy: MlpPolicy
