#!/usr/bin/env bash
# A/B of a speed change: the env benchmark of this tree and of an older one, alternating (new, base, new, base)
# in one command, so both see the same machine, warm kernel cache and clocks (speed is judged as a ratio measured
# in one command). The arguments are envs.bench's; the paths given to --policy and --trace are taken from the
# directory the script is called from, for both trees.
#
#   mkdir -p ab_base && git archive <commit> legged_ladder resources/robots | tar x -C ab_base
#   BASE=ab_base bash scripts/ab_bench.sh --task ladder_teacher --num_envs 8192 --no_raw --steps 200 \
#       --policy resources/policies/ladder_teacher/latest.pt
#
# ROUNDS pairs (default 2). A base tree inside this one (untracked, not ignored) travels with a GPU job.
set -euo pipefail
BASE=${BASE:?set BASE to a folder holding the older legged_ladder package (see the header)}
[ -d "$BASE/legged_ladder" ] || { echo "BASE=$BASE holds no legged_ladder package" >&2; exit 2; }
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd) base=$(cd "$BASE" && pwd)
[ "$base" != "$here" ] || { echo "BASE=$BASE is this tree: give an older copy" >&2; exit 2; }
rounds=${ROUNDS:-2}
[[ "$rounds" =~ ^[1-9][0-9]*$ ]] || { echo "ROUNDS=$rounds: need a whole number >= 1" >&2; exit 2; }
args=() path_next=0
for a in "$@"; do  # path flags made absolute: each bench runs from its own tree
  if [ "$path_next" = 1 ]; then args+=("$(realpath -m "$a")") path_next=0
  elif [[ "$a" == --policy=* || "$a" == --trace=* ]]; then args+=("${a%%=*}=$(realpath -m "${a#*=}")")
  else args+=("$a"); [[ "$a" == --policy || "$a" == --trace ]] && path_next=1; fi
done
for round in $(seq "$rounds"); do
  for tree in "$here" "$base"; do
    name=$([ "$tree" = "$here" ] && echo new || echo base)
    echo "=== $name, round $round: $tree"
    # from the tree itself: python -m puts the working directory ahead of PYTHONPATH
    set +e
    (cd "$tree" && PYTHONPATH="$tree${PYTHONPATH:+:$PYTHONPATH}" python -m legged_ladder.envs.bench "${args[@]}") 2>&1 |
      grep -v "^Module "
    status=${PIPESTATUS[0]}
    set -e
    [ "$status" = 0 ] || { echo "the $name bench exited with $status" >&2; exit "$status"; }
  done
done
