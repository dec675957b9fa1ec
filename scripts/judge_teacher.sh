#!/usr/bin/env bash
# The CPU evaluations by which a ladder teacher checkpoint is judged against the committed one (README
# "Evaluation", docs/TRAINING_LOG.md): noise-free, 2.5 cm cylinders, 16 ladders and 32 agents a cell, one folder
# per evaluation under OUT, then the goals per cell (legged_ladder.utils.eval_table).
#
#   bash scripts/judge_teacher.sh logs/ladder_teacher/<run>/slim.pt judge/new
#   python -m legged_ladder.utils.eval_table judge/new judge/committed --failures   # side by side
#
# An evaluation whose summary.json is in OUT (evaluate.py writes it last, whole) is kept if it is of the same
# checkpoint, so an interrupted suite continues where it stopped; one of another checkpoint stops the script.
# A failed evaluation does not stop the others: the tables of those that finished are printed, its log is
# named, and the exit status is 1. JOBS (default 2) evaluations run at once, each on one torch thread;
# DRY_RUN=1 lists the evaluations still to run; EVALUATE (default: $PYTHON legged_ladder/evaluate.py, run from
# the repository root) replaces the evaluator, PYTHON (default: python) the interpreter.
set -euo pipefail
CKPT=${1:?usage: judge_teacher.sh CHECKPOINT OUT_DIR}
OUT=${2:?usage: judge_teacher.sh CHECKPOINT OUT_DIR}
if [ ! -f "$CKPT" ]; then echo "judge_teacher.sh: no checkpoint at $CKPT" >&2; exit 2; fi
CKPT=$(realpath "$CKPT"); OUT=$(realpath -m "$OUT")  # absolute: the evaluations run from the repository root
cd "$(dirname "$0")/.."
export CKPT OUT TASK=${TASK:-ladder_teacher} PYTHON=${PYTHON:-python}
export EVALUATE=${EVALUATE:-$PYTHON legged_ladder/evaluate.py}
# name|flags: from the paper's start, from the trap at the foot, mid-climb (pocket holds), the 50-60 deg
# frontier from the start and the trap, short ladders shallow and steep, 1-1.5 m ones at 60-80 deg (between the
# short and the 1-3 m cells), steep rung starts, the top-out (rung starts at the highest rung: the step onto the
# platform, 30-52 deg), the dismount (front feet already on the platform, 45-60 deg), the paper's steep cells on
# 1-3 m ladders, and the still hang at 75/90 deg handed to the policy after 2 s (evaluate.py --hang: the state of
# training's hang bank starts), and the 1-1.5 m ladders at 70/80 deg again with training's helping hand at 0.3 of the
# weight (ladder_assist, not the paper's: how much of the climb still leans on the help while it is taken away), and
# 1.4-2.2 m ladders at 45/60/70 deg (past the 1.3-1.5 m where the 60-90 deg teachers' climbs from the floor stopped:
# the three-feet-up stall, docs/TRAINING_LOG.md, fourteenth and fifteenth sessions), and 0.5-0.9 m ladders at 80/90
# deg (the short end of the paper's steepest angles, which the 60-90 deg curriculum had hardly drawn: seventeenth)
SUITE="start|--thetas 30 45 60 --num_envs 96
trap|--thetas 30 45 60 --num_envs 96 --trap_starts
rung|--thetas 30 45 60 --num_envs 96 --rung_starts pocket
frontier_start|--thetas 50 55 60 --num_envs 96
frontier_trap|--thetas 50 55 60 --num_envs 96 --trap_starts
short|--lengths 0.5 0.9 --thetas 20 25 30 35 --num_envs 128
short_steep|--lengths 0.5 0.9 --thetas 50 60 70 --num_envs 96
mid|--lengths 1.0 1.5 --thetas 60 70 80 --num_envs 96
rung_steep|--thetas 60 75 --num_envs 64 --rung_starts pocket
top|--thetas 30 45 52 --num_envs 96 --rung_starts pocket --rung_where 1
dismount|--thetas 45 52 60 --num_envs 96 --rung_starts pocket --dismount
steep|--thetas 70 90 --num_envs 64
hang|--thetas 75 90 --num_envs 64 --rung_starts pocket --hang 2
mid_help|--lengths 1.0 1.5 --thetas 70 80 --num_envs 64 ladder_assist.into_ladder_fraction=0.3
long|--lengths 1.4 2.2 --thetas 45 60 70 --num_envs 96
short_vertical|--lengths 0.5 0.9 --thetas 80 90 --num_envs 64"

todo=()  # name, flags, name, flags, ...
while IFS='|' read -r name flags; do
  summary="$OUT/$name/summary.json"
  if [ -f "$summary" ]; then
    of=$("$PYTHON" -c 'import json, sys; print(json.load(open(sys.argv[1])).get("checkpoint", ""))' "$summary")
    if [ "$of" != "$CKPT" ]; then
      echo "judge_teacher.sh: $summary is of checkpoint '$of', not $CKPT: give another OUT_DIR" >&2; exit 2
    fi
    echo "kept $OUT/$name (summary.json there)"
  else
    todo+=("$name" "$flags")
  fi
done <<< "$SUITE"
if [ "${DRY_RUN:-0}" = 1 ]; then
  for ((i = 0; i < ${#todo[@]}; i += 2)); do echo "${todo[i]}: $EVALUATE ... ${todo[i + 1]}"; done
  exit 0
fi

run_one() {  # NAME FLAGS: one evaluation into $OUT/NAME, its console output in $OUT/NAME.log
  # shellcheck disable=SC2086  # EVALUATE and FLAGS are word lists
  $EVALUATE --task "$TASK" --policy "$CKPT" --device cpu --radii 2.5 --noise_free --ladders 16 $2 \
    --out "$OUT/$1" > "$OUT/$1.log" 2>&1 || { echo "judge_teacher.sh: $1 failed, see $OUT/$1.log" >&2; return 1; }
}
export -f run_one
export OMP_NUM_THREADS=1
mkdir -p "$OUT"
status=0
if [ ${#todo[@]} -gt 0 ]; then
  printf '%s\0' "${todo[@]}" | xargs -0 -n 2 -P "${JOBS:-2}" bash -c 'run_one "$1" "$2"' _ || status=1
fi
"$PYTHON" -m legged_ladder.utils.eval_table "$OUT" || status=1
exit $status
