"""Where the rung-start angle curriculum (ladder_starts.rung_angle_curriculum) takes a trained teacher's rung
starts, on 64 CPU worlds: every ladder reset a pocket rung start (open_prob 1, rung_progress 1), the angle from each
world's rung-start level (from the checkpoint's ladder levels); prints the mean rung-start level and the ended
rung starts' goals and stalls (the base rose too little, ``LadderEnv.climbed_too_little``: a demotion) every 250
steps.

    OMP_NUM_THREADS=1 python scripts/rung_curriculum_rollout.py 2000 resources/policies/ladder_teacher/latest.pt
"""

import sys

import torch

from legged_ladder.envs.legged_env import LeggedEnv
from legged_ladder.evaluation import reset_ended
from legged_ladder.utils.config import apply_overrides
from legged_ladder.utils.registry import get_cfgs, make_env, make_runner

steps = int(sys.argv[1])
policy_path = sys.argv[2]
env_cfg, train_cfg = get_cfgs("ladder_teacher")
apply_overrides(
    env_cfg,
    [
        "terrain.ladder_fraction=1.0",
        "ladder_starts.prob=0.0",
        "ladder_starts.open_prob=1.0",
        "ladder_starts.rung_hold=pocket",
        "ladder_starts.rung_progress=1",
        "ladder_starts.rung_angle_curriculum=True",
        "domain_rand.push_robots=False",
    ],
)
env = make_env("ladder_teacher", env_cfg, num_envs=64, device="cpu", seed=3)
runner = make_runner(env, train_cfg, log_dir=None)
runner.load(policy_path, map_location="cpu")
policy = runner.get_inference_policy(device="cpu")
rc, ids = env.rung_curriculum, torch.arange(env.num_envs)
print(f"start: mean rung level {rc.level.float().mean():.2f} (the ladder levels: the checkpoint's)", flush=True)
obs = env.get_observations()
ended = goals = stalled = 0
with torch.inference_mode():
    for t in range(steps):
        rung, reached = env.started_on_rungs.clone(), env.goal_reached_ever.clone()
        full = LeggedEnv._scored(env, ids)  # simulated from their start, as the rung-start levels count them
        too_little = env.climbed_too_little(ids)  # what demotes a rung start that misses the goal
        obs, _, dones, _ = env.step(policy(obs))
        reset_ended(policy, dones)
        d = dones & rung & full
        ended += int(d.sum())
        goals += int((d & reached).sum())
        stalled += int((d & ~reached & too_little).sum())
        if (t + 1) % 250 == 0:
            level, theta = rc.level.float(), env.terrain.ladder.params.theta_deg
            print(
                f"step {t + 1}: mean rung level {level.mean():.2f} (min {int(level.min())}, max {int(level.max())}); "
                f"rung starts ended {ended}: goals {goals}, stalled {stalled}; ladders now {theta.mean():.1f} deg mean",
                flush=True,
            )
