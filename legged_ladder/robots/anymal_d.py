"""ANYmal D model builder: the hand-written base MJCF plus a foot choice (and, later, terrain).

The base MJCF (resources/robots/anymal_d/anymal_d.xml) carries the legs up to an empty ``<LEG>_FOOT``
body at the foot centre; ``build_spec`` adds the chosen foot's geoms there, so a foot is one argument.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

RESOURCES = Path(__file__).resolve().parents[2] / "resources"
ANYMAL_D_XML = RESOURCES / "robots" / "anymal_d" / "anymal_d.xml"

LEGS = ("LF", "RF", "LH", "RH")
JOINTS_PER_LEG = ("HAA", "HFE", "KFE")
JOINT_NAMES = tuple(f"{leg}_{j}" for leg in LEGS for j in JOINTS_PER_LEG)
FOOT_BODIES = tuple(f"{leg}_FOOT" for leg in LEGS)

BALL_FOOT_RADIUS_M = 0.031455
# the drive's peak torque and speed (ANYdrive, shared/docs/anymal_d.md): the one home of both limits
TORQUE_LIMIT_NM = 80.0
VELOCITY_LIMIT_RAD_S = 8.5
# joint PD gains of the 400 Hz loop: legged_gym's ANYmal values (shared/docs/anymal_d.md)
PD_STIFFNESS_NM_PER_RAD = 80.0
PD_DAMPING_NMS_PER_RAD = 2.0
# Default standing pose (rad), ANYmal C/D convention: HAA 0, HFE +-0.4, KFE -+0.8 (front / hind).
DEFAULT_JOINT_POS = {"HAA": (0.0, 0.0), "HFE": (0.4, -0.4), "KFE": (-0.8, 0.8)}
SPAWN_CLEARANCE_M = 0.01  # spawns put the default pose this far above flat ground (no contact at spawn)
BODY_LENGTH_M = 0.86  # implied by the paper: 0.44 m/s climbing = 0.51 body lengths/s (shared/docs/anymal_d.md)
# Soft joint position ranges (rad) of the left legs (HAA, HFE, KFE); right legs mirror HAA. HFE/KFE are
# +-3 pi in the URDF: these are our assumption of what keeps the legs clear of the torso and of their
# hard stops (HAA: the URDF's range). IPO's joint-position constraint and the gym action bounds use them.
SOFT_JOINT_POS_LOWER_RAD = (-0.72, -1.6, -2.6)
SOFT_JOINT_POS_UPPER_RAD = (0.49, 1.6, 2.6)


def soft_joint_limits(lower=SOFT_JOINT_POS_LOWER_RAD, upper=SOFT_JOINT_POS_UPPER_RAD) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) [12] in JOINT_NAMES order from the left legs' (HAA, HFE, KFE) ranges."""
    lo, hi = [], []
    for leg in LEGS:
        leg_lo, leg_hi = list(lower), list(upper)
        if leg[0] == "R":  # right legs mirror the HAA range
            leg_lo[0], leg_hi[0] = -upper[0], -lower[0]
        lo += leg_lo
        hi += leg_hi
    return np.array(lo, dtype=np.float64), np.array(hi, dtype=np.float64)


# Robot geoms collide with terrain only: robot contype=1/conaffinity=0, terrain contype=0/conaffinity=1.
TERRAIN_CONTYPE, TERRAIN_CONAFFINITY = 0, 1


def default_joint_pos() -> np.ndarray:
    """Default standing joint positions (12,) in JOINT_NAMES order."""
    return np.array(
        [DEFAULT_JOINT_POS[j][0 if leg[1] == "F" else 1] for leg in LEGS for j in JOINTS_PER_LEG], dtype=np.float64
    )


def _add_ball_foot(spec: mujoco.MjSpec) -> None:
    for leg in LEGS:
        spec.body(f"{leg}_FOOT").add_geom(
            name=f"{leg}_foot",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[BALL_FOOT_RADIUS_M, 0, 0],
            density=0,
            rgba=[0.15, 0.15, 0.15, 1],
        )  # massless: the shank's 0.796 kg includes the foot


