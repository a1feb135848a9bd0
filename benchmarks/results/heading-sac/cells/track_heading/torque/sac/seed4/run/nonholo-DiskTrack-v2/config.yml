batch_size: 256
buffer_size: 300000
env_kwargs:
  action_mode: torque
  max_tracking_error: 5.0
  observation_frame: heading
gamma: 0.98
gradient_steps: 1
learning_rate: 0.00073
learning_starts: 10000
n_envs: 1
n_timesteps: 300000.0
normalize: dict(norm_obs=True, norm_reward=False)
policy: MlpPolicy
policy_kwargs: dict(log_std_init=-3, net_arch=[256, 256])
tau: 0.02
train_freq: 1
use_sde: true
