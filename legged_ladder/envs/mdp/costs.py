"""The IPO constraint costs of the ladder tasks: their names, in the column order of ``extras["costs"]``,
and the function that computes them.

The one list of them: ``constraint_costs`` computes the columns in this order and the IPO config
(``IPOAlgorithmCfg.cost_names``) takes its default from here.
"""

from __future__ import annotations

import torch

COST_NAMES = ("joint_position", "joint_velocity", "joint_torque")


def constraint_costs(env) -> torch.Tensor:
    """[N, 3] per-step violations, summed over joints (0 inside the limits): joint position outside its soft
    range (rad), joint speed above the drive limit (rad/s), and the torque the actuator in use (PD or
    network) demanded before the drive's clip, the largest of the step's substeps, above the peak torque (Nm)."""
    c = env.cfg.constraints
    q, qd = env.robot.joint_pos, env.robot.joint_vel
    pos = ((env.soft_pos_lower - q).clamp(min=0) + (q - env.soft_pos_upper).clamp(min=0)).sum(-1)
    vel = (qd.abs() - c.joint_vel_limit_rad_s).clamp(min=0).sum(-1)
    tau = (env.sim.actuator.peak_demand - c.joint_torque_limit_nm).clamp(min=0).sum(-1)
    return torch.stack([pos, vel, tau], -1)
