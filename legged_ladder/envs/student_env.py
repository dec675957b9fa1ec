"""The student's env: the teacher's ladder env plus the student's noisy onboard observation groups.

The teacher groups (policy, imu, height_scan, privileged) stay noiseless: the frozen teacher labels the
student's states from them, and the belief decoder's reconstruction target is the privileged group.
Student groups (sizes in ``observation_layout()``):
  student_policy  o_p with noise (the same terms as ``policy``)
  student_imu     o_i^H with noise
  student_ladder  s_l and p_l with a per-episode offset and per-step noise (``StudentNoiseSection``)
"""

from __future__ import annotations

import math

import torch

from legged_ladder.envs.ladder_env import LadderEnv


class StudentLadderEnv(LadderEnv):
    STUDENT_LADDER_OBS = (("ladder_state", 6), ("ladder_pose", 4))
    GROUPS = LadderEnv.GROUPS + (
        ("student_policy", "POLICY_OBS"),
        ("student_imu", "IMU_OBS"),
        ("student_ladder", "STUDENT_LADDER_OBS"),
    )

    def _init_buffers(self) -> None:
        super()._init_buffers()
        self.ladder_offset = torch.zeros(self.num_envs, 10, device=self.device)  # per-episode s_l, p_l error
        self._student_noise = self._student_noise_vectors()
        # the ladder channel's source: s_l and p_l inside the privileged group (computed once per step there)
        where = {name: (start, size) for name, start, size in self.observation_layout()["privileged"]}
        self._ladder_slice = slice(where["ladder_state"][0], where["ladder_pose"][0] + where["ladder_pose"][1])

    def _student_noise_vectors(self) -> dict[str, torch.Tensor]:
        """Per-entry uniform amplitudes (observation units) of each student group, and of the ladder
        channel's per-episode offset."""
        nz, nm = self.cfg.student_noise, self.cfg.normalization
        deg = math.radians(1.0)
        per_term = {
            "goal_direction": nz.goal_direction_step,
            "goal_distance": nz.goal_distance_m_step,
            "heading_error": nz.heading_error_step,
            "projected_gravity": nz.projected_gravity_step,
            "joint_pos": nz.joint_pos_rad_step * nm.joint_pos,
            "joint_vel_history": nz.joint_vel_rad_s_step * nm.joint_vel,
            "tracking_error_history": nz.joint_pos_rad_step,
        }
        policy = torch.cat([torch.full((size,), per_term.get(name, 0.0)) for name, size in self.POLICY_OBS])
        samples = self.sim.decimation  # IMU samples per policy step
        imu = torch.tensor([nz.imu_acc_m_s2_step * nm.imu_acc] * 3 + [nz.imu_gyro_rad_s_step * nm.ang_vel] * 3).repeat(
            samples
        )
        # s_l: present, theta (rad), width, radius, spacing, scaled rung count (presence and count are known exactly)
        pos, yaw = nz.ladder_position_m_step, nz.ladder_yaw_deg_step * deg
        ladder_step = torch.tensor([0.0] * 6 + [pos, pos, pos, yaw])
        pos, yaw = nz.ladder_position_m_episode, nz.ladder_yaw_deg_episode * deg
        ladder_episode = torch.tensor(
            [
                0.0,
                nz.ladder_theta_deg_episode * deg,
                nz.ladder_width_m_episode,
                nz.ladder_radius_m_episode,
                nz.ladder_spacing_m_episode,
                0.0,
                pos,
                pos,
                pos,
                yaw,
            ]
        )
        scaled = {
            "student_policy": policy,
            "student_imu": imu,
            "student_ladder": ladder_step,
            "ladder_episode": ladder_episode,
        }
        return {k: v.to(self.device) * nz.noise_level for k, v in scaled.items()}

    def _begin_episodes(self, env_ids: torch.Tensor) -> None:
        super()._begin_episodes(env_ids)
        self._draw_ladder_offsets(env_ids)

    def _resume_previous_state(self, env_ids: torch.Tensor) -> None:
        super()._resume_previous_state(env_ids)
        self._draw_ladder_offsets(env_ids)

    def _draw_ladder_offsets(self, env_ids: torch.Tensor) -> None:
        u = torch.rand(len(env_ids), 10, device=self.device, generator=self.gen) * 2 - 1
        self.ladder_offset[env_ids] = u * self._student_noise["ladder_episode"]

    def _observation_groups(self) -> dict[str, torch.Tensor]:
        """The teacher's groups from their terms (noiseless: teacher tasks have add_noise=False), the student's
        as noisy copies of them (the base clamps every group afterwards)."""
        groups = {group: self._group(getattr(self, attr)) for group, attr in LadderEnv.GROUPS}
        clip = self.cfg.normalization.clip_observations
        ladder = groups["privileged"][:, self._ladder_slice]
        on = ladder[:, :1] > 0  # no ladder: the channel stays zero, as for the teacher
        for group, source in (
            ("student_policy", groups["policy"]),
            ("student_imu", groups["imu"]),
            ("student_ladder", ladder),
        ):
            value = source.clamp(-clip, clip)
            u = torch.rand(value.shape, device=self.device, generator=self.gen) * 2 - 1
            noisy = value + u * self._student_noise[group]
            if group == "student_ladder":
                noisy = torch.where(on, noisy + self.ladder_offset, value)
            groups[group] = noisy
        return groups
