"""Ladders leaning on an end platform, parameterized as in the paper: length ``L_len``, inclination
``L_theta`` (from the ground), width ``L_width``, inter-rung spacing ``L_space`` and rung radius
``L_radius``; one sample per world in batched geom fields.

Geometry (world frame of a world): the ladder's foot is on the ground at x = ``foot_x``, it rises in +x
at ``L_theta``; rung k (k = 1..n, n = ceil(L_len / L_space) - 1) sits k * L_space along the ladder from
its foot; two rails run the ladder's length at y = +-(L_width/2 + rail half width). The end platform (the
"wooden boxes" the robot dismounts onto) has its top at the ladder's top height and its near edge a gap
of ``platform_gap`` beyond the ladder's top, in [min_clearance(L_theta), 0.15 m].

Rungs: MuJoCo has no elliptic cylinder, so a training rung is a "stadium" of primitives: two cylinders
of radius b (the minor semi-axis, 2.5 cm) at +-(a - b) plus a box between them, which has the requested
semi-axes a (horizontal) and b (vertical) and flat top/bottom faces; with a = b it is one cylinder
(evaluation rungs). Primitive pairs keep the foot-rung collision on MuJoCo's fast primitive paths
rather than GJK on a mesh, and per-world sizes only need set_const(FIXED) (bounding boxes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
import torch

from legged_ladder.robots.anymal_d import TERRAIN_CONAFFINITY, TERRAIN_CONTYPE, TERRAIN_GROUP
from legged_ladder.utils.math import quat_from_yaw_pitch

PARKED_Z_M = -20.0
RAIL_HALF_WIDTH_M, RAIL_HALF_DEPTH_M = 0.015, 0.03
RAIL_HALF_LENGTH_M = 1.6  # rails are fixed 3.2 m boxes: a shorter ladder's rails run on below ground
PLATFORM_HALF_SIZE_M = (0.75, 1.0, 1.6)  # 1.5 m deep, 2 m wide; its top is set to the ladder's top
MAX_PLATFORM_GAP_M = 0.15  # paper: ladders are randomly offset from the platform by up to 15 cm
# the paper's evaluation ladders are 1-3 m long; training logs the goal rate on ladders this long apart
# (Metrics/goal_reached_ladder_long): the teacher of iteration 2922 climbed short ladders, not long ones
PAPER_MIN_LENGTH_M = 1.0
# and of those, on ladders this steep (Metrics/goal_reached_ladder_steep): the paper trains and evaluates on 60-90 deg
# ladders, and the teacher stood below the first rung of every 1-3 m one at 60 deg up to iteration 6006
PAPER_MIN_THETA_DEG = 60.0
# and of those, the unhelped full climbs on ladders this long (Metrics/goal_reached_ladder_steep_long): the teacher of
# iteration 14099 reached no goal at 60 deg or steeper on a ladder of 1.4 m or more (its goals came where the front
# feet reach the platform from the lowest rungs), so a goal here needs a repeated gait up the rungs
LONG_CLIMB_MIN_LENGTH_M = 1.4
# and the unhelped full climbs at this angle or steeper, of any length (Metrics/goal_reached_ladder_vertical): the
# paper's hardest ladders (90 deg), which the committed teacher of iteration 15841 had not yet climbed past 0.63 m
VERTICAL_MIN_THETA_DEG = 80.0
_CYL_QUAT_Y = (math.sqrt(0.5), -math.sqrt(0.5), 0.0, 0.0)  # turns a cylinder's z axis onto world y


@dataclass(frozen=True)
class LadderParams:
    """One ladder. Lengths in m, angle in degrees from the ground; ``rung_major_m`` is the horizontal
    semi-axis of the rung (= L_radius for cylinders), ``rung_minor_m`` the vertical one."""

    length_m: float = 1.8
    theta_deg: float = 90.0
    width_m: float = 1.0
    spacing_m: float = 0.30
    rung_major_m: float = 0.025
    rung_minor_m: float = 0.025
    platform_gap_m: float = 0.10
    foot_x_m: float = 1.2
    risers: bool = False  # boards under the treads (training's easy levels)
    riser_open: float = 0.0  # share of each tread-to-tread run left open behind its board (0: a full staircase)

    def __post_init__(self):
        errors = []
        if not 0.0 <= self.riser_open < 1.0:
            errors.append(f"riser_open={self.riser_open} must be in [0, 1)")
        if not 0.0 < self.theta_deg <= 90.0:
            errors.append(f"theta_deg={self.theta_deg} must be in (0, 90]")
        for name in ("length_m", "width_m", "spacing_m", "rung_major_m", "rung_minor_m"):
            if getattr(self, name) <= 0:
                errors.append(f"{name}={getattr(self, name)} must be positive")
        if self.rung_major_m < self.rung_minor_m:
            errors.append(f"rung_major_m={self.rung_major_m} must be >= rung_minor_m={self.rung_minor_m}")
        if self.spacing_m <= 2 * self.rung_minor_m:
            errors.append(f"spacing_m={self.spacing_m} must exceed the rung diameter {2 * self.rung_minor_m}")
        if self.length_m <= self.spacing_m:
            errors.append(f"length_m={self.length_m} must exceed spacing_m={self.spacing_m} (no rung fits)")
        if not 0.0 <= self.platform_gap_m <= MAX_PLATFORM_GAP_M:
            errors.append(f"platform_gap_m={self.platform_gap_m} must be in [0, {MAX_PLATFORM_GAP_M}]")
        if errors:
            raise ValueError("invalid ladder: " + "; ".join(errors))

    @property
    def num_rungs(self) -> int:
        return num_rungs(self.length_m, self.spacing_m)

    @property
    def direction(self) -> np.ndarray:
        t = math.radians(self.theta_deg)
        return np.array([math.cos(t), 0.0, math.sin(t)])

    def rung_centers(self) -> np.ndarray:
        """[n, 3] world positions of the rung axes, bottom rung first."""
        k = np.arange(1, self.num_rungs + 1)[:, None]
        return np.array([self.foot_x_m, 0.0, 0.0]) + k * self.spacing_m * self.direction

    @property
    def top(self) -> np.ndarray:
        return np.array([self.foot_x_m, 0.0, 0.0]) + self.length_m * self.direction


def num_rungs(length_m, spacing_m):
    """Rungs at k * spacing for k = 1.. while strictly below the ladder's top: ceil(L_len / L_space) - 1
    (the paper's 1.8 m ladder at 30 cm spacing has five)."""
    if isinstance(length_m, torch.Tensor):
        return torch.ceil(length_m / spacing_m - 1e-6).long() - 1
    return int(math.ceil(length_m / spacing_m - 1e-6)) - 1


def check_ladder_fits(max_length_m: float, min_spacing_m: float, max_rungs: int, what: str) -> None:
    """Raises if the longest, most closely spaced ladder of a range needs more rung slots than the model
    has (the top rungs would be missing while ladder_state counts them) or rails longer than the model's."""
    if max_length_m > 2 * RAIL_HALF_LENGTH_M:
        raise ValueError(f"{what}: ladders up to {max_length_m} m exceed the model's {2 * RAIL_HALF_LENGTH_M} m rails")
    needed = num_rungs(max_length_m, min_spacing_m)
    if needed > max_rungs:
        raise ValueError(
            f"{what}: a {max_length_m} m ladder at {min_spacing_m} m spacing has {needed} rungs, more than "
            f"the model's max_rungs={max_rungs} slots (raise terrain.ladder.max_rungs or shorten the ladders)"
        )


def min_platform_clearance_m(theta_deg, clearance_at_90_m: float = 0.08, from_deg: float = 45.0):
    """Least gap between the ladder's top and the platform: 0 up to ``from_deg``, growing linearly to
    ``clearance_at_90_m`` at a vertical ladder, where the feet need room to hook behind the top rung."""
    frac = (theta_deg - from_deg) / (90.0 - from_deg)
    if isinstance(frac, torch.Tensor):
        return clearance_at_90_m * frac.clamp(0.0, 1.0)
    return clearance_at_90_m * min(max(frac, 0.0), 1.0)


RISER_FADES = ("drop", "narrow")


@dataclass
class LadderRanges:
    """Training ladders by curriculum progress p in [0, 1] (0 easiest): angle and length are drawn from
    [easy, lerp(easy, hard, p)] (or from the top of that range: theta_draw_span, length_draw_span), the spacing
    from [lo, lerp(spacing_easy_max_m, hi, p)], the rung's major semi-axis is lerp(easy, hard, p /
    rung_shrink_until_progress), a cylinder from that progress on (0.5: level 5); the length's progress is p /
    length_grow_until_progress (1: p), capped at 1.

    The easy end is ours (the paper trains on 1-3 m, 60-90 deg ladders but gives no curriculum): at p = 0 a
    5 deg, 0.4 m ladder has one rung (its top 5 cm up, legged_gym's first stair) and a 3.5 cm platform;
    with the earlier 30 deg end (a 0.15 m first step) the ladder level stayed 0 for 550 iterations, from 5 deg
    it rose (docs/TRAINING_LOG.md). The 60-90 deg / 1-3 m ladders of the paper come from p = 0.65 on. Risers
    (boards that close the space under each tread, so that the rungs become a staircase and the front
    shanks cannot catch under rung 1: docs/CLIMBING_ANALYSIS.md, "the trap at the foot") fade out by
    risers_until_progress (0 disables them), as ``riser_fade`` says: "drop", each ladder has them with
    probability 1 - p / risers_until_progress; "narrow", every ladder has them up to that progress, each board
    cut back from the next rung by p / risers_until_progress of the run between the rungs, so that the gap
    between the treads (the one a foot falls into) widens with the levels instead of opening all at once.

    ``theta_draw_span`` narrows the angle's draw to the top of its range: the angle is drawn at progress
    p * U(1 - span, 1), so 1 draws from the easy end (the committed teacher up to iteration 2012), and 0 gives
    every world its level's steepest angle (legged_gym's one difficulty per level). 0.5 (ours, since iteration
    2013) doubled the share of worlds on 40 deg and steeper at the same levels; 423 iterations with it took
    the teacher from 38% to 75% at 40 deg and from 0% to 12.5% at 60 deg (docs/TRAINING_LOG.md).
    ``length_draw_span`` does the same for the length: 1 draws it from [easy, lerp(easy, hard, p)] (the
    committed teacher up to iteration 2922, which climbed short ladders and stalled on long ones of the same
    angles), 0.5 (ours, since iteration 2923) from the upper half of that range: in 663 iterations with it
    the teacher went from 2/32 to 6/32 on 1-3 m ladders at 30-40 deg (docs/TRAINING_LOG.md)."""

    theta_deg: tuple[float, float] = (5.0, 90.0)
    length_m: tuple[float, float] = (0.4, 3.0)
    rung_major_m: tuple[float, float] = (0.06, 0.025)
    rung_minor_m: float = 0.025
    width_m: tuple[float, float] = (0.8, 1.3)
    spacing_m: tuple[float, float] = (0.25, 0.35)
    spacing_easy_max_m: float = 0.28  # the spacing's upper bound at p = 0 (lower steps)
    foot_x_m: tuple[float, float] = (1.0, 1.6)  # distance of the ladder's foot ahead of the spawn point
    clearance_at_90_m: float = 0.08
    max_rungs: int = 12  # rung slots in the model (3 m / 0.25 m -> 11; checked against length_m and spacing_m)
    risers_until_progress: float = 0.4  # risers fade out by this progress (level 4 of 10); 0: never
    riser_rungs: int = 6  # riser slots in the model: the lowest rungs get one (longer ladders have none)
    # "narrow" (ours: the committed teacher trains with it since iteration 1373, so that resuming it keeps its
    # curriculum; docs/TRAINING_LOG.md) or "drop" (see above)
    riser_fade: str = "narrow"
    theta_draw_span: float = 0.5
    length_draw_span: float = 0.5
    # the rungs reach their hard size (rung_major_m[1]) by this progress: the major semi-axis is
    # lerp(easy, hard, min(1, p / this)). 1 spreads the shrink over the whole curriculum (the committed
    # teacher up to iteration 6006); then a rung fits the hook's 2.75 cm pocket only at p > 0.95 (level 9 of
    # 10), so the 50-80 deg ladders of levels 5-8 can be climbed only on the soles. 0.5 (ours, since
    # iteration 6007): 2.5 cm cylinders from level 5 (up to 52 deg) on, hookable before the ladders get
    # steep; in 745 iterations with it the goals on 1-3 m ladders at 45 deg went from 6/32 to 12/32
    # (docs/TRAINING_LOG.md)
    rung_shrink_until_progress: float = 0.5
    # the lengths reach their hard end (length_m[1]) by this progress: the length is drawn at progress
    # min(1, p / this) instead of p. 1 (the default, the paper's "longer, steeper" on one scale) keeps the
    # ladders of iteration 8220's mean level (5.7 of 9) at most 2.04 m long. At 45 deg that teacher
    # reached 14 of 18 goals on 1-2.11 m ladders from the start and none of 14 on 2.36-2.91 m ones, from the
    # start, the trap or rung starts (docs/TRAINING_LOG.md). Below 1 (ours; 0.7 trained since iteration 14100)
    # long ladders come before steep ones; on the riser levels that leaves fewer ladders short enough for boards
    # (riser_rungs)
    length_grow_until_progress: float = 1.0
    # the share of the curriculum's floor-start ladders (not the rung, trap and bank starts: LadderTerrain.free_ok)
    # whose angle is drawn uniformly over all of theta_deg instead of at the world's progress, without risers (at
    # 90 deg their boards would stack into a wall before the rungs); their length, rungs and spacing stay at the
    # world's level, their episodes do not move it (LadderTerrain.theta_free: unscored) and the open/long/steep
    # goal rates leave them out (paper_masks), so that those keep measuring the levels' ladders.
    # 0 (the default, the paper's "longer, steeper" on one scale). Why (ours, a candidate): under 60-90 deg the
    # committed teacher of iteration 15841 held 3% of its ladder worlds at levels 7-9, so 1.2% of its ladders were
    # 80 deg or steeper, and all of those 1.5 m or longer; it reached 7 of 32 goals on 0.5-0.9 m ladders at 90 deg
    # (0.5-0.6 m ones, mounted with the front feet) and 18 of 32 at 80 deg, and no 90 deg goal on 1-3 m
    # (docs/TRAINING_LOG.md, seventeenth session). Tried at 0.3 from 15841 for 230 iterations: the 80-90 deg judge
    # cells rose, the paper's 60 deg 1-3 m cells fell 44 -> 30 of 128 (not kept; eighteenth session)
    theta_free_share: float = 0.0

    def __post_init__(self):
        for name in ("theta_deg", "length_m", "rung_major_m", "width_m", "spacing_m", "foot_x_m"):
            if len(getattr(self, name)) != 2:
                raise ValueError(f"ladder.{name}={getattr(self, name)} must be a (easy, hard) or (lo, hi) pair")
        for name in ("width_m", "spacing_m", "foot_x_m"):  # (lo, hi) ranges, unlike the (easy, hard) pairs
            lo, hi = getattr(self, name)
            if not 0.0 < lo <= hi:
                raise ValueError(f"ladder.{name}={getattr(self, name)} must be a range 0 < lo <= hi")
        if not (0.0 < min(self.theta_deg) and max(self.theta_deg) <= 90.0):
            raise ValueError(f"ladder.theta_deg={self.theta_deg} must lie in (0, 90]")
        for name in ("theta_draw_span", "length_draw_span", "theta_free_share"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"ladder.{name}={getattr(self, name)} must lie in [0, 1]")
        if not 0.0 < self.rung_shrink_until_progress <= 1.0:
            raise ValueError(
                f"ladder.rung_shrink_until_progress={self.rung_shrink_until_progress} must lie in (0, 1] "
                "(the progress by which the rungs reach their hard size)"
            )
        if not 0.0 < self.length_grow_until_progress <= 1.0:
            raise ValueError(
                f"ladder.length_grow_until_progress={self.length_grow_until_progress} must lie in (0, 1] "
                "(the progress by which the lengths reach their hard end)"
            )
        check_ladder_fits(max(self.length_m), min(self.spacing_m), self.max_rungs, f"ladder.length_m={self.length_m}")
        if min(self.length_m) <= max(self.spacing_m):
            raise ValueError(
                f"ladder.length_m={self.length_m} must exceed the largest spacing "
                f"{max(self.spacing_m)} (a ladder needs a rung)"
            )
        if not self.spacing_m[0] <= self.spacing_easy_max_m <= self.spacing_m[1]:
            raise ValueError(
                f"ladder.spacing_easy_max_m={self.spacing_easy_max_m} must lie in spacing_m={self.spacing_m}"
            )
        if min(self.spacing_m) <= 2 * max(self.rung_major_m[1], self.rung_minor_m):
            raise ValueError(f"ladder.spacing_m={self.spacing_m} must exceed the rung diameter")
        if self.risers_until_progress < 0 or not 0 <= self.riser_rungs < self.max_rungs:
            raise ValueError(
                f"ladder.risers_until_progress={self.risers_until_progress} must be >= 0 and "
                f"riser_rungs={self.riser_rungs} in [0, max_rungs={self.max_rungs})"
            )
        if self.riser_fade not in RISER_FADES:
            raise ValueError(f"ladder.riser_fade={self.riser_fade!r}; choose one of {list(RISER_FADES)}")

    @property
    def has_risers(self) -> bool:
        return self.risers_until_progress > 0 and self.riser_rungs > 0


def add_ladder_geoms(
    spec: mujoco.MjSpec, max_rungs: int, friction: float = 1.0, riser_rungs: int = 0
) -> dict[str, list[str]]:
    """Adds the parked ladder geoms (rung stadium parts, rails, platform, ``riser_rungs`` riser boards);
    returns their names by role."""
    kw = dict(
        contype=TERRAIN_CONTYPE,
        conaffinity=TERRAIN_CONAFFINITY,
        group=TERRAIN_GROUP,
        friction=[friction, 0.005, 0.0001],
        pos=[0, 0, PARKED_Z_M],
    )
    wood, steel = [0.6, 0.45, 0.3, 1], [0.7, 0.7, 0.75, 1]
    names = {"rung_cyl_a": [], "rung_cyl_b": [], "rung_box": [], "rail": [], "platform": [], "riser": []}
    for i in range(max_rungs):
        for part in ("a", "b"):
            name = f"ladder_rung{i}_cyl_{part}"
            spec.worldbody.add_geom(
                name=name,
                type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                size=[0.025, 0.5, 0],
                quat=list(_CYL_QUAT_Y),
                rgba=steel,
                **kw,
            )
            names[f"rung_cyl_{part}"].append(name)
        name = f"ladder_rung{i}_box"
        spec.worldbody.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.01, 0.5, 0.025], rgba=steel, **kw)
        names["rung_box"].append(name)
    for side in ("left", "right"):
        name = f"ladder_rail_{side}"
        spec.worldbody.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[RAIL_HALF_LENGTH_M, RAIL_HALF_WIDTH_M, RAIL_HALF_DEPTH_M],
            rgba=steel,
            **kw,
        )
        names["rail"].append(name)
    spec.worldbody.add_geom(
        name="ladder_platform", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(PLATFORM_HALF_SIZE_M), rgba=wood, **kw
    )
    names["platform"].append("ladder_platform")
    for i in range(riser_rungs):
        name = f"ladder_riser{i}"
        spec.worldbody.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.1, 0.5, 0.1], rgba=wood, **kw)
        names["riser"].append(name)
    return names


