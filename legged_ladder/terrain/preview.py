"""Draws what the curriculum trains on: ladders (side views) and rough terrain (top views) by level.

    python -m legged_ladder.terrain.preview --out terrain.png

Side views show the rungs' cross-sections (stadiums of the requested semi-axes), the rails' line, the
end platform and its gap to the ladder's top; top views show boxes (shade: top height) and slopes
(with their rising direction). Needs no GPU and no display (matplotlib's Agg backend).
"""

from __future__ import annotations

import argparse
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.patches as mpatches  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from legged_ladder.terrain.generator import TerrainSection  # noqa: E402
from legged_ladder.terrain.ladder import PLATFORM_HALF_SIZE_M, sample_ladders  # noqa: E402
from legged_ladder.terrain.rough import rough_half_sizes, sample_rough_layout  # noqa: E402


def _draw_ladder(ax, lad, i: int) -> None:
    foot, top = lad.foot()[i].numpy(), lad.top()[i].numpy()
    ax.plot([foot[0], top[0]], [foot[2], top[2]], color="0.6", lw=2, zorder=1, label="rails")
    a, b = float(lad.rung_major_m[i]), float(lad.rung_minor_m[i])
    for c in lad.rung_centers(12)[i, : int(lad.num_rungs[i])].numpy():
        ax.add_patch(
            mpatches.FancyBboxPatch(
                (c[0] - a + b, c[2] - b),
                2 * (a - b),
                2 * b,
                boxstyle=f"round,pad=0,rounding_size={b}",
                color="tab:blue",
                zorder=2,
            )
        )
    plat = lad.platform_top_center()[i].numpy()
    hx = PLATFORM_HALF_SIZE_M[0]
    ax.add_patch(mpatches.Rectangle((plat[0] - hx, 0), 2 * hx, plat[2], color="burlywood", zorder=0))
    gap = float(lad.platform_gap_m[i])
    ax.annotate(
        f"gap {100 * gap:.0f} cm",
        (top[0] + gap / 2, top[2]),
        (top[0] - 0.9, top[2] + 0.25),
        fontsize=7,
        arrowprops={"arrowstyle": "->", "lw": 0.6},
    )
    ax.axhline(0, color="k", lw=0.8)
    ax.set_title(
        f"θ={float(lad.theta_deg[i]):.0f}°, L={float(lad.length_m[i]):.2f} m, "
        f"{int(lad.num_rungs[i])} rungs\nspace={100 * float(lad.spacing_m[i]):.1f} cm, "
        f"a={100 * a:.1f} cm, b={100 * b:.1f} cm",
        fontsize=7,
    )
    ax.set_aspect("equal")
    ax.set_xlim(-0.2, 4.2)
    ax.set_ylim(-0.1, 3.4)
    ax.tick_params(labelsize=6)


def _draw_rough(ax, cfg, half, slope, layout, i: int, goal) -> None:
    for k in range(half.shape[0]):
        if not layout["placed"][i, k]:
            continue
        x, y, z = layout["pos"][i, k].tolist()
        yaw = float(layout["yaw"][i, k])
        hx, hy = float(half[k, 0]), float(half[k, 1])
        c, s = math.cos(yaw), math.sin(yaw)
        corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]]) @ np.array([[c, s], [-s, c]]) + [x, y]
        if slope[k]:
            ax.add_patch(mpatches.Polygon(corners, color="tab:green", alpha=0.6))
            ax.arrow(x, y, 0.4 * c, 0.4 * s, width=0.02, color="k")
        else:
            top = z + float(half[k, 2])
            ax.add_patch(mpatches.Polygon(corners, color=plt.cm.copper(1 - top / max(cfg.box_height_m[1], 1e-3))))
    ax.plot(0, 0, "r^", ms=6)
    ax.plot(*goal, "g*", ms=9)
    a = cfg.area_half_size_m
    ax.set_xlim(-a - 1, a + 1)
    ax.set_ylim(-a - 1, a + 1)
    ax.set_aspect("equal")
    ax.tick_params(labelsize=6)
    ax.set_title(
        f"max slope {math.degrees(float(layout['tilt'][i].max())):.0f}°, "
        f"max box {100 * float((layout['pos'][i, ~slope, 2] + half[~slope, 2]).max()):.0f} cm",
        fontsize=7,
    )


def render(out: str, levels=(0.0, 0.33, 0.66, 1.0), seed: int = 0, cfg: TerrainSection | None = None) -> None:
    cfg = cfg or TerrainSection()
    gen = torch.Generator().manual_seed(seed)
    fig, axes = plt.subplots(2, len(levels), figsize=(3.4 * len(levels), 6.8))
    lad = sample_ladders(cfg.ladder, torch.tensor(levels, dtype=torch.float32), gen)
    half_np, slope_np = rough_half_sizes(cfg, np.random.default_rng(seed))
    half, slope = torch.tensor(half_np, dtype=torch.float32), torch.tensor(slope_np)
    goals = torch.tensor([[3.0, 1.0]] * len(levels))
    layout = sample_rough_layout(cfg, half, slope, goals, torch.tensor(levels), 0.0, gen)
    for j, p in enumerate(levels):
        _draw_ladder(axes[0, j], lad, j)
        _draw_rough(axes[1, j], cfg, half, slope, layout, j, goals[j].tolist())
        axes[0, j].set_xlabel(f"ladder, curriculum progress {p:.2f} (side view, m)", fontsize=7)
        axes[1, j].set_xlabel(f"rough, progress {p:.2f} (top view, m; ▲ spawn, ★ goal)", fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description="Draw sampled training terrains across curriculum levels")
    p.add_argument("--out", default="terrain.png")
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args(argv)
    render(a.out, seed=a.seed)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
