env_id: PingPong-v0
algo: sac
obs_mode: null
serve: paper
seed: 0
episodes: 1500
best_eval_score: 0.5752055813868141
made_by: scripts/train_small_policy.py --episodes 1500 --seed 0
hyperparams:
  n_timesteps: 3000
  policy: MlpPolicy
  learning_rate: 0.002
  buffer_size: 1500
  learning_starts: 100
  batch_size: 256
  gamma: 0.0
  tau: 0.02
  train_freq: 1
  gradient_steps: 2
  ent_coef: auto_0.05
  policy_kwargs:
    net_arch:
    - 64
    - 64
  env_wrapper:
  - agents.wrappers.LandingShaping:
      weight: 1.0
      scale_m: 0.15
