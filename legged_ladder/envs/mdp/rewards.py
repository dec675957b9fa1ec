"""Table I of the paper, one function per term (symbols of Table II), registered under its name.

Each function takes the env and returns the bracketed term per world; the table's coefficient is the default
scale in ``RewardScales`` (a term runs where its scale is non-zero) and the env multiplies by the policy dt.
The robot state is ``env.robot`` (``envs/state.py``), read after every policy step (``LeggedEnv._update_state``).
Four terms are not in the table: ``termination`` (legged_gym's tip-over penalty, see its comment),
``stalling`` and ``step_up`` (off by default) and ``joint_limits`` (the PPO baseline's penalty). A new reward: a
function here with ``@reward`` and a scale.
"""

from __future__ import annotations

from collections.abc import Callable

import torch

REWARDS: dict[str, Callable[..., torch.Tensor]] = {}


def reward(fn: Callable[..., torch.Tensor]) -> Callable[..., torch.Tensor]:
    """Registers ``fn`` as the reward term named like the function."""
    REWARDS[fn.__name__] = fn
    return fn


@reward
def position_tracking(env) -> torch.Tensor:
    # 3 (not delta_goal (v_b . p_goal_hat - v_over^2) + 1.5 delta_goal)
    v_over = (env.robot.base_lin_vel_b.norm(dim=-1) - env.cfg.rewards.max_speed_m_s).clamp(min=0.0)
    toward = (env.robot.base_lin_vel_b * env.goal_dir_b).sum(-1)
    return torch.where(env.at_goal, torch.full_like(toward, 1.5), toward - v_over.square())


@reward
def heading_tracking(env) -> torch.Tensor:
    # 0.5 exp(-10 (psi_goal - psi_b)^2) exp(-4 |p_goal|^2); heading error wrapped to [-pi, pi]
    return torch.exp(-10.0 * env.heading_error.square()) * torch.exp(-4.0 * env.goal_dist.square())


@reward
def base_motion(env) -> torch.Tensor:
    # 0.2 (exp(-v_bz^2) + exp(-0.5 (roll_rate^2 + pitch_rate^2)))
    w = env.robot.base_ang_vel_b
    return torch.exp(-env.robot.base_lin_vel_b[:, 2].square()) + torch.exp(-0.5 * (w[:, 0].square() + w[:, 1].square()))


@reward
def joints(env) -> torch.Tensor:
    # -0.001 sum_i (0.01 tau_i^2 + qd_i^2 + 0.2 |qdd_i|). The paper prints "0.2 qdd_i": a signed sum
    # is no cost, and squared with this coefficient it would be 800x legged_gym's dof_acc penalty
    # (2e-4 vs 2.5e-7) and swamp every other term (~50 per step under random actions), so we read it
    # as the magnitude |qdd_i|, which is of the size of the qd_i^2 term.
    return (0.01 * env.robot.joint_torque.square() + env.robot.joint_vel.square() + 0.2 * env.joint_acc.abs()).sum(-1)


@reward
def action_rate(env) -> torch.Tensor:
    # -0.01 sum (q*_t - q*_{t-1})^2
    return (env.q_target - env.last_q_target).square().sum(-1)


@reward
def action_smoothness(env) -> torch.Tensor:
    # -0.01 sum (q*_{t-2} - 2 q*_{t-1} + q*_t)^2
    return (env.last_last_q_target - 2 * env.last_q_target + env.q_target).square().sum(-1)


@reward
def foot_slippage(env) -> torch.Tensor:
    # -0.25 sum_feet c_k |v_k| (1 - 0.8 * 1(mu_k < 0.5))
    low_mu = (env.foot_friction < 0.5).float()
    return (env.robot.foot_contact.float() * env.robot.foot_vel.norm(dim=-1) * (1.0 - 0.8 * low_mu)).sum(-1)


@reward
def flat_orientation(env) -> torch.Tensor:
    # -delta_f (g_x^2 + g_y^2)(1 + 8 delta_goal)
    g = env.robot.projected_gravity
    return env.terrain_flat.float() * (g[:, 0].square() + g[:, 1].square()) * (1.0 + 8.0 * env.at_goal.float())


