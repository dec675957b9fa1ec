"""Goals per cell of ``evaluate.py`` results as markdown tables: how two checkpoints are compared cell by cell
(the tables of docs/TRAINING_LOG.md) without opening each ``summary.json``.

    python -m legged_ladder.utils.eval_table eval_a eval_b          # evaluate.py --out folders: one table
    python -m legged_ladder.utils.eval_table judge/8852 judge/8220  # scripts/judge_teacher.sh suites: a table
                                                                    # per evaluation, a row per suite
    python -m legged_ladder.utils.eval_table judge/8852 --failures  # with each cell's failure counts
    python -m legged_ladder.utils.eval_table judge/14099 --by_length  # goals per ladder length, a row per cell

A cell prints as goals/agents (``success_rate`` x ``agents`` of ``summary.json``), with ``--failures`` followed by
the counts of its failure kinds that are not 0 (below1: timed out below the first rung, on: timed out on the
ladder, tip: tipped over, fell: fell off the ladder); where the summary has them, the time-outs on the ladder
follow with how many feet were off the floor at the end (``on 28 [4 up 3, 3 up 25]``: the three-feet-up stall).
Columns are the union of the rows' cells ("-" where a row lacks one), named by angle and rung radius.

``--by_length`` splits each cell by ladder length instead (the ``success_by_length`` bins of ``summary.json``): a
row per cell, a column per length bin. Why: a cell of 1-3 m ladders can be won on its short ladders alone; all of
teacher 14099's goals at 60 deg and steeper were on ladders of 1.3 m or less (docs/TRAINING_LOG.md, thirteenth
session), which the cell's total does not show.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

SUMMARY = "summary.json"
CELL_KEYS = ("theta_deg", "radius_cm", "agents", "success_rate")  # what the table reads of a cell
FAILURE_SHORT = {  # evaluation.FAILURES (not imported: torch, the envs) by short names
    "timed_out_below_first_rung": "below1",
    "timed_out_on_ladder": "on",
    "tipped_over": "tip",
    "fell_off_ladder": "fell",
}


def read_summary(folder: str | Path) -> dict:
    path = Path(folder) / SUMMARY
    if not path.is_file():
        raise FileNotFoundError(f"{folder}: no {SUMMARY} (an evaluate.py --out folder, or a suite of them)")
    try:
        summary = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not JSON ({e})") from None
    cells = summary.get("cells") if isinstance(summary, dict) else None
    if not isinstance(cells, list):
        raise ValueError(f"{path}: no list of cells (not an evaluate.py summary)")
    for cell in cells:
        missing = [k for k in CELL_KEYS if k not in cell]
        if missing:
            raise ValueError(f"{path}: a cell lacks {missing} (has {sorted(cell)})")
    return summary


def is_suite(folder: str | Path) -> bool:
    """A folder without its own summary.json whose subfolders hold evaluate.py results (judge_teacher.sh)."""
    folder = Path(folder)
    return not (folder / SUMMARY).is_file() and any((sub / SUMMARY).is_file() for sub in folder.glob("*/"))


def cell_key(cell: dict) -> tuple[float, float]:
    return float(cell["theta_deg"]), float(cell["radius_cm"])


def cell_name(key: tuple[float, float]) -> str:
    return f"{key[0]:g} deg, {key[1]:g} cm"


def goals_text(entry: dict) -> str:
    """goals/agents of a cell or of one of its length bins (``success_rate`` x ``agents``)."""
    return f"{round(entry['success_rate'] * entry['agents'])}/{entry['agents']}"


def cell_text(cell: dict, failures: bool = False) -> str:
    text = goals_text(cell)
    if failures:
        counts = cell.get("failures", {})
        order = [k for k in FAILURE_SHORT if k in counts] + [k for k in counts if k not in FAILURE_SHORT]
        by_feet = cell.get("timed_out_on_ladder_by_feet_up") or []  # absent in summaries before 14704's judge
        feet = ", ".join(f"{k} up {by_feet[k]}" for k in range(len(by_feet) - 1, -1, -1) if by_feet[k])
        kinds = [
            f"{FAILURE_SHORT.get(k, k)} {counts[k]}" + (f" [{feet}]" if feet and k == "timed_out_on_ladder" else "")
            for k in order
            if counts[k]
        ]
        if kinds:
            text += " (" + ", ".join(kinds) + ")"
    return text


def flags_of(summary: dict) -> str:
    """The evaluate.py command of a summary without its checkpoint and output folder: what the rows share."""
    words, out, skip = summary.get("command", "").split(), [], False
    for word in words:
        if skip:
            skip = False
        elif word in ("--policy", "--out"):
            skip = True
        else:
            out.append(word)
    return " ".join(out)


def markdown(rows: list[tuple[str, dict]], failures: bool = False) -> str:
    """One table: a row per (label, summary), a column per (angle, radius) cell of any of them."""
    keys = sorted({cell_key(cell) for _, summary in rows for cell in summary["cells"]})
    head = "| | " + " | ".join(cell_name(k) for k in keys) + " |"
    rule = "|---" * (len(keys) + 1) + "|"
    body = []
    for label, summary in rows:
        by_key = {cell_key(c): c for c in summary["cells"]}
        texts = [cell_text(by_key[k], failures) if k in by_key else "-" for k in keys]
        body.append(f"| {label} | " + " | ".join(texts) + " |")
    return "\n".join([head, rule, *body])


def length_markdown(rows: list[tuple[str, dict]]) -> str:
    """One table: a row per (label, cell), a column per ladder-length bin of any of them."""
    bins = sorted(
        {(b["from_m"], b["to_m"]) for _, s in rows for c in s["cells"] for b in c.get("success_by_length", [])}
    )
    if not bins:
        labels = [label for label, _ in rows]
        raise ValueError(f"{labels}: no cell has success_by_length (summaries of an older evaluate.py)")
    head = "| | cell | " + " | ".join(f"{lo:g}-{hi:g} m" for lo, hi in bins) + " |"
    rule = "|---" * (len(bins) + 2) + "|"
    body = []
    for label, summary in rows:
        for cell in sorted(summary["cells"], key=cell_key):
            by_bin = {(b["from_m"], b["to_m"]): b for b in cell.get("success_by_length", [])}
            texts = [goals_text(by_bin[k]) if k in by_bin else "-" for k in bins]
            body.append(f"| {label} | {cell_name(cell_key(cell))} | " + " | ".join(texts) + " |")
    return "\n".join([head, rule, *body])


def tables(paths: list[str | Path], failures: bool = False, by_length: bool = False) -> str:
    """Plain result folders make one table (a row each); suites make a table per evaluation any of them holds,
    in alphabetical order, with a row per suite that holds it."""
    if not paths:
        raise ValueError("give at least one evaluate.py --out folder or judge_teacher.sh suite")
    kinds = [(Path(p), is_suite(p)) for p in paths]
    suites = [p for p, suite in kinds if suite]
    plain = [p for p, suite in kinds if not suite]
    if suites and plain:
        raise ValueError(f"mix of suites {[str(s) for s in suites]} and result folders {[str(p) for p in plain]}")
    table = length_markdown if by_length else lambda rows: markdown(rows, failures)
    if plain:
        return table([(str(p), read_summary(p)) for p in plain])
    names = sorted({sub.name for suite in suites for sub in suite.glob("*/") if (sub / SUMMARY).is_file()})
    out = []
    for name in names:
        rows = [(str(s), read_summary(s / name)) for s in suites if (s / name / SUMMARY).is_file()]
        flags = {label: flags_of(summary) for label, summary in rows}
        title = f"{name} (`{flags[rows[0][0]]}`)"
        if len(set(flags.values())) > 1:  # rows not of the same evaluation: say how each ran
            title += "; flags differ: " + "; ".join(f"{label}: `{f}`" for label, f in flags.items())
        out.append(title + "\n\n" + table(rows))
    return "\n\n".join(out)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description="Goals per cell of evaluate.py results (markdown tables)")
    p.add_argument("paths", nargs="+", help="evaluate.py --out folders, or suites of them (scripts/judge_teacher.sh)")
    p.add_argument("--failures", action="store_true", help="add each cell's failure counts")
    p.add_argument("--by_length", action="store_true", help="goals per ladder-length bin, a row per cell")
    a = p.parse_args(argv)
    if a.failures and a.by_length:
        p.error("--failures and --by_length make different tables: give one")
    try:
        print(tables(a.paths, a.failures, a.by_length))
    except (FileNotFoundError, ValueError) as e:
        p.error(str(e))


if __name__ == "__main__":
    main()
