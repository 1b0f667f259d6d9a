#!/usr/bin/env bash
# The main job (README command 1): set up, train the default hitting policy (SAC as a residual on the spin-aware
# scripted controller, agents/configs/sac_residual.yaml; adaptive-predictor observations, paper serves, a landing
# target drawn per episode over the opponent's half) for a few minutes on 2 cores, evaluate it and the scripted
# controller on the same 500 seeded episodes of each serve preset in EVAL_SERVES, and print and plot the
# comparison (RUN/result.md, RUN/result.png).
# Environment: RUN (default runs/main_sac_adaptive), ENV (default PingPong-v0; PingPongOracle-v0 for the
# true-state reference), SERVE (training serves, default paper), EVAL_SERVES (default SERVE), EPISODES (default
# 5000), N_ENVS (default 2), EVAL_EPISODES (default 500), CONFIG (default agents/configs/sac_residual.yaml;
# agents/configs/sac.yaml trains SAC from scratch), TRAIN_ARGS (more `pingpong train` options, e.g.
# "--eval-every-episodes 300 --eval-episodes 100"), EVAL_JOBS (default 2: worker processes of each evaluation,
# `pingpong evaluate --jobs`; the same records as one process). scripts/spin_task.sh sets them for the task with spin.
source "$(dirname "${BASH_SOURCE[0]}")/_venv.sh"
RUN="${RUN:-runs/main_sac_adaptive}"
ENV="${ENV:-PingPong-v0}"
SERVE="${SERVE:-paper}"
EVAL_SERVES="${EVAL_SERVES:-$SERVE}"
EPISODES="${EPISODES:-5000}"
N_ENVS="${N_ENVS:-2}"
EVAL_EPISODES="${EVAL_EPISODES:-500}"
EVAL_JOBS="${EVAL_JOBS:-2}"
CONFIG="${CONFIG:-agents/configs/sac_residual.yaml}"
export PYTHONWARNINGS="${PYTHONWARNINGS:-ignore::RuntimeWarning}"

echo "== training SAC ($CONFIG) on $ENV ($SERVE serves, random targets): $EPISODES episodes, $N_ENVS envs -> $RUN"
pingpong train --env "$ENV" --serve "$SERVE" --algo sac --config "$CONFIG" --episodes "$EPISODES" \
  --n-envs "$N_ENVS" --seed 0 --out "$RUN" --overwrite ${TRAIN_ARGS:-}
pairs=()
for s in $EVAL_SERVES; do
  echo "== evaluating the trained policy and the scripted controller on $EVAL_EPISODES seeded $s episodes"
  pingpong evaluate "$RUN" --serve "$s" --episodes "$EVAL_EPISODES" --seed 0 --jobs "$EVAL_JOBS" --json \
    > "$RUN/eval_policy_$s.json"
  pingpong evaluate --policy scripted --env "$ENV" --serve "$s" --episodes "$EVAL_EPISODES" --seed 0 \
    --jobs "$EVAL_JOBS" --csv "$RUN/eval_scripted_${s}_episodes.csv" --json > "$RUN/eval_scripted_$s.json"
  pairs+=("$RUN/eval_policy_$s.json" "$RUN/eval_scripted_$s.json")
done
python -m agents.report "$RUN" "${pairs[@]}"
