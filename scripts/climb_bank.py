"""A start bank of mid-climb states from a policy's own successful climbs, for training to start from (#15).

Why: from the floor the teacher now climbs some long steep ladders (15841: 3 of 32 on 1.4-2.2 m ladders at 60 deg
and at 70 deg), but from posed rung starts on 60-75 deg ladders it reaches none: it stands with four feet on the
rungs until the time-out (docs/TRAINING_LOG.md). A posed start has no gait phase and no velocity. The states of
real climbs, recorded while all feet are on the rungs, hand training the robot in the middle of a moving climb,
higher up long ladders than the floor climbs mostly get. This script rolls a policy out on ``evaluate.py``'s
ladders, snapshots every ``--record_every_s`` the agents in their first episode with at least ``--min_feet_up``
feet off the floor and not yet at the goal, and keeps the snapshots of the agents that went on to reach the goal
(``--outcome any``: of every agent), with their ladders, as a start bank (``legged_ladder/envs/start_bank.py``):
``ladder_starts.bank_file=FILE ladder_starts.bank_prob=P`` (unscored, logged as ``Metrics/*_ladder_bank_start``).

    OMP_NUM_THREADS=1 python scripts/climb_bank.py --bank resources/start_banks/climb_60_70.pt --device cpu \\
        --policy resources/policies/ladder_teacher/latest.pt --thetas 60 70 --lengths 1.4 2.2 --radii 2.5 \\
        --ladders 16 --num_envs 256 --noise_free

Every other flag is ``legged_ladder/evaluate.py``'s (the policy, the ladders and the time limit of its
protocol; ``--task`` defaults to ladder_teacher), and so are config overrides (``ladder_assist.*`` records helped
climbs: the bank's meta keeps the overrides). A bank start's climb counts from where the recorded agent's episode
began (``start_base_z``: the floor, or the rung start's height with ``--rung_starts``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from legged_ladder import evaluate, evaluation  # noqa: E402
from legged_ladder.envs.start_bank import StartBank  # noqa: E402
from legged_ladder.utils import cli  # noqa: E402

# evaluate.py flags with no meaning here: the rollouts are recorded, not filmed, compared, pushed or scored by term,
# and the policy acts from the first step
REFUSED_FLAGS = ("--video", "--out", "--compare", "--perturb", "--hold_start", "--hang", "--reward_terms_from")
OUTCOME_CHOICES = ("success", "any")


def parse_args(argv=None) -> tuple[argparse.Namespace, argparse.Namespace, list[str]]:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0], add_help=False)
    p.add_argument("--bank", required=True, metavar="FILE", help="where the start bank is written")
    p.add_argument("--record_every_s", type=float, default=0.25, help="seconds between an agent's snapshots")
    p.add_argument("--min_feet_up", type=int, default=4, help="feet off the floor (1-4) for a snapshot to count")
    p.add_argument(
        "--outcome", choices=OUTCOME_CHOICES, default="success", help="keep the snapshots of agents with this end"
    )
    own, rest = p.parse_known_args(argv)
    if own.record_every_s <= 0:
        p.error(f"--record_every_s={own.record_every_s} must be > 0")
    if not 1 <= own.min_feet_up <= 4:
        p.error(f"--min_feet_up={own.min_feet_up}: a robot has 1-4 feet to lift off the floor")
    refused = [r for r in rest if r.split("=")[0] in REFUSED_FLAGS]
    if refused:
        p.error(f"{refused}: not for climb_bank.py (it records the policy's own unpushed rollouts)")
    if not any(r == "--policy" or r.startswith("--policy=") for r in rest):
        p.error("--policy FILE is required: the climbs recorded are that checkpoint's")
    if not any(r == "--task" or r.startswith("--task=") for r in rest):
        rest = ["--task", "ladder_teacher", *rest]
    overrides = [r for r in rest if "=" in r and not r.startswith("-")]
    return own, evaluate.parse_args(rest), overrides


class Snapshots:
    """The ``on_step`` hook of ``evaluation.run_protocol``: every ``every`` steps, the states of the agents still
    in their first episode, not yet at the goal, with ``min_feet_up`` feet or more off the floor."""

    def __init__(self, env, every: int, min_feet_up: int):
        self.env, self.every, self.min_feet_up = env, every, min_feet_up
        self.steps = 0
        self.reached = torch.zeros(env.num_envs, dtype=torch.bool, device=env.device)
        self.banks: list[StartBank] = []
        self.agents: list[torch.Tensor] = []  # the world of each snapshot, per bank

    def __call__(self) -> None:
        env = self.env
        self.steps += 1
        first = env.episode_steps == self.steps  # no reset since the protocol's start
        self.reached |= first & env.at_goal
        if self.steps % self.every:
            return
        _, sole_z = evaluation.foot_positions(env)
        up = (sole_z > evaluation.FLOOR_CLEARANCE_M).sum(-1)
        rows = (first & ~self.reached & (up >= self.min_feet_up) & env.terrain.is_ladder).nonzero().flatten()
        if len(rows):
            self.banks.append(StartBank.record(env, rows))
            self.agents.append(rows.cpu())


def record(own: argparse.Namespace, args: argparse.Namespace, overrides: list[str]) -> StartBank:
    protocol = evaluate.protocol_from_args(args)
    _, train_cfg = cli.task_cfgs(args)
    path = cli.policy_path(args, train_cfg)
    env, policy = evaluate.protocol_env(args.task, path, protocol, args)
    every = max(1, round(own.record_every_s / env.dt))
    snaps = Snapshots(env, every, own.min_feet_up)
    results = evaluation.run_protocol(env, policy, protocol, progress=False, on_step=snaps)
    success = results["outcome"] == evaluation.OUTCOMES.index("success")
    keep_agent = success if own.outcome == "success" else torch.ones_like(success)
    theta = results["theta_deg"]
    for t in sorted({float(v) for v in theta.tolist()}):
        at = theta == t
        print(f"{t:g} deg: {int((at & success).sum())} of {int(at.sum())} agents reach the goal")
    if not snaps.banks:
        raise SystemExit(
            f"climb_bank: no agent of {env.num_envs} had {own.min_feet_up} feet off the floor; no bank written"
        )
    agents = torch.cat(snaps.agents)
    kept = keep_agent[agents]
    if not kept.any():
        raise SystemExit(
            f"climb_bank: none of the {int(agents.unique().numel())} agents snapshot on the rungs had the outcome "
            f"{own.outcome!r}; no bank written"
        )
    meta = dict(
        policy=str(path),
        record_every_s=every * env.dt,
        min_feet_up=own.min_feet_up,
        outcome=own.outcome,
        thetas=list(args.thetas),
        lengths=list(args.lengths),
        overrides=overrides,
        start_base_z="the recorded episode's start",
    )
    bank = StartBank.cat(snaps.banks).take(kept.to(env.device))
    bank.meta = meta
    print(f"{int(kept.sum())} snapshots of {int(agents[kept].unique().numel())} agents kept")
    return bank


def main(argv=None) -> StartBank:
    own, args, overrides = parse_args(argv)
    bank = record(own, args, overrides)
    bank.save(own.bank)
    print(f"{len(bank)} mid-climb states -> {own.bank}")
    return bank


if __name__ == "__main__":
    main()
