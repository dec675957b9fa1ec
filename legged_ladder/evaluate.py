"""Evaluate a ladder policy with the paper's simulation protocol (see legged_ladder/evaluation.py).

    python legged_ladder/evaluate.py --task=ladder_teacher --policy resources/policies/ladder_teacher/latest.pt
    python legged_ladder/evaluate.py --task=ladder_teacher --load_run <run> --checkpoint 500 --noise_free
    python legged_ladder/evaluate.py --task=ladder_teacher --policy P.pt --thetas 70 90 --radii 2.5 \\
        --ladders 10 --num_envs 64 --device cpu --out eval_small
    python legged_ladder/evaluate.py --task=ladder_teacher --compare HOOK.pt ladder_teacher_ball:BALL.pt
    python legged_ladder/evaluate.py --task=ladder_teacher --policy P.pt --video climb.mp4

Writes ``agents.csv`` (one row per agent), ``summary.json`` (per cell: success rate, failures, climbing
speed; their means) and ``success.png`` (the grid) to --out (with --compare: a/ and b/ of those,
``compare.png`` with both grids and their difference, ``compare.json``) (default: ``eval_<mode>`` next to the
checkpoint), prints a progress bar and a one-line summary (with --reward_terms_from S also each agent's reward per
second by term in ``agents.csv``, their medians per cell and outcome in ``summary.json``, printed per outcome).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
import time
from pathlib import Path

# MuJoCo picks its OpenGL backend when it is first imported: headless EGL for --video unless the user chose one
# (as play.py does; without it the video failed on a machine without a display)
os.environ.setdefault("MUJOCO_GL", "egl")

if __package__ in (None, ""):  # run as a file path: make the repository importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from legged_ladder import evaluation
from legged_ladder.envs.ladder_config import RUNG_HOLDS
from legged_ladder.utils import cli
from legged_ladder.utils.registry import make_env, make_runner
from rsl_rl_ext.runners import read_checkpoint


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description="Success grid of a ladder policy (the paper's simulation protocol)")
    d = evaluation.Protocol()
    cli.add_common_args(p, num_envs_default=f"{d.num_envs}, the agents over all cells")
    p.add_argument("--policy", metavar="FILE", help="checkpoint file (full or slim); default: --load_run/--checkpoint")
    p.add_argument(
        "--thetas",
        type=float,
        nargs="+",
        default=list(d.thetas_deg),
        help="ladder inclinations (deg; default: %(default)s)",
    )
    p.add_argument(
        "--radii", type=float, nargs="+", default=list(d.radii_cm), help="rung radii (cm; default: %(default)s)"
    )
    p.add_argument(
        "--ladders", type=int, default=d.ladders_per_cell, help="different ladders per cell (default: %(default)s)"
    )
    p.add_argument("--lengths", type=float, nargs=2, default=list(d.lengths_m), metavar=("LO", "HI"))
    p.add_argument("--widths", type=float, nargs=2, default=list(d.widths_m), metavar=("LO", "HI"))
    p.add_argument("--spacings", type=float, nargs=2, default=list(d.spacings_m), metavar=("LO", "HI"))
    p.add_argument("--time_limit", type=float, default=d.time_limit_s, help="seconds to reach the goal")
    p.add_argument("--noise_free", action="store_true", help="no observation noise and no pushes")
    p.add_argument(
        "--risers",
        type=float,
        nargs="?",
        const=0.0,
        metavar="OPEN",
        help="diagnostics, not the paper's ladders: boards under the treads (a staircase) as on the first "
        "curriculum levels; OPEN in [0, 1) cuts each back from the next rung by that share of the run "
        "(riser_fade=narrow)",
    )
    p.add_argument(
        "--rung_starts",
        choices=RUNG_HOLDS,
        help="diagnostics, not the paper's start: every agent starts mid-climb on its ladder's rungs "
        "(LadderEnv.rung_starts) with this hold (ladder_starts.rung_hold), to measure rung-to-rung climbing",
    )
    p.add_argument(
        "--rung_where",
        type=float,
        metavar="F",
        help="with --rung_starts: the hind feet's rung, 0 (rung 1) to 1 (the highest that leaves the front feet "
        "a rung; ladder_starts.rung_where), to tell a long climb from the last rungs (default: uniform)",
    )
    p.add_argument(
        "--dismount",
        action="store_true",
        help="with --rung_starts: every agent starts with its front feet on the platform and its hind feet on the "
        "rungs below (ladder_starts.dismount_prob=1), to measure the step onto the platform apart",
    )
    p.add_argument(
        "--trap_starts",
        action="store_true",
        help="diagnostics, not the paper's start: every agent whose ladder leaves room starts in the trap at the "
        "foot (LadderEnv.trap_starts: standing, front feet under rung 1; each cell counts them in trap_starts), "
        "to measure whether a policy gets out",
    )
    p.add_argument(
        "--hang",
        type=float,
        default=0.0,
        metavar="SECONDS",
        help="with --rung_starts pocket: every agent first hangs SECONDS under the PD alone (its start's targets "
        "plus evaluation.HANG_OFFSET, knees flipped: the still hang of scripts/hang_bank.py), then the policy "
        "acts for --time_limit s, to measure climbing from a hang on steep ladders",
    )
    p.add_argument(
        "--hold_start",
        action="store_true",
        help="diagnostics, no policy: every agent holds the joint targets of its start state "
        "(evaluation.HoldStartTargets), to see whether the start states stand, e.g. with --rung_starts",
    )
    p.add_argument(
        "--reward_terms_from",
        type=float,
        metavar="SECONDS",
        help="diagnostics: from SECONDS of the policy's time on, each agent's reward per second by term under the "
        "env's reward config (pass the training's overrides, e.g. rewards.scales.stalling=-1.0): agents.csv's "
        "reward_per_s_* columns, summary.json's per-cell medians by outcome, and the medians printed, to see "
        "what a behaviour (a stall at the time-out) earns (evaluation.Protocol.reward_terms_from_s)",
    )
    p.add_argument("--out", help="output folder (default: eval_<protocol|noise_free> next to the checkpoint)")
    p.add_argument(
        "--compare",
        nargs=2,
        metavar="CHECKPOINT",
        help="evaluate two checkpoints on the same ladders "
        "and pushes (e.g. hook vs ball): [TASK:]FILE, the task from the file when it names one",
    )
    p.add_argument(
        "--perturb",
        action="store_true",
        help="instead of the grid: rope pulls on the front-left "
        "foot, then the base, during an 80 deg climb (Fig. 6-7): perturbation.csv, foot_force.png, base.png",
    )
    p.add_argument(
        "--video",
        metavar="PATH.mp4",
        help="also film agent 0's climb, side view (needs [video]; with --compare PATH_a.mp4 and PATH_b.mp4)",
    )
    a = cli.parse_args(p, argv)
    if a.num_envs is None:
        a.num_envs = d.num_envs
    return a


def protocol_from_args(a: argparse.Namespace) -> evaluation.Protocol:
    return evaluation.Protocol(
        thetas_deg=tuple(a.thetas),
        radii_cm=tuple(a.radii),
        ladders_per_cell=a.ladders,
        num_envs=a.num_envs,
        lengths_m=tuple(a.lengths),
        widths_m=tuple(a.widths),
        spacings_m=tuple(a.spacings),
        time_limit_s=a.time_limit,
        noise_free=a.noise_free,
        seed=0 if a.seed is None else a.seed,
        risers=a.risers is not None,
        riser_open=a.risers or 0.0,
        rung_starts=a.rung_starts,
        rung_where=a.rung_where,
        dismount=a.dismount,
        trap_starts=a.trap_starts,
        hang_s=a.hang,
        reward_terms_from_s=a.reward_terms_from,
    )


def load_runner(env, train_cfg, path: Path):
    """A runner holding the weights of checkpoint ``path`` (it names a file made for other observations). A
    student checkpoint's teacher is not restored by this weights-only load."""
    runner = make_runner(env, train_cfg, log_dir=None)
    runner.write_slim = False
    runner.load(str(path), map_location=str(env.device), weights_only=True)
    return runner