@dataclass
class LadderBatch:
    """Ladder parameters of a batch of worlds (torch tensors [m]); angles in degrees."""

    length_m: torch.Tensor
    theta_deg: torch.Tensor
    width_m: torch.Tensor
    spacing_m: torch.Tensor
    rung_major_m: torch.Tensor
    rung_minor_m: torch.Tensor
    platform_gap_m: torch.Tensor
    foot_x_m: torch.Tensor
    risers: torch.Tensor  # bool: boards under the treads (a staircase)
    riser_open: torch.Tensor  # share of each tread-to-tread run left open behind its board

    @property
    def direction(self) -> torch.Tensor:
        t = torch.deg2rad(self.theta_deg)
        return torch.stack([torch.cos(t), torch.zeros_like(t), torch.sin(t)], -1)

    @property
    def num_rungs(self) -> torch.Tensor:
        return num_rungs(self.length_m, self.spacing_m)

    def fields(self) -> dict[str, torch.Tensor]:
        """Each field by name, [m] each."""
        return {k: getattr(self, k) for k in LadderBatch.__dataclass_fields__}

    def map(self, fn) -> LadderBatch:
        """The batch with ``fn`` applied to every field."""
        return LadderBatch(**{k: fn(v) for k, v in self.fields().items()})

    def take(self, idx: torch.Tensor) -> LadderBatch:
        """The ladders at ``idx``."""
        return self.map(lambda v: v[idx])

    def where(self, mask: torch.Tensor, other: LadderBatch) -> LadderBatch:
        """This batch's ladders where ``mask`` [m] holds, ``other``'s elsewhere."""
        theirs = other.fields()
        return LadderBatch(**{k: torch.where(mask, v, theirs[k]) for k, v in self.fields().items()})

    @staticmethod
    def cat(batches: list[LadderBatch]) -> LadderBatch:
        return LadderBatch(**{k: torch.cat([getattr(b, k) for b in batches]) for k in LadderBatch.__dataclass_fields__})

    def foot(self) -> torch.Tensor:
        return torch.stack([self.foot_x_m, torch.zeros_like(self.foot_x_m), torch.zeros_like(self.foot_x_m)], -1)

    def top(self) -> torch.Tensor:
        return self.foot() + self.length_m[:, None] * self.direction

    def rung_centers(self, max_rungs: int) -> torch.Tensor:
        """[m, max_rungs, 3]; slots beyond a ladder's rung count hold positions past its top."""
        k = torch.arange(1, max_rungs + 1, device=self.length_m.device, dtype=torch.float32)
        return self.foot()[:, None] + (k[None, :, None] * self.spacing_m[:, None, None]) * self.direction[:, None]

    def tread_runs(self, slots: int) -> tuple[torch.Tensor, torch.Tensor]:
        """x of each tread's front edge (its rung's) and of where its run ends (the next rung's front edge,
        the platform edge after the last rung), [m, slots] each; slots past the rung count hold positions
        past the top. A riser board spans the run less ``riser_open`` of it at its end."""
        front = self.rung_centers(slots + 1)[..., 0] - self.rung_major_m[:, None]
        last = torch.arange(slots, device=front.device)[None] + 1 >= self.num_rungs[:, None]
        plat_edge = self.platform_edge_x()[:, None]
        return front[:, :slots], torch.where(last, plat_edge.expand_as(last), front[:, 1:])

    def platform_edge_x(self) -> torch.Tensor:
        """x of the platform's near edge (the ladder's top plus the gap before the platform)."""
        return self.top()[:, 0] + self.platform_gap_m

    def platform_top_center(self) -> torch.Tensor:
        """Middle of the platform's top face."""
        return self.platform_top_point(PLATFORM_HALF_SIZE_M[0])

    def platform_top_point(self, past_edge_m: float) -> torch.Tensor:
        """The point of the platform's top face on the ladder's centre line ``past_edge_m`` past its near edge."""
        top = self.top()  # once: platform_edge_x would compute it again (this runs on every ladder reset)
        x = top[:, 0] + self.platform_gap_m + past_edge_m
        return torch.stack([x, torch.zeros_like(x), top[:, 2]], -1)

    def rung1_near_x(self) -> torch.Tensor:
        """x of rung 1's near edge: a front foot past it and below the rung is in the trap at the foot."""
        return self.foot_x_m + self.spacing_m * self.direction[:, 0] - self.rung_major_m

    def rung1_axis_z(self) -> torch.Tensor:
        """z of rung 1's axis (one spacing up the ladder from its foot on the ground)."""
        return self.spacing_m * self.direction[:, 2]

    def first_rung_top_z(self) -> torch.Tensor:
        return self.rung1_axis_z() + self.rung_minor_m

    def rung1_bottom_z(self) -> torch.Tensor:
        """z of rung 1's underside: a front sole below it and past rung1_near_x is in the trap at the foot."""
        return self.rung1_axis_z() - self.rung_minor_m


