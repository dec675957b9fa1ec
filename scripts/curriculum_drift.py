"""How a checkpoint's curriculum levels drift under a curriculum rule, without learning: the policy acts on its own
training levels (``--checkpoint_levels`` of the env bench) with the given overrides, and the ladder levels and the
rung starts' angle levels are printed as histograms (levels 0-9) every ``--every`` steps. Compares rules (e.g.
``terrain.ladder_demote_below_fraction``) before spending GPU time on them.

    OMP_NUM_THREADS=1 python scripts/curriculum_drift.py --policy resources/policies/ladder_teacher/latest.pt \
        --num_envs 128 --steps 3000 terrain.ladder_demote_below_fraction=0.3 <the training's ladder_starts overrides>
"""

from __future__ import annotations

import argparse
import time

import torch

from legged_ladder.envs.bench import build, policy_actions


def histogram(levels: torch.Tensor, num_levels: int) -> str:
    return f"{torch.bincount(levels, minlength=num_levels).tolist()} mean {levels.float().mean():.2f}"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="ladder_teacher")
    p.add_argument("--policy", required=True, metavar="FILE", help="a checkpoint with its curriculum (slim or full)")
    p.add_argument("--num_envs", type=int, default=128)
    p.add_argument("--device", default="cpu")
    p.add_argument("--steps", type=int, default=3000, help="policy steps (50 Hz: 1000 is 20 s, about one episode)")
    p.add_argument("--every", type=int, default=250)
    p.add_argument("overrides", nargs="*", help="config overrides, key=value (train ones as train.key=value)")
    a = p.parse_args()
    env, _, train_cfg = build(a.task, a.num_envs, a.device, ["terrain.ladder_fraction=1.0", *a.overrides])
    act = policy_actions(env, train_cfg, a.policy, levels=True)
    cur, rungs = env.terrain.curriculum, getattr(env, "rung_curriculum", None)
    ladder = cur.is_ladder
    t0 = time.time()
    for i in range(a.steps + 1):
        if i % a.every == 0:
            line = f"step {i} ({time.time() - t0:.0f} s) ladder levels {histogram(cur.level[ladder], cur.num_levels)}"
            if rungs is not None:
                line += f"; rung-start levels {histogram(rungs.level[ladder], cur.num_levels)}"
            print(line, flush=True)
        with torch.inference_mode():
            env.step(act())


if __name__ == "__main__":
    main()
