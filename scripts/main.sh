#!/usr/bin/env bash
# The main job (README command 1): set up, train the default hitting policy (SAC as a residual on the scripted
# controller, agents/configs/sac_residual.yaml; adaptive-predictor observations, paper serves) for a few minutes
# on 2 cores, evaluate it and the scripted controller on the same 500 seeded episodes, and print and plot the
# comparison (RUN/result.md, RUN/result.png).
# Environment: RUN (default runs/main_sac_adaptive), EPISODES (default 5000), N_ENVS (default 2),
# EVAL_EPISODES (default 500), CONFIG (default agents/configs/sac_residual.yaml; agents/configs/sac.yaml trains
# SAC from scratch).
source "$(dirname "${BASH_SOURCE[0]}")/_venv.sh"
RUN="${RUN:-runs/main_sac_adaptive}"
EPISODES="${EPISODES:-5000}"
N_ENVS="${N_ENVS:-2}"
EVAL_EPISODES="${EVAL_EPISODES:-500}"
CONFIG="${CONFIG:-agents/configs/sac_residual.yaml}"
export PYTHONWARNINGS="${PYTHONWARNINGS:-ignore::RuntimeWarning}"

echo "== training SAC ($CONFIG) on PingPong-v0 (adaptive observations, paper serves): $EPISODES episodes, $N_ENVS envs -> $RUN"
pingpong train --env PingPong-v0 --serve paper --algo sac --config "$CONFIG" --episodes "$EPISODES" --n-envs "$N_ENVS" \
  --seed 0 --out "$RUN" --overwrite
echo "== evaluating the trained policy and the scripted controller on $EVAL_EPISODES seeded episodes"
pingpong evaluate "$RUN" --serve paper --episodes "$EVAL_EPISODES" --seed 0 --json > "$RUN/eval_policy.json"
pingpong evaluate --policy scripted --env PingPong-v0 --serve paper --episodes "$EVAL_EPISODES" --seed 0 \
  --csv "$RUN/eval_scripted_episodes.csv" --json > "$RUN/eval_scripted.json"
python -m agents.report "$RUN" "$RUN/eval_policy.json" "$RUN/eval_scripted.json"
