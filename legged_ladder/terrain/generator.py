"""Per-world terrain of the legged envs: rough boxes/slopes or a ladder with its platform, by curriculum.

Each world's sample lives in batched geom fields (its own boxes, ladder and platform), re-sampled when
the world resets; goals and spawn poses follow the sample (ladder worlds: goal on the platform top).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import mujoco
import mujoco_warp as mjw
import numpy as np
import torch

from legged_ladder.terrain.curriculum import TerrainCurriculum
from legged_ladder.terrain.ladder import LadderRanges, LadderTerrain
from legged_ladder.terrain.rough import RoughTerrain
from legged_ladder.utils.config import to_dict
from legged_ladder.utils.math import quat_rotate_inverse, wrap_to_pi

if TYPE_CHECKING:
    from legged_ladder.envs.goals import EpisodeGoals

# batched model fields the terrain writes (set_const's derived bounds come with geom_size)
GEOM_FIELDS = ("geom_pos", "geom_quat", "geom_size")


@dataclass
class TerrainSection:
    """Terrain config: the mix of types, the curriculum, rough-terrain and ladder ranges."""

    ladder_fraction: float = 0.0  # share of worlds with a ladder (the rest rough); fixed per world. Each
    # terrain type but the first (generator.TERRAIN_TYPES) has its <name>_fraction here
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
    # ours, off by default (0): also demoted when the base rose less than this share of the climb to the goal
    # (legged_gym demotes below half the commanded distance). Under the 0.1 m rule alone a robot that rears up
    # on a ladder it cannot climb keeps its level, so worlds pile up on the hardest levels: at iteration 9113,
    # 2,262 of the 6,144 ladder worlds were on the top two (80-90 deg), where no goal had been reached
    ladder_demote_below_fraction: float = 0.0

    def __post_init__(self):
        promote, demote = self.ladder_promote_height_fraction, self.ladder_demote_below_fraction
        if not 0.0 <= promote <= 1.0:
            raise ValueError(f"terrain.ladder_promote_height_fraction must be in [0, 1], got {promote}")
        if not 0.0 <= demote < (promote if promote > 0 else 1.0):
            raise ValueError(
                f"terrain.ladder_demote_below_fraction must be in [0, ladder_promote_height_fraction = {promote})"
                f" (or [0, 1) when that is 0), got {demote}"
            )


class TerrainType(Protocol):
    """One kind of world: its geoms (added to the spec once, parked where unused), how a world of this kind
    gets its terrain and goal on reset, and how an episode on it moves the curriculum. A new kind: a class
    with these members in ``TERRAIN_TYPES`` and a ``<name>_fraction`` in ``TerrainSection``."""

    name: str
    changes_sizes: bool  # sampling writes geom sizes: bounding boxes need set_const(FIXED) afterwards
    geom_ids: torch.Tensor  # [K] all of its geoms

    @staticmethod
    def add_geoms(spec: mujoco.MjSpec, cfg: TerrainSection, rng: np.random.Generator): ...  # -> names

    def park(self, env_ids: torch.Tensor) -> None: ...  # out of reach: those worlds are of another type

    def sample_worlds(self, env_ids, progress, goals: EpisodeGoals, rows) -> None: ...  # may move goals[rows]

    def curriculum_outcome(self, env_ids, reached, final_dist, start_dist, height_gained): ...  # promoted, failed

    def episode_metrics(self, env_ids, reached, height_gained) -> dict[str, torch.Tensor]: ...  # logged as is


# the terrain types by name, in the order of the curriculum's type indices; the first takes the worlds the
# others' fractions leave, and is always built (it also gives the flat-ground flag)
TERRAIN_TYPES: dict[str, type] = {"rough": RoughTerrain, "ladder": LadderTerrain}


class TerrainGenerator:
    def __init__(self, cfg: TerrainSection, num_envs: int, seed: int):
        self.cfg, self.num_envs = cfg, num_envs
        self._rng = np.random.default_rng(seed)
        first, *others = TERRAIN_TYPES
        self.fractions = {first: None} | {name: float(getattr(cfg, f"{name}_fraction")) for name in others}
        # the types with worlds in this env (the first always): the others add no geoms
        self.built = [name for name, share in self.fractions.items() if share is None or share > 0]
        self.has_ladders = "ladder" in self.built

    def add_geoms(self, spec: mujoco.MjSpec) -> None:
        self._names = {name: TERRAIN_TYPES[name].add_geoms(spec, self.cfg, self._rng) for name in self.built}

    def bind(self, sim, gen: torch.Generator) -> None:
        self.sim, self.gen, dev = sim, gen, sim.device
        # name -> the type's instance, None where it has no worlds in this env
        self.types: dict[str, TerrainType | None] = {
            name: TERRAIN_TYPES[name](self.cfg, sim, self._names[name], gen) if name in self.built else None
            for name in TERRAIN_TYPES
        }
        self.rough, self.ladder = self.types["rough"], self.types["ladder"]
        self.curriculum = TerrainCurriculum(
            self.num_envs,
            self.cfg.num_levels,
            self.fractions,
            self.cfg.initial_max_level,
            self.cfg.curriculum,
            dev,
            gen,
        )
        self.flat = self.rough.flat  # delta_f: flat ground (rough-type worlds without boxes)
        self.geom_ids = torch.cat([t.geom_ids for t in self.types.values() if t is not None])

    @property
    def is_ladder(self) -> torch.Tensor:
        return self.curriculum.is_ladder

    def uniform(self, *shape) -> torch.Tensor:
        """U(0, 1) draws from the terrain's random stream (terrain samples and the goals drawn with them)."""
        return torch.rand(*shape, device=self.sim.device, generator=self.gen)

    def _by_type(self, env_ids: torch.Tensor):
        """(type, rows, others) for each type with worlds in this env: ``rows`` the positions in ``env_ids`` of its
        worlds (in env_ids' order), ``others`` those of the rest. The group sizes are read once, for all the
        types; a boolean mask per type cost a host wait at every ``any()`` and every masked index (GPU idle)."""
        kind = self.curriculum.type[env_ids]
        order = torch.argsort(kind, stable=True)  # stable: each type's worlds keep their order (and RNG draws)
        # the one host wait (torch.bincount would add two on CUDA: it reads the input's min and max first)
        sizes = (kind[:, None] == torch.arange(len(self.types), device=kind.device)).sum(0)
        groups = order.split(sizes.tolist())
        return [
            (terrain, rows, torch.cat(groups[:t] + groups[t + 1 :]))
            for t, (terrain, rows) in enumerate(zip(self.types.values(), groups))
            if terrain is not None
        ]

    def reset(self, env_ids: torch.Tensor, goals: EpisodeGoals, progress: torch.Tensor | None = None) -> None:
        """New terrain for ``env_ids`` at ``progress`` in [0, 1] (default: their curriculum levels), each world by
        its type: the other types park their geoms there, its own samples the world's terrain and may move its
        ``goals`` (in place)."""
        if progress is None:
            progress = self.curriculum.progress(env_ids)
        for terrain, rows, others in self._by_type(env_ids):
            if len(others):
                terrain.park(env_ids[others])
            if len(rows):
                terrain.sample_worlds(env_ids[rows], progress[rows], goals, rows)
        if any(t is not None and t.changes_sizes for t in self.types.values()):
            self.sim.set_const(int(mjw.SetConstGroup.FIXED))  # sizes changed: bounding boxes only
        self.sim.sync_static_geoms(env_ids, self.geom_ids)

    def fix_ladders(self, batch) -> None:
        """From now on every reset of ladder world i places ladder i of ``batch`` (a LadderBatch of
        num_envs ladders) instead of sampling one from the curriculum; None samples again."""
        if batch is not None and batch.length_m.shape[0] != self.num_envs:
            raise ValueError(f"fixed ladders: need one per world ({self.num_envs}), got {batch.length_m.shape[0]}")
        self.ladder.fixed = batch

    def end_episodes(
        self,
        env_ids: torch.Tensor,
        reached: torch.Tensor,
        final_dist: torch.Tensor,
        start_dist: torch.Tensor,
        height_gained: torch.Tensor,
        scored: torch.Tensor,
    ) -> None:
        """Curriculum update for finished episodes, by each world's type (``curriculum_outcome``); those
        with ``scored`` False keep their level."""
        promoted, failed = torch.zeros_like(reached), torch.zeros_like(reached)
        for terrain, rows, _ in self._by_type(env_ids):
            if len(rows):
                outcome = terrain.curriculum_outcome(
                    env_ids[rows], reached[rows], final_dist[rows], start_dist[rows], height_gained[rows]
                )
                promoted[rows], failed[rows] = outcome
        self.curriculum.update(env_ids, promoted & scored, failed & scored)

    def episode_metrics(
        self,
        env_ids: torch.Tensor,
        reached: torch.Tensor,
        height_gained: torch.Tensor,
        rates: dict[str, torch.Tensor] | None = None,
    ) -> dict:
        """For the finished episodes ``env_ids``: each type's own metrics (``episode_metrics``) over its worlds
        among them, and the mean of each of ``rates`` (per-episode values, e.g. the env's goal and tip-over
        flags) over them as ``<key>_<type>``; a type's keys are absent when none of its worlds ended."""
        out = {}
        for terrain, rows, _ in self._by_type(env_ids):
            if len(rows):
                out.update({f"{key}_{terrain.name}": value[rows].mean() for key, value in (rates or {}).items()})
                out.update(terrain.episode_metrics(env_ids[rows], reached[rows], height_gained[rows]))
        return out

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
        """The levels, and the ladder ranges that map them to ladders (``ladder_range_changes`` compares them)."""
        return {"curriculum": self.curriculum.state_dict(), "ladder_ranges": to_dict(self.cfg.ladder)}

    def load_state_dict(self, state: dict) -> None:
        self.curriculum.load_state_dict(state["curriculum"], self.gen)


def ladder_range_changes(terrain_state: dict, ranges: LadderRanges) -> list[str]:
    """The ``terrain.ladder`` fields whose value in a checkpoint's terrain state (``TerrainGenerator.state_dict``)
    differs from ``ranges``, as override strings of the checkpoint's values (empty for a checkpoint saved before
    the ranges were kept): restored under other ranges, the levels draw other ladders than they were trained on."""
    saved = terrain_state.get("ladder_ranges")
    if saved is None:
        return []
    mine = to_dict(ranges)  # tuples as lists, as the checkpoint holds them
    shown = lambda v: str(tuple(v)) if isinstance(v, list) else str(v)
    return [f"terrain.ladder.{k}={shown(v)}" for k, v in saved.items() if k in mine and mine[k] != v]
