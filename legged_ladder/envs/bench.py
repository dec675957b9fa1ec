"""Env benchmark: end-to-end env steps/s of a task (physics, terrain, observations, rewards, resets)
next to the raw simulation figure of the same robot, measured in the same process.

    python -m legged_ladder.envs.bench --task anymal_d_rough --num_envs 4096
    python -m legged_ladder.envs.bench --task ladder_teacher --num_envs 4096 control.actuator=net
    python -m legged_ladder.envs.bench --task anymal_d_rough --num_envs 4 --device cpu --steps 20 --no_raw
    python -m legged_ladder.envs.bench --task ladder_teacher --num_envs 4096 --profile   # time per phase
    python -m legged_ladder.envs.bench --task ladder_teacher --num_envs 4096 --no_raw --profile \
        --policy resources/policies/ladder_teacher/latest.pt sim.broadphase=sap_tile   # a trained policy's
    python -m legged_ladder.envs.bench --task ladder_teacher --num_envs 16 --contacts --policy <checkpoint>
    python -m legged_ladder.envs.bench --task ladder_teacher --num_envs 16 --contacts --policy <checkpoint> \
        --checkpoint_levels terrain.ladder_fraction=1.0                   # on the terrain it trained on
    python -m legged_ladder.envs.bench --task ladder_teacher --num_envs 8192 --no_raw --physics_trace \
        --policy resources/policies/ladder_teacher/latest.pt        # ms per mujoco_warp function (CUDA)
    python -m legged_ladder.envs.bench --task ladder_teacher --num_envs 4096 --train 5 \
        --policy resources/policies/ladder_teacher/latest.pt        # rsl-rl's loop: collection, learning
    python -m legged_ladder.envs.bench --task ladder_teacher --num_envs 4096 --train 3 --trace /tmp/trace \
        --policy resources/policies/ladder_teacher/latest.pt        # + one iteration under torch's profiler

Actions are random (uniform +-0.3) as an untrained policy's would be, or a checkpoint's (``--policy``);
figures come after a warm-up that compiles kernels and records graphs. ``--profile`` adds the milliseconds
per env step spent in each phase (physics, state update, rewards, resets, observations and, inside them, the
height scan), measured with a device synchronization around every phase: the syncs cost a little, so the
profiled run's own steps/s is printed apart from the unprofiled figure.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch

from legged_ladder.sim import bench as sim_bench
from legged_ladder.utils.cli import split_overrides as cli_split
from legged_ladder.utils.config import apply_overrides
from legged_ladder.utils.registry import get_cfgs, make_env
from legged_ladder.utils.warp_init import entry_point_warp_settings


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


# env methods timed by --profile: (label, owner attribute or "" for the env itself, method name)
PROFILED_PHASES = (
    ("physics", "sim", "step"),
    ("state_update", "", "_update_state"),
    ("rewards", "", "_compute_rewards"),
    ("resets", "", "reset_idx"),
    ("observations", "", "_compute_observations"),
    ("height_scan", "height_scanner", "scan"),  # part of observations
)


def random_actions(env):
    """Uniform +-0.3 actions, as an untrained policy's would be, from a seeded generator."""
    gen = torch.Generator(device=env.device).manual_seed(0)
    return lambda: (torch.rand(env.num_envs, env.num_actions, device=env.device, generator=gen) * 2 - 1) * 0.3


def build(task: str, num_envs: int, device: str | None, overrides: list[str]):
    """The task's env with ``overrides`` (train ones as train.key=value) applied; (env, env_cfg, train_cfg)."""
    env_cfg, train_cfg = get_cfgs(task)
    env_over, train_over = cli_split(overrides)
    apply_overrides(env_cfg, env_over)
    apply_overrides(train_cfg, train_over)
    return make_env(task, env_cfg, num_envs=num_envs, device=device), env_cfg, train_cfg


def load_policy(runner, policy: str, levels: bool) -> None:
    """The checkpoint's networks; with ``levels`` its curriculum too: every world redrawn at the levels it
    trained on (steeper, longer ladders, robots on the rungs), the physics load of its training, where a new
    env's worlds stand at levels 0..terrain.initial_max_level."""
    runner.load(policy, map_location=str(runner.env.device), weights_only=not levels)


