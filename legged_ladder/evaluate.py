"""Evaluate a ladder policy with the paper's simulation protocol (see legged_ladder/evaluation.py).

    python legged_ladder/evaluate.py --task=ladder_teacher --policy resources/policies/ladder_teacher/latest.pt
    python legged_ladder/evaluate.py --task=ladder_teacher --load_run <run> --checkpoint 500 --noise_free
    python legged_ladder/evaluate.py --task=ladder_teacher --policy P.pt --thetas 70 90 --radii 2.5 \\
        --ladders 10 --num_envs 64 --device cpu --out eval_small

Writes ``agents.csv`` (one row per agent), ``summary.json`` (per cell: success rate, failures, climbing
speed; their means) and ``success.png`` (the grid) to --out (default: ``eval_<mode>`` next to the
checkpoint), prints a progress bar and a one-line summary.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

if __package__ in (None, ""):  # run as a file path: make the repository importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import torch

from legged_ladder import evaluation
from legged_ladder.utils import cli
from legged_ladder.utils.registry import make_env, make_runner


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description="Success grid of a ladder policy (the paper's simulation protocol)")
    cli.add_common_args(p)
    d = evaluation.Protocol()
    p.add_argument("--policy", metavar="FILE", help="checkpoint file (full or slim); default: --load_run/--checkpoint")
    p.add_argument("--thetas", type=float, nargs="+", default=list(d.thetas_deg), help="ladder inclinations (deg)")
    p.add_argument("--radii", type=float, nargs="+", default=list(d.radii_cm), help="rung radii (cm)")
    p.add_argument("--ladders", type=int, default=d.ladders_per_cell, help="different ladders per cell")
    p.add_argument("--lengths", type=float, nargs=2, default=list(d.lengths_m), metavar=("LO", "HI"))
    p.add_argument("--widths", type=float, nargs=2, default=list(d.widths_m), metavar=("LO", "HI"))
    p.add_argument("--spacings", type=float, nargs=2, default=list(d.spacings_m), metavar=("LO", "HI"))
    p.add_argument("--time_limit", type=float, default=d.time_limit_s, help="seconds to reach the goal")
    p.add_argument("--noise_free", action="store_true", help="no observation noise and no pushes")
    p.add_argument("--out", help="output folder (default: eval_<protocol|noise_free> next to the checkpoint)")
    a = p.parse_args(argv)
    if a.num_envs is None:
        a.num_envs = d.num_envs
    return a


def protocol_from_args(a: argparse.Namespace) -> evaluation.Protocol:
    return evaluation.Protocol(
        thetas_deg=tuple(a.thetas), radii_cm=tuple(a.radii), ladders_per_cell=a.ladders, num_envs=a.num_envs,
        lengths_m=tuple(a.lengths), widths_m=tuple(a.widths), spacings_m=tuple(a.spacings),
        time_limit_s=a.time_limit, noise_free=a.noise_free, seed=0 if a.seed is None else a.seed)


def load_policy(env, train_cfg, path: Path):
    """The inference policy of checkpoint ``path`` (the runner names a file made for other observations)."""
    runner = make_runner(env, train_cfg, log_dir=None)
    runner.write_slim = False
    runner.load(str(path), map_location=str(env.device), weights_only=True)
    return runner.get_inference_policy(device=str(env.device))


def write_results(results: dict, summary: dict, p: evaluation.Protocol, out: Path, meta: dict) -> None:
    out.mkdir(parents=True, exist_ok=True)
    cols = list(results)
    with (out / "agents.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols[:-3] + ["outcome", "time_to_goal_s", "climb_speed_m_s"])
        for i in range(len(results["cell"])):
            row = [f"{float(results[c][i]):.6g}" for c in cols[:-3]]
            row += [evaluation.OUTCOMES[int(results["outcome"][i])]]
            row += ["" if results[c][i].isnan() else f"{float(results[c][i]):.4g}" for c in cols[-2:]]
            w.writerow(row)
    (out / "summary.json").write_text(json.dumps({**meta, **summary}, indent=2))
    mode = "noise-free" if p.noise_free else "protocol"
    evaluation.heatmap(summary, p, out / "success.png",
                       f"{meta['task']}: success (%), {mode}, mean {100 * summary['mean_success_rate']:.1f}%")


def main(argv=None) -> dict:
    args = parse_args(argv)
    cfgs = cli.task_cfgs(args)
    if cfgs is None:
        return {}
    env_cfg, train_cfg = cfgs
    if not hasattr(env_cfg, "ladder_starts"):
        raise SystemExit(f"--task {args.task}: evaluation needs a ladder task (one with LadderEnv), e.g. ladder_teacher")
    protocol = protocol_from_args(args)
    experiment = args.experiment_name or train_cfg.experiment_name
    path = Path(args.policy) if args.policy else cli.find_checkpoint(experiment, args.load_run, args.checkpoint)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint {str(path)!r} does not exist")
    evaluation.prepare_env_cfg(env_cfg, protocol)
    cli.announce_build(args.task, env_cfg.env.num_envs, args.device)
    env = make_env(args.task, env_cfg, device=args.device)
    policy = load_policy(env, train_cfg, path)
    mode = "noise_free" if protocol.noise_free else "protocol"
    out = Path(args.out) if args.out else path.parent / f"eval_{mode}"
    print(f"evaluating {path} on {protocol.num_cells} cells x {protocol.agents_per_cell} agents "
          f"({protocol.ladders_per_cell} ladders per cell, {mode}) on {env.device}")
    start = time.time()
    results = evaluation.run_protocol(env, policy, protocol)
    wall = time.time() - start
    summary = evaluation.summarize(results, protocol)
    meta = {"task": args.task, "checkpoint": str(path), "mode": mode, "wall_time_s": round(wall, 1),
            "device": str(env.device), "command": " ".join(sys.argv)}
    write_results(results, summary, protocol, out, meta)
    best = max(summary["cells"], key=lambda c: c["success_rate"])
    print(f"success {100 * summary['mean_success_rate']:.1f}% ({mode}) over {protocol.num_cells} cells; best "
          f"{best['theta_deg']:g} deg / {best['radius_cm']:g} cm: {100 * best['success_rate']:.0f}%; "
          f"{wall:.0f} s; results in {out}")
    return summary


if __name__ == "__main__":
    main()
