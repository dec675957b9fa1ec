"""Table I of the paper as ``_reward_<name>`` methods (symbols of Table II). Each returns the bracketed
term per env; the table's coefficient is the default scale in ``RewardScales`` and the env multiplies by
the policy dt. All quantities come from the env's state buffers updated after every policy step.
One term is not in the table: ``_reward_termination`` (legged_gym's tip-over penalty, see its comment)."""

from __future__ import annotations

import torch


class TableIRewards:
    """Mixin for a goal-reaching legged env; see ``LeggedEnv._update_state`` for the buffers used."""

    def _reward_position_tracking(self) -> torch.Tensor:
        # 3 (not delta_goal (v_b . p_goal_hat - v_over^2) + 1.5 delta_goal)
        v_over = (self.base_lin_vel_b.norm(dim=-1) - self.cfg.rewards.max_speed_m_s).clamp(min=0.0)
        toward = (self.base_lin_vel_b * self.goal_dir_b).sum(-1)
        return torch.where(self.at_goal, torch.full_like(toward, 1.5), toward - v_over.square())

    def _reward_heading_tracking(self) -> torch.Tensor:
        # 0.5 exp(-10 (psi_goal - psi_b)^2) exp(-4 |p_goal|^2); heading error wrapped to [-pi, pi]
        return torch.exp(-10.0 * self.heading_error.square()) * torch.exp(-4.0 * self.goal_dist.square())

    def _reward_base_motion(self) -> torch.Tensor:
        # 0.2 (exp(-v_bz^2) + exp(-0.5 (roll_rate^2 + pitch_rate^2)))
        w = self.base_ang_vel_b
        return torch.exp(-self.base_lin_vel_b[:, 2].square()) + torch.exp(-0.5 * (w[:, 0].square() + w[:, 1].square()))

    def _reward_joints(self) -> torch.Tensor:
        # -0.001 sum_i (0.01 tau_i^2 + qd_i^2 + 0.2 |qdd_i|). The paper prints "0.2 qdd_i": a signed sum
        # is no cost, and squared with this coefficient it would be 800x legged_gym's dof_acc penalty
        # (2e-4 vs 2.5e-7) and swamp every other term (~50 per step under random actions), so we read it
        # as the magnitude |qdd_i|, which is of the size of the qd_i^2 term.
        return (0.01 * self.joint_torque.square() + self.joint_vel.square() + 0.2 * self.joint_acc.abs()).sum(-1)

    def _reward_action_rate(self) -> torch.Tensor:
        # -0.01 sum (q*_t - q*_{t-1})^2
        return (self.q_target - self.last_q_target).square().sum(-1)

    def _reward_action_smoothness(self) -> torch.Tensor:
        # -0.01 sum (q*_{t-2} - 2 q*_{t-1} + q*_t)^2
        return (self.last_last_q_target - 2 * self.last_q_target + self.q_target).square().sum(-1)

    def _reward_foot_slippage(self) -> torch.Tensor:
        # -0.25 sum_feet c_k |v_k| (1 - 0.8 * 1(mu_k < 0.5))
        low_mu = (self.foot_friction < 0.5).float()
        return (self.foot_contact.float() * self.foot_vel.norm(dim=-1) * (1.0 - 0.8 * low_mu)).sum(-1)

    def _reward_flat_orientation(self) -> torch.Tensor:
        # -delta_f (g_x^2 + g_y^2)(1 + 8 delta_goal)
        g = self.projected_gravity
        return self.terrain_flat.float() * (g[:, 0].square() + g[:, 1].square()) * (1.0 + 8.0 * self.at_goal.float())

    def _reward_stand_still(self) -> torch.Tensor:
        # -0.5 delta_f delta_goal sum |q*_i - q_i0|
        dev = (self.q_target - self.default_joint_pos).abs().sum(-1)
        return self.terrain_flat.float() * self.at_goal.float() * dev

    def _reward_stand_still_contact(self) -> torch.Tensor:
        # -0.5 delta_goal sum_feet (not c_k)
        return self.at_goal.float() * (~self.foot_contact).float().sum(-1)

    def _reward_collision(self) -> torch.Tensor:
        # -0.1 sum_{thighs, shanks} c_k
        return self.leg_contact.float().sum(-1)

    def _reward_base_collision(self) -> torch.Tensor:
        # -c_base
        return self.base_contact.float()

    def _reward_termination(self) -> torch.Tensor:
        # not in Table I: 1 on the step an episode ends by tipping beyond 100 deg (time-outs excluded).
        # Without a cost on falling, lunging toward the goal (position_tracking paid at once) and falling
        # out-earns standing still, and the ladder teacher settles there (README, Status).
        return self.tipped_buf.float()
