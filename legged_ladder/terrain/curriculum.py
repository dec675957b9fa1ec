"""Terrain curriculum in legged_gym's spirit: each env has a terrain type (fixed) and a difficulty level;
reaching the goal promotes it, failing badly demotes it."""

from __future__ import annotations

import copy

import torch


class TerrainCurriculum:
    """``fractions``: each terrain type's share of the worlds, by name, in the order of the type indices;
    the first type takes the worlds the others leave (its value is not read)."""

    def __init__(
        self,
        num_envs: int,
        num_levels: int,
        fractions: dict[str, float | None],
        initial_max_level: int,
        enabled: bool,
        device,
        gen: torch.Generator,
    ):
        if not 1 <= num_levels <= 127:  # checkpoints store levels as int8
            raise ValueError(f"num_levels must be in [1, 127], got {num_levels}")
        self.names = tuple(fractions)
        shares = {name: fractions[name] for name in self.names[1:]}
        for name, share in shares.items():
            if not 0.0 <= share <= 1.0:
                raise ValueError(f"{name}_fraction must be in [0, 1], got {share}")
        if sum(shares.values()) > 1.0:
            raise ValueError(f"terrain fractions {shares} add up to more than 1")
        self.num_levels, self.enabled = num_levels, enabled
        # a fixed, reproducible split: the first round(f * N) worlds are of the second type, the next of the
        # third, ...; the rest of the first
        self.type = torch.zeros(num_envs, dtype=torch.long, device=device)
        start = 0
        for name, share in shares.items():
            count = int(round(share * num_envs))
            self.type[start : start + count] = self.names.index(name)
            start += count
        self.type_counts = torch.bincount(self.type, minlength=len(self.names)).tolist()  # worlds per type (fixed)
        top = min(max(initial_max_level, 0), num_levels - 1)
        self.level = torch.randint(0, top + 1, (num_envs,), device=device, generator=gen)

    def with_own_levels(self) -> TerrainCurriculum:
        """A curriculum of the same worlds, types and bounds whose levels (a copy of these to start) move apart
        from these: e.g. the rung starts' angle levels (ladder_starts.rung_angle_curriculum)."""
        other = copy.copy(self)  # the world types are fixed: shared
        other.level = self.level.clone()
        return other

    def of_type(self, name: str) -> torch.Tensor:
        """[num_envs] bool: the worlds of terrain type ``name``."""
        return self.type == self.names.index(name)

    @property
    def is_ladder(self) -> torch.Tensor:
        return self.of_type("ladder")

    def progress(self, env_ids: torch.Tensor) -> torch.Tensor:
        """Level mapped to [0, 1] (0 easiest)."""
        return self.level[env_ids].float() / max(self.num_levels - 1, 1)

    def update(self, env_ids: torch.Tensor, reached: torch.Tensor, failed_badly: torch.Tensor) -> None:
        """Promotes envs that reached their goal, demotes those that failed badly (bounded levels)."""
        if not self.enabled or len(env_ids) == 0:
            return
        step = reached.long() - (failed_badly & ~reached).long()
        self.level[env_ids] = (self.level[env_ids] + step).clamp(0, self.num_levels - 1)

    def stats(self) -> dict[str, torch.Tensor]:
        out = {f"Terrain/{name}_share": self.of_type(name).float().mean() for name in self.names[1:]}
        # each type's mean level from one scatter-add, no host wait (the types' sizes are known on the host)
        sums = torch.zeros(len(self.names), device=self.level.device).index_add_(0, self.type, self.level.float())
        for t, (name, count) in enumerate(zip(self.names, self.type_counts)):
            if count:
                out[f"Terrain/mean_level_{name}"] = sums[t] / count
        return out

    def state_dict(self) -> dict:
        """Levels and types as int8 (a level < num_levels, a type index < a handful): 2 bytes a world, so
        that the curriculum of 16384 worlds keeps a slim checkpoint within its 5 MB."""
        return {"level": self.level.detach().to("cpu", torch.int8), "type": self.type.detach().to("cpu", torch.int8)}

    def load_state_dict(self, state: dict, gen: torch.Generator) -> None:
        """Restores the levels. The world types always come from this env's config (ladder_fraction): with
        the checkpoint's split, levels are restored world by world; with another split or env count (a new
        ladder_fraction, play.py), each world draws its level from the checkpoint's levels of its type."""
        level = state["level"].to(self.level.device, self.level.dtype)  # int64 in checkpoints before int8
        kind = state["type"].to(self.type.device, self.type.dtype)
        if level.shape != self.level.shape or not torch.equal(kind, self.type):
            for t in range(len(self.names)):
                mine, theirs = self.type == t, level[kind == t]
                if mine.any() and len(theirs):
                    pick = torch.randint(len(theirs), (int(mine.sum()),), device=level.device, generator=gen)
                    self.level[mine] = theirs[pick]
            return
        self.level[:] = level.clamp(0, self.num_levels - 1)
