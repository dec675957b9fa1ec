"""Training curves as a small CSV: the scalars that matter, one row per iteration, read from a run's
tensorboard events and appended to a CSV that outlives the machine (``resources/policies/<task>/curves.csv``).

    python -m legged_ladder.utils.curves logs/ladder_teacher/<run> --csv resources/policies/ladder_teacher/curves.csv

Rows whose iteration the CSV already holds are skipped, so a run can be appended again as it grows.
The committed CSV must stay small (<= 5 MB): ``--thin_before 10000`` keeps every second row of the early
iterations, whose curves are long settled, so the file can keep growing.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

# (CSV column, tensorboard tag): rsl-rl's and the env's (Metrics/, Terrain/) scalars
COLUMNS = (
    ("goal_reached_rough", "Metrics/goal_reached_rough"),
    ("goal_reached_ladder", "Metrics/goal_reached_ladder"),
    ("mean_level_rough", "Terrain/mean_level_rough"),
    ("mean_level_ladder", "Terrain/mean_level_ladder"),
    ("climb_height_ladder_m", "Metrics/climb_height_m_ladder"),
    ("above_first_rung_ladder", "Metrics/above_first_rung_ladder"),
    ("tipped_rough", "Metrics/tipped_rough"),
    ("tipped_ladder", "Metrics/tipped_ladder"),
    ("violation_joint_position", "Metrics/violation_joint_position"),
    ("violation_joint_velocity", "Metrics/violation_joint_velocity"),
    ("violation_joint_torque", "Metrics/violation_joint_torque"),
    ("violation_joint_position_ladder", "Metrics/violation_joint_position_ladder"),
    ("goal_reached_ladder_start", "Metrics/goal_reached_ladder_start"),
    ("goal_reached_ladder_rung_start", "Metrics/goal_reached_ladder_rung_start"),
    ("climb_height_ladder_rung_start_m", "Metrics/climb_height_m_ladder_rung_start"),
    ("tipped_ladder_rung_start", "Metrics/tipped_ladder_rung_start"),
    ("mean_level_ladder_rung_start", "Terrain/mean_level_ladder_rung_start"),  # ladder_starts.rung_angle_curriculum
    # ladder_starts.rung_knees=mixed: the rung starts by their knees
    ("goal_reached_ladder_rung_start_stance_knees", "Metrics/goal_reached_ladder_rung_start_stance_knees"),
    ("climb_height_ladder_rung_start_stance_knees_m", "Metrics/climb_height_m_ladder_rung_start_stance_knees"),
    ("tipped_ladder_rung_start_stance_knees", "Metrics/tipped_ladder_rung_start_stance_knees"),
    ("goal_reached_ladder_rung_start_flipped_knees", "Metrics/goal_reached_ladder_rung_start_flipped_knees"),
    ("climb_height_ladder_rung_start_flipped_knees_m", "Metrics/climb_height_m_ladder_rung_start_flipped_knees"),
    ("tipped_ladder_rung_start_flipped_knees", "Metrics/tipped_ladder_rung_start_flipped_knees"),
    # the rung starts on ladders of 60 deg and steeper
    ("goal_reached_ladder_rung_start_steep", "Metrics/goal_reached_ladder_rung_start_steep"),
    ("climb_height_ladder_rung_start_steep_m", "Metrics/climb_height_m_ladder_rung_start_steep"),
    ("tipped_ladder_rung_start_steep", "Metrics/tipped_ladder_rung_start_steep"),
    # ladder_starts.dismount_prob: the rung starts with the front feet on the platform
    ("goal_reached_ladder_rung_start_dismount", "Metrics/goal_reached_ladder_rung_start_dismount"),
    ("climb_height_ladder_rung_start_dismount_m", "Metrics/climb_height_m_ladder_rung_start_dismount"),
    ("tipped_ladder_rung_start_dismount", "Metrics/tipped_ladder_rung_start_dismount"),
    # ladder_starts.trap_prob: the starts in the trap at the ladder's foot
    ("goal_reached_ladder_trap_start", "Metrics/goal_reached_ladder_trap_start"),
    ("climb_height_ladder_trap_start_m", "Metrics/climb_height_m_ladder_trap_start"),
    ("tipped_ladder_trap_start", "Metrics/tipped_ladder_trap_start"),
    # ladder_starts.bank_prob: the starts from a start bank (scripts/hang_bank.py, scripts/student_gap.py --bank)
    ("goal_reached_ladder_bank_start", "Metrics/goal_reached_ladder_bank_start"),
    ("climb_height_ladder_bank_start_m", "Metrics/climb_height_m_ladder_bank_start"),
    ("tipped_ladder_bank_start", "Metrics/tipped_ladder_bank_start"),
    ("goal_reached_ladder_open", "Metrics/goal_reached_ladder_open"),
    ("goal_reached_ladder_long", "Metrics/goal_reached_ladder_long"),
    ("goal_reached_ladder_steep", "Metrics/goal_reached_ladder_steep"),  # and of them at 60 deg or steeper
    # of them, the episodes without the helping hand (ladder_assist.world_share below 1: absent otherwise)
    ("goal_reached_ladder_steep_unhelped", "Metrics/goal_reached_ladder_steep_unhelped"),
    # of the unhelped ones (all, without the help), on ladders of LONG_CLIMB_MIN_LENGTH_M (1.4 m) or more
    ("goal_reached_ladder_steep_long", "Metrics/goal_reached_ladder_steep_long"),
    # of the unhelped full climbs, those at VERTICAL_MIN_THETA_DEG (80 deg) or steeper, of any length
    ("goal_reached_ladder_vertical", "Metrics/goal_reached_ladder_vertical"),
    ("ended_in_trap_ladder", "Metrics/ended_in_trap_ladder"),  # full climbs that end with a front foot under rung 1
    # the share of the ladder steps by kind of start (LadderEnv.start_kinds): the full climbs (from the paper's start),
    # the staircase, rung, trap and bank starts, and unplaced ones (a rung or trap ladder that took no such start)
    ("step_share_ladder_full", "Metrics/step_share_ladder_full"),
    ("step_share_ladder_start", "Metrics/step_share_ladder_start"),
    ("step_share_ladder_rung_start", "Metrics/step_share_ladder_rung_start"),
    ("step_share_ladder_trap_start", "Metrics/step_share_ladder_trap_start"),
    ("step_share_ladder_bank_start", "Metrics/step_share_ladder_bank_start"),
    ("step_share_ladder_unplaced", "Metrics/step_share_ladder_unplaced"),
    # the higher hind foot's rise over where it first stood (LeggedEnv.hind_foot_rise_m): do the hind legs mount?
    ("hind_foot_rise_ladder_m", "Metrics/hind_foot_rise_m_ladder"),
    ("hind_foot_rise_ladder_steep_m", "Metrics/hind_foot_rise_m_ladder_steep"),  # on the paper's ladders alone
    ("stalling_reward", "Episode_Reward/stalling"),  # rewards.scales.stalling (off by default: absent)
    ("step_up_reward", "Episode_Reward/step_up"),  # rewards.scales.step_up (off by default: absent)
    ("loss_behavior", "Loss/behavior"),  # the student's distillation losses
    ("loss_reconstruction", "Loss/reconstruction"),
    ("noise_std", "Policy/mean_std"),
    ("episode_length", "Train/mean_episode_length"),
    ("steps_per_s", "Perf/total_fps"),
)
HEADER = ["iteration"] + [name for name, _ in COLUMNS]


def read_run(run_dir: str | Path) -> dict[int, dict[str, float]]:
    """{iteration: {column: value}} from every tensorboard event file under ``run_dir``."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    files = sorted(Path(run_dir).rglob("events.out.tfevents.*"))
    if not files:
        raise FileNotFoundError(f"no tensorboard event files under {run_dir}")
    rows: dict[int, dict[str, float]] = {}
    for f in files:
        acc = EventAccumulator(str(f), size_guidance={"scalars": 0})
        acc.Reload()
        tags = set(acc.Tags()["scalars"])
        for name, tag in COLUMNS:
            if tag in tags:
                for ev in acc.Scalars(tag):
                    rows.setdefault(int(ev.step), {})[name] = float(ev.value)
    return rows