def load_policy(env, train_cfg, path: Path):
    """The inference policy of checkpoint ``path``."""
    return load_runner(env, train_cfg, path).get_inference_policy(device=str(env.device))


def _number(v) -> str:
    """A CSV cell: 6 significant digits, empty for NaN (an agent a rate was not measured for)."""
    v = float(v)
    return "" if math.isnan(v) else f"{v:.6g}"


def write_results(results: dict, summary: dict, p: evaluation.Protocol, out: Path, meta: dict) -> None:
    out.mkdir(parents=True, exist_ok=True)
    cols = list(results)
    with (out / "agents.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols[:-3] + ["outcome", "time_to_goal_s", "climb_speed_m_s"])
        for i in range(len(results["cell"])):
            row = [_number(results[c][i]) for c in cols[:-3]]
            row += [evaluation.OUTCOMES[int(results["outcome"][i])]]
            row += ["" if results[c][i].isnan() else f"{float(results[c][i]):.4g}" for c in cols[-2:]]
            w.writerow(row)
    # written whole or not at all (a temporary file renamed): scripts/judge_teacher.sh counts a folder with a
    # summary.json as a finished evaluation
    tmp = out / "summary.json.tmp"
    tmp.write_text(json.dumps({**meta, **summary}, indent=2))
    os.replace(tmp, out / "summary.json")
    mode = p.mode.replace("_", " ")
    evaluation.heatmap(
        summary,
        p,
        out / "success.png",
        f"{meta['task']}: success (%), {mode}, mean {100 * summary['mean_success_rate']:.1f}%",
    )


def checkpoint_task(spec: str, default: str) -> tuple[str, Path]:
    """(task, file) of a [TASK:]FILE argument: the task given, else the one the checkpoint was trained for
    (saved by train.py), else its run's config.json, else ``default``."""
    task, _, name = spec.rpartition(":") if ":" in spec and not Path(spec).is_file() else ("", "", spec)
    path = Path(name)
    infos = read_checkpoint(path, "cpu").get("infos") or {}  # a missing or broken file: an error naming it
    if not task:
        config = path.parent / "config.json"
        task = (
            infos.get("task") or (json.loads(config.read_text()).get("task") if config.is_file() else None) or default
        )
    return task, path


def protocol_env(task: str, path: Path | None, protocol: evaluation.Protocol, args, load=load_policy):
    """(env, policy): the task's env prepared for ``protocol`` and ``load(env, train_cfg, path)``, by default the
    checkpoint's inference policy (path None: the start-holding script of --hold_start)."""
    env_cfg, train_cfg = cli.task_cfgs(argparse.Namespace(**{**vars(args), "task": task, "list_tasks": False}))
    if not hasattr(env_cfg, "ladder_starts"):
        raise SystemExit(f"--task {task}: evaluation needs a ladder task (one with LadderEnv), e.g. ladder_teacher")
    evaluation.prepare_env_cfg(env_cfg, protocol)
    cli.announce_build(task, env_cfg.env.num_envs, args.device)
    env = make_env(task, env_cfg, device=args.device)
    policy = evaluation.HoldStartTargets(env) if path is None else load(env, train_cfg, path)
    if protocol.hang_s:  # the agents hang first, then the policy takes over
        policy = evaluation.HangHandover(env, policy, evaluation.hang_steps(protocol, env.dt))
    return env, policy


def evaluate_one(
    task: str, path: Path | None, protocol: evaluation.Protocol, args, out: Path, video: str | None
) -> dict:
    """Builds the task's env for the protocol, rolls the checkpoint's policy out (filming agent 0 into
    ``video``), writes the results."""
    env, policy = protocol_env(task, path, protocol, args)
    mode = protocol.mode
    print(
        f"evaluating {path or 'held start targets'} ({task}) on {protocol.num_cells} cells x "
        f"{protocol.agents_per_cell} agents "
        f"({protocol.ladders_per_cell} ladders per cell, {mode}) on {env.device}"
    )
    recorder = None
    if video:
        from legged_ladder.utils.video import VideoRecorder

        recorder = VideoRecorder(env, video)
    start = time.time()
    try:
        results = evaluation.run_protocol(env, policy, protocol, on_step=recorder.capture if recorder else None)
    finally:
        if recorder is not None:
            recorder.close()
    wall = time.time() - start
    summary = evaluation.summarize(results, protocol)
    meta = {
        "task": task,
        "checkpoint": str(path) if path else "hold_start",
        "mode": mode,
        "wall_time_s": round(wall, 1),
        "device": str(env.device),
        "command": " ".join(sys.argv),
    }
    write_results(results, summary, protocol, out, meta)
    if protocol.reward_terms_from_s is not None:
        print_reward_rates(results, protocol.reward_terms_from_s)
    best = max(summary["cells"], key=lambda c: c["success_rate"])
    print(
        f"success {100 * summary['mean_success_rate']:.1f}% ({mode}) over {protocol.num_cells} cells; best "
        f"{best['theta_deg']:g} deg / {best['radius_cm']:g} cm: {100 * best['success_rate']:.0f}%; "
        f"{wall:.0f} s; results in {out}"
    )
    return {**meta, **summary}


def print_reward_rates(results: dict, from_s: float) -> None:
    """The medians over all agents of each outcome: reward per second by term from ``from_s`` s on."""
    print(f"reward per second from {from_s:g} s on, medians per column (the terms need not add up to the total):")
    for outcome, rates in evaluation.reward_medians(results).items():
        agents, total = rates.pop("agents"), rates.pop("total")
        terms = ", ".join(f"{k} {v:+.3f}" for k, v in sorted(rates.items(), key=lambda kv: kv[1]) if v != 0)
        print(f"  {outcome} ({agents} agent{'' if agents == 1 else 's'}): total {total:+.3f}; {terms}")


def main(argv=None) -> dict:
    args = parse_args(argv)
    if args.list_tasks or not args.task:
        cli.task_cfgs(args)  # lists the tasks (and exits without --task)
        return {}
    if args.hold_start and (args.policy or args.compare or args.perturb):
        raise SystemExit("--hold_start holds the start states' joint targets: no --policy, --compare or --perturb")
    if args.hang and (args.hold_start or args.perturb):
        raise SystemExit(
            f"--hang {args.hang} hands a policy the hang: not with --hold_start (scripts/hang_bank.py holds the "
            "hang alone) or --perturb (its own rollout)"
        )
    if args.reward_terms_from is not None and args.perturb:
        raise SystemExit(f"--reward_terms_from {args.reward_terms_from} sums a protocol's rewards: not with --perturb")
    protocol = protocol_from_args(args)
    mode = protocol.mode
    if args.compare:
        (task_a, a), (task_b, b) = (checkpoint_task(spec, args.task) for spec in args.compare)
        out = Path(args.out) if args.out else a.parent / f"compare_{mode}"
        side = lambda tag: str(Path(args.video).with_stem(Path(args.video).stem + f"_{tag}")) if args.video else None
        sa = evaluate_one(task_a, a, protocol, args, out / "a", side("a"))
        sb = evaluate_one(task_b, b, protocol, args, out / "b", side("b"))
        labels = (f"{task_a}: {a.name}", f"{task_b}: {b.name}")
        evaluation.compare_heatmaps(sa, sb, protocol, out / "compare.png", labels)
        diff = [ca["success_rate"] - cb["success_rate"] for ca, cb in zip(sa["cells"], sb["cells"])]
        result = {
            "a": sa,
            "b": sb,
            "difference_per_cell": diff,
            "mean_difference": sa["mean_success_rate"] - sb["mean_success_rate"],
        }
        (out / "compare.json").write_text(json.dumps(result, indent=2))
        print(f"{labels[0]} minus {labels[1]}: {100 * result['mean_difference']:+.1f} points; {out / 'compare.png'}")
        return result
    _, train_cfg = cli.task_cfgs(args)  # an unknown task is a clear error before anything is built
    if args.hold_start:
        out = Path(args.out) if args.out else cli.log_root() / args.task / f"eval_{mode}_hold_start"
        return evaluate_one(args.task, None, protocol, args, out, args.video)
    path = cli.policy_path(args, train_cfg)
    if args.perturb:
        return perturbation(
            args, path, Path(args.out) if args.out else cli.results_dir(path, args.task, "perturbation")
        )
    out = Path(args.out) if args.out else cli.results_dir(path, args.task, f"eval_{mode}")
    return evaluate_one(args.task, path, protocol, args, out, args.video)


def perturbation(args, path: Path, out: Path) -> dict:
    """The rope-pull study on one 80 deg ladder (noise-free, agent 0 recorded)."""
    q = evaluation.Perturbation(duration_s=min(evaluation.Perturbation.duration_s, args.time_limit))
    p = evaluation.Protocol(
        thetas_deg=(q.theta_deg,),
        radii_cm=(q.radius_cm,),
        ladders_per_cell=1,
        num_envs=1,
        time_limit_s=q.duration_s,
        noise_free=True,
    )
    env, policy = protocol_env(args.task, path, p, args)
    series = evaluation.run_perturbation(env, policy, q)
    out.mkdir(parents=True, exist_ok=True)
    with (out / "perturbation.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(evaluation.PERTURB_COLUMNS)
        w.writerows([[f"{v:.5g}" for v in row.tolist()] for row in series])
    plots = evaluation.perturbation_plots(series, q, out)
    print(f"perturbation study of {path}: {len(series)} steps; {', '.join(str(p) for p in plots)}")
    return {"steps": len(series), "files": [str(out / "perturbation.csv")] + [str(p) for p in plots]}


if __name__ == "__main__":
    cli.run_main(main)
