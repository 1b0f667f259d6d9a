# SAC as a residual on the scripted controller (Silver et al. 2018, agents.wrappers.ResidualScripted): the policy's
# action is a correction of at most 0.3 action units to the scripted stroke, so learning starts at the scripted
# controller's return rate. Used by the main job (scripts/main.sh). Same SAC settings as sac.yaml otherwise
# (tests/test_agents_config.py keeps the two in step).
# Not for raw camera frames (obs_mode raw): the controller would run its own predictor on the frames.
PingPong-v0:
  n_timesteps: 3000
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
PingPong-v0 obs_mode=raw: null
