#!/usr/bin/env bash
# The main job: train SAC as a residual on the scripted controller, evaluate the policy and the scripted controller
# on the same seeded episodes of every serve preset in EVAL_SERVES, and write RUN/result.md and RUN/result.png.
# Progress goes to stderr: a bar on a terminal, otherwise a line about every 30 s (PINGPONG_PROGRESS_INTERVAL).
# Environment (default):
#   RUN            run folder (runs/main_sac_OBS_MODE)
#   ENV            Gymnasium id (PingPong-v0; PingPongReplan-v0 for the re-planning env)
#   OBS_MODE       observation mode (adaptive; oracle for the true-state reference)
#   SERVE          serve preset of the training episodes (paper)
#   EVAL_SERVES    serve presets evaluated, space-separated (SERVE)
#   EPISODES       training episodes (5000)
#   N_ENVS         parallel training envs (2)
#   EVAL_EPISODES  seeded episodes per evaluation (500)
#   EVAL_JOBS      worker processes per evaluation (2)
#   CONFIG         hyperparameter file (agents/configs/sac_residual.yaml)
#   TRAIN_ARGS     more `pingpong train` options, e.g. "--eval-every-episodes 300 --eval-episodes 100"
source "$(dirname "${BASH_SOURCE[0]}")/_venv.sh"
ENV="${ENV:-PingPong-v0}"
OBS_MODE="${OBS_MODE:-adaptive}"
RUN="${RUN:-runs/main_sac_$OBS_MODE}"
SERVE="${SERVE:-paper}"
EVAL_SERVES="${EVAL_SERVES:-$SERVE}"
EPISODES="${EPISODES:-5000}"
N_ENVS="${N_ENVS:-2}"
EVAL_EPISODES="${EVAL_EPISODES:-500}"
EVAL_JOBS="${EVAL_JOBS:-2}"
CONFIG="${CONFIG:-agents/configs/sac_residual.yaml}"
export PYTHONWARNINGS="${PYTHONWARNINGS:-ignore::RuntimeWarning}"
read -r -a serves <<< "$EVAL_SERVES"
steps=$((1 + ${#serves[@]}))
step() { echo "== [$1/$steps] $(date -u +%H:%M:%S) $2"; }

step 1 "training SAC ($CONFIG) on $ENV obs_mode=$OBS_MODE ($SERVE serves): $EPISODES episodes, $N_ENVS envs -> $RUN"
pingpong train --env "$ENV" --obs-mode "$OBS_MODE" --serve "$SERVE" --algo sac --config "$CONFIG" \
  --episodes "$EPISODES" --n-envs "$N_ENVS" --seed 0 --out "$RUN" --overwrite ${TRAIN_ARGS:-}
pairs=()
k=1
for s in "${serves[@]}"; do
  k=$((k + 1))
  step "$k" "evaluating the policy and the scripted controller on $EVAL_EPISODES seeded $s episodes"
  pingpong evaluate "$RUN" --serve "$s" --episodes "$EVAL_EPISODES" --seed 0 --jobs "$EVAL_JOBS" --json \
    > "$RUN/eval_policy_$s.json"
  pingpong evaluate --policy scripted --env "$ENV" --obs-mode "$OBS_MODE" --serve "$s" --episodes "$EVAL_EPISODES" \
    --seed 0 --jobs "$EVAL_JOBS" --out "$RUN/eval_scripted_${s}_episodes.csv" --json > "$RUN/eval_scripted_$s.json"
  pairs+=("$RUN/eval_policy_$s.json" "$RUN/eval_scripted_$s.json")
done
python -m agents.report "$RUN" "${pairs[@]}"
