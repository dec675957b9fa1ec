"""Simulation benchmark: physics and policy-rate steps/s of ANYmal D under PD at 400 Hz.

    python -m legged_ladder.sim.bench --num_envs 4096 --device cuda
    python -m legged_ladder.sim.bench --num_envs 4 --device cpu --steps 50

The robot stands on flat ground and receives random joint targets around the standing pose each policy
step (uniform +-``--target_noise`` rad), as a policy's actions would. Figures are taken after a warm-up
that compiles the kernels and records the graphs. One policy step = ``decimation`` physics steps.
"""

from __future__ import annotations

import argparse
import json
import time

import torch

from legged_ladder.robots import build_model, default_joint_pos
from legged_ladder.robots.anymal_d import standing_base_height_m
from legged_ladder.sim.simulator import SimConfig, Simulator


def standing_qpos(mjm) -> torch.Tensor:
    """The default pose 1 cm above flat ground."""
    qpos = torch.zeros(mjm.nq)
    qpos[2], qpos[3] = standing_base_height_m(mjm) + 0.01, 1.0
    qpos[7:] = torch.as_tensor(default_joint_pos())
    return qpos


def run(num_envs: int, device: str | None, steps: int, warmup: int, foot: str, target_noise: float,
        use_graph: bool = True) -> dict:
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
        "device": str(sim.device), "gpu": torch.cuda.get_device_name(sim.device) if sim.device.type == "cuda" else None,
        "num_envs": num_envs, "foot": foot, "decimation": sim.decimation, "graph": use_graph,
        "policy_steps_per_s": round(policy_sps), "physics_steps_per_s": round(policy_sps * sim.decimation),
        "realtime_factor": round(policy_sps * sim.dt), "bad_world_steps": int(sim.total_bad),
        "solver_warnings": int(sim.total_solver_warnings), "mean_base_height_m": float(sim.qpos[:, 2].mean()),
        "last_step_bad": int(health.bad.sum()),
    }


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--num_envs", type=int, default=64)
    p.add_argument("--device", default=None, help="cpu, cuda, cuda:N (default: CUDA when present)")
    p.add_argument("--steps", type=int, default=200, help="timed policy steps")
    p.add_argument("--warmup", type=int, default=20, help="untimed policy steps first")
    p.add_argument("--foot", default="ball")
    p.add_argument("--target_noise", type=float, default=0.1, help="rad, uniform around the standing pose")
    p.add_argument("--no_graph", action="store_true", help="launch kernels one by one (for comparison)")
    a = p.parse_args(argv)
    result = run(a.num_envs, a.device, a.steps, a.warmup, a.foot, a.target_noise, not a.no_graph)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
