# SAC hyperparameters, rl-baselines3-zoo layout: one key per environment id.
# The pingpong envs are one-step episodes (a contextual bandit): gamma = 0 makes the critic learn E[reward | s, a]
# directly, and several gradient steps per sample buy sample efficiency (the env, not the learner, is the cost).
PingPong-v0:
  n_timesteps: 3000
  policy: MlpPolicy
  learning_rate: 2.0e-3
  buffer_size: 100000
  learning_starts: 100
  batch_size: 256
  gamma: 0.0
  tau: 0.02
  train_freq: 1
  gradient_steps: 2
  # start with little entropy: the default (auto from 1.0) keeps the 6-D stroke random for ~1000 episodes
  ent_coef: auto_0.05
  policy_kwargs:
    net_arch: [128, 128]
  # a narrow bell around the landing target on top of the env's broad (0.5 m) landing term: returned balls land
  # nearer the target (evaluation always scores the env's own info, never this reward)
  env_wrapper:
    - agents.wrappers.LandingShaping: {weight: 1.0, scale_m: 0.15}

# The re-planning envs (pingpong_env.replan): many decisions per episode, the reward at the last (the commit), so
# the critic needs a horizon: gamma 0.99 over the ~16 decisions of a 40 Hz episode (every 3rd camera frame; every
# frame gives ~48 and triples the cost of an episode) weighs the first decision's outcome at ~0.85. One gradient
# step per decision (there are ~16 per episode) and a buffer of ~20k episodes.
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
  ent_coef: auto_0.05
  policy_kwargs:
    net_arch: [256, 256]
  env_wrapper:
    - agents.wrappers.LandingShaping: {weight: 1.0, scale_m: 0.15}

# Generic control benchmark: used by the harness's own tests (rl-zoo's tuned values, shorter budget).
Pendulum-v1:
  n_timesteps: 20000
  policy: MlpPolicy
  learning_rate: 1.0e-3
  learning_starts: 100
  batch_size: 256
  gamma: 0.98
  tau: 0.02
  train_freq: 1
  gradient_steps: 1
  policy_kwargs:
    net_arch: [64, 64]
