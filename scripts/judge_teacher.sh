#!/usr/bin/env bash
# The CPU evaluations by which a ladder teacher checkpoint is judged against the committed one (README Status,
# docs/TRAINING_LOG.md): noise-free, 2.5 cm cylinders, 16 ladders a cell, 32 agents a cell, into one folder per
# evaluation under OUT, then the goals per cell (legged_ladder.utils.eval_table). About 14 minutes on 2 cores.
#
#   bash scripts/judge_teacher.sh logs/ladder_teacher/<run>/slim.pt judge/new
#   bash scripts/judge_teacher.sh resources/policies/ladder_teacher/latest.pt judge/committed
#   python -m legged_ladder.utils.eval_table judge/new judge/committed --failures   # side by side
#
# An evaluation whose summary.json is already in OUT is skipped, so an interrupted suite continues where it
# stopped. JOBS (default 2) evaluations run at once, each on one torch thread; DRY_RUN=1 prints the commands;
# EVALUATE (default: python legged_ladder/evaluate.py) runs another evaluator with the same flags.
set -euo pipefail
CKPT=${1:?usage: judge_teacher.sh CHECKPOINT OUT_DIR}
OUT=${2:?usage: judge_teacher.sh CHECKPOINT OUT_DIR}
TASK=${TASK:-ladder_teacher}
JOBS=${JOBS:-2}
if [ ! -f "$CKPT" ]; then echo "judge_teacher.sh: no checkpoint at $CKPT" >&2; exit 2; fi
CKPT=$(realpath "$CKPT"); OUT=$(realpath -m "$OUT")  # absolute: the evaluations run from the repository root
cd "$(dirname "$0")/.."
BASE="${EVALUATE:-python legged_ladder/evaluate.py} --task $TASK --policy $CKPT --device cpu --radii 2.5 --noise_free --ladders 16"
# name | flags: from the paper's start, from the trap at the foot, mid-climb (pocket holds), the frontier, short
# ladders shallow and steep, steep rung starts, and the paper's steep cells on 1-3 m ladders
SUITE="start|--thetas 30 45 60 --num_envs 96
trap|--thetas 30 45 60 --num_envs 96 --trap_starts
rung|--thetas 30 45 60 --num_envs 96 --rung_starts pocket
frontier_start|--thetas 50 55 60 --num_envs 96
frontier_trap|--thetas 50 55 60 --num_envs 96 --trap_starts
short|--lengths 0.5 0.9 --thetas 20 25 30 35 --num_envs 128
short_steep|--lengths 0.5 0.9 --thetas 50 60 70 --num_envs 96
rung_steep|--thetas 60 75 --num_envs 64 --rung_starts pocket
steep|--thetas 70 90 --num_envs 64"
mkdir -p "$OUT"
commands=()
while IFS='|' read -r name flags; do
  if [ -f "$OUT/$name/summary.json" ]; then echo "kept $OUT/$name (summary.json there)"; continue; fi
  commands+=("$BASE $flags --out $OUT/$name > $OUT/$name.log 2>&1")
done <<< "$SUITE"
if [ "${DRY_RUN:-0}" = 1 ]; then printf '%s\n' "${commands[@]}"; exit 0; fi
export OMP_NUM_THREADS=1
if [ ${#commands[@]} -gt 0 ]; then
  printf '%s\0' "${commands[@]}" | xargs -0 -P "$JOBS" -I{} bash -c '{} || { echo "failed: {}" >&2; exit 255; }'
fi
python -m legged_ladder.utils.eval_table "$OUT"
