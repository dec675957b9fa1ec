"""Observation terms, one function per term, registered under its name.

Each function takes the env and returns the term's block [num_envs, size] (scaled; noise and clipping are
added per group by the env). Which terms form a group, in which order and with which documented size, is
declared on the env class (``POLICY_OBS``, ``PRIVILEGED_OBS``, ... and ``GROUPS``); the env checks the sizes at
run time. A new term: a function here with ``@observation`` and an entry in a group.
"""

from __future__ import annotations

from collections.abc import Callable

import torch

OBSERVATIONS: dict[str, Callable[..., torch.Tensor]] = {}


def observation(fn: Callable[..., torch.Tensor]) -> Callable[..., torch.Tensor]:
    """Registers ``fn`` as the observation term named like the function."""
    OBSERVATIONS[fn.__name__] = fn
    return fn


# the terms of LeggedEnv's groups (anymal_d_rough), several shared by the ladder tasks


@observation
def goal_direction(env) -> torch.Tensor:
    return env.goal_dir_b


@observation
def goal_distance(env) -> torch.Tensor:
    return env.goal_dist[:, None].clamp(max=env.cfg.normalization.goal_distance_clip_m)


@observation
def heading_error(env) -> torch.Tensor:
    return torch.stack([torch.sin(env.heading_error), torch.cos(env.heading_error)], -1)


@observation
def projected_gravity(env) -> torch.Tensor:
    return env.robot.projected_gravity


@observation
def base_lin_vel(env) -> torch.Tensor:
    return env.robot.base_lin_vel_b * env.cfg.normalization.lin_vel


@observation
def base_ang_vel(env) -> torch.Tensor:
    return env.robot.base_ang_vel_b * env.cfg.normalization.ang_vel


@observation
def joint_pos(env) -> torch.Tensor:
    return (env.robot.joint_pos - env.default_joint_pos) * env.cfg.normalization.joint_pos


@observation
def joint_vel(env) -> torch.Tensor:
    return env.robot.joint_vel * env.cfg.normalization.joint_vel


@observation
def actions(env) -> torch.Tensor:
    return env.actions


@observation
def standing_mode(env) -> torch.Tensor:
    return env.at_goal.float()[:, None]


@observation
def foot_contact(env) -> torch.Tensor:
    return env.robot.foot_contact.float()


@observation
def foot_contact_force(env) -> torch.Tensor:
    return env.robot.foot_contact_force.flatten(1) * env.cfg.normalization.contact_force


@observation
def leg_contact(env) -> torch.Tensor:
    return env.robot.leg_contact.float()


@observation
def base_contact(env) -> torch.Tensor:
    return env.robot.base_contact.float()[:, None]


@observation
def foot_friction(env) -> torch.Tensor:
    return env.foot_friction


@observation
def added_base_mass(env) -> torch.Tensor:
    return env.added_base_mass[:, None]


@observation
def external_wrench_base(env) -> torch.Tensor:
    return env.external_wrench_base * env.cfg.normalization.external_force


@observation
def terrain_flat(env) -> torch.Tensor:
    return env.terrain_flat.float()[:, None]


# the terms only the ladder tasks' groups use (LadderEnv: policy o_p, imu, height_scan, privileged s_p)


@observation
def joint_vel_history(env) -> torch.Tensor:
    return env.joint_vel_hist.flatten(1) * env.cfg.normalization.joint_vel


@observation
def tracking_error_history(env) -> torch.Tensor:
    return env.tracking_err_hist.flatten(1)


@observation
def imu_history(env) -> torch.Tensor:
    h = env.imu.samples
    nm = env.cfg.normalization
    return torch.cat([h[..., :3] * nm.imu_acc, h[..., 3:] * nm.ang_vel], -1).flatten(1)


@observation
def height_scan(env) -> torch.Tensor:
    clip = env.cfg.normalization.height_scan_clip_m
    return (env.terrain_z - env.robot.base_pos[:, 2:3]).clamp(-clip, clip)


@observation
def body_contact(env) -> torch.Tensor:
    return torch.cat([env.robot.base_contact[:, None], env.robot.leg_contact, env.robot.foot_contact], -1).float()


@observation
def external_force_feet(env) -> torch.Tensor:
    return env.external_force_feet.flatten(1) * env.cfg.normalization.external_force


@observation
def foot_air_time(env) -> torch.Tensor:
    return env.foot_air_time


@observation
def foot_pos_base(env) -> torch.Tensor:
    return env.foot_pos_b.flatten(1)


@observation
def ladder_state(env) -> torch.Tensor:
    s = env.terrain.ladder_state().clone()
    s[:, 5] *= env.cfg.normalization.ladder_rungs
    return s


@observation
def ladder_pose(env) -> torch.Tensor:
    return env.terrain.ladder_pose_b(env.robot.base_pos, env.robot.base_quat, env.robot.base_yaw)
