#!/usr/bin/env bash
# One chunk of training on a machine that may be taken back (time-limited jobs, preemptible GPUs):
# continues the newest full checkpoint of the experiment on this machine, else the slim checkpoint
# $FROM (default: the task's committed teacher), runs for SECONDS, stops with SIGINT (train.py saves
# first), and copies the run's slim.pt, tensorboard events and config.json to $OUT for the next machine.
#
#   OUT=/tmp/out bash scripts/train_chunk.sh 540 ladder_starts.prob=0.3
#   TASK=ladder_student FROM=logs/ladder_student/<run>/slim.pt bash scripts/train_chunk.sh 540
#
# A warp kernel cache saved by an earlier chunk ($KERNELS, a .tgz of ~/.cache/warp) is unpacked first:
# on a fresh machine of the same kind it saves the minutes of kernel compile. Each chunk writes one
# to $OUT/warp_cache.tgz (SAVE_KERNELS=0: not).
set -euo pipefail
SECONDS_TO_RUN=${1:?usage: train_chunk.sh SECONDS [train.py overrides...]}; shift
TASK=${TASK:-ladder_teacher}
EXP=${EXP:-$TASK}
FROM=${FROM:-resources/policies/$TASK/latest.pt}
OUT=${OUT:-chunk_out}
KERNELS=${KERNELS:-$OUT/warp_cache.tgz}
export PYTHONUNBUFFERED=1
ROOT=${LEGGED_LADDER_LOG_ROOT:-logs}
echo "chunk start $(date -u +%FT%TZ)"
if [ -f "$KERNELS" ]; then
  mkdir -p ~/.cache/warp && tar xzf "$KERNELS" -C ~/.cache/warp && echo "warp kernel cache restored from $KERNELS"
fi
full=$(ls -t "$ROOT/$EXP"/*/model_*.pt 2>/dev/null | head -1 || true)
if [ -n "$full" ]; then from=(--resume_from "$full")
elif [ -f "$FROM" ]; then from=(--resume_from "$FROM")
else from=(); fi
timeout -s INT "$SECONDS_TO_RUN" python legged_ladder/train.py --task="$TASK" --experiment_name "$EXP" \
  --max_iterations 100000 "${from[@]}" "$@" || [ $? -eq 124 ]
run=$(ls -td "$ROOT/$EXP"/*/ | head -1)
mkdir -p "$OUT"
cp "$run"/slim.pt "$run"/config.json "$OUT"/
cp "$run"/events.out.tfevents.* "$OUT"/
if [ "${SAVE_KERNELS:-1}" != 0 ]; then tar czf "$OUT/warp_cache.tgz" -C ~/.cache/warp . 2>/dev/null || true; fi
ls -la "$OUT"
