"""utils.eval_table (goals per cell of evaluate.py results) and scripts/judge_teacher.sh (the judging suite)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from legged_ladder.utils import eval_table

REPO = Path(__file__).resolve().parents[2]
JUDGE = REPO / "scripts" / "judge_teacher.sh"


def write_summary(folder: Path, cells, command="evaluate.py --task ladder_teacher --policy P.pt --thetas 30 --out X"):
    """A summary.json as evaluate.py writes it, reduced to what the table reads: cells (angle, radius, agents,
    success rate, failures) and the command."""
    folder.mkdir(parents=True)
    summary = {"command": command, "checkpoint": "P.pt", "cells": []}
    for theta, radius, agents, goals, fails in cells:
        summary["cells"].append(
            {
                "theta_deg": theta,
                "radius_cm": radius,
                "agents": agents,
                "success_rate": goals / agents,
                "failures": dict(
                    zip(("tipped_over", "fell_off_ladder", "timed_out_below_first_rung", "timed_out_on_ladder"), fails)
                ),
            }
        )
    (folder / "summary.json").write_text(json.dumps(summary))
    return folder


def test_result_folders_make_one_table_over_the_union_of_their_cells(tmp_path):
    a = write_summary(tmp_path / "a", [(45.0, 2.5, 32, 19, (0, 0, 11, 2)), (30.0, 2.5, 32, 27, (0, 0, 2, 3))])
    b = write_summary(tmp_path / "b", [(60.0, 2.5, 32, 1, (1, 0, 24, 6))])
    lines = eval_table.tables([a, b]).splitlines()
    assert lines[0] == "| | 30 deg, 2.5 cm | 45 deg, 2.5 cm | 60 deg, 2.5 cm |"
    assert lines[2] == f"| {a} | 27/32 | 19/32 | - |"
    assert lines[3] == f"| {b} | - | - | 1/32 |"
    # failures in a fixed order, kinds with no agent left out
    with_failures = eval_table.tables([b], failures=True).splitlines()[2]
    assert with_failures == f"| {b} | 1/32 (below1 24, on 6, tip 1) |"
    # the time-outs on the ladder by feet off the floor at the end, where the summary has them
    summary = json.loads((b / "summary.json").read_text())
    summary["cells"][0]["timed_out_on_ladder_by_feet_up"] = [0, 0, 1, 5, 0]
    (b / "summary.json").write_text(json.dumps(summary))
    with_feet = eval_table.tables([b], failures=True).splitlines()[2]
    assert with_feet == f"| {b} | 1/32 (below1 24, on 6 [3 up 5, 2 up 1], tip 1) |"


def test_suites_make_a_table_per_evaluation_with_a_row_per_suite(tmp_path):
    new, old = tmp_path / "judge" / "new", tmp_path / "judge" / "old"
    write_summary(new / "start", [(45.0, 2.5, 32, 19, (0, 0, 11, 2))], "evaluate.py --policy N.pt --thetas 45 --out O")
    write_summary(new / "trap", [(45.0, 2.5, 32, 16, (0, 0, 15, 1))])
    write_summary(old / "start", [(45.0, 2.5, 32, 14, (0, 0, 15, 3))], "evaluate.py --policy M.pt --thetas 45 --out P")
    assert eval_table.is_suite(new) and not eval_table.is_suite(new / "start")
    title_start, start, title_trap, trap = eval_table.tables([new, old]).split("\n\n")
    # the shared flags head each table: no checkpoint, no output folder
    assert title_start == "start (`evaluate.py --thetas 45`)" and title_trap.startswith("trap (`")
    assert f"| {new} | 19/32 |" in start and f"| {old} | 14/32 |" in start
    assert f"| {new} | 16/32 |" in trap and str(old) not in trap  # the old suite has no trap evaluation


def test_bad_paths_are_refused_by_name(tmp_path, capsys):
    with pytest.raises(FileNotFoundError, match="missing: no summary.json"):
        eval_table.tables([tmp_path / "missing"])
    suite = tmp_path / "suite"
    write_summary(suite / "start", [(45.0, 2.5, 32, 19, (0, 0, 11, 2))])
    plain = write_summary(tmp_path / "plain", [(45.0, 2.5, 32, 19, (0, 0, 11, 2))])
    with pytest.raises(ValueError, match="mix of suites"):
        eval_table.tables([suite, plain])
    with pytest.raises(SystemExit):
        eval_table.main([str(tmp_path / "missing")])
    assert "no summary.json" in capsys.readouterr().err
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "summary.json").write_text("{")
    with pytest.raises(ValueError, match="broken/summary.json: not JSON"):
        eval_table.tables([broken])
    (broken / "summary.json").write_text(json.dumps({"cells": [{"theta_deg": 45, "agents": 32}]}))
    with pytest.raises(ValueError, match=r"a cell lacks \['radius_cm', 'success_rate'\]"):
        eval_table.tables([broken])


def test_suites_whose_rows_ran_differently_say_so(tmp_path):
    write_summary(tmp_path / "a" / "start", [(45.0, 2.5, 32, 19, (0, 0, 11, 2))], "evaluate.py --thetas 45")
    write_summary(tmp_path / "b" / "start", [(45.0, 2.5, 32, 14, (0, 0, 15, 3))], "evaluate.py --thetas 45 --seed 2")
    title = eval_table.tables([tmp_path / "a", tmp_path / "b"]).split("\n\n")[0]
    assert "flags differ" in title and "`evaluate.py --thetas 45 --seed 2`" in title


def test_by_length_splits_each_cell_by_ladder_length(tmp_path):
    a = write_summary(tmp_path / "a", [(60.0, 2.5, 32, 6, (0, 0, 1, 25)), (30.0, 2.5, 32, 20, (0, 0, 2, 10))])
    summary = json.loads((a / "summary.json").read_text())
    bins = {  # goals, agents per bin: 6 = 6 + 0 at 60 deg, 20 = 12 + 8 at 30 deg
        60.0: [(1.0, 1.5, 6, 8), (1.5, 2.0, 0, 24)],
        30.0: [(1.0, 1.5, 12, 12), (1.5, 2.0, 8, 20)],
    }
    for cell in summary["cells"]:
        cell["success_by_length"] = [
            {"from_m": lo, "to_m": hi, "agents": n, "success_rate": g / n} for lo, hi, g, n in bins[cell["theta_deg"]]
        ]
    (a / "summary.json").write_text(json.dumps(summary))
    b = write_summary(tmp_path / "b", [(60.0, 2.5, 32, 1, (0, 0, 1, 30))])  # an older summary: no bins
    lines = eval_table.tables([a, b], by_length=True).splitlines()
    assert lines[0] == "| | cell | 1-1.5 m | 1.5-2 m |"
    assert lines[2] == f"| {a} | 30 deg, 2.5 cm | 12/12 | 8/20 |"  # rows by angle, as the columns of the plain table
    assert lines[3] == f"| {a} | 60 deg, 2.5 cm | 6/8 | 0/24 |"
    assert lines[4] == f"| {b} | 60 deg, 2.5 cm | - | - |"
    with pytest.raises(ValueError, match="no cell has success_by_length"):
        eval_table.tables([b], by_length=True)
    with pytest.raises(SystemExit):  # two kinds of table at once
        eval_table.main([str(a), "--by_length", "--failures"])


FAKE_EVALUATE = """
import json, sys
from pathlib import Path
args = sys.argv[1:]
out = Path(args[args.index("--out") + 1])
if "--trap_starts" in args and "FAIL_TRAP" in str(out.parent):
    sys.exit("stand-in evaluator: failing on purpose")
