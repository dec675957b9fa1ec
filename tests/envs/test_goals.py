"""Goal sampling (envs/goals.py) and the ladder type moving its worlds' goals onto the platform."""

import math

import torch

from legged_ladder.envs.goals import sample_goals


def test_goals_lie_at_the_commanded_distance_and_height():
    gen = torch.Generator().manual_seed(0)
    goals = sample_goals(2000, (1.0, 5.0), 0.55, lambda m: torch.rand(m, generator=gen))
    dist = goals.pos_w[:, :2].norm(dim=-1)
    assert dist.min() >= 1.0 - 1e-6 and dist.max() <= 5.0 + 1e-6 and dist.std() > 0.8
    assert (goals.pos_w[:, 2] == 0.55).all()
    for yaw in (goals.yaw, goals.spawn_yaw):
        assert yaw.abs().max() <= math.pi and yaw.min() < -3.0 and yaw.max() > 3.0
    angle = torch.atan2(goals.pos_w[:, 1], goals.pos_w[:, 0])
    assert abs((angle > 0).float().mean().item() - 0.5) < 0.05  # all directions around the spawn


def test_ladder_worlds_get_their_goal_on_the_platform(teacher_env):
    env = teacher_env
    ids = torch.arange(env.num_envs)
    goals = sample_goals(env.num_envs, (1.0, 5.0), 0.55, env.terrain.uniform)
    rough_goal = goals.pos_w.clone()
    env.terrain.reset(ids, goals)
    ladder = env.terrain.is_ladder
    plat = env.terrain.ladder.params.platform_top_point(env.cfg.terrain.ladder_goal_past_edge_m)
    torch.testing.assert_close(goals.pos_w[ladder, :2], plat[ladder, :2])
    torch.testing.assert_close(goals.pos_w[ladder, 2], plat[ladder, 2] + 0.55)
    assert (goals.yaw[ladder] == 0).all()
    assert (goals.spawn_yaw[ladder].abs() <= math.radians(env.cfg.terrain.ladder_spawn_yaw_deg) + 1e-6).all()
    torch.testing.assert_close(goals.pos_w[~ladder], rough_goal[~ladder])  # rough worlds keep theirs
    env.reset_worlds(ids)  # back to a consistent episode for the other tests
