env_kwargs:
  action_mode: torque
  rotor_penalty:
  - 0.3
  - 0.5
normalize: true
policy: MlpPolicy
