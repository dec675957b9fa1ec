"""A start bank of robots hanging still on steep ladders, for the teacher to learn steep climbing from (#15).

No teacher yet holds on at 90 deg: from rung starts it tips over or slides down the rungs (docs/TRAINING_LOG.md).
The model can hang there: rung starts with pocket holds and flipped knees, held at their start's joint targets
plus one constant offset (``HANG_OFFSET``) under the PD alone, stay on their rungs. This script settles such
starts for ``--settle_s`` and saves the agents still on their ladder (not tipped over, the base sunk less than
``--max_sink_m``), with their ladders, as a start bank (``legged_ladder/envs/start_bank.py``) that training starts a
share of its ladder episodes from: ``ladder_starts.bank_file=FILE ladder_starts.bank_prob=P`` (unscored, logged as
``Metrics/*_ladder_bank_start``).

    OMP_NUM_THREADS=1 python scripts/hang_bank.py --bank resources/start_banks/hang_60_90.pt --device cpu \\
        --thetas 60 70 80 90 --radii 2.5 --ladders 32 --num_envs 512 --noise_free

Every other flag is ``legged_ladder/evaluate.py``'s (the ladders of its protocol; ``--rung_starts pocket`` is
implied, ``--time_limit`` is ``--settle_s``, ``--task`` defaults to ladder_teacher), and so are config overrides
(``ladder_starts.rung_knees`` defaults to flipped here).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from legged_ladder import evaluate, evaluation  # noqa: E402
from legged_ladder.envs.start_bank import StartBank  # noqa: E402
from legged_ladder.evaluation import HANG_OFFSET, HoldWithOffset  # noqa: E402

# evaluate.py flags that have no meaning here (hang_bank.py sets --rung_starts, --time_limit and --noise_free itself)
REFUSED_FLAGS = (
    "--policy",
    "--video",
    "--out",
    "--compare",
    "--perturb",
    "--hold_start",
    "--rung_starts",
    "--time_limit",
    "--trap_starts",
    "--dismount",
    "--risers",
    "--hang",
)


def parse_args(argv=None) -> tuple[argparse.Namespace, argparse.Namespace]:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0], add_help=False)
    p.add_argument("--bank", required=True, metavar="FILE", help="where the start bank is written")
    p.add_argument("--settle_s", type=float, default=2.0, help="seconds the starts settle before they are saved")
    p.add_argument("--max_sink_m", type=float, default=0.15, help="keep agents whose base sank less than this (m)")
    p.add_argument(
        "--offset", type=float, nargs=12, default=list(HANG_OFFSET), help="joint-target offset (action units)"
    )
    own, rest = p.parse_known_args(argv)
    if own.settle_s <= 0 or own.max_sink_m <= 0:
        p.error(f"--settle_s={own.settle_s} and --max_sink_m={own.max_sink_m} must be > 0")
    # the PD alone holds the robot: no policy, video or output folder of evaluate.py, no help, no pushes
    refused = [r for r in rest if r.split("=")[0] in REFUSED_FLAGS or r.startswith("ladder_assist.")]
    if refused:
        p.error(f"{refused}: not for hang_bank.py (it holds each start under the PD alone, noise-free, unhelped)")
    if not any(r.startswith("ladder_starts.rung_knees=") for r in rest):
        rest.insert(0, "ladder_starts.rung_knees=flipped")  # first: a trailing --thetas would take it as a value
    if not any(r == "--task" or r.startswith("--task=") for r in rest):
        rest = ["--task", "ladder_teacher", *rest]
    ev = evaluate.parse_args([*rest, "--rung_starts", "pocket", "--time_limit", str(own.settle_s), "--noise_free"])
    return own, ev


def record(own: argparse.Namespace, args: argparse.Namespace) -> StartBank:
    protocol = evaluate.protocol_from_args(args)
    env, _ = evaluate.protocol_env(args.task, None, protocol, args)
    policy = HoldWithOffset(env, own.offset)
    evaluation.run_protocol(env, policy, protocol, progress=False)
    # no reset since the start: the world did not tip over (or blow up)
    unbroken = env.episode_steps == evaluation.protocol_steps(protocol, env.dt)
    sink = env.start_base_z - env.robot.base_pos[:, 2]  # from the rung start's own height
    keep = unbroken & (sink < own.max_sink_m) & env.terrain.is_ladder
    rows = keep.nonzero().flatten()
    theta = env.terrain.ladder.params.theta_deg
    for t in sorted({float(v) for v in theta.tolist()}):
        at, kept = theta == t, keep & (theta == t)
        sank = f"{float(sink[kept].median()):.3f} m" if kept.any() else "-"
        print(f"{t:g} deg: {int(kept.sum())} of {int(at.sum())} hang (their base sank {sank}, median)")
    if len(rows) == 0:
        raise SystemExit(f"hang_bank: no agent hung on for {own.settle_s} s (of {env.num_envs}); no bank written")
    meta = dict(settle_s=own.settle_s, offset=list(own.offset), thetas=list(args.thetas), rung_where=args.rung_where)
    meta["start_base_z"] = "rung start"
    return StartBank.record(env, rows, **meta)


def main(argv=None) -> None:
    own, args = parse_args(argv)
    bank = record(own, args)
    bank.save(own.bank)
    print(f"{len(bank)} hanging states -> {own.bank}")


if __name__ == "__main__":
    main()
