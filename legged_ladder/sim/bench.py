"""Simulation benchmark: physics and policy-rate steps/s of ANYmal D under PD at 400 Hz.

    python -m legged_ladder.sim.bench --num_envs 4096 --device cuda
    python -m legged_ladder.sim.bench --num_envs 4 --device cpu --steps 50
    python -m legged_ladder.sim.bench --hooks_on_rungs --num_envs 4 --device cpu --steps 10

The robot stands on flat ground and receives random joint targets around the standing pose each policy
step (uniform +-``--target_noise`` rad), as a policy's actions would. ``--hooks_on_rungs`` instead hangs
the hook robot with all four hooks seated on two round 2.5 cm rungs (the densest climbing contact) and
reports the contact demand per world (broadphase pairs, contacts, constraint rows) against the env's pool.
Figures are taken after a warm-up
that compiles the kernels and records the graphs. One policy step = ``decimation`` physics steps.
"""

from __future__ import annotations

import argparse
import json
import time

import torch

from legged_ladder.robots import build_model, default_joint_pos
from legged_ladder.robots.anymal_d import SPAWN_CLEARANCE_M, standing_base_height_m
from legged_ladder.sim.simulator import SimConfig, Simulator
from legged_ladder.utils.warp_init import entry_point_warp_settings


def standing_qpos(mjm) -> torch.Tensor:
    """The default pose SPAWN_CLEARANCE_M above flat ground."""
    qpos = torch.zeros(mjm.nq)
    qpos[2], qpos[3] = standing_base_height_m(mjm) + SPAWN_CLEARANCE_M, 1.0
    qpos[7:] = torch.as_tensor(default_joint_pos())
    return qpos


def run(
    num_envs: int, device: str | None, steps: int, warmup: int, foot: str, target_noise: float, use_graph: bool = True
) -> dict:
    sim = Simulator(build_model(foot), SimConfig(num_envs=num_envs, device=device, use_graph=use_graph))
    qpos0 = standing_qpos(sim.mjm).to(sim.device)
    q_default = qpos0[7:]
    sim.reset(torch.arange(num_envs, device=sim.device), qpos0)
    gen = torch.Generator(device=sim.device).manual_seed(0)

    def policy_step():
        noise = torch.rand((num_envs, sim.nu), device=sim.device, generator=gen) * 2 - 1
        sim.q_target[:] = q_default + target_noise * noise
        return sim.step()

    for _ in range(warmup):
        policy_step()
    if sim.device.type == "cuda":
        torch.cuda.synchronize(sim.device)
    t0 = time.perf_counter()
    for _ in range(steps):
        health = policy_step()
    if sim.device.type == "cuda":
        torch.cuda.synchronize(sim.device)
    elapsed = time.perf_counter() - t0
    policy_sps = steps * num_envs / elapsed
    return {
        "device": str(sim.device),
        "gpu": torch.cuda.get_device_name(sim.device) if sim.device.type == "cuda" else None,
        "num_envs": num_envs,
        "foot": foot,
        "decimation": sim.decimation,
        "graph": use_graph,
        "policy_steps_per_s": round(policy_sps),
        "physics_steps_per_s": round(policy_sps * sim.decimation),
        "realtime_factor": round(policy_sps * sim.dt),
        "bad_world_steps": int(sim.total_bad),
        "solver_warnings": int(sim.total_solver_warnings),
        "mean_base_height_m": float(sim.qpos[:, 2].mean()),
        "last_step_bad": int(health.bad.sum()),
    }


