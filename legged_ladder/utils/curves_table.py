"""Means of a curves CSV (``utils.curves``) over stretches of iterations, as a markdown table: how a run is
judged between sessions without tensorboard, and the tables of docs/TRAINING_LOG.md.

    python -m legged_ladder.utils.curves_table resources/policies/ladder_teacher/curves.csv --since 6007 --bins 6

Rates (columns named goal_reached_*, tipped_*, violation_*, above_first_rung_*, ended_in_trap_*) print as
percentages; empty cells (a metric the run did not log) are left out of the means, and a bin without any value
prints "-".
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from legged_ladder.utils.curves import HEADER

# the teacher's judging columns (README Status, #15), in the order the log's tables give them
DEFAULT_COLUMNS = (
    "goal_reached_ladder",
    "goal_reached_ladder_long",
    "goal_reached_ladder_steep",
    "goal_reached_ladder_steep_unhelped",  # (ladder_assist.world_share runs only)
    "goal_reached_ladder_steep_long",
    "goal_reached_ladder_vertical",
    "hind_foot_rise_ladder_steep_m",
    "ended_in_trap_ladder",
    "goal_reached_ladder_trap_start",
    "goal_reached_ladder_start",
    "goal_reached_rough",
    "mean_level_ladder",
    "mean_level_ladder_rung_start",
    "goal_reached_ladder_rung_start",
    "above_first_rung_ladder",
    "tipped_ladder",
    "stalling_reward",  # (rewards.scales.stalling runs only; "-" elsewhere)
    "noise_std",
    "steps_per_s",
)
RATE_PREFIXES = ("goal_reached_", "tipped_", "violation_", "above_first_rung_", "ended_in_trap_")


def read_rows(path: str | Path) -> list[dict[str, str]]:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no curves CSV at {path} (written by python -m legged_ladder.utils.curves)")
    with path.open() as f:
        return list(csv.DictReader(f))


def bin_means(
    rows: list[dict[str, str]], columns, since: int | None = None, until: int | None = None, bins: int = 5
) -> tuple[list[tuple[int, int]], dict[str, list[float | None]]]:
    """([(first, last) iteration of each bin], {column: [mean per bin, None where the bin has no value]}):
    the rows with ``since`` <= iteration <= ``until`` cut into ``bins`` runs of (nearly) equal length."""
    unknown = [c for c in columns if c not in HEADER[1:]]
    if unknown:
        raise ValueError(f"unknown curves column(s) {unknown}; the CSV has {HEADER[1:]}")
    if bins < 1:
        raise ValueError(f"bins={bins} must be >= 1")
    its = sorted(
        int(r["iteration"])
        for r in rows
        if (since is None or int(r["iteration"]) >= since) and (until is None or int(r["iteration"]) <= until)
    )
    if not its:
        raise ValueError(f"no rows between iterations {since} and {until}")
    by_it = {int(r["iteration"]): r for r in rows}
    bins = min(bins, len(its))
    cuts = [round(i * len(its) / bins) for i in range(bins + 1)]
    spans = [its[a:b] for a, b in zip(cuts, cuts[1:])]
    means: dict[str, list[float | None]] = {}
    for col in columns:
        means[col] = []
        for span in spans:
            vals = [float(by_it[i][col]) for i in span if by_it[i].get(col, "") != ""]
            means[col].append(sum(vals) / len(vals) if vals else None)
    return [(s[0], s[-1]) for s in spans], means


def _cell(col: str, value: float | None) -> str:
    if value is None:
        return "-"
    if col.startswith(RATE_PREFIXES):
        return f"{100 * value:.3g}%"
    if col == "steps_per_s":
        return f"{value / 1000:.1f} k"
    return f"{value:.3g}"


def markdown(spans, means) -> str:
    head = "| iterations | " + " | ".join(f"{a}-{b}" for a, b in spans) + " |"
    rule = "|---" * (len(spans) + 1) + "|"
    body = ["| " + col + " | " + " | ".join(_cell(col, v) for v in vals) + " |" for col, vals in means.items()]
    return "\n".join([head, rule, *body])


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description="Means of a curves CSV over stretches of iterations (markdown)")
    p.add_argument("csv", help="a curves CSV, e.g. resources/policies/ladder_teacher/curves.csv")
    p.add_argument("--since", type=int, help="first iteration (default: the CSV's first)")
    p.add_argument("--until", type=int, help="last iteration (default: the CSV's last)")
    p.add_argument("--bins", type=int, default=5, help="stretches of equal length (default: %(default)s)")
    p.add_argument("--columns", nargs="+", default=list(DEFAULT_COLUMNS), help="CSV columns (default: %(default)s)")
    a = p.parse_args(argv)
    try:
        print(markdown(*bin_means(read_rows(a.csv), a.columns, a.since, a.until, a.bins)))
    except (FileNotFoundError, ValueError) as e:
        p.error(str(e))


if __name__ == "__main__":
    main()
