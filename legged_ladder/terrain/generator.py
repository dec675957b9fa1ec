"""Per-world terrain of the legged envs: rough boxes/slopes or a ladder with its platform, by curriculum.

Each world's sample lives in batched geom fields (its own boxes, ladder and platform), re-sampled when
the world resets; goals and spawn poses follow the sample (ladder worlds: goal on the platform top).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import mujoco
import mujoco_warp as mjw
import numpy as np
import torch

from legged_ladder.terrain.curriculum import TerrainCurriculum
from legged_ladder.terrain.ladder import LadderRanges, LadderTerrain, add_ladder_geoms, sample_ladders
from legged_ladder.terrain.rough import RoughTerrain, add_rough_geoms
from legged_ladder.utils.math import quat_rotate_inverse, wrap_to_pi

if TYPE_CHECKING:
    from legged_ladder.envs.goals import EpisodeGoals

# batched model fields the terrain writes (set_const's derived bounds come with geom_size)
GEOM_FIELDS = ("geom_pos", "geom_quat", "geom_size")


@dataclass
class TerrainSection:
    """Terrain config: the mix of types, the curriculum, rough-terrain and ladder ranges."""

    ladder_fraction: float = 0.0  # share of worlds with a ladder (the rest rough); fixed per world
    flat_fraction: float = 0.25  # share of rough-type resets that come out flat (no boxes)
    curriculum: bool = True
    num_levels: int = 10
    initial_max_level: int = 3  # envs start at random levels 0..this
    failure_distance_fraction: float = 0.5  # demote when the episode ends farther than this x start distance
    # rough: boxes and slopes
    num_boxes: int = 12
    num_slopes: int = 4
    area_half_size_m: float = 4.0
    clear_radius_m: float = 0.7
    box_height_m: tuple[float, float] = (0.03, 0.15)  # top height; the upper bound scales with the level
    box_size_m: tuple[float, float] = (0.3, 1.0)
    slope_deg: tuple[float, float] = (5.0, 25.0)
    friction: float = 1.0
    # ladders
    ladder: LadderRanges = field(default_factory=LadderRanges)
    ladder_spawn_yaw_deg: float = 45.0  # ladder worlds: spawn facing the ladder +- this
    # ladder worlds' goal: on the platform this far past its near edge (ours: the paper says "on the
    # platform"; 0.6 m puts all four feet on the platform at the goal, 0.75 is its centre)
    ladder_goal_past_edge_m: float = 0.6
    # ladder worlds are also promoted when the base rose by this share of the platform height (legged_gym
    # promotes on distance walked), and demoted only when it rose less than ladder_demote_below_m and
    # missed the goal; ladder_promote_height_fraction=0 promotes on the goal alone
    ladder_promote_height_fraction: float = 0.6
    ladder_demote_below_m: float = 0.1


class TerrainGenerator:
    def __init__(self, cfg: TerrainSection, num_envs: int, seed: int):
        self.cfg, self.num_envs = cfg, num_envs
        self._rng = np.random.default_rng(seed)
        self.has_ladders = cfg.ladder_fraction > 0
        self.fixed_ladders = None  # set by fix_ladders (evaluation): ladder worlds always get these

    def add_geoms(self, spec: mujoco.MjSpec) -> None:
        self._rough_names = add_rough_geoms(spec, self.cfg, self._rng)
        lad = self.cfg.ladder
        self._ladder_names = (
            add_ladder_geoms(spec, lad.max_rungs, self.cfg.friction, lad.riser_rungs if lad.has_risers else 0)
            if self.has_ladders
            else None
        )

    def bind(self, sim, gen: torch.Generator) -> None:
        self.sim, self.gen, dev = sim, gen, sim.device
        self.rough = RoughTerrain(self.cfg, sim, self._rough_names, gen)
        self.ladder = LadderTerrain(sim, self._ladder_names, self.cfg.ladder.max_rungs) if self.has_ladders else None
        self.curriculum = TerrainCurriculum(
            self.num_envs,
            self.cfg.num_levels,
            self.cfg.ladder_fraction,
            self.cfg.initial_max_level,
            self.cfg.curriculum,
            dev,
            gen,
        )
        self.flat = self.rough.flat  # delta_f: flat ground (rough-type worlds without boxes)
        # (terrain, its placer) in the order of curriculum.TYPES; None: the type has no geoms in this env
        self.types = ((self.rough, self._place_rough), (self.ladder, self._place_ladder))
        self.geom_ids = (
            self.rough.geom_ids if self.ladder is None else torch.cat([self.rough.geom_ids, self.ladder.all_ids])
        )

    @property
    def is_ladder(self) -> torch.Tensor:
        return self.curriculum.is_ladder

    def uniform(self, *shape) -> torch.Tensor:
        """U(0, 1) draws from the terrain's random stream (terrain samples and the goals drawn with them)."""
        return torch.rand(*shape, device=self.sim.device, generator=self.gen)

    def reset(self, env_ids: torch.Tensor, goals: EpisodeGoals) -> None:
        """New terrain for ``env_ids`` at their curriculum levels, each world by its type: the other types
        park their geoms there, its own places a sample and may move the world's ``goals`` (in place)."""
        progress = self.curriculum.progress(env_ids)
        kind = self.curriculum.type[env_ids]
        for t, (terrain, place) in enumerate(self.types):
            if terrain is None:
                continue
            mine = kind == t
            if (~mine).any():
                terrain.park(env_ids[~mine])
            if mine.any():
                place(env_ids[mine], progress[mine], goals, mine)
        if self.has_ladders:
            self.sim.set_const(int(mjw.SetConstGroup.FIXED))  # rung sizes changed: bounding boxes only
        self.sim.sync_static_geoms(env_ids, self.geom_ids)

    def _place_rough(self, env_ids, progress, goals: EpisodeGoals, rows: torch.Tensor) -> None:
        """Boxes and slopes kept clear of the rough goal drawn for the world."""
        self.rough.sample(env_ids, goals.pos_w[rows, :2], progress, flat_fraction=self.cfg.flat_fraction)

    def _place_ladder(self, env_ids, progress, goals: EpisodeGoals, rows: torch.Tensor) -> None:
        """A ladder from the curriculum (or the fixed one of the world), the goal on its platform facing on,
        the spawn facing the ladder within ladder_spawn_yaw_deg."""
        cfg = self.cfg
        if self.fixed_ladders is None:
            batch = sample_ladders(cfg.ladder, progress, self.gen)
        else:
            batch = self.fixed_ladders.take(env_ids)
        self.ladder.place(env_ids, batch)
        plat = batch.platform_top_point(cfg.ladder_goal_past_edge_m)
        plat[:, 2] += goals.pos_w[rows, 2]  # the goal's base height above the platform top
        goals.pos_w[rows] = plat
        goals.yaw[rows] = 0.0  # facing on, away from the ladder
        spread = math.radians(cfg.ladder_spawn_yaw_deg)
        goals.spawn_yaw[rows] = (self.uniform(len(env_ids)) * 2 - 1) * spread

    def fix_ladders(self, batch) -> None:
        """From now on every reset of ladder world i places ladder i of ``batch`` (a LadderBatch of
        num_envs ladders) instead of sampling one from the curriculum; None samples again."""
        if batch is not None and batch.length_m.shape[0] != self.num_envs:
            raise ValueError(f"fixed ladders: need one per world ({self.num_envs}), got {batch.length_m.shape[0]}")
        self.fixed_ladders = batch

    def end_episodes(
        self,
        env_ids: torch.Tensor,
        reached: torch.Tensor,
        final_dist: torch.Tensor,
        start_dist: torch.Tensor,
        height_gained: torch.Tensor,
        scored: torch.Tensor,
    ) -> None:
        """Curriculum update for finished episodes; those with ``scored`` False keep their level.
        Rough worlds: promoted on the goal, demoted when they end farther than failure_distance_fraction
        of the start distance. Ladder worlds: promoted on the goal or on climbing
        ladder_promote_height_fraction of the platform height, demoted when the base rose less than
        ladder_demote_below_m (``height_gained``, m)."""
        cfg = self.cfg
        promoted = reached
        failed = final_dist > cfg.failure_distance_fraction * start_dist
        if self.has_ladders:
            lad = self.is_ladder[env_ids]
            climb = self.ladder.params.top()[env_ids, 2]
            if cfg.ladder_promote_height_fraction > 0:
                promoted = reached | (lad & (height_gained >= cfg.ladder_promote_height_fraction * climb))
            failed = torch.where(lad, height_gained < cfg.ladder_demote_below_m, failed)
        self.curriculum.update(env_ids, promoted & scored, failed & scored)

    def climb_metrics(self, env_ids: torch.Tensor, height_gained: torch.Tensor) -> dict[str, torch.Tensor]:
        """Of ladder worlds among ``env_ids``: the mean height the base gained (m) and the share that rose
        above the first rung's top (the base at least that much higher than at its start)."""
        first = self.ladder.params.first_rung_top_z()[env_ids]
        return {"climb_height_m": height_gained.mean(), "above_first_rung": (height_gained >= first).float().mean()}

    # ---------------------------------------------------------------------------- observations
    def ladder_state(self) -> torch.Tensor:
        """s_l [N, 6]: present, L_theta (rad), L_width, L_radius, L_space, number of rungs."""
        if self.ladder is None:
            return torch.zeros(self.num_envs, 6, device=self.sim.device)
        return self.ladder.state_vector()

    def ladder_pose_b(self, base_pos: torch.Tensor, base_quat: torch.Tensor, base_yaw: torch.Tensor) -> torch.Tensor:
        """p_l [N, 4]: bottom rung position in the base frame and the ladder's yaw relative to the base."""
        if self.ladder is None:
            return torch.zeros(self.num_envs, 4, device=self.sim.device)
        pos_w, yaw_w = self.ladder.bottom_rung_w()
        on = self.ladder.present.float()[:, None]
        pos_b = quat_rotate_inverse(base_quat, pos_w - base_pos)
        return torch.cat([pos_b, wrap_to_pi(yaw_w - base_yaw)[:, None]], -1) * on

    def stats(self) -> dict[str, torch.Tensor]:
        return self.curriculum.stats()

    def state_dict(self) -> dict:
        return {"curriculum": self.curriculum.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        self.curriculum.load_state_dict(state["curriculum"], self.gen)