def policy_actions(env, train_cfg, policy: str, levels: bool = False):
    """A checkpoint's policy acting on the env's latest observations (a trained policy's contacts and resets
    differ from random actions'); ``levels``: see ``load_policy``."""
    from legged_ladder.utils.registry import make_runner

    runner = make_runner(env, train_cfg, log_dir=None)
    load_policy(runner, policy, levels)
    act = runner.get_inference_policy(device=env.device)

    def actions():
        with torch.inference_mode():
            return act(env.get_observations())

    return actions


def timed_steps(env, act, steps: int, warmup: int) -> float:
    """Env steps/s over ``steps`` steps after ``warmup`` untimed ones."""
    for _ in range(warmup):
        env.step(act())
    _sync(env.device)
    t0 = time.perf_counter()
    for _ in range(steps):
        env.step(act())
    _sync(env.device)
    return steps * env.num_envs / (time.perf_counter() - t0)


def _profile(env, steps: int, act) -> dict:
    """Wraps each phase's method with synchronized timers, runs ``steps`` env steps, restores the methods.
    Returns ms per env step for every phase the env has. Only calls through the instance are timed (a
    subclass's ``super().reset_idx`` runs inside its caller's timer), so no phase is counted twice."""
    totals, originals = {}, []

    def timed(label, fn):
        def wrapper(*args, **kwargs):
            _sync(env.device)
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                _sync(env.device)
                totals[label] += time.perf_counter() - t0

        return wrapper

    phases = []  # checked before any is wrapped
    for label, owner_attr, name in PROFILED_PHASES:
        owner = getattr(env, owner_attr, None) if owner_attr else env
        if owner is None:
            continue  # an env without that part (no height scanner on rough-only tasks)
        if not callable(getattr(owner, name, None)):
            raise RuntimeError(
                f"profiled phase {label!r}: {type(owner).__name__} has no method {name!r} (renamed? "
                "update PROFILED_PHASES in envs/bench.py)"
            )
        phases.append((label, owner, name))
    for label, owner, name in phases:
        originals.append((owner, name, owner.__dict__.get(name)))
        setattr(owner, name, timed(label, getattr(owner, name)))
        totals[label] = 0.0  # a phase that never ran (no reset in the window) reads 0
    try:
        _sync(env.device)
        t0 = time.perf_counter()
        for _ in range(steps):
            env.step(act())
        _sync(env.device)
        total = time.perf_counter() - t0
    finally:
        for owner, name, own in originals:  # drop the instance wrapper (or put back an instance attribute)
            if own is None:
                delattr(owner, name)
            else:
                setattr(owner, name, own)
    out = {label: round(t / steps * 1e3, 3) for label, t in totals.items()}
    out["step_total"] = round(total / steps * 1e3, 3)
    out["other"] = round(
        out["step_total"] - sum(v for k, v in out.items() if k not in ("step_total", "height_scan")), 3
    )
    out["profiled_env_steps_per_s"] = round(steps * env.num_envs / total)
    return out


