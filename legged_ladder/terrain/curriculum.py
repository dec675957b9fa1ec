"""Terrain curriculum in legged_gym's spirit: each env has a terrain type (fixed) and a difficulty level;
reaching the goal promotes it, failing badly demotes it."""

from __future__ import annotations

import torch

TYPES = ("rough", "ladder")


class TerrainCurriculum:
    def __init__(
        self,
        num_envs: int,
        num_levels: int,
        ladder_fraction: float,
        initial_max_level: int,
        enabled: bool,
        device,
        gen: torch.Generator,
    ):
        if num_levels < 1:
            raise ValueError(f"num_levels must be >= 1, got {num_levels}")
        if not 0.0 <= ladder_fraction <= 1.0:
            raise ValueError(f"ladder_fraction must be in [0, 1], got {ladder_fraction}")
        self.num_levels, self.enabled = num_levels, enabled
        # the first round(f * N) envs are ladder worlds: a fixed, reproducible split
        self.type = torch.zeros(num_envs, dtype=torch.long, device=device)
        self.type[: int(round(ladder_fraction * num_envs))] = TYPES.index("ladder")
        top = min(max(initial_max_level, 0), num_levels - 1)
        self.level = torch.randint(0, top + 1, (num_envs,), device=device, generator=gen)

    @property
    def is_ladder(self) -> torch.Tensor:
        return self.type == TYPES.index("ladder")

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
        out = {"Terrain/ladder_share": self.is_ladder.float().mean()}
        for t, name in enumerate(TYPES):
            mask = self.type == t
            if mask.any():
                out[f"Terrain/mean_level_{name}"] = self.level[mask].float().mean()
        return out

    def state_dict(self) -> dict:
        return {"level": self.level.detach().cpu().clone(), "type": self.type.detach().cpu().clone()}

    def load_state_dict(self, state: dict, gen: torch.Generator) -> None:
        """Restores the levels. The world types always come from this env's config (ladder_fraction): with
        the checkpoint's split, levels are restored world by world; with another split or env count (a new
        ladder_fraction, play.py), each world draws its level from the checkpoint's levels of its type."""
        level, kind = state["level"].to(self.level.device), state["type"].to(self.level.device)
        if level.shape != self.level.shape or not torch.equal(kind, self.type):
            for t in range(len(TYPES)):
                mine, theirs = self.type == t, level[kind == t]
                if mine.any() and len(theirs):
                    pick = torch.randint(len(theirs), (int(mine.sum()),), device=level.device, generator=gen)
                    self.level[mine] = theirs[pick]
            return
        self.level[:] = level.clamp(0, self.num_levels - 1)
