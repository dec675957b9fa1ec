"""Golden rollouts: every built-in task, 8 CPU worlds, a fixed seed and 60 steps of fixed actions.

Records what a refactor of the env must keep: every observation group, each reward term and the IPO costs.
``python tests/envs/golden_rollout.py`` re-records ``tests/envs/golden/<task>.pt`` (only when a change of behaviour
is intended: say why in the commit); ``tests/envs/test_golden_rollout.py`` compares against them.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import torch

GOLDEN_DIR = Path(__file__).parent / "golden"
NUM_WORLDS, NUM_STEPS, SEED = 8, 60, 7
FULL_EVERY = 10  # every observation group in full at steps 9, 19, ...; their row sums at every step


def fixed_actions(step: int, num_worlds: int, num_actions: int) -> torch.Tensor:
    """A smooth, world- and joint-dependent pattern (no randomness)."""
    w = torch.arange(num_worlds, dtype=torch.float32)[:, None]
    j = torch.arange(num_actions, dtype=torch.float32)[None, :]
    return 0.6 * torch.sin(0.35 * step + 0.7 * j + 0.3 * w) + 0.1 * math.cos(0.05 * step)


def rollout(task: str) -> dict:
    """Runs the task's golden rollout; returns {"obs/<group>/sum": [steps, worlds], "obs/<group>/<step>":
    [worlds, dim], "reward/<term>": [steps, worlds], "costs": [steps, worlds, costs], "done": ...}."""
    from legged_ladder.utils.registry import get_cfgs, make_env

    cfg, _ = get_cfgs(task)
    cfg.terrain.ladder_fraction = 0.5  # ladder and rough worlds both
    cfg.env.episode_length_s = 0.5  # time-outs at steps 25 and 50: the reset path (and snapshot resumes) too
    env = make_env(task, cfg, num_envs=NUM_WORLDS, device="cpu", seed=SEED)
    out: dict[str, list] = {}
    add = lambda key, value: out.setdefault(key, []).append(value.detach().cpu().clone())
    for step in range(NUM_STEPS):
        obs, _, dones, extras = env.step(fixed_actions(step, NUM_WORLDS, env.num_actions))
        for group in sorted(obs.keys()):
            add(f"obs/{group}/sum", obs[group].sum(-1))
            if step % FULL_EVERY == FULL_EVERY - 1:
                out[f"obs/{group}/{step}"] = obs[group].detach().cpu().clone()
        for name, term in sorted(env.reward_terms.items()):
            add(f"reward/{name}", term)
        if "costs" in extras:
            add("costs", extras["costs"])
        add("done", dones.float())
    return {k: torch.stack(v) if isinstance(v, list) else v for k, v in out.items()}


def golden_tasks() -> list[str]:
    from legged_ladder.utils.registry import task_names

    return task_names()


def record(tasks: list[str]) -> None:
    GOLDEN_DIR.mkdir(exist_ok=True)
    for task in tasks:
        path = GOLDEN_DIR / f"{task}.pt"
        torch.save(rollout(task), path)
        print(f"recorded {path} ({path.stat().st_size / 1e3:.0f} kB)")


if __name__ == "__main__":
    torch.set_num_threads(1)
    record(sys.argv[1:] or golden_tasks())
