"""Screening of foot designs without learning: how hard can a foot pull on and push along a rung?

    python -m legged_ladder.robots.hook_screen --out hook_screen.png

One batched MuJoCo-Warp simulation per foot (every hook variant and the ball foot): each world holds a
rung (a cylinder of radius 2.0-3.5 cm, axis y) and a shank-like probe carrying the foot on x/z slide
joints and a torsional spring about the rung axis (a leg holds the foot's orientation, compliantly; no
gravity). The foot is seated on the rung (hooks:
the rung in the pocket; the ball: on top of it) by a 20 N seating force, then a force along the test
direction ramps up to ``--max_force``; the force at which the foot has moved 2 cm from its seat is
what it held (or 30 degrees of rotation: the foot rolled off). For a ladder at angle theta, tension pulls
the foot away from the ladder plane,
n = (-sin theta, 0, cos theta) (the leg pulling the body in), and shear pushes it down along the ladder,
-d = (-cos theta, 0, -sin theta) (the leg carrying weight). Each test direction is also tilted over a fan
(default -60..+60 deg in the x-z plane) and the worst direction counts: the paper asks for "passively stable
ladder engagement over a large range of angles".

Pass criterion (our choice, printed with the table): a foot grips a rung when it holds, in tension over the
whole fan, half the hook robot's weight (0.5 m g = 257 N): the load of one front leg when the robot hangs
from the rungs with its centre of mass outside the support triangle (paper, "Hook design"). Our reproducible
version of the paper's "heuristically evaluated and iteratively refined through simulation".
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

import mujoco
import mujoco_warp as mjw
import numpy as np
import torch
import trimesh
import warp as wp

import legged_ladder.sim  # noqa: F401  (quiet warp logging)
from legged_ladder.robots.anymal_d import BALL_FOOT_RADIUS_M, TERRAIN_CONAFFINITY, TERRAIN_CONTYPE
from legged_ladder.robots.hook import HOOK_VARIANTS, add_hook_foot, cached_hook_mesh
from legged_ladder.utils.warp_init import entry_point_warp_settings

SEAT_FORCE_N = 20.0
FAIL_DISPLACEMENT_M = 0.02
FAIL_ROTATION_RAD = math.radians(30.0)
# the leg holds the foot's orientation only compliantly: a torsional spring about the rung axis
HOLD_STIFFNESS_NM_PER_RAD = 30.0
HOLD_DAMPING_NMS_PER_RAD = 1.0
TIMESTEP_S = 0.0025
DEFAULT_PULL_OFFSETS_DEG = (-60.0, -30.0, 0.0, 30.0, 60.0)
DEFAULT_MAX_FORCE_N = 400.0  # test cap: above the grip requirement, so a pass is decided before it


def required_tension_n() -> float:
    """The grip requirement: half the weight of the hook robot (N)."""
    from legged_ladder.robots.anymal_d import build_model

    return 0.5 * float(build_model(foot="hook").body_subtreemass[0]) * 9.81


@dataclass
class ScreenResult:
    foot: str
    radius_m: np.ndarray  # [n]
    theta_deg: np.ndarray
    test: np.ndarray  # "tension" | "shear"
    held_n: np.ndarray  # force held before 2 cm of travel (max_force if it never let go)
    offset_deg: np.ndarray  # tilt of the test direction


def _model(foot: str) -> mujoco.MjModel:
    spec = mujoco.MjSpec()
    spec.option.timestep = TIMESTEP_S
    spec.option.gravity = [0, 0, 0]
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10
    spec.worldbody.add_geom(
        name="rung",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[0.025, 0.3, 0],
        quat=[math.sqrt(0.5), -math.sqrt(0.5), 0, 0],
        contype=TERRAIN_CONTYPE,
        conaffinity=TERRAIN_CONAFFINITY,
        friction=[1.0, 0.005, 0.0001],
    )
    probe = spec.worldbody.add_body(name="P_FOOT", pos=[0, 0, 0.2])
    probe.add_joint(name="slide_x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
    probe.add_joint(name="slide_z", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1])
    probe.add_joint(
        name="hinge_y",
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[0, 1, 0],
        stiffness=HOLD_STIFFNESS_NM_PER_RAD,
        damping=HOLD_DAMPING_NMS_PER_RAD,
    )
    probe.add_geom(
        name="probe_mass", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.05, 0, 0], mass=1.0, contype=0, conaffinity=0
    )
    if foot == "ball":
        probe.add_geom(
            name="P_foot",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[BALL_FOOT_RADIUS_M, 0, 0],
            density=0,
            friction=[1.0, 0.005, 0.0001],
        )
    else:
        if foot not in HOOK_VARIANTS:
            raise ValueError(f"unknown foot {foot!r}; choose 'ball' or one of {sorted(HOOK_VARIANTS)}")
        add_hook_foot(spec, HOOK_VARIANTS[foot], legs=("P",), tag=foot)
    return spec.compile()


def _seat(foot: str, radius: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Initial foot positions (x, z) [n, 2] relative to the rung axis and unit seating directions [n, 2].

    The ball starts on top of the rung; a hook starts with the rung just outside its mouth (as far out
    along the mouth's direction as needed to clear the claw) and the seating force pushes it on."""
    n = len(radius)
    if foot == "ball":
        return np.stack([np.zeros(n), radius + BALL_FOOT_RADIUS_M + 1e-3], -1), np.tile([0.0, -1.0], (n, 1))
    p = HOOK_VARIANTS[foot]
    mouth = math.radians(p.mouth_direction_deg)
    u = np.array([math.cos(mouth), math.sin(mouth)])
    pts, _ = trimesh.sample.sample_surface_even(cached_hook_mesh(p), 20000, seed=0)
    xz = pts[:, [0, 2]]
    pocket = np.array(p.pocket_offset_m)
    pos = np.zeros((n, 2))
    for i, r in enumerate(radius):
        d = 0.0
        while np.min(np.linalg.norm(xz - (pocket + d * u), axis=1)) < r + 1e-3:
            d += 1e-3
        pos[i] = -(pocket + d * u)  # the rung (at the origin) sits at pocket + d u in the foot frame
    return pos, np.tile(u, (n, 1))


