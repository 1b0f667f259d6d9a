#!/usr/bin/env bash
# The task with spin (README, the hard task): SAC as a residual on the spin-aware scripted controller, trained on
# 10,000 episodes of `mixed` serves (spin 0-600 rad/s about any axis) with random targets
# (agents/configs/sac_residual_spin.yaml), evaluated with the scripted controller on 500 seeded episodes each of
# topspin, backspin, sidespin, mixed and paper serves. ENV=PingPongOracle-v0 trains the true-state reference;
# ENV=PingPongReplan-v0 (PingPongReplanOracle-v0) the same in the re-planning env, on the re-planning controller;
# RUN, EPISODES, N_ENVS, EVAL_EPISODES, EVAL_SERVES, EVAL_JOBS, TRAIN_ARGS as in scripts/main.sh.
ENV="${ENV:-PingPong-v0}"
case "$ENV" in
  PingPongOracle-v0) default_run=runs/spin_sac_oracle ;;
  PingPongReplan-v0) default_run=runs/spin_sac_replan ;;
  PingPongReplanOracle-v0) default_run=runs/spin_sac_replan_oracle ;;
  *) default_run=runs/spin_sac_adaptive ;;
esac
case "$ENV" in
  PingPongReplan*) N_ENVS="${N_ENVS:-1}" ;;  # its config draws the exploration noise per episode: one env
esac
export ENV RUN="${RUN:-$default_run}" SERVE=mixed EPISODES="${EPISODES:-10000}" N_ENVS="${N_ENVS:-2}"
export CONFIG="${CONFIG:-agents/configs/sac_residual_spin.yaml}"
export EVAL_SERVES="${EVAL_SERVES:-topspin backspin sidespin mixed paper}"
exec bash "$(dirname "${BASH_SOURCE[0]}")/main.sh"
