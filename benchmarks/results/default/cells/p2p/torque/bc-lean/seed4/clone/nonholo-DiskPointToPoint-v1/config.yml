env_kwargs:
  action_mode: torque
normalize: true
policy: MlpPolicy
