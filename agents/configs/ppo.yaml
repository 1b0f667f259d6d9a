# PPO hyperparameters, rl-baselines3-zoo layout: one key per environment id.
# One-step episodes: gamma and gae_lambda do not matter; short rollouts keep updates frequent.
PingPong-v0:
  n_timesteps: 20000
  policy: MlpPolicy
  n_steps: 256
  batch_size: 64
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.0
  gae_lambda: 0.95
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs:
    net_arch: [128, 128]
    log_std_init: -1.0

# The re-planning envs: ~16 decisions an episode (every 3rd frame), the reward at the commit: a horizon now.
PingPongReplan-v0:
  n_timesteps: 100000
  env_kwargs:
    replan: {every: 3}
  policy: MlpPolicy
  n_steps: 1024
  batch_size: 128
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs:
    net_arch: [128, 128]
    log_std_init: -1.0

Pendulum-v1:
  n_timesteps: 20000
  policy: MlpPolicy
  n_steps: 1024
  gae_lambda: 0.95
  gamma: 0.9
  n_epochs: 10
  ent_coef: 0.0
  learning_rate: 1.0e-3
  clip_range: 0.2
  use_sde: true
  sde_sample_freq: 4