@reward
def stand_still(env) -> torch.Tensor:
    # -0.5 delta_f delta_goal sum |q*_i - q_i0|
    dev = (env.q_target - env.default_joint_pos).abs().sum(-1)
    return env.terrain_flat.float() * env.at_goal.float() * dev


@reward
def stand_still_contact(env) -> torch.Tensor:
    # -0.5 delta_goal sum_feet (not c_k)
    return env.at_goal.float() * (~env.robot.foot_contact).float().sum(-1)


@reward
def collision(env) -> torch.Tensor:
    # -0.1 sum_{thighs, shanks} c_k
    return env.robot.leg_contact.float().sum(-1)


@reward
def base_collision(env) -> torch.Tensor:
    # -c_base
    return env.robot.base_contact.float()


@reward
def termination(env) -> torch.Tensor:
    # not in Table I: 1 on the step an episode ends by tipping beyond 100 deg (time-outs excluded).
    # Without a cost on falling, lunging toward the goal (position_tracking paid at once) and falling
    # out-earns standing still, and the ladder teacher settles there (docs/TRAINING_LOG.md).
    return env.tipped_buf.float()


@reward
def stalling(env) -> torch.Tensor:
    # not in Table I (ours, after the stalling penalty of Rudin et al. 2022): 1 while the base moves slower than
    # rewards.stall_speed_m_s farther than rewards.stall_goal_distance_m from the goal. Table I pays a robot that
    # stands still before or on a ladder (Base Motion, up to 0.4 /s) and nothing takes that away, so the stuck
    # teachers stand ~80% of their failed climbs (docs/TRAINING_LOG.md). Scale 0 (the default): off
    # rewards.stall_window_s > 0: slow over that window (the base moved under stall_speed_m_s x window since its
    # start, a full window into the episode), so that swaying in place is stalling too
    r = env.cfg.rewards
    if r.stall_window_s > 0:
        full = env.episode_steps >= env.stall_window_steps
        slow = full & (env.base_moved_window_m < r.stall_speed_m_s * r.stall_window_s)
    else:
        slow = env.robot.base_lin_vel_b.norm(dim=-1) < r.stall_speed_m_s
    return (slow & (env.goal_dist > r.stall_goal_distance_m)).float()


@reward
def step_up(env) -> torch.Tensor:
    # not in Table I (ours): how far each foot standing on something rose above the highest point it had stood on
    # this episode, summed over the feet, per second of the step (the scale reads per metre; LeggedEnv.foot_step_up_m).
    # Standing: the terrain pushes the foot up by STEP_UP_MIN_SUPPORT_N or more (a foot against a riser's face or
    # under a rung, the trap at the ladder's foot, earns nothing). A ratchet (foot_height_gain): a foot that steps
    # down and up again earns nothing twice, a fall nothing. Why: handed a still hang on a 90 deg ladder, the teacher
    # moves no foot (docs/TRAINING_LOG.md, 2026-12-24, seventh session); a step to the next rung pays nothing there
    # until the base follows. Scale 0 (the default): off
    return env.foot_step_up_m / env.dt


STEP_UP_MIN_SUPPORT_N = 20.0  # upward terrain force on a foot that counts as standing for step_up (~4% of the weight)


def foot_height_gain(
    best_z: torch.Tensor, z: torch.Tensor, standing: torch.Tensor, weight: torch.Tensor | None = None
) -> tuple[torch.Tensor, torch.Tensor]:
    """(gain [N], new best [N, 4]) of the step_up term: each standing foot gains what its height ``z`` (m) lies
    above ``best_z``, the highest it stood on so far (NaN, as after a reset: the foot's height now, no gain),
    times its ``weight`` [4] if given (rewards.step_up_hind_weight)."""
    best = torch.where(best_z.isnan(), z, best_z)
    per_foot = torch.where(standing, (z - best).clamp(min=0.0), 0.0)
    gain = (per_foot if weight is None else per_foot * weight).sum(-1)
    return gain, torch.where(standing, torch.maximum(best, z), best)


@reward
def joint_limits(env) -> torch.Tensor:
    # not in Table I: the IPO constraint costs as a reward penalty (the PPO baseline, ladder_teacher_ppo)
    return env.costs.sum(-1)
