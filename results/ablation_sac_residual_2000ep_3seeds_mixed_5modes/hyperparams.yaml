PingPong-v0:
  n_timesteps: 10000
  env_kwargs:
    serve: mixed
  policy: MlpPolicy
  learning_rate: 0.002
  buffer_size: 100000
  learning_starts: 100
  batch_size: 256
  gamma: 0.0
  tau: 0.02
  train_freq: 1
  gradient_steps: 2
  ent_coef: auto_0.05
  policy_kwargs:
    net_arch:
    - 128
    - 128
  env_wrapper:
  - agents.wrappers.ResidualScripted:
      scale: 0.3
  - agents.wrappers.LandingShaping:
      weight: 1.0
      scale_m: 0.15
PingPongFixed-v0:
  n_timesteps: 10000
  env_kwargs:
    serve: mixed
  policy: MlpPolicy
  learning_rate: 0.002
  buffer_size: 100000
  learning_starts: 100
  batch_size: 256
  gamma: 0.0
  tau: 0.02
  train_freq: 1
  gradient_steps: 2
  ent_coef: auto_0.05
  policy_kwargs:
    net_arch:
    - 128
    - 128
  env_wrapper:
  - agents.wrappers.ResidualScripted:
      scale: 0.3
  - agents.wrappers.LandingShaping:
      weight: 1.0
      scale_m: 0.15
PingPongPoly-v0:
  n_timesteps: 10000
  env_kwargs:
    serve: mixed
  policy: MlpPolicy
  learning_rate: 0.002
  buffer_size: 100000
  learning_starts: 100
  batch_size: 256
  gamma: 0.0
  tau: 0.02
  train_freq: 1
  gradient_steps: 2
  ent_coef: auto_0.05
  policy_kwargs:
    net_arch:
    - 128
    - 128
  env_wrapper:
  - agents.wrappers.ResidualScripted:
      scale: 0.3
  - agents.wrappers.LandingShaping:
      weight: 1.0
      scale_m: 0.15
PingPongLearned-v0:
  n_timesteps: 10000
  env_kwargs:
    serve: mixed
  policy: MlpPolicy
  learning_rate: 0.002
  buffer_size: 100000
  learning_starts: 100
  batch_size: 256
  gamma: 0.0
  tau: 0.02
  train_freq: 1
  gradient_steps: 2
  ent_coef: auto_0.05
  policy_kwargs:
    net_arch:
    - 128
    - 128
  env_wrapper:
  - agents.wrappers.ResidualScripted:
      scale: 0.3
  - agents.wrappers.LandingShaping:
      weight: 1.0
      scale_m: 0.15
PingPongOracle-v0:
  n_timesteps: 10000
  env_kwargs:
    serve: mixed
  policy: MlpPolicy
  learning_rate: 0.002
  buffer_size: 100000
  learning_starts: 100
  batch_size: 256
  gamma: 0.0
  tau: 0.02
  train_freq: 1
  gradient_steps: 2
  ent_coef: auto_0.05
  policy_kwargs:
    net_arch:
    - 128
    - 128
  env_wrapper:
  - agents.wrappers.ResidualScripted:
      scale: 0.3
  - agents.wrappers.LandingShaping:
      weight: 1.0
      scale_m: 0.15
