"""The episode's command: a goal position and heading (Table II's p_goal, psi_goal) and the spawn heading.

Every world first draws a rough-terrain goal (a random point at a random distance, random headings); a
terrain type may then move the goals of its worlds (ladder worlds: onto the platform, facing on).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import torch


@dataclass
class EpisodeGoals:
    pos_w: torch.Tensor  # [m, 3] goal base position in the world's frame (m)
    yaw: torch.Tensor  # [m] goal heading (rad)
    spawn_yaw: torch.Tensor  # [m] the robot's heading at the spawn (rad)


def sample_goals(
    m: int, distance_m: tuple[float, float], base_height_m: float, rand: Callable[[int], torch.Tensor]
) -> EpisodeGoals:
    """``m`` goals at a uniform angle and a distance in ``distance_m`` from the spawn (the world origin),
    at base height ``base_height_m``; goal and spawn headings uniform in [-pi, pi). ``rand(m)`` draws U(0, 1)."""
    angle = rand(m) * 2 * math.pi
    lo, hi = distance_m
    dist = lo + (hi - lo) * rand(m)
    pos = torch.stack([dist * torch.cos(angle), dist * torch.sin(angle), torch.full_like(dist, base_height_m)], -1)
    goal_yaw = (rand(m) * 2 - 1) * math.pi
    spawn_yaw = (rand(m) * 2 - 1) * math.pi
    return EpisodeGoals(pos, goal_yaw, spawn_yaw)
