# TD3 hyperparameters, rl-baselines3-zoo layout: one key per environment id.
PingPong-v0:
  n_timesteps: 3000
  policy: MlpPolicy
  learning_rate: 1.0e-3
  buffer_size: 100000
  learning_starts: 200
  batch_size: 256
  gamma: 0.0
  tau: 0.02
  train_freq: 1
  gradient_steps: 2
  noise_type: normal
  noise_std: 0.2
  policy_kwargs:
    net_arch: [256, 256]

# The re-planning envs: ~16 decisions an episode (every 3rd frame), the reward at the commit (see sac.yaml).
PingPongReplan-v0:
  n_timesteps: 50000
  env_kwargs:
    replan: {every: 3}
  policy: MlpPolicy
  learning_rate: 1.0e-3
  buffer_size: 300000
  learning_starts: 1000
  batch_size: 256
  gamma: 0.99
  tau: 0.01
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.2
  policy_kwargs:
    net_arch: [256, 256]

Pendulum-v1:
  n_timesteps: 20000
  policy: MlpPolicy
  learning_rate: 1.0e-3
  learning_starts: 100
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  policy_kwargs:
    net_arch: [64, 64]