def flatten_physics_trace(trace: dict, calls: int = 1) -> dict[str, float]:
    """mujoco_warp's event trace ({function: (elapsed ms of each call, sub-trace)}) as {"a.b.c": ms}: the sum of
    each function's calls, over ``calls`` steps. Its calls' second half alone are counted: the first half are the
    eager run that precedes the graph capture (``Simulator._run``), the second the replayed graph's."""
    out: dict[str, float] = {}

    def walk(prefix: str, node: dict) -> None:
        for name, (times, sub) in node.items():
            key = prefix + name
            out[key] = out.get(key, 0.0) + sum(times[len(times) // 2 :]) / calls
            walk(key + ".", sub)

    walk("", trace)
    return out


def physics_trace(env, act, steps: int) -> dict[str, float]:
    """Milliseconds per env step of each mujoco_warp function in the physics substep loop (collision, its
        broadphase and narrowphase kinds, constraint, solver, ...), from CUDA events that mujoco_warp's own
        EventTracer records into a freshly captured step graph, over ``steps`` env steps under ``act`` (on a warm env:
    its kernels loaded)."""
    if env.device.type != "cuda":
        raise ValueError(f"--physics_trace times kernels with CUDA events: it needs a CUDA device, got {env.device}")
    try:
        from mujoco_warp._src.warp_util import EventTracer
    except ImportError as e:  # a private module of mujoco_warp: its testspeed's tracer
        raise RuntimeError(f"--physics_trace needs mujoco_warp's EventTracer (mujoco_warp._src.warp_util): {e}") from e
    _sync(env.device)
    total: dict[str, float] = {}
    with EventTracer() as tracer:
        env.sim._step_graph = None  # re-recorded with the tracer's events inside (the reset graph stays as it is)
        env.step(act())  # the eager run and the capture
        for _ in range(steps):
            env.step(act())
            _sync(env.device)
            trace = tracer.trace()
            if "step" not in trace:
                raise RuntimeError(
                    f"mujoco_warp's event trace has no 'step' (the substep loop's mjw.step): {list(trace)}"
                )
            # the step graph's alone: eager calls outside it (the height scan's rays) add events at every step
            for key, ms in flatten_physics_trace({"step": trace["step"]}, steps).items():
                total[key] = total.get(key, 0.0) + ms
    env.sim._step_graph = None  # the next step records a graph without events
    return {key: round(ms, 3) for key, ms in sorted(total.items(), key=lambda kv: -kv[1])}


def run(
    task: str,
    num_envs: int,
    device: str | None,
    steps: int,
    warmup: int,
    overrides: list[str],
    raw: bool = True,
    profile: bool = False,
    policy: str | None = None,
    trace_physics: bool = False,
    levels: bool = False,
) -> dict:
    env, env_cfg, train_cfg = build(task, num_envs, device, overrides)
    act = policy_actions(env, train_cfg, policy, levels) if policy else random_actions(env)
    sps = timed_steps(env, act, steps, warmup)
    out = {
        "task": task,
        "device": str(env.device),
        "num_envs": env.num_envs,
        "foot": env_cfg.asset.foot,
        "actuator": env_cfg.control.actuator,
        "policy": policy,
        "checkpoint_levels": levels,
        "overrides": overrides,
        "env_steps_per_s": round(sps),
        "bad_world_resets": int(env.bad_world_resets),
    }
    if env.device.type == "cuda":
        out["gpu"] = torch.cuda.get_device_name(env.device)
    if profile:
        out["ms_per_step"] = _profile(env, steps, act)
    if trace_physics:
        out["physics_ms_per_step"] = physics_trace(env, act, min(steps, 50))  # after the timed (warm) steps
    if raw:
        ref = sim_bench.run(num_envs, str(env.device), steps, warmup, env_cfg.asset.foot, 0.1)
        out["raw_policy_steps_per_s"] = ref["policy_steps_per_s"]
        out["env_over_raw"] = round(sps / ref["policy_steps_per_s"], 3)
    return out


def train_run(
    task: str,
    num_envs: int,
    device: str | None,
    iterations: int,
    overrides: list[str],
    policy: str | None = None,
    trace_dir: str | None = None,
    levels: bool = False,
) -> dict:
    """rsl-rl's training loop on the task for 1 + ``iterations`` iterations (the first warms up): collection
    steps/s, learning seconds per iteration and end-to-end steps/s, next to the same env stepped alone with
    random actions (collection over env: what the runner's loop adds). ``policy``: start from these weights
    (a trained policy's contacts and resets differ from an untrained one's). ``trace_dir``: one more
    iteration under torch's profiler (see ``trace_iteration``)."""
    from legged_ladder.utils import cli
    from legged_ladder.utils.registry import is_student, make_runner

    env, _, train_cfg = build(task, num_envs, device, overrides)
    runner = make_runner(env, train_cfg, log_dir=None)
    if policy:
        load_policy(runner, policy, levels)
    if is_student(train_cfg):
        runner.load_teacher(str(cli.teacher_path(train_cfg.teacher_checkpoint, task)), map_location=str(env.device))
    times = []
    log = runner.logger.log

    def record(**kwargs):
        times.append((kwargs["collect_time"], kwargs["learn_time"]))
        return log(**kwargs)

    runner.logger.log = record
    runner.learn(num_learning_iterations=1 + iterations)
    collect = sum(t[0] for t in times[1:]) / iterations
    learn = sum(t[1] for t in times[1:]) / iterations
    steps = train_cfg.num_steps_per_env * env.num_envs
    with torch.inference_mode():
        env_sps = timed_steps(env, random_actions(env), train_cfg.num_steps_per_env, warmup=1)
    out = {
        "task": task,
        "device": str(env.device),
        "num_envs": env.num_envs,
        "iterations": iterations,
        "policy": policy,
        "checkpoint_levels": levels,
        "overrides": overrides,
        "steps_per_iteration": steps,
        "collection_steps_per_s": round(steps / collect),
        "learn_s_per_iteration": round(learn, 3),
        "end_to_end_steps_per_s": round(steps / (collect + learn)),
        "env_steps_per_s": round(env_sps),
        "collection_over_env": round(steps / collect / env_sps, 3),
    }
    if env.device.type == "cuda":
        out["gpu"] = torch.cuda.get_device_name(env.device)
    if trace_dir:
        out["trace"] = trace_iteration(runner, Path(trace_dir))
    return out


# calls that make the host wait for the device (each one drains the launch queue): the CUDA runtime's, and
# the innermost ATen ops under every device read (.item(), bool(tensor), nonzero, masked indexing), which the
# profiler lists on the CPU device too (utils/host_syncs.py names them by call site, for tests)
HOST_WAITS = (
    "cudaStreamSynchronize",
    "cudaDeviceSynchronize",
    "cudaEventSynchronize",
    "cudaMemcpy",
    "aten::_local_scalar_dense",
    "aten::nonzero",
)


def trace_iteration(runner, out_dir: Path) -> dict:
    """One training iteration under torch's profiler: writes ``ops.txt`` (ops by self device time and by self
    host time) and ``trace.json.gz`` (a chrome://tracing / Perfetto timeline) to ``out_dir`` and returns the
    count of host waits per env step (synchronizing CUDA calls): where the host waits, the GPU idles while
    the next step's launches queue up, so these are what keep collection slower than the device allows."""
    from torch.profiler import ProfilerActivity, profile

    out_dir.mkdir(parents=True, exist_ok=True)
    acts = [ProfilerActivity.CPU] + ([ProfilerActivity.CUDA] if torch.cuda.is_available() else [])
    with profile(activities=acts, record_shapes=False) as prof:
        runner.learn(num_learning_iterations=1)
    table = prof.key_averages()
    by_device = "self_cuda_time_total" if torch.cuda.is_available() else "self_cpu_time_total"
    (out_dir / "ops.txt").write_text(
        table.table(sort_by=by_device, row_limit=40) + "\n\n" + table.table(sort_by="self_cpu_time_total", row_limit=40)
    )
    prof.export_chrome_trace(str(out_dir / "trace.json.gz"))  # torch gzips a path ending in .gz
    steps = runner.cfg["num_steps_per_env"]
    waits = {e.key: e.count for e in table if e.key.startswith(HOST_WAITS)}
    return {"host_waits_per_env_step": {k: round(v / steps, 2) for k, v in waits.items()}, "dir": str(out_dir)}


def geom_kind(name: str) -> str:
    """The census's label of a collision geom, from its name: robot part or terrain piece."""
    for part in ("foot", "shank", "thigh", "rung", "rail", "platform", "riser", "slope", "box", "ground"):
        if part in name.lower():
            return part
    return name  # the base


def contact_census(
    task: str,
    num_envs: int,
    device: str | None,
    steps: int,
    overrides: list[str],
    policy: str | None = None,
    levels: bool = False,
) -> dict:
    """Where the physics time goes with terrain: per world and policy step (sampled after the step's last
    substep), the broadphase's candidate pairs, the contacts by (robot part, terrain piece), the constraint
    rows and the solver iterations; the policy's actions (``policy``: a checkpoint) or random ones."""
    from collections import Counter

    env, _, train_cfg = build(task, num_envs, device, overrides)
    act = policy_actions(env, train_cfg, policy, levels) if policy else random_actions(env)
    mjm, d = env.mjm, env.sim.data
    kinds = [geom_kind(mjm.geom(g).name) for g in range(mjm.ngeom)]
    pairs, candidates, contacts, nefc, niter = Counter(), 0, 0, [], []
    with torch.inference_mode():
        for _ in range(steps):
            env.step(act())
            n = int(d.nacon.numpy()[0])
            candidates += int(d.ncollision.numpy()[0])
            contacts += n
            for a, b in d.contact.geom.numpy()[:n]:
                pairs[tuple(sorted((kinds[a], kinds[b])))] += 1
            nefc.append(torch.as_tensor(d.nefc.numpy()).float())
            niter.append(torch.as_tensor(d.solver_niter.numpy()).float())
    world_steps = steps * env.num_envs
    nefc, niter = torch.stack(nefc), torch.stack(niter)
    return {
        "task": task,
        "num_envs": env.num_envs,
        "steps": steps,
        "policy": policy,
        "checkpoint_levels": levels,
        "nxn_pairs_per_world": int(env.sim.model.nxn_geom_pair_filtered.shape[0]),
        "broadphase_candidates_per_world": round(candidates / world_steps, 2),
        "contacts_per_world": round(contacts / world_steps, 2),
        "contacts_per_world_by_pair": {f"{a}-{b}": round(c / world_steps, 3) for (a, b), c in pairs.most_common()},
        "constraint_rows_per_world": {"mean": round(nefc.mean().item(), 1), "max": int(nefc.max())},
        "solver_iterations": {"mean": round(niter.mean().item(), 2), "max": int(niter.max())},
    }


def main(argv=None) -> dict:
    entry_point_warp_settings()
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="anymal_d_rough")
    p.add_argument("--num_envs", type=int, default=64)
    p.add_argument("--device", default=None)
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--warmup", type=int, default=20)
    p.add_argument("--no_raw", action="store_true", help="skip the raw sim benchmark of the same robot")
    p.add_argument("--profile", action="store_true", help="also print ms per env step of each phase")
    p.add_argument(
        "--train",
        type=int,
        metavar="N",
        help="instead: N timed iterations of rsl-rl's training loop (after one warm-up) next to the env alone",
    )
    p.add_argument(
        "--contacts", action="store_true", help="instead: the contact census (candidates, contacts by pair, rows)"
    )
    p.add_argument("--policy", metavar="FILE", help="act with this checkpoint's policy (default: random actions)")
    p.add_argument(
        "--checkpoint_levels",
        action="store_true",
        help="with --policy: its worlds at the checkpoint's curriculum levels, not a new env's levels 0-3",
    )
    p.add_argument("--trace", metavar="DIR", help="with --train: profile one more iteration, write ops.txt, trace")
    p.add_argument(
        "--physics_trace",
        action="store_true",
        help="also ms per env step of each mujoco_warp function in the physics (CUDA events; CUDA only)",
    )
    p.add_argument(
        "overrides",
        nargs="*",
        metavar="section.key=value",
        help="env overrides; train ones as train.key=value (--train)",
    )
    a = p.parse_intermixed_args(argv)
    if a.policy and not Path(a.policy).is_file():
        p.error(f"--policy {a.policy}: no such checkpoint file")
    if a.checkpoint_levels and not a.policy:
        p.error("--checkpoint_levels takes the levels of the --policy checkpoint: give --policy FILE too")
    if a.trace and a.train is None:
        p.error("--trace profiles a training iteration: give --train N too")
    if a.train is not None and a.train < 1:
        p.error(f"--train {a.train}: time at least one iteration")
    if a.train is not None:
        result = train_run(a.task, a.num_envs, a.device, a.train, a.overrides, a.policy, a.trace, a.checkpoint_levels)
    elif a.contacts:
        result = contact_census(a.task, a.num_envs, a.device, a.steps, a.overrides, a.policy, a.checkpoint_levels)
    else:
        result = run(
            a.task,
            a.num_envs,
            a.device,
            a.steps,
            a.warmup,
            a.overrides,
            not a.no_raw,
            a.profile,
            a.policy,
            a.physics_trace,
            a.checkpoint_levels,
        )
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