@dataclass(frozen=True)
class FootSpec:
    """A foot option: ``add(spec)`` puts the foot geoms (and any extra mass) into the four foot bodies."""

    name: str
    add: Callable[[mujoco.MjSpec], None]
    description: str


FOOTS: dict[str, FootSpec] = {
    "ball": FootSpec("ball", _add_ball_foot, f"ANYmal D's sphere foot, radius {BALL_FOOT_RADIUS_M} m"),
}


def register_foot(foot: FootSpec) -> None:
    """Adds a foot option (the hook module registers its variants here)."""
    FOOTS[foot.name] = foot


TERRAIN_GROUP = 2  # geom group of all terrain geoms: the height scan's rays see this group only


def add_flat_ground(spec: mujoco.MjSpec, friction: float = 1.0) -> None:
    """An infinite ground plane at z = 0 that the robot collides with."""
    spec.worldbody.add_geom(
        name="ground",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0, 0, 0.05],
        group=TERRAIN_GROUP,
        contype=TERRAIN_CONTYPE,
        conaffinity=TERRAIN_CONAFFINITY,
        friction=[friction, 0.005, 0.0001],
        rgba=[0.5, 0.55, 0.6, 1],
    )
    spec.worldbody.add_light(
        name="sun",
        pos=[0, 0, 6],
        dir=[0.3, 0.3, -1],
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        diffuse=[0.8, 0.8, 0.8],
    )


def build_spec(foot: str = "ball", ground: bool = True) -> mujoco.MjSpec:
    """The ANYmal D spec with the given foot; ``ground`` adds a flat ground plane."""
    import legged_ladder.robots.hook  # noqa: F401  (registers the hook variants)

    if foot not in FOOTS:
        raise ValueError(f"unknown foot {foot!r}; choose one of {sorted(FOOTS)}")
    spec = mujoco.MjSpec.from_file(str(ANYMAL_D_XML))
    FOOTS[foot].add(spec)
    if ground:
        add_flat_ground(spec)
    return spec


def build_model(foot: str = "ball", ground: bool = True) -> mujoco.MjModel:
    """Compiles the ANYmal D model with the given foot (see ``FOOTS``)."""
    return build_spec(foot, ground).compile()


def lowest_robot_point_z(mjm: mujoco.MjModel, qpos: np.ndarray) -> float:
    """World z of the lowest point of the robot's collision geoms (contype != 0) at ``qpos``: spheres,
    capsules and mesh hulls exactly, other shapes by their bounding box."""
    d = mujoco.MjData(mjm)
    d.qpos[:] = qpos
    mujoco.mj_kinematics(mjm, d)
    lowest = math.inf
    for g in range(mjm.ngeom):
        if mjm.geom_contype[g] == 0:
            continue  # terrain and visual geoms (robot collision geoms have contype 1)
        kind, size, pos, rot = mjm.geom_type[g], mjm.geom_size[g], d.geom_xpos[g], d.geom_xmat[g].reshape(3, 3)
        if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
            z = pos[2] - size[0]
        elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            z = pos[2] - abs(rot[2, 2]) * size[1] - size[0]
        elif kind == mujoco.mjtGeom.mjGEOM_MESH:
            m = mjm.geom_dataid[g]
            verts = mjm.mesh_vert[mjm.mesh_vertadr[m] : mjm.mesh_vertadr[m] + mjm.mesh_vertnum[m]]
            z = float((verts @ rot.T)[:, 2].min() + pos[2])
        else:
            center, half = mjm.geom_aabb[g, :3], mjm.geom_aabb[g, 3:]
            corners = center + half * np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)])
            z = float((corners @ rot.T)[:, 2].min() + pos[2])
        lowest = min(lowest, float(z))
    return lowest


def standing_base_height_m(mjm: mujoco.MjModel) -> float:
    """Base height at which the robot of ``mjm`` (its first 7 qpos the free base) in its default joint pose
    touches flat ground with its lowest point: the foot in use sets it (hook 0.633 m, ball 0.616 m)."""
    qpos = np.zeros(mjm.nq)
    qpos[3] = 1.0
    qpos[7:] = default_joint_pos()
    return -lowest_robot_point_z(mjm, qpos)
