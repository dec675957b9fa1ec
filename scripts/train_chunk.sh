#!/usr/bin/env bash
# One chunk of training on a machine that may be taken back (time-limited jobs, preemptible GPUs):
# continues the newest run of the experiment on this machine (its slim.pt: the last good save), else
# $FROM (default: the handed-over $OUT/slim.pt, else the task's committed checkpoint), runs for SECONDS,
# stops with SIGINT (train.py saves first), and copies the run's slim.pt, config.json and tensorboard
# events to $OUT for the next machine.
#
#   OUT=/tmp/out bash scripts/train_chunk.sh 540 ladder_starts.prob=0.3
#   TASK=ladder_student FROM=logs/ladder_student/<run>/slim.pt bash scripts/train_chunk.sh 540
#
# A warp kernel cache saved by an earlier chunk ($KERNELS, a .tgz of ~/.cache/warp) is unpacked first:
# on a fresh machine of the same kind it saves the minutes of kernel compile. Each chunk writes one
# to $OUT/warp_cache.tgz (SAVE_KERNELS=0: not).
set -euo pipefail
shopt -s nullglob
SECONDS_TO_RUN=${1:?usage: train_chunk.sh SECONDS [train.py overrides...]}; shift
TASK=${TASK:-ladder_teacher}
EXP=${EXP:-$TASK}
OUT=${OUT:-chunk_out}
if [ -z "${FROM:-}" ]; then
  if [ -f "$OUT/slim.pt" ]; then FROM=$OUT/slim.pt; else FROM=resources/policies/$TASK/latest.pt; fi
fi
KERNELS=${KERNELS:-$OUT/warp_cache.tgz}
export PYTHONUNBUFFERED=1
ROOT=${LEGGED_LADDER_LOG_ROOT:-logs}
mkdir -p "$OUT"
start_mark=$(mktemp)
echo "chunk start $(date -u +%FT%TZ)"
# the card in the chunk's own log, so that each stretch of curves names the GPU it ran on
gpu=$(nvidia-smi --query-gpu=name --format=csv,noheader 2>/dev/null | head -1 || true)
echo "gpu: ${gpu:-none}"
if [ -f "$KERNELS" ]; then
  mkdir -p ~/.cache/warp && tar xzf "$KERNELS" -C ~/.cache/warp && echo "warp kernel cache restored from $KERNELS"
fi
slims=("$ROOT/$EXP"/*/slim.pt)
if [ ${#slims[@]} -gt 0 ]; then from=(--resume_from "$(ls -t "${slims[@]}" | head -1)")
elif [ -f "$FROM" ]; then from=(--resume_from "$FROM")
else from=(); fi
echo "continuing from: ${from[*]:-scratch}"
status=0
timeout -k 120 -s INT "$SECONDS_TO_RUN" python legged_ladder/train.py --task="$TASK" --experiment_name "$EXP" \
  --max_iterations 100000 "${from[@]}" "$@" || status=$?
runs=("$ROOT/$EXP"/*/)
run=$([ ${#runs[@]} -gt 0 ] && ls -td "${runs[@]}" | head -1 || echo "$ROOT/$EXP/none")
if [ ! "$run/slim.pt" -nt "$start_mark" ]; then
  echo "train.py exited with $status and saved no checkpoint in this chunk ($run)" >&2; exit 1
fi
[ "$status" -eq 0 ] || [ "$status" -eq 124 ] || echo "train.py exited with $status (its last checkpoint is kept)" >&2
cp "$run"/slim.pt "$run"/config.json "$OUT"/
for f in "$run"/events.out.tfevents.*; do cp "$f" "$OUT"/; done
if [ "${SAVE_KERNELS:-1}" != 0 ]; then
  tar czf "$OUT/.warp_cache.tgz.tmp" -C ~/.cache/warp . 2>/dev/null && mv "$OUT/.warp_cache.tgz.tmp" "$OUT/warp_cache.tgz" || true
fi
ls -la "$OUT"
