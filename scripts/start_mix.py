"""The mix of starts that ``ladder_starts`` overrides give: the share of the fresh ladder-world resets that begin from
the start bank, on the rungs, in the trap at the foot, on a staircase, unplaced (a ladder of rung_progress or
trap_progress that took no such start, begun before it) or from the floor ("full": the paper's start), counted over
``--resets`` resets of every world, without learning or stepping. With ``--policy`` the worlds stand at that
checkpoint's curriculum levels (which ladders, so which starts fit), as training resumed from it would.

    OMP_NUM_THREADS=2 python scripts/start_mix.py --policy resources/policies/ladder_teacher/latest.pt \\
        --num_envs 1024 <the training's overrides> ladder_starts.open_prob=0.1

Why (docs/TRAINING_LOG.md, 2026-12-25): under the eleventh session's command two thirds of the ladder steps went to
starts that reached no goal. Training logs the steps' shares (``Metrics/step_share_ladder_<kind>``); this says
what a change of the start probabilities does before GPU time is spent on it.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from legged_ladder.envs.bench import build, load_policy  # noqa: E402
from legged_ladder.envs.ladder_env import START_KINDS  # noqa: E402


def start_mix(env, resets: int) -> dict[str, float]:
    """Shares of ``START_KINDS`` (``LadderEnv.start_kinds``; "full": from the floor, the paper's start) over
    ``resets`` resets of every world of ``env``, among its ladder worlds."""
    counts = torch.zeros(len(START_KINDS))
    all_worlds = torch.arange(env.num_envs, device=env.device)
    for _ in range(resets):
        env.reset_idx(all_worlds)
        counts += (env.start_kinds() & env.terrain.is_ladder).sum(-1).float().cpu()
    total = counts.sum().item()
    return {kind: round(c / total, 4) for kind, c in zip(START_KINDS, counts.tolist())}


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="ladder_teacher")
    p.add_argument("--policy", metavar="FILE", help="a checkpoint whose curriculum levels the worlds take")
    p.add_argument("--num_envs", type=int, default=1024)
    p.add_argument("--resets", type=int, default=4, help="resets of every world counted")
    p.add_argument("--device", default="cpu")
    p.add_argument("overrides", nargs="*", help="config overrides, key=value")
    a = p.parse_intermixed_args(argv)
    for flag in ("resets", "num_envs"):
        if getattr(a, flag) < 1:
            p.error(f"--{flag} {getattr(a, flag)}: must be >= 1")
    if a.policy and not Path(a.policy).is_file():
        p.error(f"--policy {a.policy}: no such checkpoint file")
    env, _, train_cfg = build(a.task, a.num_envs, a.device, a.overrides)
    if not hasattr(env, "start_kinds"):
        p.error(f"--task {a.task}: its worlds hold no ladders (a ladder task with terrain.ladder_fraction > 0)")
    if not env.num_ladder_worlds:
        p.error(f"no ladder world among {a.num_envs}: give more --num_envs or a larger terrain.ladder_fraction")
    if a.policy:
        from legged_ladder.utils.registry import make_runner

        load_policy(make_runner(env, train_cfg, log_dir=None), a.policy, levels=True)
    result = {"ladder_worlds": env.num_ladder_worlds, "resets": a.resets, "policy": a.policy}
    result |= start_mix(env, a.resets)
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
