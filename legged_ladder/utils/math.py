"""Quaternion and frame helpers on torch tensors; quaternions are (w, x, y, z) as in MuJoCo."""

from __future__ import annotations

import math

import torch


def quat_rotate_inverse(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Rotates a world-frame ``v`` [..., 3] into the body frame of ``q`` [..., 4]."""
    w, xyz = q[..., :1], q[..., 1:]
    t = 2.0 * torch.cross(xyz, v, dim=-1)
    return v - w * t + torch.cross(xyz, t, dim=-1)


def yaw_from_quat(q: torch.Tensor) -> torch.Tensor:
    """Heading (rad, [-pi, pi]) of the body x axis projected on the ground plane."""
    w, x, y, z = q.unbind(-1)
    return torch.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def twist_yaw_from_quat(q: torch.Tensor) -> torch.Tensor:
    """Yaw (rad, [-pi, pi]) of the rotation's twist about the world z axis (its swing-twist split): 2 atan2(q_z, q_w).
    Equal to ``yaw_from_quat`` for yaw-pitch and yaw-roll rotations, and unlike it smooth through a vertical body x
    axis (a robot on a 90 deg ladder), where the x axis's ground projection vanishes; singular only upside down
    (w = z = 0). legged_gym aligns its height scan with this yaw (``quat_apply_yaw``: x, y of the quaternion zeroed)."""
    return wrap_to_pi(2.0 * torch.atan2(q[..., 3], q[..., 0]))


def quat_from_yaw(yaw: torch.Tensor) -> torch.Tensor:
    half = 0.5 * yaw
    zeros = torch.zeros_like(yaw)
    return torch.stack([torch.cos(half), zeros, zeros, torch.sin(half)], dim=-1)


def quat_from_yaw_pitch(yaw: torch.Tensor, pitch: torch.Tensor) -> torch.Tensor:
    """(w, x, y, z) of R = Rz(yaw) Ry(pitch); a positive pitch turns +x toward -z (nose down)."""
    cy, sy = torch.cos(0.5 * yaw), torch.sin(0.5 * yaw)
    cp, sp = torch.cos(0.5 * pitch), torch.sin(0.5 * pitch)
    return torch.stack([cy * cp, -sy * sp, cy * sp, sy * cp], dim=-1)


def wrap_to_pi(angle: torch.Tensor) -> torch.Tensor:
    """Wraps angles (rad) to [-pi, pi)."""
    return torch.remainder(angle + math.pi, 2.0 * math.pi) - math.pi


def inclination_from_gravity(gravity_b: torch.Tensor) -> torch.Tensor:
    """Angle (rad, [0, pi]) between the base z axis and the world's up: 90 deg on a vertical ladder.

    For a pure pitch or a pure roll it is that angle, so "beyond 100 degrees in pitch or roll" is
    "inclination beyond 100 degrees"; unlike Euler angles it needs no branch at 90 degrees of pitch.
    """
    return torch.acos((-gravity_b[..., 2]).clamp(-1.0, 1.0))


def quat_to_mat(q: torch.Tensor) -> torch.Tensor:
    """Rotation matrices [..., 3, 3] of unit quaternions [..., 4] (w, x, y, z)."""
    w, x, y, z = q.unbind(-1)
    return torch.stack(
        [
            1 - 2 * (y * y + z * z),
            2 * (x * y - w * z),
            2 * (x * z + w * y),
            2 * (x * y + w * z),
            1 - 2 * (x * x + z * z),
            2 * (y * z - w * x),
            2 * (x * z - w * y),
            2 * (y * z + w * x),
            1 - 2 * (x * x + y * y),
        ],
        -1,
    ).reshape(*q.shape[:-1], 3, 3)
