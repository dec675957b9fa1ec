"""Sagittal-plane inverse kinematics of ANYmal D's legs (HFE, KFE; HAA held at 0), for placing the feet
of a start state on chosen footholds. Link offsets are read from the compiled model, not restated.

A leg is a two-link chain in the base's x-z plane: HFE at ``hfe_b``, the thigh vector HFE -> KFE and the
shank vector KFE -> foot centre at zero joint angles; a joint angle q about +y turns a vector (x, z) into
(x cos q + z sin q, z cos q - x sin q). The knee bends the way the default stance bends it, unless the
caller flips it (``knee_sign``: the other of the two solutions, e.g. the front knees bent forward).
"""

from __future__ import annotations

import math

import mujoco
import torch

from legged_ladder.robots.anymal_d import LEGS, default_joint_pos


class SagittalLegIK:
    def __init__(self, mjm: mujoco.MjModel, device="cpu"):
        pos = lambda name: mjm.body_pos[mjm.body(name).id]
        hfe, thigh, shank, knee_sign = [], [], [], []
        default = default_joint_pos().reshape(4, 3)
        for i, leg in enumerate(LEGS):
            p = pos(f"{leg}_HIP") + pos(f"{leg}_THIGH")
            hfe.append([p[0], p[2]])
            s = pos(f"{leg}_SHANK")
            thigh.append([s[0], s[2]])
            f = pos(f"{leg}_FOOT")
            shank.append([f[0], f[2]])
            knee_sign.append(math.copysign(1.0, default[i, 2]))
        t = lambda v: torch.tensor(v, dtype=torch.float32, device=device)
        self.hfe_b, self.thigh, self.shank, self.knee_sign = t(hfe), t(thigh), t(shank), t(knee_sign)
        self.l1, self.l2 = self.thigh.norm(dim=-1), self.shank.norm(dim=-1)
        # the shank's angle from straight down at KFE = 0 (forward positive)
        self.alpha = torch.atan2(self.shank[:, 0], -self.shank[:, 1])
        self.beta = torch.atan2(self.thigh[:, 0], -self.thigh[:, 1])

    @staticmethod
    def _rot(v: torch.Tensor, q: torch.Tensor) -> torch.Tensor:
        c, s = torch.cos(q), torch.sin(q)
        return torch.stack([v[..., 0] * c + v[..., 1] * s, v[..., 1] * c - v[..., 0] * s], -1)

    def knee(self, hfe: torch.Tensor) -> torch.Tensor:
        """Knee (KFE) positions [..., 4, 2] (base-frame x, z) for HFE angles [..., 4]."""
        return self.hfe_b + self._rot(self.thigh.expand(*hfe.shape, 2), hfe)

    def forward(self, hfe: torch.Tensor, kfe: torch.Tensor) -> torch.Tensor:
        """Foot centres [..., 4, 2] (base-frame x, z) for joint angles [..., 4]."""
        return self.knee(hfe) + self._rot(self.shank.expand(*hfe.shape, 2), hfe + kfe)

    def inverse(
        self, foot_b: torch.Tensor, margin_m: float = 0.01, knee_sign: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """HFE, KFE [..., 4] that put the foot centres at ``foot_b`` [..., 4, 2] (base-frame x, z); targets
        out of reach are pulled in along the hip-foot line to ``margin_m`` short of the stretched leg.
        ``knee_sign`` [4] or [..., 4] (+-1 per leg; default the standing pose's) picks which way each knee bends."""
        rel = foot_b - self.hfe_b
        d = rel.norm(dim=-1)
        d_max = self.l1 + self.l2 - margin_m
        d_min = (self.l1 - self.l2).abs() + margin_m
        d_c = torch.minimum(torch.maximum(d, d_min), d_max)
        # |foot - hfe|^2 = l1^2 + l2^2 + 2 l1 l2 cos(kfe - (alpha - beta))
        c = ((d_c**2 - self.l1**2 - self.l2**2) / (2 * self.l1 * self.l2)).clamp(-1.0, 1.0)
        sign = self.knee_sign if knee_sign is None else knee_sign
        kfe = (self.alpha - self.beta) + sign * torch.acos(c)
        foot_t = self.thigh + self._rot(self.shank.expand_as(rel), kfe)  # foot in the thigh frame (hfe = 0)
        angle = lambda v: torch.atan2(v[..., 0], v[..., 1])
        hfe = angle(rel) - angle(foot_t)
        hfe = torch.atan2(torch.sin(hfe), torch.cos(hfe))
        return hfe, kfe
