"""Height scan around the robot by ray casting (mujoco_warp.rays): a yaw-aligned grid (the teacher's: 2 m x 1 m
at 10 cm, ``LadderEnvCfg.height_scan_*``), rays cast straight down from above all terrain against terrain geoms only.

By default the rays go through a per-world BVH of the terrain geoms (a mujoco_warp render context with
no cameras, refit before every scan because resets move terrain geoms): without it every ray tests every
geom of its world (101 in the ladder task, 52 of them terrain, most parked far away), which made the scan 26% of a
CPU env step; with it the scan (refit included) is 11x faster on CPU and returns the same heights."""

from __future__ import annotations

import mujoco_warp as mjw
import numpy as np
import torch
import warp as wp

from legged_ladder.terrain.ladder import TERRAIN_GROUP

RAY_ORIGIN_Z_M = 10.0  # above every terrain piece (ladders top out near 3 m)


class HeightScanner:
    def __init__(self, sim, length_m: float, width_m: float, resolution_m: float, use_bvh: bool = True):
        self.sim = sim
        nx, ny = int(round(length_m / resolution_m)) + 1, int(round(width_m / resolution_m)) + 1
        xs = torch.linspace(-length_m / 2, length_m / 2, nx)
        ys = torch.linspace(-width_m / 2, width_m / 2, ny)
        gx, gy = torch.meshgrid(xs, ys, indexing="ij")
        self.points_b = torch.stack([gx.flatten(), gy.flatten()], -1).to(sim.device)  # [nray, 2] base-yaw frame
        self.num_rays = self.points_b.shape[0]
        n, dev = sim.num_envs, sim.wp_device
        self._pnt = wp.zeros((n, self.num_rays), dtype=wp.vec3, device=dev)
        down = np.zeros((n, self.num_rays, 3), dtype=np.float32)
        down[..., 2] = -1.0
        self._vec = wp.array(down, dtype=wp.vec3, device=dev)
        self._dist = wp.zeros((n, self.num_rays), dtype=float, device=dev)
        self._geomid = wp.zeros((n, self.num_rays), dtype=int, device=dev)
        self._normal = wp.zeros((n, self.num_rays), dtype=wp.vec3, device=dev)
        self._exclude = wp.full(self.num_rays, -1, dtype=int, device=dev)
        group = [0.0] * 6
        group[TERRAIN_GROUP] = 1.0
        self._group = wp.types.vector(6, wp.float32)(*group)  # include only the terrain group
        self.pnt, self.dist = wp.to_torch(self._pnt), wp.to_torch(self._dist)
        self._rc = None  # None: brute force over all geoms (use_bvh=False)
        if use_bvh:
            with wp.ScopedDevice(dev):
                self._rc = mjw.create_render_context(
                    sim.mjm,
                    nworld=n,
                    cam_res=(1, 1),
                    render_rgb=False,
                    render_depth=False,
                    use_textures=False,
                    enabled_geom_groups=[TERRAIN_GROUP],
                    cam_active=[],
                )

    def scan(self, base_pos: torch.Tensor, base_yaw: torch.Tensor) -> torch.Tensor:
        """Terrain height (m, world z) under each grid point, [num_envs, num_rays]; -inf-free (a miss
        reads as ground level 0)."""
        c, s = torch.cos(base_yaw)[:, None], torch.sin(base_yaw)[:, None]
        px, py = self.points_b[None, :, 0], self.points_b[None, :, 1]
        self.pnt[..., 0] = base_pos[:, :1] + c * px - s * py
        self.pnt[..., 1] = base_pos[:, 1:2] + s * px + c * py
        self.pnt[..., 2] = RAY_ORIGIN_Z_M
        with wp.ScopedDevice(self.sim.wp_device):
            if self._rc is not None:
                mjw.refit_bvh(self.sim.model, self.sim.data, self._rc)  # terrain geoms move on resets
            mjw.rays(
                self.sim.model,
                self.sim.data,
                self._pnt,
                self._vec,
                self._group,
                True,
                self._exclude,
                self._dist,
                self._geomid,
                self._normal,
                rc=self._rc,
            )
        return torch.where(self.dist >= 0, RAY_ORIGIN_Z_M - self.dist, torch.zeros_like(self.dist))
