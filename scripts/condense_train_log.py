"""Condenses train.py's console output (rsl-rl's block of "key: value" lines per iteration) to one line every
``--every`` iterations with the ladder teacher's figures; other lines (start-up, warnings, errors) pass as they
are, and the wall-clock time of the first iteration is printed (the start-up time of a chunk on a fresh
machine). For the output of a remote job that comes back as a tail of a few thousand characters:

    bash scripts/train_chunk.sh 480 ladder_starts.open_prob=0.3 2>&1 | python scripts/condense_train_log.py
"""

from __future__ import annotations

import argparse
import re
import sys
import time

ANSI = re.compile(r"\x1b\[[0-9;]*m")
HEAD = re.compile(r"Learning iteration (\d+)/(\d+)")
NUMBER = re.compile(r"^\s*([^:]+):\s+(-?[0-9.]+(?:[eE][+-]?[0-9]+)?)s?\s*$")  # "  Mean reward: 12.3"
BLOCK_TEXT = re.compile(r"^\s{2,}[^:]+:\s")  # an indented non-numeric line of a block: run name, elapsed time, ETA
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
    ("chRSs", "Metrics/climb_height_m_ladder_rung_start_stance_knees"),
    ("chRSf", "Metrics/climb_height_m_ladder_rung_start_flipped_knees"),
    ("tipRSs", "Metrics/tipped_ladder_rung_start_stance_knees"),
    ("tipRSf", "Metrics/tipped_ladder_rung_start_flipped_knees"),
    ("grLong", "Metrics/goal_reached_ladder_long"),
    ("grOpen", "Metrics/goal_reached_ladder_open"),
    ("lvlL", "Terrain/mean_level_ladder"),
    ("lvlR", "Terrain/mean_level_rough"),
    ("t", "Iteration time"),
    ("sps", "Steps per second"),
)


def condense(lines, every: int = 10, clock=time.gmtime):
    """Yields the condensed lines of ``lines`` (train.py's output, one string per line)."""
    it, values, seen_first = None, {}, False

    def summary():
        if it is not None and it % every == 0:
            return " ".join([f"it {it}"] + [f"{short} {values[label]}" for short, label in COLUMNS if label in values])

    for raw in lines:
        line = ANSI.sub("", raw.rstrip("\n"))
        head = HEAD.search(line)
        if head:
            if (done := summary()) is not None:
                yield done
            it, values = int(head.group(1)), {}
            if not seen_first:
                seen_first = True
                yield "first iteration " + time.strftime("%H:%M:%S", clock())
            continue
        number = NUMBER.match(line)
        if number and it is not None:
            values[number.group(1).strip()] = number.group(2)
        elif it is not None and BLOCK_TEXT.match(line):
            continue
        elif line.strip() and not set(line.strip()) <= set("-#="):
            yield line
    if (done := summary()) is not None:
        yield done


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
