"""The robot's state after a policy step, typed: what the reward, cost and observation terms read.

``RobotState.read`` takes it from the sim once per step (and again for reset worlds). The ``LIVE_FIELDS`` are
views of the sim's memory, overwritten by the next step or reset (``.clone()`` what you keep); the others are
tensors computed by ``read``. Frames: ``_b`` the base frame, ``_w`` the world frame. Shapes: N worlds.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from legged_ladder.robots import anymal_d
from legged_ladder.utils.math import inclination_from_gravity, quat_rotate_inverse, twist_yaw_from_quat, yaw_from_quat

# fields that are views of the sim's memory (qpos, qvel, the actuator's torques), not copies
LIVE_FIELDS = ("base_pos", "base_quat", "base_ang_vel_b", "joint_pos", "joint_vel", "joint_torque")


@dataclass
class RobotState:
    base_pos: torch.Tensor  # [N, 3] base position, world frame (m); live
    base_quat: torch.Tensor  # [N, 4] base orientation (w, x, y, z); live
    base_lin_vel_b: torch.Tensor  # [N, 3] base linear velocity (m/s)
    base_ang_vel_b: torch.Tensor  # [N, 3] base angular velocity (rad/s); live (MuJoCo's free joint: body frame)
    projected_gravity: torch.Tensor  # [N, 3] unit gravity direction in the base frame
    inclination: torch.Tensor  # [N] angle between the base's z axis and the world's (rad)
    base_yaw: torch.Tensor  # [N] yaw (rad): the twist about world z, or the x axis heading (EnvSection.base_yaw)
    joint_pos: torch.Tensor  # [N, 12] (rad); live
    joint_vel: torch.Tensor  # [N, 12] (rad/s); live
    joint_torque: torch.Tensor  # [N, 12] applied by the actuator model (Nm); live
    foot_contact: torch.Tensor  # [N, 4] bool, legs in anymal_d.LEGS order
    foot_contact_force: torch.Tensor  # [N, 4, 3] force of the terrain on the foot, world frame (N)
    foot_vel: torch.Tensor  # [N, 4, 3] foot centre velocity, world frame (m/s)
    leg_contact: torch.Tensor  # [N, 8] bool: thighs then shanks
    base_contact: torch.Tensor  # [N] bool

    @staticmethod
    def read(sim, sensors: RobotSensors, yaw: str) -> RobotState:
        """The state now; ``yaw`` picks the base yaw (EnvSection.base_yaw: "twist" or "heading")."""
        base_quat = sim.qpos[:, 3:7]
        projected_gravity = quat_rotate_inverse(base_quat, sensors.gravity)
        foot = torch.stack(sensors.feet, 1)  # [N, 4, 4]: found, force of the foot on the terrain
        # foot velocity from the com-based spatial velocity about the robot's subtree com
        cvel = sim.cvel[:, sensors.foot_ids]
        offset = sim.xpos[:, sensors.foot_ids] - sim.subtree_com[:, sensors.base_id, None, :]
        return RobotState(
            base_pos=sim.qpos[:, :3],
            base_quat=base_quat,
            base_lin_vel_b=quat_rotate_inverse(base_quat, sim.qvel[:, :3]),
            base_ang_vel_b=sim.qvel[:, 3:6],
            projected_gravity=projected_gravity,
            inclination=inclination_from_gravity(projected_gravity),
            base_yaw=twist_yaw_from_quat(base_quat) if yaw == "twist" else yaw_from_quat(base_quat),
            joint_pos=sim.joint_pos,
            joint_vel=sim.joint_vel,
            joint_torque=sim.joint_torque,
            foot_contact=foot[..., 0] > 0,
            foot_contact_force=-foot[..., 1:4],
            foot_vel=cvel[..., 3:6] + torch.cross(cvel[..., 0:3], offset, dim=-1),
            leg_contact=torch.cat(sensors.legs, 1) > 0,
            base_contact=sensors.base[:, 0] > 0,
        )


class RobotSensors:
    """Where ``RobotState`` is read from, found once per sim: the base and foot bodies, live views of the
    contact sensors (feet in ``anymal_d.LEGS`` order; thighs then shanks) and the gravity direction."""

    def __init__(self, sim):
        self.base_id = sim.body_id("base")
        self.foot_ids = torch.tensor([sim.body_id(b) for b in anymal_d.FOOT_BODIES], device=sim.device)
        self.feet = [sim.sensor(f"{leg}_foot_contact") for leg in anymal_d.LEGS]
        self.legs = [sim.sensor(f"{leg}_{part}_contact") for part in ("thigh", "shank") for leg in anymal_d.LEGS]
        self.base = sim.sensor("base_contact")
        # the world's unit gravity direction per world, made once (not a host-to-device copy every step)
        self.gravity = torch.tensor([0.0, 0.0, -1.0], device=sim.device).expand(sim.num_envs, 3)