def screen(
    foot: str,
    radii=(0.020, 0.025, 0.030, 0.035),
    thetas=(70.0, 80.0, 90.0),
    tests=("tension", "shear"),
    max_force_n: float = DEFAULT_MAX_FORCE_N,
    ramp_s: float = 1.5,
    settle_s: float = 0.3,
    device: str = "cpu",
    pull_offsets_deg=DEFAULT_PULL_OFFSETS_DEG,
) -> ScreenResult:
    """``pull_offsets_deg`` tilts each test direction by these angles (in the x-z plane) as extra cases."""
    cases = [(r, t, k, o) for r in radii for t in thetas for k in tests for o in pull_offsets_deg]
    n = len(cases)
    radius = np.array([c[0] for c in cases])
    theta = np.radians([c[1] for c in cases])
    # test direction angle in the x-z plane: tension along the ladder normal, shear down along the ladder
    ang = np.array(
        [
            (math.pi / 2 + t if k == "tension" else math.pi + t) + math.radians(o)
            for (_, _, k, o), t in zip(cases, theta)
        ]
    )
    direction = np.stack([np.cos(ang), np.sin(ang)], -1)
    mjm = _model(foot)
    with wp.ScopedDevice(device):
        m = mjw.put_model(mjm, batch_sizes={f: n for f in ("geom_size", "geom_aabb", "geom_rbound")})
        m.opt.warn_overflow = 0
        d = mjw.make_data(mjm, nworld=n, nconmax=48, njmax=256)
        size = wp.to_torch(m.geom_size)
        size[:, 0, 0] = torch.as_tensor(radius, dtype=torch.float32)
        seat_pos, seat_dir = _seat(foot, radius)
        qpos, qvel, xfrc = wp.to_torch(d.qpos), wp.to_torch(d.qvel), wp.to_torch(d.xfrc_applied)
        qpos[:, :2] = torch.as_tensor(seat_pos - np.array([0.0, 0.2]), dtype=torch.float32)  # slides from (0, 0.2)
        qvel.zero_()
        mjw.set_const(m, d)
        mjw.forward(m, d)
        body = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_BODY, "P_FOOT")
        seat = torch.as_tensor(seat_dir * SEAT_FORCE_N, dtype=torch.float32)
        test = torch.as_tensor(direction, dtype=torch.float32)
        held = torch.full((n,), max_force_n)
        failed = torch.zeros(n, dtype=torch.bool)
        settle_steps, ramp_steps = int(settle_s / TIMESTEP_S), int(ramp_s / TIMESTEP_S)
        seated = None
        for i in range(settle_steps + ramp_steps):
            f = max(0, i - settle_steps) / ramp_steps * max_force_n
            force = seat + f * test
            xfrc[:, body, 0], xfrc[:, body, 2] = force[:, 0], force[:, 1]
            mjw.step(m, d)
            if i == settle_steps - 1:
                seated = qpos.clone()
            elif seated is not None:
                moved = ((qpos[:, :2] - seated[:, :2]).norm(dim=-1) > FAIL_DISPLACEMENT_M) | (
                    (qpos[:, 2] - seated[:, 2]).abs() > FAIL_ROTATION_RAD
                )
                new = moved & ~failed
                held[new] = f
                failed |= moved
    return ScreenResult(
        foot, radius, np.degrees(theta), np.array([c[2] for c in cases]), held.numpy(), np.array([c[3] for c in cases])
    )