thetas = []
for a in args[args.index("--thetas") + 1:]:
    if a.startswith("--"):
        break
    thetas.append(float(a))
cells = [{"theta_deg": t, "radius_cm": 2.5, "agents": 32, "success_rate": 0.5, "failures": {}} for t in thetas]
out.mkdir(parents=True)
ckpt = args[args.index("--policy") + 1]
(out / "summary.json").write_text(json.dumps({"command": " ".join(args), "checkpoint": ckpt, "cells": cells}))
"""


def judge(ckpt, out, env=None):
    return subprocess.run(["bash", str(JUDGE), str(ckpt), str(out)], env=env, capture_output=True, text=True)


@pytest.fixture
def stand_in(tmp_path):
    """An environment whose evaluator is a stand-in that writes a summary.json (50% of 32 agents a cell), and a
    checkpoint file in a folder with a space in its name."""
    fake = tmp_path / "fake_evaluate.py"
    fake.write_text(FAKE_EVALUATE)
    ckpt = tmp_path / "my runs" / "teacher.pt"
    ckpt.parent.mkdir()
    ckpt.write_bytes(b"not read by the stand-in")
    return {**os.environ, "EVALUATE": f"{sys.executable} {fake}", "PYTHON": sys.executable}, ckpt


NAMES = [
    "start",
    "trap",
    "rung",
    "frontier_start",
    "frontier_trap",
    "short",
    "short_steep",
    "mid",
    "rung_steep",
    "top",
    "dismount",
    "steep",
    "hang",
    "mid_help",
    "long",
    "short_vertical",
]


def test_judge_teacher_runs_its_suite_and_resumes(stand_in, tmp_path):
    """The evaluations of the suite run (paths with spaces intact), the tables follow, and a second call keeps every
    finished evaluation of the same checkpoint and refuses a folder of another."""
    env, ckpt = stand_in
    out = tmp_path / "judge out"
    done = judge(ckpt, out, env)
    assert done.returncode == 0, done.stderr
    assert sorted(p.parent.name for p in out.glob("*/summary.json")) == sorted(NAMES)
    steep = json.loads((out / "steep" / "summary.json").read_text())
    assert steep["checkpoint"] == str(ckpt)
    assert "--noise_free" in steep["command"] and "--thetas 70 90" in steep["command"]
    parts = done.stdout.split("\n\n")
    at = next(i for i, part in enumerate(parts) if part.startswith("steep (`"))
    assert parts[at + 1].splitlines()[2] == f"| {out} | 16/32 | 16/32 |"  # 70 and 90 deg, 50% of 32

    again = judge(ckpt, out, env)
    assert again.returncode == 0 and again.stdout.count("kept ") == len(NAMES)
    fresh = tmp_path / "fresh"
    dry = subprocess.run(
        ["bash", str(JUDGE), str(ckpt), str(fresh)], env={**env, "DRY_RUN": "1"}, capture_output=True, text=True
    )
    assert [line.split(":")[0] for line in dry.stdout.splitlines()] == NAMES and not fresh.exists()

    other = tmp_path / "other.pt"
    other.write_bytes(b"another teacher")
    refused = judge(other, out, env)
    assert refused.returncode == 2 and f"is of checkpoint '{ckpt}', not {other}" in refused.stderr


def test_judge_teacher_finishes_the_others_when_one_fails(stand_in, tmp_path):
    env, ckpt = stand_in
    out = tmp_path / "FAIL_TRAP"  # the stand-in fails the two trap-start evaluations here
    done = judge(ckpt, out, env)
    assert done.returncode == 1
    assert "judge_teacher.sh: trap failed, see" in done.stderr and "frontier_trap failed" in done.stderr
    finished = sorted(p.parent.name for p in out.glob("*/summary.json"))
    assert finished == sorted(n for n in NAMES if "trap" not in n)
    titles = [part.split(" (`")[0] for part in done.stdout.strip().split("\n\n")[::2]]
    assert titles == finished  # a table for each that finished, in alphabetical order


def test_judge_teacher_refuses_a_missing_checkpoint(tmp_path):
    missing = judge(tmp_path / "nope.pt", tmp_path / "out")
    assert missing.returncode == 2 and "no checkpoint at" in missing.stderr and "nope.pt" in missing.stderr


def test_the_short_failure_names_cover_the_protocols_failure_kinds():
    """eval_table keeps evaluation's failure kinds under short names without importing it (torch, the envs):
    a kind added there must get a short name here."""
    from legged_ladder import evaluation

    assert set(eval_table.FAILURE_SHORT) == set(evaluation.FAILURES)