def hooks_on_rungs_model(press_m: float = 0.0005, foot: str = "hook"):
    """(model, qpos): the robot in its default pose, base 1 m up, with each pair of feet (front, hind)
    seated on one round 2.5 cm rung across the ladder's width, pressed ``press_m`` into the pocket's roof."""
    import mujoco
    import numpy as np

    from legged_ladder.robots import anymal_d, hook

    spec = anymal_d.build_spec(foot, ground=True)
    m = spec.compile()
    d = mujoco.MjData(m)
    d.qpos[:] = standing_qpos(m).numpy()
    d.qpos[2] = 1.0
    mujoco.mj_kinematics(m, d)
    p = hook.HOOK_VARIANTS[foot]
    for pair in (("LF", "RF"), ("LH", "RH")):
        seats = []
        for leg in pair:
            body = m.body(f"{leg}_FOOT").id
            rot = d.xmat[body].reshape(3, 3)
            pocket = d.xpos[body] + rot @ p.pocket_centre_m
            seats.append(pocket + rot[:, 2] * (p.opening_radius_m - 0.025 + press_m))
        spec.worldbody.add_geom(
            name=f"rung_{pair[0]}",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[0.025, 0.5, 0],
            pos=np.mean(seats, 0),
            quat=[np.sqrt(0.5), np.sqrt(0.5), 0, 0],
            contype=anymal_d.TERRAIN_CONTYPE,
            conaffinity=anymal_d.TERRAIN_CONAFFINITY,
        )
    return spec.compile(), torch.as_tensor(d.qpos.copy(), dtype=torch.float32)


def contact_demand(num_envs: int, device: str | None, steps: int, nconmax: int, njmax: int) -> dict:
    """Per-world broadphase pairs, contacts and constraint rows (max over ``steps`` policy steps) of the
    hooks-on-rungs stance held by the PD, against the pool of ``nconmax``/``njmax`` per world."""
    import warp as wp

    model, qpos = hooks_on_rungs_model()
    sim = Simulator(model, SimConfig(num_envs=num_envs, device=device, nconmax=nconmax, njmax=njmax))
    sim.reset(torch.arange(num_envs, device=sim.device), qpos.to(sim.device))
    sim.q_target[:] = qpos[7:].to(sim.device)
    peak = {"pairs": 0, "contacts": 0, "rows": 0}
    lost = 0
    for _ in range(steps):
        health = sim.step()
        lost += int(health.lost_state.sum())
        peak["pairs"] = max(peak["pairs"], int(sim.data.ncollision.numpy()[0]) / num_envs)
        peak["contacts"] = max(peak["contacts"], int(sim.nacon[0]) / num_envs)
        peak["rows"] = max(peak["rows"], int(wp.to_torch(sim.data.nefc).max()))
    return {
        "device": str(sim.device),
        "num_envs": num_envs,
        "nconmax": nconmax,
        "njmax": njmax,
        "max_pairs_per_world": peak["pairs"],
        "max_contacts_per_world": peak["contacts"],
        "max_constraint_rows": peak["rows"],
        "lost_state_world_steps": lost,
        "base_height_m": float(sim.qpos[:, 2].mean()),
    }


def main(argv=None) -> None:
    entry_point_warp_settings()
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--num_envs", type=int, default=64)
    p.add_argument("--device", default=None, help="cpu, cuda, cuda:N (default: CUDA when present)")
    p.add_argument("--steps", type=int, default=200, help="timed policy steps")
    p.add_argument("--warmup", type=int, default=20, help="untimed policy steps first")
    p.add_argument("--foot", default="ball")
    p.add_argument("--target_noise", type=float, default=0.1, help="rad, uniform around the standing pose")
    p.add_argument("--no_graph", action="store_true", help="launch kernels one by one (for comparison)")
    p.add_argument(
        "--hooks_on_rungs",
        action="store_true",
        help="contact demand per world with four hooks seated on rungs, against the env's pool",
    )
    a = p.parse_args(argv)
    if a.hooks_on_rungs:
        from legged_ladder.envs.base_config import SimSection

        print(json.dumps(contact_demand(a.num_envs, a.device, a.steps, SimSection.nconmax, SimSection.njmax)))
        return
    result = run(a.num_envs, a.device, a.steps, a.warmup, a.foot, a.target_noise, not a.no_graph)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