def _read_csv(path: Path) -> tuple[list[str], list[list[str]]]:
    """(header, rows) of a curves CSV, blank lines left out."""
    with path.open() as f:
        reader = csv.reader(f)
        header = next(reader)
        return header, [line for line in reader if line]


def append_csv(rows: dict[int, dict[str, float]], path: str | Path, continue_numbering: bool = False) -> int:
    """Appends the rows of iterations past the CSV's last one; returns how many were written.
    ``continue_numbering``: a run that counts from 0 again (``train.py --init_from``: fresh iteration counter)
    is shifted to start right after the CSV's last iteration, all its rows kept."""
    path = Path(path)
    last = -1
    if path.is_file() and path.stat().st_size:
        header, lines = _read_csv(path)
        if header != HEADER:
            if not set(header) <= set(HEADER):
                raise ValueError(f"{path} has columns {header}; this version writes {HEADER}")
            # columns were added since the file was written: rewrite it with them (empty in old rows)
            with path.open("w", newline="") as f:
                writer = csv.writer(f)
                writer.writerow(HEADER)
                for line in lines:
                    old = dict(zip(header, line))
                    writer.writerow([old.get(name, "") for name in HEADER])
        last = max((int(line[0]) for line in lines), default=-1)
    if continue_numbering and rows:
        shift = last + 1 - min(rows)
        rows = {it + shift: row for it, row in rows.items()}
    new = [it for it in sorted(rows) if it > last]
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a", newline="") as f:
        writer = csv.writer(f)
        if last < 0 and (not path.is_file() or path.stat().st_size == 0):
            writer.writerow(HEADER)
        for it in new:
            writer.writerow([it] + [_fmt(rows[it].get(name)) for name, _ in COLUMNS])
    return len(new)


