"""The base yaw the heading error, the height scan and the ladder pose use (EnvSection.base_yaw): the twist about
world z agrees with the body x axis's ground heading wherever that is well defined, and stays put where it is not
(the body x axis near vertical, as on a 90 deg ladder)."""

import math

import mujoco
import numpy as np
import torch

from legged_ladder.utils.math import quat_from_yaw_pitch, twist_yaw_from_quat, wrap_to_pi, yaw_from_quat


def _leaned(yaw: float, pitch: float, lean: float) -> torch.Tensor:
    """(w, x, y, z) of Rx(lean) Rz(yaw) Ry(pitch): a yawed, pitched body then leaned about the world x axis."""
    q = np.zeros(4)
    mujoco.mju_mulQuat(
        q,
        np.array([math.cos(lean / 2), math.sin(lean / 2), 0.0, 0.0]),
        quat_from_yaw_pitch(torch.tensor(yaw), torch.tensor(pitch)).double().numpy(),
    )
    return torch.tensor(q, dtype=torch.float32)


def test_the_twist_is_the_heading_for_yaw_and_pitch():
    gen = torch.Generator().manual_seed(0)
    yaw = (torch.rand(256, generator=gen) * 2 - 1) * math.pi
    pitch = (torch.rand(256, generator=gen) * 2 - 1) * math.radians(85)
    q = quat_from_yaw_pitch(yaw, pitch)
    torch.testing.assert_close(twist_yaw_from_quat(q), yaw_from_quat(q), atol=1e-4, rtol=0)
    torch.testing.assert_close(wrap_to_pi(twist_yaw_from_quat(q) - yaw), torch.zeros(256), atol=1e-4, rtol=0)


def test_the_twist_stays_put_as_the_body_x_axis_turns_vertical():
    """A body pitched 88 deg nose-up, leaned 3 deg sideways either way: the ground heading of its x axis swings by
    tens of degrees between the two, the twist by a few."""
    yaw = 0.3
    left, right = (_leaned(yaw, -math.radians(88), math.radians(d)) for d in (-3.0, 3.0))
    heading = torch.stack([yaw_from_quat(q) for q in (left, right)])
    twist = torch.stack([twist_yaw_from_quat(q) for q in (left, right)])
    assert wrap_to_pi(heading[0] - heading[1]).abs() > math.radians(60)
    assert (wrap_to_pi(twist - yaw).abs() < math.radians(5)).all()
