# SAC from scratch on the real task: `mixed` serves (spin 0-600 rad/s about any axis), a landing target drawn per
# episode over the opponent's half. For the observation-mode ablation on spin serves
# (`pingpong ablate --config agents/configs/sac_spin.yaml --serve mixed`); same SAC settings as sac.yaml otherwise.
PingPong-v0:
  n_timesteps: 10000
  env_kwargs:
    serve: mixed
  policy: MlpPolicy
  learning_rate: 2.0e-3
  buffer_size: 100000
  learning_starts: 100
  batch_size: 256
  gamma: 0.0
  tau: 0.02
  train_freq: 1
  gradient_steps: 2
  ent_coef: auto_0.05
  policy_kwargs:
    net_arch: [128, 128]
  env_wrapper:
    - agents.wrappers.LandingShaping: {weight: 1.0, scale_m: 0.15}

# The same in the re-planning envs (`pingpong ablate --replan --serve mixed` trains these; gamma, buffer and the
# 40 Hz decisions as in sac.yaml's re-planning entries).
PingPongReplan-v0:
  n_timesteps: 50000
  env_kwargs:
    serve: mixed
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
  ent_coef: auto_0.05
  policy_kwargs:
    net_arch: [256, 256]
  env_wrapper:
    - agents.wrappers.LandingShaping: {weight: 1.0, scale_m: 0.15}