def climbed_too_little(cfg, height_gained: torch.Tensor, climb_m: torch.Tensor) -> torch.Tensor:
    """Whether a ladder episode demotes its curriculum level (if it missed the goal): its base rose less than
    ``cfg.ladder_demote_below_m``, or than ``cfg.ladder_demote_below_fraction`` of ``climb_m``, the climb
    (m) from its start to the goal. One rule for the ladder levels and the rung starts' angle levels."""
    return height_gained < torch.clamp(cfg.ladder_demote_below_fraction * climb_m, min=cfg.ladder_demote_below_m)


def front_feet_under_rung(
    foot_x: torch.Tensor, sole_z: torch.Tensor, near_x: torch.Tensor, bottom_z: torch.Tensor
) -> torch.Tensor:
    """[N] a front foot (LF, RF: the first two of [N, 4]) is past the rung's near edge and its sole below the
    rung's underside: the stance in which the shank catches under the rung (docs/CLIMBING_ANALYSIS.md)."""
    return ((foot_x[:, :2] > near_x[:, None]) & (sole_z[:, :2] < bottom_z[:, None])).any(-1)


def sample_ladders(
    ranges: LadderRanges,
    progress: torch.Tensor,
    gen: torch.Generator,
    angle_progress: torch.Tensor | None = None,
    theta_free: torch.Tensor | None = None,
) -> LadderBatch:
    """Training ladders for curriculum progress ``progress`` [m] in [0, 1]; ``angle_progress`` [m] (NaN: the
    world's ``progress``) draws the angle at another progress than the rest of the ladder (the rung-start
    angle curriculum, LadderStartSection.rung_angle_curriculum); where ``theta_free`` [m] (bool) is set, the angle
    is drawn uniformly over all of ``ranges.theta_deg`` (LadderRanges.theta_free_share), after every other draw, so
    that the other ladders and fields are those drawn without it, and the ladder has no risers."""
    dev, m = progress.device, progress.shape[0]
    u = lambda: torch.rand(m, device=dev, generator=gen)
    lerp = lambda lo_hi, p: lo_hi[0] + (lo_hi[1] - lo_hi[0]) * p
    p = progress.clamp(0, 1)
    upper = lambda span, p=p: p * (span * u() + (1.0 - span))  # progress drawn from the top span of [0, p]
    p_angle = p if angle_progress is None else torch.where(angle_progress.isnan(), p, angle_progress.clamp(0, 1))
    theta = lerp(ranges.theta_deg, upper(ranges.theta_draw_span, p_angle))  # span 1: p * u exactly
    p_length = (p / ranges.length_grow_until_progress).clamp(max=1.0)
    length = lerp(ranges.length_m, upper(ranges.length_draw_span, p_length))
    spacing_hi = lerp((ranges.spacing_easy_max_m, ranges.spacing_m[1]), p)
    spacing = ranges.spacing_m[0] + (spacing_hi - ranges.spacing_m[0]) * u()
    length = torch.maximum(length, spacing * 1.01 + 1e-3)
    open_ = torch.zeros(m, device=dev)
    if ranges.has_risers:  # and only where a board fits under every rung
        fade, fits = p / ranges.risers_until_progress, num_rungs(length, spacing) <= ranges.riser_rungs
        draw = u()  # drawn in both modes: the ladders' other draws stay the same whichever fade is chosen
        if ranges.riser_fade == "drop":
            risers = (draw < 1.0 - fade) & fits
        else:
            risers = (fade < 1.0) & fits
            open_ = torch.where(risers, fade, open_)
    else:
        risers = torch.zeros(m, dtype=torch.bool, device=dev)
    width, gap_u, foot_x = lerp(ranges.width_m, u()), u(), lerp(ranges.foot_x_m, u())
    if theta_free is not None:  # drawn last: the other draws stay those of the ladders without it
        theta = torch.where(theta_free, lerp(ranges.theta_deg, u()), theta)
        # and open: boards under the rungs of a near-vertical ladder would stack into a wall before its rungs
        risers, open_ = risers & ~theta_free, torch.where(theta_free, 0.0, open_)
    gap_lo = min_platform_clearance_m(theta, ranges.clearance_at_90_m)
    return LadderBatch(
        length_m=length,
        theta_deg=theta,
        width_m=width,
        spacing_m=spacing,
        rung_major_m=lerp(ranges.rung_major_m, (p / ranges.rung_shrink_until_progress).clamp(max=1.0)),
        rung_minor_m=torch.full((m,), ranges.rung_minor_m, device=dev),
        platform_gap_m=gap_lo + (MAX_PLATFORM_GAP_M - gap_lo) * gap_u,
        foot_x_m=foot_x,
        risers=risers,
        riser_open=open_,
    )


