# The real task: SAC as a residual on the spin-aware scripted controller (agents.wrappers.ResidualScripted), trained
# on `mixed` serves (spin 0-600 rad/s about any axis) with a landing target drawn per episode over the opponent's
# half (the env's default). The observation carries the predictor's spin estimate, its sd and the target
# (pingpong_env.observations). Used by `bash scripts/main.sh` (CONFIG=agents/configs/sac_residual_spin.yaml, the
# README's hard-task command); same SAC settings as sac_residual.yaml otherwise.
# In raw mode (obs_mode raw) the controller would run its own predictor on the frames, so raw frames have no
# residual: the one-step env has no entry for them, the re-planning one (the raw row of `pingpong ablate --replan`
# with this file) is SAC alone with sac_spin.yaml's re-planning settings.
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

# The re-planning env (`ENV=PingPongReplan-v0 bash scripts/spin_task.sh`): the residual on the re-planning
# scripted controller at every decision (every 3rd frame), gamma 0.99 over the ~22 decisions of an episode. The
# exploration must not shake the plan from one decision to the next: gSDE (use_sde) with its noise drawn once per
# episode (train_freq [1, episode], one env: n_envs 1). The actor's output layer starts at zero (zero_init_actor),
# so the untrained policy is the controller exactly. The residual's scale is per channel: 0.1 action units on the
# contact point, 0.01 on the face's pitch and yaw and 0.02 on the paddle speed (the channels that move a return's
# landing ~7 / 7 / 3.5 cm per 0.02 action units); the critic learns alone for the first 10,000 decisions
# (actor_burn_in_steps, ~450 episodes).
PingPongReplan-v0:
  n_timesteps: 100000
  n_envs: 1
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
  train_freq: [1, episode]
  gradient_steps: -1
  use_sde: true
  ent_coef: auto_0.05
  zero_init_actor: true
  actor_burn_in_steps: 10000
  policy_kwargs:
    net_arch: [256, 256]
  env_wrapper:
  - agents.wrappers.ResidualScripted:
      scale: [0.1, 0.1, 0.1, 0.01, 0.01, 0.02]
  - agents.wrappers.LandingShaping:
      weight: 1.0
      scale_m: 0.15

# raw camera frames: no prediction for a scripted base, SAC alone (agents/configs/sac_spin.yaml's re-planning entry)
PingPong-v0 obs_mode=raw: null
PingPongReplan-v0 obs_mode=raw:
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
  - agents.wrappers.LandingShaping:
      weight: 1.0
      scale_m: 0.15
