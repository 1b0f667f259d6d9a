#!/usr/bin/env bash
# The task with spin: scripts/main.sh with SAC as a residual on the spin-aware scripted controller, trained on
# 10,000 episodes of `mixed` serves (agents/configs/sac_residual_spin.yaml) and evaluated on 500 seeded episodes
# each of topspin, backspin, sidespin, mixed and paper serves.
# Environment: as scripts/main.sh; ENV=PingPongReplan-v0 for the re-planning env, OBS_MODE=oracle for the
# true-state reference (default RUN runs/spin_sac_OBS_MODE, runs/spin_sac_replan[_OBS_MODE] in the re-planning env).
ENV="${ENV:-PingPong-v0}"
OBS_MODE="${OBS_MODE:-adaptive}"
case "$ENV" in
  PingPongReplan*)
    default_run=runs/spin_sac_replan
    [ "$OBS_MODE" = adaptive ] || default_run="runs/spin_sac_replan_$OBS_MODE"
    N_ENVS="${N_ENVS:-1}" ;;  # its config draws the exploration noise per episode: one env
  *) default_run="runs/spin_sac_$OBS_MODE" ;;
esac
export ENV OBS_MODE RUN="${RUN:-$default_run}" SERVE=mixed EPISODES="${EPISODES:-10000}" N_ENVS="${N_ENVS:-2}"
export CONFIG="${CONFIG:-agents/configs/sac_residual_spin.yaml}"
export EVAL_SERVES="${EVAL_SERVES:-topspin backspin sidespin mixed paper}"
exec bash "$(dirname "${BASH_SOURCE[0]}")/main.sh"