def thin_csv(path: str | Path, before_iteration: int, keep_every: int = 2) -> int:
    """Keeps only the rows whose iteration is a multiple of ``keep_every`` among those before
    ``before_iteration`` (later rows untouched); returns how many rows were dropped."""
    if keep_every < 1:
        raise ValueError(f"keep_every={keep_every} must be >= 1 (1 keeps every row)")
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no curves CSV at {path} to thin")
    header, lines = _read_csv(path)
    kept = [line for line in lines if int(line[0]) >= before_iteration or int(line[0]) % keep_every == 0]
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        writer.writerows(kept)
    return len(lines) - len(kept)


def _fmt(value) -> str:
    return "" if value is None else f"{value:.6g}"


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description="Append a run's training curves to a CSV")
    p.add_argument("run_dir", nargs="*", help="run folder(s) with tensorboard events, oldest first")
    p.add_argument("--csv", required=True, help="the CSV to append to (created with a header if absent)")
    p.add_argument(
        "--continue_numbering",
        action="store_true",
        help="the run counts its iterations from 0 again (train.py --init_from): number its rows on from the "
        "CSV's last iteration instead of skipping them",
    )
    p.add_argument(
        "--thin_before",
        type=int,
        metavar="ITERATION",
        help="after appending, keep only every --keep_every-th row before this iteration (keeps the file small)",
    )
    p.add_argument("--keep_every", type=int, default=2, help="with --thin_before: keep iterations divisible by this")
    args = p.parse_args(argv)
    if not args.run_dir and args.thin_before is None:
        p.error("give run folder(s) to append, --thin_before to thin the CSV, or both")
    for run in args.run_dir:
        rows = read_run(run)
        n = append_csv(rows, args.csv, args.continue_numbering)
        print(f"{run}: {n} new rows -> {args.csv}")
        if rows and n == 0 and not args.continue_numbering:
            print(
                f"  all {len(rows)} iterations of {run} are at or before the CSV's last one: already appended, or a "
                "run that counts from 0 again (--init_from): then add --continue_numbering"
            )
    if args.thin_before is not None:
        n = thin_csv(args.csv, args.thin_before, args.keep_every)
        print(f"{args.csv}: dropped {n} rows before iteration {args.thin_before} (kept every {args.keep_every})")


if __name__ == "__main__":
    main()
