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
from legged_ladder.utils.math import quat_from_yaw_pitch

BOX_HALF_HEIGHT_M = 0.25
SLOPE_HALF_LENGTH_M = 0.6  # a ramp rises over 0.6 m to at most 0.6 sin(20 deg) = 0.2 m, then drops
PARKED_Z_M = -20.0


def rough_half_sizes(cfg, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Fixed half sizes [K, 3] of the terrain boxes and which of them are slopes (the last num_slopes)."""
    sizes, slope = [], []
    for i in range(cfg.num_boxes):
        is_slope = i >= cfg.num_boxes - cfg.num_slopes
        a, b = 0.5 * rng.uniform(*cfg.box_size_m), 0.5 * rng.uniform(*cfg.box_size_m)
        sizes.append([SLOPE_HALF_LENGTH_M, b + 0.25, BOX_HALF_HEIGHT_M] if is_slope else [a, b, BOX_HALF_HEIGHT_M])
        slope.append(is_slope)
    return np.array(sizes), np.array(slope)


def add_rough_geoms(spec: mujoco.MjSpec, cfg, rng: np.random.Generator) -> list[str]:
    """Adds the static boxes to the spec (parked); returns their geom names. Sizes are fixed per geom."""
    names = []
    sizes, slopes = rough_half_sizes(cfg, rng)
    for i, (size, slope) in enumerate(zip(sizes, slopes)):
        name = f"terrain_{'slope' if slope else 'box'}_{i}"
        spec.worldbody.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=size.tolist(),
            pos=[0, 0, PARKED_Z_M],
            contype=TERRAIN_CONTYPE,
            group=TERRAIN_GROUP,
            conaffinity=TERRAIN_CONAFFINITY,
            friction=[cfg.friction, 0.005, 0.0001],
            rgba=[0.45, 0.4, 0.35, 1] if not slope else [0.4, 0.45, 0.35, 1],
        )
        names.append(name)
    return names


def sample_rough_layout(
    cfg,
    half_sizes: torch.Tensor,
    is_slope: torch.Tensor,
    goals_xy: torch.Tensor,
    difficulty: torch.Tensor,
    flat_fraction: float,
    gen: torch.Generator,
) -> dict:
    """Box/slope poses for m worlds: flat with probability ``flat_fraction``, else boxes scattered in
    [-a, a]^2 clear of the spawn point and the goal, top heights and slope angles scaled by ``difficulty``
    in [0, 1]. Returns geom ``pos`` [m, K, 3], ``quat`` [m, K, 4] and the ``rough`` flag [m]."""
    dev, m, k = goals_xy.device, goals_xy.shape[0], half_sizes.shape[0]
    rand = lambda *sh: torch.rand(*sh, device=dev, generator=gen)
    rough = rand(m) >= flat_fraction
    tries = 8
    xy = (rand(m, k, tries, 2) * 2 - 1) * cfg.area_half_size_m
    clear = cfg.clear_radius_m + half_sizes[:, :2].norm(dim=-1)[None, :, None]  # + footprint radius
    ok = (xy.norm(dim=-1) > clear) & ((xy - goals_xy[:, None, None, :]).norm(dim=-1) > clear)
    first = torch.where(ok.any(-1), ok.float().argmax(-1), torch.full_like(ok[..., 0], -1, dtype=torch.long))
    pick = xy.gather(2, first.clamp(min=0)[..., None, None].expand(m, k, 1, 2)).squeeze(2)
    placed = (first >= 0) & rough[:, None]
    diff = difficulty[:, None].clamp(0, 1)
    h_lo, h_hi = cfg.box_height_m
    top = h_lo + (h_hi - h_lo) * diff * rand(m, k)
    yaw = rand(m, k) * 2 * math.pi
    s_lo, s_hi = cfg.slope_deg
    tilt = torch.where(
        is_slope[None], torch.deg2rad(s_lo + (s_hi - s_lo) * diff * rand(m, k)), torch.zeros(m, k, device=dev)
    )
    # a slope's top face (half height hz) passes through the ground at its centre and rises to +x
    hz = half_sizes[None, :, 2]
    z = torch.where(is_slope[None], -hz / torch.cos(tilt), top - hz)
    z = torch.where(placed, z, torch.full_like(z, PARKED_Z_M))
    return {
        "pos": torch.stack([pick[..., 0], pick[..., 1], z], dim=-1),
        "quat": quat_from_yaw_pitch(yaw, -tilt),
        "rough": rough,
        "tilt": tilt,
        "yaw": yaw,
        "placed": placed,
    }


class RoughTerrain:
    """Samples boxes and slopes per world around the spawn point (the origin of every world). A terrain type
    (``generator.TerrainType``): the goal stays the random one every world draws."""

    name = "rough"
    changes_sizes = False  # the boxes keep their sizes: no set_const after sampling

    @staticmethod
    def add_geoms(spec: mujoco.MjSpec, cfg, rng: np.random.Generator) -> list[str]:
        return add_rough_geoms(spec, cfg, rng)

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

    def park(self, env_ids: torch.Tensor) -> None:
        """Moves the boxes of ``env_ids`` out of reach (those worlds carry another terrain type)."""
        ids = env_ids[:, None].expand(-1, len(self.geom_ids))
        self.geom_pos[ids, self.geom_ids[None].expand_as(ids), 2] = PARKED_Z_M
        self.flat[env_ids] = False

    def sample_worlds(self, env_ids: torch.Tensor, progress: torch.Tensor, goals, rows: torch.Tensor) -> None:
        """Boxes and slopes at curriculum ``progress``, kept clear of the goal drawn for the world."""
        self.sample(env_ids, goals.pos_w[rows, :2], progress, flat_fraction=self.cfg.flat_fraction)

    def curriculum_outcome(self, env_ids, reached, final_dist, start_dist, height_gained):
        """Promoted on the goal, demoted when the episode ended farther than failure_distance_fraction of
        the start distance."""
        return reached, final_dist > self.cfg.failure_distance_fraction * start_dist

    def episode_metrics(self, env_ids, reached, height_gained) -> dict[str, torch.Tensor]:
        return {}

    def sample(
        self, env_ids: torch.Tensor, goals_xy: torch.Tensor, difficulty: torch.Tensor, flat_fraction: float = 0.0
    ) -> None:
        """New terrain for ``env_ids``: flat with probability ``flat_fraction``, else boxes and slopes
        scaled by ``difficulty`` in [0, 1] (box height and slope angle); nothing within
        ``clear_radius_m`` of the spawn or the goal."""
        m, k = len(env_ids), len(self.geom_ids)
        if m == 0:
            return
        layout = sample_rough_layout(
            self.cfg, self.half_sizes, self.is_slope, goals_xy, difficulty, flat_fraction, self.gen
        )
        self.flat[env_ids] = ~layout["rough"]
        ids, gids = env_ids[:, None].expand(m, k), self.geom_ids[None].expand(m, k)
        self.geom_pos[ids, gids] = layout["pos"]
        self.geom_quat[ids, gids] = layout["quat"]
