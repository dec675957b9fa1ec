"""Parametric hooked end effector (paper: "Hook design", Fig. 2): geometry with trimesh, collision hulls by
CoACD (cached under resources/robots/anymal_d/meshes/<hash>/), variants for screening.

Profile (the foot's sagittal x-z plane, extruded along y, the rung axis): a C-shaped claw around a
pocket of radius ``opening_radius_m`` (2.75 cm: rungs of 2.5 cm fit, 3.5 cm ones do not). The C's wall
is ``thickness_m`` thick and leaves a mouth of ``mouth_angle_deg`` facing ``mouth_direction_deg``
(0 = forward +x, -90 = down). The best design opens down and back: the foot reaches over a rung and
the claw's front finger catches it when the leg pulls back (tension), while its top wall carries the
robot's weight when pushing (compression). A bead (``lip_radius_m``) on the finger tip is the pulling
protrusion; an optional spur (``spur_length_m``) behind the pocket the pushing one. A stem joins the
claw to the shank's end. The claw's outer bottom is the sole for walking.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import trimesh

from legged_ladder.robots.anymal_d import RESOURCES

MESH_CACHE = RESOURCES / "robots" / "anymal_d" / "meshes"
# Aluminium core + 3D-printed shell (paper): we assume ~30% aluminium (2700 kg/m^3) by volume in PLA-like
# plastic (1240 kg/m^3): 0.3 * 2700 + 0.7 * 1240 = 1680 kg/m^3.
HOOK_DENSITY_KG_M3 = 1680.0
POCKET_CLEARANCE_M = 0.003  # the shank capsule keeps this far outside the pocket (free_the_pocket)
# the hull cap of every design cached before HookParams.collision_hulls existed: at this count the cache key leaves
# the field out, so that those designs keep their folders (and hulls)
CACHED_DESIGNS_HULLS = 8


@dataclass(frozen=True)
class HookParams:
    opening_radius_m: float = 0.0275  # pocket radius (paper: 2.75 cm)
    thickness_m: float = 0.012  # C wall thickness
    width_m: float = 0.04  # extent along the rung axis (y)
    mouth_angle_deg: float = 160.0  # angular width of the C's opening (its chord must pass the rung)
    mouth_direction_deg: float = -135.0  # where the opening faces in the x-z plane (0 = +x, -90 = down)
    lip_radius_m: float = 0.006  # bead on the finger tip (pulling protrusion); 0: none
    spur_length_m: float = 0.0  # spur behind the pocket (pushing protrusion); 0: none
    pocket_offset_m: tuple[float, float] = (0.0, -0.01)  # pocket centre (x, z) from the foot centre
    stem_height_m: float = 0.05  # the stem reaches this far above the foot centre (shank capsule end)
    stem_radius_m: float = 0.02
    # at most this many CoACD hulls (collision geoms per foot): each hull near a rung is one more convex
    # narrowphase pair, the costliest part of the collision stage on ladders (#17)
    collision_hulls: int = CACHED_DESIGNS_HULLS

    def __post_init__(self):
        errors = []
        if self.collision_hulls < 1:
            errors.append(f"collision_hulls={self.collision_hulls} must be >= 1")
        for name in ("opening_radius_m", "thickness_m", "width_m", "stem_radius_m"):
            if getattr(self, name) <= 0:
                errors.append(f"{name}={getattr(self, name)} must be positive")
        if not 0.0 <= self.mouth_angle_deg < 300.0:
            errors.append(f"mouth_angle_deg={self.mouth_angle_deg} must be in [0, 300)")
        if self.lip_radius_m < 0 or self.spur_length_m < 0:
            errors.append("lip_radius_m and spur_length_m must be >= 0")
        if errors:
            raise ValueError("invalid hook: " + "; ".join(errors))

    @property
    def pocket_centre_m(self) -> np.ndarray:
        """The pocket's centre in the foot body's frame (x, y, z)."""
        return np.array([self.pocket_offset_m[0], 0.0, self.pocket_offset_m[1]])

    def key(self) -> str:
        """Hash of the parameters: the cache folder of this design's hulls (the hull count only where it is not
        CACHED_DESIGNS_HULLS)."""
        fields = asdict(self)
        if fields["collision_hulls"] == CACHED_DESIGNS_HULLS:
            del fields["collision_hulls"]
        return hashlib.sha256(json.dumps(fields, sort_keys=True).encode()).hexdigest()[:12]


# Screened designs (the paper's Fig. 2 top row shows several); "hook" is the default, best one.
HOOK_VARIANTS: dict[str, HookParams] = {
    "hook": HookParams(),
    "hook_spur": HookParams(spur_length_m=0.02),
    "hook_fwd": HookParams(mouth_direction_deg=-45.0),  # opens down and forward: catches when pushed, not pulled
    "hook_wide": HookParams(mouth_angle_deg=180.0, lip_radius_m=0.0),  # a half pipe: pushes only
    "hook_tight": HookParams(opening_radius_m=0.022),  # pocket smaller than a 2.5 cm rung
    # the default design in 6 hulls instead of 8: the same screened grip (README, "Terrain and feet"), fewer
    # convex pairs per foot on a rung (#17)
    "hook_6hulls": HookParams(collision_hulls=6),
}


def _prism_y(points_xz: np.ndarray, width: float) -> trimesh.Trimesh:
    """Convex prism: the convex hull of the x-z points, extruded symmetrically along y."""
    pts = [[x, y, z] for x, z in points_xz for y in (-width / 2, width / 2)]
    return trimesh.convex.convex_hull(np.array(pts))


def _cylinder_y(radius: float, length: float, center_xz, sections: int = 48) -> trimesh.Trimesh:
    cyl = trimesh.creation.cylinder(radius=radius, height=length, sections=sections)
    cyl.apply_transform(trimesh.transformations.rotation_matrix(math.pi / 2, [1, 0, 0]))
    cyl.apply_translation([center_xz[0], 0, center_xz[1]])
    return cyl


def hook_mesh(p: HookParams, sections: int = 96) -> trimesh.Trimesh:
    """The watertight hook mesh in the foot body frame (m)."""
    r_in, r_out = p.opening_radius_m, p.opening_radius_m + p.thickness_m
    cx, cz = p.pocket_offset_m
    half = math.radians(p.mouth_angle_deg) / 2
    mouth = math.radians(p.mouth_direction_deg)
    # the C: a ring minus a wedge (convex for mouths up to 180 deg) for the mouth
    ring = trimesh.boolean.difference(
        [_cylinder_y(r_out, p.width_m, (cx, cz), sections), _cylinder_y(r_in, 2 * p.width_m, (cx, cz), sections)],
        engine="manifold",
    )
    a0 = mouth + half  # the finger tip: the C's end after the mouth
    if p.mouth_angle_deg > 0:
        ang = np.linspace(mouth - half, mouth + half, 16)
        far = 2 * r_out / max(math.cos(min(half, math.radians(89)) / 2), 0.1)
        wedge_pts = np.concatenate([[[cx, cz]], np.stack([cx + far * np.cos(ang), cz + far * np.sin(ang)], -1)])
        if p.mouth_angle_deg > 180:
            raise ValueError(f"mouth_angle_deg={p.mouth_angle_deg}: mouths wider than 180 deg are not supported")
        ring = trimesh.boolean.difference([ring, _prism_y(wedge_pts, 2 * p.width_m)], engine="manifold")
    parts = [ring]
    r_mid = 0.5 * (r_in + r_out)
    if p.lip_radius_m > 0 and p.mouth_angle_deg > 0:  # bead on the finger tip
        tip = a0
        r_bead = max(p.lip_radius_m, 0.5 * p.thickness_m)
        rc = r_in + r_bead  # tangent to the pocket from outside: the opening radius stays as requested
        parts.append(_cylinder_y(r_bead, p.width_m, (cx + rc * math.cos(tip), cz + rc * math.sin(tip))))
    if p.spur_length_m > 0:  # a block behind the pocket, opposite the mouth
        back = mouth + math.pi
        c = np.array(
            [cx + (r_out + p.spur_length_m / 2) * math.cos(back), cz + (r_out + p.spur_length_m / 2) * math.sin(back)]
        )
        spur = trimesh.creation.box([p.spur_length_m + p.thickness_m, 0.98 * p.width_m, p.thickness_m])
        spur.apply_transform(trimesh.transformations.rotation_matrix(-back, [0, 1, 0]))
        spur.apply_translation([c[0], 0, c[1]])
        parts.append(spur)
    # stem from the C's top up to the shank's end
    z0 = cz + r_mid
    stem = trimesh.creation.cylinder(
        radius=p.stem_radius_m, segment=[[cx, 0, z0], [cx, 0, p.stem_height_m]], sections=32
    )
    parts.append(stem)
    mesh = trimesh.boolean.union(parts, engine="manifold")
    if not mesh.is_watertight:
        raise RuntimeError(f"hook mesh for {p} is not watertight")
    return mesh


def opening_radius(mesh: trimesh.Trimesh, p: HookParams) -> float:
    """Largest circle about the pocket centre (axis along y) free of the mesh: the measured opening radius."""
    cx, cz = p.pocket_offset_m
    # sample the surface densely: vertices alone miss the chord midpoints of the pocket's facets
    pts, _ = trimesh.sample.sample_surface_even(mesh, 20000, seed=0)
    pts = np.concatenate([pts, mesh.vertices])
    return float(np.min(np.hypot(pts[:, 0] - cx, pts[:, 2] - cz)))


def convex_hulls(
    p: HookParams,
    cache_dir: Path = MESH_CACHE,
    max_hull_vertices: int = 32,
    threshold: float = 0.05,
) -> list[Path]:
    """CoACD hulls of the hook as .obj files, computed once per parameter hash and then read from disk."""
    folder = Path(cache_dir) / f"hook_{p.key()}"
    meta = folder / "params.json"
    hulls = sorted(folder.glob("hull_*.obj"))
    if meta.is_file() and hulls:
        return hulls
    import coacd

    coacd.set_log_level("error")
    mesh = cached_hook_mesh(p, cache_dir)
    parts = coacd.run_coacd(
        coacd.Mesh(mesh.vertices, mesh.faces),
        threshold=threshold,
        max_convex_hull=p.collision_hulls,
        max_ch_vertex=max_hull_vertices,
        decimate=True,
        preprocess_mode="off",
        seed=0,
    )
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, (v, f) in enumerate(parts):
        hull = trimesh.Trimesh(v, f).convex_hull
        path = folder / f"hull_{i}.obj"
        hull.export(path)
        paths.append(path)
    meta.write_text(json.dumps({**asdict(p), "hulls": len(paths), "max_hull_vertices": max_hull_vertices}, indent=1))
    return paths


def cached_hook_mesh(p: HookParams, cache_dir: Path = MESH_CACHE) -> trimesh.Trimesh:
    """The full hook mesh (visual + mass), built once and read from the cache folder afterwards, so that a
    cached design needs neither the boolean engine (manifold3d) nor its build time."""
    path = Path(cache_dir) / f"hook_{p.key()}" / "visual.obj"
    if path.is_file():
        return trimesh.load(path, force="mesh")
    mesh = hook_mesh(p)
    path.parent.mkdir(parents=True, exist_ok=True)
    mesh.export(path)
    return mesh


def variant(name: str) -> HookParams:
    if name not in HOOK_VARIANTS:
        raise ValueError(f"unknown hook variant {name!r}; choose one of {sorted(HOOK_VARIANTS)}")
    return HOOK_VARIANTS[name]


def add_hook_foot(
    spec, p: HookParams, legs=("LF", "RF", "LH", "RH"), cache_dir: Path = MESH_CACHE, tag: str = "hook"
) -> None:
    """Puts the hook into the ``<leg>_FOOT`` bodies: CoACD hulls as collision geoms (massless) and the full
    mesh as a visual geom carrying the hook's mass (volume x HOOK_DENSITY_KG_M3) and inertia. The hook's
    mass comes on top of the shank's 0.796 kg (which includes the ball foot it replaces)."""
    import mujoco

    full = cached_hook_mesh(p, cache_dir)
    spec.add_mesh(
        name=f"{tag}_visual", uservert=full.vertices.flatten().tolist(), userface=full.faces.flatten().tolist()
    )
    hulls = [trimesh.load(path, force="mesh") for path in convex_hulls(p, cache_dir)]
    for i, hull in enumerate(hulls):
        spec.add_mesh(
            name=f"{tag}_hull{i}", uservert=hull.vertices.flatten().tolist(), userface=hull.faces.flatten().tolist()
        )
    mass = float(full.volume * HOOK_DENSITY_KG_M3)
    for leg in legs:
        free_the_pocket(spec, leg, p)
        body = spec.body(f"{leg}_FOOT")
        for i in range(len(hulls)):
            body.add_geom(
                name=f"{leg}_foot" if i == 0 else f"{leg}_foot_hull{i}",
                type=mujoco.mjtGeom.mjGEOM_MESH,
                meshname=f"{tag}_hull{i}",
                density=0,
                rgba=[0.2, 0.2, 0.25, 1],
            )
        body.add_geom(
            name=f"{leg}_hook_visual",
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=f"{tag}_visual",
            contype=0,
            conaffinity=0,
            group=1,
            mass=mass,
            rgba=[0.3, 0.3, 0.35, 1],
        )


