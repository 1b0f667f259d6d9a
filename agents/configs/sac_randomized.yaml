# SAC for transfer: the sac.yaml settings in a world whose physics and camera are drawn per episode from
# pingpong_env.task.DEFAULT_RANDOMIZATION (drag and lift, ball mass, table and rubber rebound, camera noise, frame
# rate, latency, dropped frames and jitter; docs/environments.md, "Randomised physics"). The predictor and the
# observation keep the nominal model; a policy trained here meets a world it does not know exactly.
# `pingpong train --config agents/configs/sac_randomized.yaml`; evaluate it nominally and under a shifted world with
# `pingpong evaluate ... --set 'randomize={world.aero.c_d: [0.54, 0.54]}'`.
PingPong-v0:
  n_timesteps: 5000
  env_kwargs:
    config:
      randomize: default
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

# The re-planning env (pingpong_env.replan) under the same randomisation; the settings of sac.yaml's entry.
PingPongReplan-v0:
  n_timesteps: 50000
  env_kwargs:
    replan: {every: 3}
    config:
      randomize: default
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