def stack_params(params: list[LadderParams], device) -> LadderBatch:
    """A LadderBatch from explicit (validated) LadderParams, e.g. for evaluation grids and tests."""
    t = lambda name: torch.tensor([getattr(p, name) for p in params], dtype=torch.float32, device=device)
    return LadderBatch(
        **{name: t(name) for name in LadderBatch.__dataclass_fields__ if name != "risers"},
        risers=torch.tensor([p.risers for p in params], dtype=torch.bool, device=device),
    )


class LadderTerrain:
    """Ladder worlds, a terrain type (``generator.TerrainType``): a ladder per world from the curriculum (or a
    fixed one, ``fixed``), the goal on its platform; writes the samples into the batched geom fields (and
    parks them)."""

    name = "ladder"
    changes_sizes = True  # rung sizes differ per sample: set_const(FIXED) after placing

    @staticmethod
    def add_geoms(spec: mujoco.MjSpec, cfg, rng: np.random.Generator) -> dict[str, list[str]]:
        lad = cfg.ladder
        return add_ladder_geoms(spec, lad.max_rungs, cfg.friction, lad.riser_rungs if lad.has_risers else 0)

    def __init__(self, cfg, sim, names: dict[str, list[str]], generator: torch.Generator):
        self.cfg, self.sim, self.gen, self.max_rungs = cfg, sim, generator, cfg.ladder.max_rungs
        self.fixed = None  # a LadderBatch of one ladder per world (evaluation), placed instead of sampling
        dev = sim.device
        ids = lambda role: torch.tensor([sim.geom_id(n) for n in names[role]], device=dev, dtype=torch.long)
        self.cyl_a, self.cyl_b, self.box = ids("rung_cyl_a"), ids("rung_cyl_b"), ids("rung_box")
        self.rails, self.platform = ids("rail"), ids("platform")
        # the same as host ints for indexing single geoms (a 0-d tensor index is read on the host: a wait)
        self._rail_cols, (self._platform_col,) = self.rails.tolist(), self.platform.tolist()
        self.risers = ids("riser") if names.get("riser") else torch.zeros(0, dtype=torch.long, device=dev)
        self.geom_ids = torch.cat([self.cyl_a, self.cyl_b, self.box, self.rails, self.platform, self.risers])
        self.geom_pos, self.geom_quat = sim.model_field("geom_pos"), sim.model_field("geom_quat")
        self.geom_size = sim.model_field("geom_size")
        n = sim.num_envs
        z = lambda: torch.zeros(n, device=dev)
        self.present = torch.zeros(n, dtype=torch.bool, device=dev)
        # the progress at which each world's next ladder draws its angle ([n], NaN: its progress; None: every
        # world's); made and set by the env for the rung starts' angle curriculum (rung_angle_curriculum)
        self.angle_progress: torch.Tensor | None = None
        # ladders of a start bank (ladder_starts.bank_file, envs/start_bank.py) and, per world, the bank row its
        # next ladder comes from (-1: none); set by the env for its bank starts
        self.bank_ladders: LadderBatch | None = None
        self.bank_pick = torch.full((n,), -1, dtype=torch.long, device=dev)
        # per world, whether its ladder's angle was drawn over the whole range (LadderRanges.theta_free_share): such
        # an episode does not move the world's level
        self.theta_free = torch.zeros(n, dtype=torch.bool, device=dev)
        # per world, whether its next ladder may take a free angle: set False by the env for the worlds whose next
        # episode starts on or before the ladder (rung, trap and bank starts), so that only floor starts take them
        self.free_ok = torch.ones(n, dtype=torch.bool, device=dev)
        # made once: a tensor from Python data on a GPU is a copy from the host that waits for the stream
        self._parked_pos = torch.tensor([0.0, 0.0, PARKED_Z_M], device=dev)
        self._identity_quat = torch.tensor([1.0, 0.0, 0.0, 0.0], device=dev)
        self.params = LadderBatch(
            z(), z(), z(), z(), z(), z(), z(), z(), torch.zeros(n, dtype=torch.bool, device=dev), z()
        )

    def sample_worlds(self, env_ids: torch.Tensor, progress: torch.Tensor, goals, rows: torch.Tensor) -> None:
        """A ladder from the curriculum (or the world's fixed one), the goal on its platform facing on, the
        spawn facing the ladder within ladder_spawn_yaw_deg."""
        cfg = self.cfg
        free = None
        if self.fixed is None:
            angle = None if self.angle_progress is None else self.angle_progress[env_ids]
            share = cfg.ladder.theta_free_share
            if share > 0:  # the floor starts alone (free_ok)
                free = torch.rand(len(env_ids), device=self.sim.device, generator=self.gen) < share
                free &= self.free_ok[env_ids]
            batch = sample_ladders(cfg.ladder, progress, self.gen, angle, free)
        else:
            batch = self.fixed.take(env_ids)
        if self.bank_ladders is not None:  # a bank start's world takes its state's ladder (no host wait)
            pick = self.bank_pick[env_ids]
            batch = self.bank_ladders.take(pick.clamp(min=0)).where(pick >= 0, batch)
        self.theta_free[env_ids] = False if free is None else free
        self.place(env_ids, batch)
        plat = batch.platform_top_point(cfg.ladder_goal_past_edge_m)
        plat[:, 2] += goals.pos_w[rows, 2]  # the goal's base height above the platform top
        goals.pos_w[rows] = plat
        goals.yaw[rows] = 0.0  # facing on, away from the ladder
        spread = math.radians(cfg.ladder_spawn_yaw_deg)
        u = torch.rand(len(env_ids), device=self.sim.device, generator=self.gen)
        goals.spawn_yaw[rows] = (u * 2 - 1) * spread

    def curriculum_outcome(self, env_ids, reached, final_dist, start_dist, height_gained):
        """Promoted on the goal or on climbing ladder_promote_height_fraction of the platform height (0:
        the goal alone), demoted when the base rose too little (``climbed_too_little``; ``height_gained``, m)."""
        cfg = self.cfg
        climb = self.params.top()[env_ids, 2]
        promoted = reached
        if cfg.ladder_promote_height_fraction > 0:
            promoted = reached | (height_gained >= cfg.ladder_promote_height_fraction * climb)
        return promoted, climbed_too_little(cfg, height_gained, climb)

    def episode_metrics(self, env_ids, reached, height_gained) -> dict[str, torch.Tensor]:
        """The mean height the base gained (m), the share that rose above the first rung's top, the goal
        rate on ladders without riser boards (open under the treads, as the paper's: the curriculum fades
        the risers out, so this is the rate that must rise for climbing to carry over), on open ladders
        at least PAPER_MIN_LENGTH_M long and on those of them at PAPER_MIN_THETA_DEG or steeper."""
        first = self.params.first_rung_top_z()[env_ids]
        out = {
            "climb_height_m_ladder": height_gained.mean(),
            "above_first_rung_ladder": (height_gained >= first).float().mean(),
        }
        open_, long_, steep = self.paper_masks(env_ids)
        masks = {
            "goal_reached_ladder_open": open_,
            "goal_reached_ladder_long": long_,
            "goal_reached_ladder_steep": steep,
        }
        counts = torch.stack([m.sum() for m in masks.values()]).tolist()  # one host wait for all
        for (name, mask), count in zip(masks.items(), counts):
            if count:
                out[name] = (reached * mask).sum() / count
        return out

    def paper_masks(self, env_ids: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(open, long, steep) [len(env_ids)]: the worlds' ladders without riser boards, of them those at least
        PAPER_MIN_LENGTH_M long, and of those the ones at PAPER_MIN_THETA_DEG or steeper (the paper's ladders); the
        free-angle ladders (theta_free) left out, so that these rates keep measuring the ladders of the levels."""
        open_ = ~self.params.risers[env_ids] & ~self.theta_free[env_ids]
        long_ = open_ & (self.params.length_m[env_ids] >= PAPER_MIN_LENGTH_M)
        return open_, long_, long_ & (self.params.theta_deg[env_ids] >= PAPER_MIN_THETA_DEG)

    def park(self, env_ids: torch.Tensor) -> None:
        self.present[env_ids] = self.theta_free[env_ids] = False
        ids = env_ids[:, None].expand(-1, len(self.geom_ids))
        self.geom_pos[ids, self.geom_ids[None].expand_as(ids), 2] = PARKED_Z_M

    def place(self, env_ids: torch.Tensor, lad: LadderBatch) -> None:
        """Puts ladder ``lad`` (a batch of len(env_ids)) into worlds ``env_ids``. Call
        sim.set_const(SetConstGroup.FIXED) afterwards: rung sizes changed."""
        m, r = len(env_ids), self.max_rungs
        if m == 0:
            return
        self.present[env_ids] = True
        for name in LadderBatch.__dataclass_fields__:
            getattr(self.params, name)[env_ids] = getattr(lad, name)
        centers = lad.rung_centers(r)  # [m, r, 3]
        used = torch.arange(r, device=env_ids.device)[None] < lad.num_rungs[:, None]
        a, b, half_w = lad.rung_major_m[:, None], lad.rung_minor_m[:, None], 0.5 * lad.width_m[:, None]
        offset = (a - b).expand(m, r)
        ex = torch.zeros(m, r, 3, device=env_ids.device)
        ex[..., 0] = offset
        rows = env_ids[:, None].expand(m, r)
        park = lambda pos, keep: torch.where(keep[..., None], pos, self._parked_pos)
        stadium = offset > 1e-4  # a round rung (a = b) is cyl_a alone: a second cylinder would double its contacts
        for ids, sign, keep in ((self.cyl_a, 1.0, used), (self.cyl_b, -1.0, used & stadium)):
            cols = ids[None].expand(m, r)
            self.geom_pos[rows, cols] = park(centers + sign * ex, keep)
            self.geom_size[rows, cols, 0] = b.expand(m, r)
            self.geom_size[rows, cols, 1] = half_w.expand(m, r)
        cols = self.box[None].expand(m, r)
        self.geom_pos[rows, cols] = park(centers, used & stadium)
        self.geom_size[rows, cols, 0] = offset.clamp(min=1e-4)
        self.geom_size[rows, cols, 1] = half_w.expand(m, r)
        self.geom_size[rows, cols, 2] = b.expand(m, r)
        # rails: fixed-length boxes along the ladder with their top end at the ladder's top
        d, top = lad.direction, lad.top()
        rail_center = top - RAIL_HALF_LENGTH_M * d
        quat = quat_from_yaw_pitch(torch.zeros_like(lad.theta_deg), -torch.deg2rad(lad.theta_deg))
        for k, side in enumerate((1.0, -1.0)):
            pos = rail_center.clone()
            pos[:, 1] = side * (half_w[:, 0] + RAIL_HALF_WIDTH_M)
            self.geom_pos[env_ids, self._rail_cols[k]] = pos
            self.geom_quat[env_ids, self._rail_cols[k]] = quat
        plat = lad.platform_top_center()
        plat[:, 2] -= PLATFORM_HALF_SIZE_M[2]
        self.geom_pos[env_ids, self._platform_col] = plat
        if len(self.risers):
            self._place_risers(env_ids, lad, centers)

    def _place_risers(self, env_ids: torch.Tensor, lad: LadderBatch, centers: torch.Tensor) -> None:
        """Riser k fills the space under rung k from the ground to the rung's top, from the rung's front edge
        back to the next rung's front edge (the last one to the platform), less ``riser_open`` of that run at
        its back: a staircase whose treads are the rungs, with a gap before each next tread. Worlds without
        risers, and rungs beyond the riser slots, get theirs parked."""
        m, k = len(env_ids), len(self.risers)
        n = lad.num_rungs[:, None]
        idx = torch.arange(k, device=env_ids.device)[None]
        front, end = lad.tread_runs(k)  # [m, k]
        back = end - lad.riser_open[:, None] * (end - front)
        top = centers[:, :k, 2] + lad.rung_minor_m[:, None]
        half_x = (0.5 * (back - front)).clamp(min=0.005)
        pos = torch.stack([front + half_x, torch.zeros_like(front), 0.5 * top], -1)
        used = lad.risers[:, None] & (idx < n) & (n <= k)  # a ladder with more rungs than slots gets none
        rows, cols = env_ids[:, None].expand(m, k), self.risers[None].expand(m, k)
        self.geom_pos[rows, cols] = torch.where(used[..., None], pos, self._parked_pos)
        self.geom_size[rows, cols, 0] = half_x
        self.geom_size[rows, cols, 1] = 0.5 * lad.width_m[:, None].expand(m, k)
        self.geom_size[rows, cols, 2] = (0.5 * top).clamp(min=0.005)
        self.geom_quat[rows, cols] = self._identity_quat

    def state_vector(self) -> torch.Tensor:
        """The paper's ladder state s_l: [present, L_theta (rad), L_width, L_radius, L_space, n_rungs]
        (zeros without a ladder); L_radius is the rung's horizontal semi-axis (its radius for cylinders)."""
        p, on = self.params, self.present.float()
        return torch.stack(
            [
                on,
                torch.deg2rad(p.theta_deg) * on,
                p.width_m * on,
                p.rung_major_m * on,
                p.spacing_m * on,
                p.num_rungs.clamp(min=0).float() * on,
            ],
            -1,
        )

    def tread_edges(self, env_ids: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """The staircase of riser ladders ``env_ids``: the near edge x of each tread [m, max_rungs] (the
        rung's front edge), its height (the rung top), the platform edge x [m] and where each tread's run
        ends [m, max_rungs] (``LadderBatch.tread_runs``); edges and ends are +inf for unused slots."""
        sub = self.params.take(env_ids)
        front, end = sub.tread_runs(self.max_rungs)
        used = torch.arange(self.max_rungs, device=env_ids.device)[None] < sub.num_rungs[:, None]
        inf = torch.full_like(front, math.inf)
        top = sub.rung_centers(self.max_rungs)[..., 2] + sub.rung_minor_m[:, None]
        return torch.where(used, front, inf), top, sub.platform_edge_x(), torch.where(used, end, inf)

    def staircase_height(self, env_ids: torch.Tensor, x: torch.Tensor, edges=None) -> torch.Tensor:
        """Ground height [m, K] at world x [m, K] along the centre line of riser ladders ``env_ids``: the
        floor (0) before the first tread, the highest tread whose near edge lies behind x, the platform top
        past its edge. ``edges``: their ``tread_edges``, when the caller has them already."""
        front, top, plat_edge, _ = self.tread_edges(env_ids) if edges is None else edges
        on = front[:, None, :] <= x[..., None]
        h = torch.where(on, top[:, None, :], torch.zeros_like(top[:, None, :])).amax(-1)
        plat_top = (self.params.top()[env_ids, 2])[:, None].expand_as(x)
        return torch.where(x >= plat_edge[:, None], plat_top, h)

    def bottom_rung_w(self) -> tuple[torch.Tensor, torch.Tensor]:
        """World position of the bottom rung's centre and the ladder's yaw (it climbs along +x: yaw 0)."""
        p = self.params
        pos = p.foot() + p.spacing_m[:, None] * p.direction
        return pos, torch.zeros_like(p.length_m)