def free_the_pocket(spec, leg: str, p: HookParams, clearance_m: float = POCKET_CLEARANCE_M) -> float:
    """Shortens the ``<leg>_SHANK`` capsule (at its foot end, along its axis) until its surface stays
    ``clearance_m`` outside the hook's pocket: the base MJCF's capsule, sized for the ball foot, reached
    1.5 mm into the pocket and carried the whole rung load instead of the hook. Returns the trim (m)."""
    geom, foot = spec.geom(f"{leg}_SHANK"), spec.body(f"{leg}_FOOT")
    if geom is None:  # a foot-only model (hook_screen)
        return 0.0
    start, end = np.array(geom.fromto[:3]), np.array(geom.fromto[3:])
    axis = (end - start) / np.linalg.norm(end - start)
    w = end - (np.array(foot.pos) + p.pocket_centre_m)  # pocket centre -> capsule axis end
    need = p.opening_radius_m + clearance_m + geom.size[0]  # least distance of the axis end from the centre
    if np.linalg.norm(w) >= need:
        return 0.0
    # |w - t axis| = need for the trim t >= 0 (the larger root: the end moves back up the axis)
    along = float(w @ axis)
    trim = along + math.sqrt(along**2 - float(w @ w) + need**2)
    geom.fromto = np.concatenate([start, end - trim * axis])
    return trim


def _register_variants() -> None:
    from legged_ladder.robots.anymal_d import FootSpec, register_foot

    for name, params in HOOK_VARIANTS.items():
        register_foot(
            FootSpec(
                name,
                (lambda spec, p=params, n=name: add_hook_foot(spec, p, tag=n)),
                f"hooked end effector {name!r} ({params.opening_radius_m * 100:.2f} cm opening)",
            )
        )


_register_variants()
