"""Condenses train.py's console output (rsl-rl's block of "key: value" lines per iteration) to one line every
``--every`` iterations, and for the last iteration read, with the ladder teacher's figures; lines outside the
blocks (start-up, warnings, errors) pass as they are. Piped live, it also prints the wall-clock time (UTC) at
which the first iteration's block arrived: the start-up time of a chunk on a fresh machine. For the output of a
remote job that comes back as a tail of a few thousand characters (pipefail keeps the chunk's exit status):

    set -o pipefail; bash scripts/train_chunk.sh 480 2>&1 | python scripts/condense_train_log.py
"""

from __future__ import annotations

import argparse
import re
import sys
import time

ANSI = re.compile(r"\x1b\[[0-9;]*m")
HEAD = re.compile(r"Learning iteration (\d+)/(\d+)")
NUMBER = re.compile(r"^\s*([^:]+):\s+(-?(?:[0-9.]+(?:[eE][+-]?[0-9]+)?|nan|inf))s?\s*$")  # "  Mean reward: 12.3"
KEY_VALUE = re.compile(r"^\s*[^:]+:\s")  # any line of a block: its numbers, run name, elapsed time, ETA
LAST = re.compile(r"^\s*ETA:\s")  # rsl-rl's last line of a block
# (short name, rsl-rl's label or the env's tag) in the order printed
COLUMNS = (
    ("rew", "Mean reward"),
    ("len", "Mean episode length"),
    ("std", "Mean action std"),
    ("gr", "Metrics/goal_reached_rough"),
    ("grL", "Metrics/goal_reached_ladder"),
    ("grLS", "Metrics/goal_reached_ladder_start"),
    ("grRS", "Metrics/goal_reached_ladder_rung_start"),
    ("chRS", "Metrics/climb_height_m_ladder_rung_start"),
    ("tipRS", "Metrics/tipped_ladder_rung_start"),
    ("grRSs", "Metrics/goal_reached_ladder_rung_start_stance_knees"),
    ("grRSf", "Metrics/goal_reached_ladder_rung_start_flipped_knees"),
    ("chRSs", "Metrics/climb_height_m_ladder_rung_start_stance_knees"),
    ("chRSf", "Metrics/climb_height_m_ladder_rung_start_flipped_knees"),
    ("tipRSs", "Metrics/tipped_ladder_rung_start_stance_knees"),
    ("tipRSf", "Metrics/tipped_ladder_rung_start_flipped_knees"),
    ("grLong", "Metrics/goal_reached_ladder_long"),
    ("grOpen", "Metrics/goal_reached_ladder_open"),
    ("lvlL", "Terrain/mean_level_ladder"),
    ("lvlRS", "Terrain/mean_level_ladder_rung_start"),  # ladder_starts.rung_angle_curriculum
    ("lvlR", "Terrain/mean_level_rough"),
    ("t", "Iteration time"),
    ("sps", "Steps per second"),
)


def condense(lines, every: int = 10, clock=time.gmtime):
    """Yields the condensed lines of ``lines`` (train.py's output, one string per line)."""
    it, values, in_block, printed, seen_first = None, {}, False, True, False

    def summary():
        return " ".join([f"it {it}"] + [f"{short} {values[label]}" for short, label in COLUMNS if label in values])

    for raw in lines:
        line = ANSI.sub("", raw.rstrip("\n"))
        head = HEAD.search(line)
        if head:
            if in_block and not printed and it % every == 0:  # the previous block, cut short (no ETA line)
                yield summary()
            it, values, in_block, printed = int(head.group(1)), {}, True, False
            if not seen_first:
                seen_first = True
                yield "first iteration " + time.strftime("%H:%M:%S", clock())
            continue
        if in_block:
            number = NUMBER.match(line)
            if number:
                values[number.group(1).strip()] = number.group(2)
            if LAST.match(line):
                in_block = False
                if it % every == 0:
                    printed = True
                    yield summary()
            if KEY_VALUE.match(line):  # (numbers too); blank and separator lines go below
                continue
        if line.strip() and not set(line.strip()) <= set("-#="):
            yield line
    if not printed:  # the last iteration read, whatever its number
        yield summary()


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--every", type=int, default=10, help="one line per this many iterations (default 10)")
    args = p.parse_args(argv)
    if args.every < 1:
        p.error(f"--every {args.every}: must be 1 or more")
    for line in condense(sys.stdin, args.every):
        print(line, flush=True)


if __name__ == "__main__":
    main()
