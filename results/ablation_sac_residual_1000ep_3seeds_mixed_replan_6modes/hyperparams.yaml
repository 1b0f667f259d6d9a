PingPongReplan-v0:
  n_timesteps: 100000
  n_envs: 1
  env_kwargs:
    serve: mixed
    replan:
      every: 3
  policy: MlpPolicy
  learning_rate: 0.001
  buffer_size: 300000
  learning_starts: 1000
  batch_size: 256
  gamma: 0.99
  tau: 0.01
  train_freq:
  - 1
  - episode
  gradient_steps: -1
  use_sde: true
  ent_coef: auto_0.05
  zero_init_actor: true
  actor_burn_in_steps: 10000
  policy_kwargs:
    net_arch:
    - 256
    - 256
  env_wrapper:
  - agents.wrappers.ResidualScripted:
      scale:
      - 0.1
      - 0.1
      - 0.1
      - 0.01
      - 0.01
      - 0.02
  - agents.wrappers.LandingShaping:
      weight: 1.0
      scale_m: 0.15
PingPongReplanFixed-v0:
  n_timesteps: 100000
  n_envs: 1
  env_kwargs:
    serve: mixed
    replan:
      every: 3
  policy: MlpPolicy
  learning_rate: 0.001
  buffer_size: 300000
  learning_starts: 1000
  batch_size: 256
  gamma: 0.99
  tau: 0.01
  train_freq:
  - 1
  - episode
  gradient_steps: -1
  use_sde: true
  ent_coef: auto_0.05
  zero_init_actor: true
  actor_burn_in_steps: 10000
  policy_kwargs:
    net_arch:
    - 256
    - 256
  env_wrapper:
  - agents.wrappers.ResidualScripted:
      scale:
      - 0.1
      - 0.1
      - 0.1
      - 0.01
      - 0.01
      - 0.02
  - agents.wrappers.LandingShaping:
      weight: 1.0
      scale_m: 0.15
PingPongReplanPoly-v0:
  n_timesteps: 100000
  n_envs: 1
  env_kwargs:
    serve: mixed
    replan:
      every: 3
  policy: MlpPolicy
  learning_rate: 0.001
  buffer_size: 300000
  learning_starts: 1000
  batch_size: 256
  gamma: 0.99
  tau: 0.01
  train_freq:
  - 1
  - episode
  gradient_steps: -1
  use_sde: true
  ent_coef: auto_0.05
  zero_init_actor: true
  actor_burn_in_steps: 10000
  policy_kwargs:
    net_arch:
    - 256
    - 256
  env_wrapper:
  - agents.wrappers.ResidualScripted:
      scale:
      - 0.1
      - 0.1
      - 0.1
      - 0.01
      - 0.01
      - 0.02
  - agents.wrappers.LandingShaping:
      weight: 1.0
      scale_m: 0.15
PingPongReplanLearned-v0:
  n_timesteps: 100000
  n_envs: 1
  env_kwargs:
    serve: mixed
    replan:
      every: 3
  policy: MlpPolicy
  learning_rate: 0.001
  buffer_size: 300000
  learning_starts: 1000
  batch_size: 256
  gamma: 0.99
  tau: 0.01
  train_freq:
  - 1
  - episode
  gradient_steps: -1
  use_sde: true
  ent_coef: auto_0.05
  zero_init_actor: true
  actor_burn_in_steps: 10000
  policy_kwargs:
    net_arch:
    - 256
    - 256
  env_wrapper:
  - agents.wrappers.ResidualScripted:
      scale:
      - 0.1
      - 0.1
      - 0.1
      - 0.01
      - 0.01
      - 0.02
  - agents.wrappers.LandingShaping:
      weight: 1.0
      scale_m: 0.15
PingPongReplanOracle-v0:
  n_timesteps: 100000
  n_envs: 1
  env_kwargs:
    serve: mixed
    replan:
      every: 3
  policy: MlpPolicy
  learning_rate: 0.001
  buffer_size: 300000
  learning_starts: 1000
  batch_size: 256
  gamma: 0.99
  tau: 0.01
  train_freq:
  - 1
  - episode
  gradient_steps: -1
  use_sde: true
  ent_coef: auto_0.05
  zero_init_actor: true
  actor_burn_in_steps: 10000
  policy_kwargs:
    net_arch:
    - 256
    - 256
  env_wrapper:
  - agents.wrappers.ResidualScripted:
      scale:
      - 0.1
      - 0.1
      - 0.1
      - 0.01
      - 0.01
      - 0.02
  - agents.wrappers.LandingShaping:
      weight: 1.0
      scale_m: 0.15
PingPongReplanRaw-v0:
  n_timesteps: 50000
  env_kwargs:
    serve: mixed
    replan:
      every: 3
  policy: MlpPolicy
  learning_rate: 0.001
  buffer_size: 300000
  learning_starts: 1000
  batch_size: 256
  gamma: 0.99
  tau: 0.01
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto_0.05
  policy_kwargs:
    net_arch:
    - 256
    - 256
  env_wrapper:
  - agents.wrappers.LandingShaping:
      weight: 1.0
      scale_m: 0.15
