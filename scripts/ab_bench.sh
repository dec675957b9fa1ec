#!/usr/bin/env bash
# A/B of a speed change: the env benchmark of this tree and of an older one, alternating (new, base, new, base)
# in one command, so both see the same machine, warm kernel cache and clocks (speed is judged as a ratio measured
# in one command). The arguments are envs.bench's; paths among them may be relative to this tree.
#
#   mkdir -p ab_base && git archive <commit> legged_ladder resources/robots | tar x -C ab_base
#   BASE=ab_base bash scripts/ab_bench.sh --task ladder_teacher --num_envs 8192 --no_raw --steps 200 \
#       --policy resources/policies/ladder_teacher/latest.pt
#
# ROUNDS pairs (default 2). A base tree inside this one (untracked, not ignored) travels with a GPU job.
set -euo pipefail
BASE=${BASE:?set BASE to a folder holding the older legged_ladder package (see the header)}
[ -d "$BASE/legged_ladder" ] || { echo "BASE=$BASE holds no legged_ladder package" >&2; exit 2; }
here=$PWD base=$(cd "$BASE" && pwd)
args=()
for a in "$@"; do [ -e "$a" ] && args+=("$(realpath "$a")") || args+=("$a"); done  # paths valid from either tree
for round in $(seq "${ROUNDS:-2}"); do
  for tree in "$here" "$base"; do
    name=$([ "$tree" = "$here" ] && echo new || echo base)
    echo "=== $name, round $round: $tree"
    # run from the tree itself: python -m puts the working directory ahead of PYTHONPATH
    (cd "$tree" && PYTHONPATH="$tree${PYTHONPATH:+:$PYTHONPATH}" python -m legged_ladder.envs.bench "${args[@]}") 2>&1 |
      grep -v "^Module "
  done
done