def summary(res: ScreenResult, radius_m: float, test: str) -> float:
    """Held force at one rung radius: the worst pull direction of the fan, averaged over ladder angles."""
    vals = []
    for t in sorted(set(res.theta_deg.round(3))):
        sel = np.isclose(res.radius_m, radius_m) & (res.test == test) & np.isclose(res.theta_deg, t)
        if sel.any():
            vals.append(res.held_n[sel].min())
    return float(np.mean(vals))


def grips(res: ScreenResult, radius_m: float, required_n: float) -> bool:
    """Whether the foot meets the grip requirement on this rung: tension held over the whole fan."""
    return summary(res, radius_m, "tension") >= required_n


def table(results: list[ScreenResult], required_n: float | None = None) -> str:
    """``required_n``: mark each tension figure + (grips) or - (does not)."""
    radii = sorted(set(results[0].radius_m.round(4)))
    offsets = ", ".join(f"{o:+.0f}" for o in sorted(set(results[0].offset_deg)))
    lines = [
        "held force (N): worst of pull directions tilted by "
        + offsets
        + " deg, mean over ladder angles "
        + ", ".join(f"{t:.0f}" for t in sorted(set(results[0].theta_deg.round())))
        + " deg; tension / shear",
        f"{'foot':<12}" + "".join(f"  r={100 * r:.1f}cm T/S    " for r in radii),
    ]
    for res in results:
        row = f"{res.foot:<12}"
        for r in radii:
            mark = "" if required_n is None else ("+" if grips(res, r, required_n) else "-")
            row += f"  {summary(res, r, 'tension'):6.0f}{mark:1} / {summary(res, r, 'shear'):6.0f}  "
        lines.append(row)
    if required_n is not None:
        lines.append(f"+ / -: grips / does not (tension >= {required_n:.0f} N = half the hook robot's weight)")
    return "\n".join(lines)


def plot(results: list[ScreenResult], out: str, required_n: float | None = None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, kind in zip(axes, ("tension", "shear")):
        for res in results:
            radii = sorted(set(res.radius_m.round(4)))
            vals = [summary(res, r, kind) for r in radii]
            ax.plot(np.array(radii) * 100, vals, "o-", label=res.foot, lw=2.5 if res.foot in ("hook", "ball") else 1)
        ax.set_xlabel("rung radius (cm)")
        ax.set_ylabel("force held before 2 cm of travel (N)")
        ax.set_title(f"{kind} (worst pull direction, mean over ladder angles)")
        ax.axvline(2.75, color="0.5", ls=":", lw=1)
    if required_n is not None:
        axes[0].axhline(required_n, color="k", ls="--", lw=1, label="grip requirement")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv=None) -> list[ScreenResult]:
    entry_point_warp_settings()
    p = argparse.ArgumentParser(description="Screen foot designs on rungs (pull-out and shear holding force)")
    p.add_argument("--feet", nargs="*", default=["ball", *HOOK_VARIANTS])
    p.add_argument("--out", default="hook_screen.png")
    p.add_argument("--max_force", type=float, default=DEFAULT_MAX_FORCE_N)
    p.add_argument("--device", default="cpu")
    p.add_argument(
        "--pull_offsets",
        type=float,
        nargs="*",
        default=list(DEFAULT_PULL_OFFSETS_DEG),
        help="tilts (deg) of the test directions: a fan for passive stability over angles",
    )
    a = p.parse_args(argv)
    results = []
    for i, foot in enumerate(a.feet):
        print(
            f"screening {foot} ({i + 1}/{len(a.feet)}){'; the first compiles warp kernels' if i == 0 else ''}",
            flush=True,
        )
        results.append(screen(foot, max_force_n=a.max_force, device=a.device, pull_offsets_deg=tuple(a.pull_offsets)))
    required = required_tension_n()
    print(table(results, required))
    plot(results, a.out, required)
    print(f"wrote {a.out}")
    return results


if __name__ == "__main__":
    main()
