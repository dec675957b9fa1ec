"""Rough terrain of boxes and slopes, one sample per world, moved by batched ``geom_pos``/``geom_quat``.

The model holds ``num_boxes`` static boxes of fixed sizes; a world's sample only moves them (position,
yaw, tilt, how deep they sit in the ground), so no set_const is needed on re-sampling. Boxes of flat
worlds are parked far below the ground. Slopes are large boxes tilted about their y axis so that their
top face rises out of the ground.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import torch

from legged_ladder.robots.anymal_d import TERRAIN_CONAFFINITY, TERRAIN_CONTYPE
from legged_ladder.terrain.ladder import TERRAIN_GROUP

BOX_HALF_HEIGHT_M = 0.25
SLOPE_HALF_LENGTH_M = 0.6  # a ramp rises over 0.6 m to at most 0.6 sin(20 deg) = 0.2 m, then drops
PARKED_Z_M = -20.0


def add_rough_geoms(spec: mujoco.MjSpec, cfg, rng: np.random.Generator) -> list[str]:
    """Adds the static boxes to the spec (parked); returns their geom names. Sizes are fixed per geom."""
    names = []
    for i in range(cfg.num_boxes):
        slope = i >= cfg.num_boxes - cfg.num_slopes
        if slope:
            size = [SLOPE_HALF_LENGTH_M, 0.5 * rng.uniform(*cfg.box_size_m) + 0.25, BOX_HALF_HEIGHT_M]
        else:
            size = [0.5 * rng.uniform(*cfg.box_size_m), 0.5 * rng.uniform(*cfg.box_size_m), BOX_HALF_HEIGHT_M]
        name = f"terrain_{'slope' if slope else 'box'}_{i}"
        spec.worldbody.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=size,
                                pos=[0, 0, PARKED_Z_M], contype=TERRAIN_CONTYPE, group=TERRAIN_GROUP,
                                conaffinity=TERRAIN_CONAFFINITY, friction=[cfg.friction, 0.005, 0.0001],
                                rgba=[0.45, 0.4, 0.35, 1] if not slope else [0.4, 0.45, 0.35, 1])
        names.append(name)
    return names


class RoughTerrain:
    """Samples boxes and slopes per world around the spawn point (the origin of every world)."""

    def __init__(self, cfg, sim, geom_names: list[str], generator: torch.Generator):
        self.cfg, self.sim, self.gen = cfg, sim, generator
        self.geom_ids = torch.tensor([sim.geom_id(n) for n in geom_names], device=sim.device, dtype=torch.long)
        self.is_slope = torch.tensor([n.startswith("terrain_slope") for n in geom_names], device=sim.device)
        sizes = torch.as_tensor(sim.mjm.geom_size[self.geom_ids.cpu().numpy()], dtype=torch.float32)
        self.half_sizes = sizes.to(sim.device)  # [K, 3]
        self.geom_pos = sim.model_field("geom_pos")
        self.geom_quat = sim.model_field("geom_quat")
        n = sim.num_envs
        self.flat = torch.ones(n, dtype=torch.bool, device=sim.device)  # delta_f of the paper

    def _rand(self, *shape) -> torch.Tensor:
        return torch.rand(*shape, device=self.sim.device, generator=self.gen)

    def park(self, env_ids: torch.Tensor) -> None:
        """Moves the boxes of ``env_ids`` out of reach (those worlds carry another terrain type)."""
        ids = env_ids[:, None].expand(-1, len(self.geom_ids))
        self.geom_pos[ids, self.geom_ids[None].expand_as(ids), 2] = PARKED_Z_M
        self.flat[env_ids] = False

    def sample(self, env_ids: torch.Tensor, goals_xy: torch.Tensor, difficulty: torch.Tensor,
               flat_fraction: float = 0.0) -> None:
        """New terrain for ``env_ids``: flat with probability ``flat_fraction``, else boxes and slopes
        scaled by ``difficulty`` in [0, 1] (box height and slope angle); nothing within
        ``clear_radius_m`` of the spawn or the goal."""
        cfg, k, m = self.cfg, len(self.geom_ids), len(env_ids)
        if m == 0:
            return
        rough = self._rand(m) >= flat_fraction
        self.flat[env_ids] = ~rough
        tries = 8
        xy = (self._rand(m, k, tries, 2) * 2 - 1) * cfg.area_half_size_m
        reach = self.half_sizes[:, :2].norm(dim=-1)[None, :, None]  # a box's footprint radius
        clear = cfg.clear_radius_m + reach
        ok = (xy.norm(dim=-1) > clear) & ((xy - goals_xy[:, None, None, :]).norm(dim=-1) > clear)
        first = torch.where(ok.any(-1), ok.float().argmax(-1), torch.full_like(ok[..., 0], -1, dtype=torch.long))
        pick = xy.gather(2, first.clamp(min=0)[..., None, None].expand(m, k, 1, 2)).squeeze(2)
        placed = (first >= 0) & rough[:, None]
        diff = difficulty[:, None].clamp(0, 1)
        h_lo, h_hi = cfg.box_height_m
        top = h_lo + (h_hi - h_lo) * diff * self._rand(m, k)
        yaw = self._rand(m, k) * 2 * math.pi
        s_lo, s_hi = cfg.slope_deg
        tilt = torch.where(self.is_slope[None], torch.deg2rad(s_lo + (s_hi - s_lo) * diff * self._rand(m, k)),
                           torch.zeros(m, k, device=self.sim.device))
        # a slope's top face (half height hz) rises from the ground at its low end: centre depth follows
        hz = self.half_sizes[None, :, 2]
        z = torch.where(self.is_slope[None], -hz / torch.cos(tilt), top - hz)
        z = torch.where(placed, z, torch.full_like(z, PARKED_Z_M))
        quat = _quat_yaw_pitch(yaw, -tilt)
        ids = env_ids[:, None].expand(m, k)
        gids = self.geom_ids[None].expand(m, k)
        self.geom_pos[ids, gids] = torch.stack([pick[..., 0], pick[..., 1], z], dim=-1)
        self.geom_quat[ids, gids] = quat


def _quat_yaw_pitch(yaw: torch.Tensor, pitch: torch.Tensor) -> torch.Tensor:
    """(w, x, y, z) of R = Rz(yaw) Ry(pitch)."""
    cy, sy = torch.cos(0.5 * yaw), torch.sin(0.5 * yaw)
    cp, sp = torch.cos(0.5 * pitch), torch.sin(0.5 * pitch)
    return torch.stack([cy * cp, -sy * sp, cy * sp, sy * cp], dim=-1)
