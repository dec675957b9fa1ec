"""Train a registered task with rsl-rl.

    python legged_ladder/train.py --task=anymal_d_rough
    python legged_ladder/train.py --task=anymal_d_rough --num_envs 8 --max_iterations 2 --device cpu
    python legged_ladder/train.py --task=anymal_d_rough --resume              # latest run, latest model
    python legged_ladder/train.py --task=ladder_teacher --resume_from resources/policies/ladder_teacher/latest.pt
    python legged_ladder/train.py --task=ladder_teacher --init_from resources/policies/ladder_teacher/latest.pt
    python legged_ladder/train.py --task=anymal_d_rough rewards.scales.joints=-0.002 train.algorithm.learning_rate=3e-4
    python legged_ladder/train.py --task=ladder_student                      # distils the committed teacher
    torchrun --nproc_per_node=4 legged_ladder/train.py --task=ladder_teacher --distributed   # 4 GPUs
    python legged_ladder/train.py --task=ladder_student --teacher logs/ladder_teacher/<run>   # or a run's teacher

Runs land in logs/<experiment>/<YYYY-mm-dd_HH-MM-SS>_<run_name>/ (LEGGED_LADDER_LOG_ROOT moves the root)
with tensorboard events, model_<it>.pt, slim.pt (the latest checkpoint without optimizer state) and the
resolved configs. Ctrl-C saves a checkpoint first.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
from pathlib import Path

if __package__ in (None, ""):  # run as a file path: make the repository importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np
import torch

from legged_ladder.utils import cli
from legged_ladder.utils.config import to_dict
from legged_ladder.utils.registry import make_env, make_runner


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description="Train a legged_ladder task with rsl-rl")
    cli.add_common_args(p)
    p.add_argument("--max_iterations", type=int, help="iterations to run (default: the task's)")
    p.add_argument("--resume", action="store_true", help="continue from a checkpoint (--load_run/--checkpoint)")
    p.add_argument(
        "--logger",
        choices=["tensorboard", "wandb", "neptune"],
        help="rsl-rl's log writer (default: the task's, tensorboard)",
    )
    p.add_argument(
        "--resume_from",
        metavar="FILE",
        help="continue from this checkpoint file, full or slim (its "
        "iteration, curriculum, IPO thresholds; a slim one starts a fresh optimizer)",
    )
    p.add_argument(
        "--init_from",
        metavar="FILE",
        help="start from this checkpoint's network weights only (new "
        "iteration count, curriculum and thresholds: env or reward changes take effect; student tasks: "
        "the student's weights, distilling --teacher or the default teacher)",
    )
    p.add_argument(
        "--teacher",
        metavar="FILE_OR_RUN_DIR",
        help="student tasks: the teacher checkpoint to distil "
        "(a file, or a run folder: its slim.pt, else its newest model_*.pt); default: the task's "
        "committed teacher under resources/policies/",
    )
    p.add_argument(
        "--distributed",
        action="store_true",
        help="one process per GPU under torchrun: each rank "
        "owns cuda:LOCAL_RANK (gloo with --device cpu), its own --num_envs worlds and seed + rank; "
        "rank 0 writes the logs and checkpoints",
    )
    args = cli.parse_args(p, argv)
    if not args.distributed and int(os.environ.get("WORLD_SIZE", "1")) > 1:
        p.error(
            f"WORLD_SIZE={os.environ['WORLD_SIZE']} (torchrun): add --distributed, or every process trains "
            f"alone as rank 0 and writes its own checkpoints"
        )
    if args.distributed and "WORLD_SIZE" not in os.environ:
        p.error(
            "--distributed runs under torchrun (WORLD_SIZE is unset): torchrun --nproc_per_node=N "
            "legged_ladder/train.py --distributed ..."
        )
    if args.teacher and (args.resume or args.resume_from):
        p.error(
            "--teacher with --resume/--resume_from: a student checkpoint carries its teacher (--init_from "
            "takes a student's weights and distils the --teacher)"
        )
    if args.max_iterations is not None and args.max_iterations < 1:
        p.error(f"--max_iterations {args.max_iterations}: train at least one iteration")
    if (args.load_run is not None or args.checkpoint is not None) and not args.resume:
        p.error("--load_run/--checkpoint choose the checkpoint of --resume: add --resume")
    given = [name for name in ("resume", "resume_from", "init_from") if getattr(args, name)]
    if len(given) > 1:
        p.error(f"choose one of --resume, --resume_from, --init_from (got {', '.join('--' + g for g in given)})")
    for name in ("resume_from", "init_from"):
        path = getattr(args, name)
        if path and not Path(path).is_file():
            p.error(f"--{name} {path}: no such checkpoint file")
    return args


def main(argv=None) -> Path:
    args = parse_args(argv)
    cfgs = cli.task_cfgs(args)
    if cfgs is None:
        return None
    env_cfg, train_cfg = cfgs
    if args.experiment_name:
        train_cfg.experiment_name = args.experiment_name
    if args.run_name is not None:
        train_cfg.run_name = args.run_name
    if args.max_iterations is not None:
        train_cfg.max_iterations = args.max_iterations
    if args.logger:
        train_cfg.logger = logger_cfg(args.logger, train_cfg.experiment_name)
    if args.seed is not None:
        train_cfg.seed = env_cfg.env.seed = args.seed
    rank, world = distributed_rank(args)
    if world > 1:
        train_cfg.seed += rank  # each rank's worlds differ
        env_cfg.env.seed = train_cfg.seed
    torch.manual_seed(train_cfg.seed)
    np.random.seed(train_cfg.seed)

    from legged_ladder.utils.registry import is_student

    if args.teacher and not is_student(train_cfg):
        raise SystemExit(
            f"--teacher is for student tasks (ladder_student, ladder_student_ball); {args.task} is not one"
        )
    teacher = None
    if is_student(train_cfg) and not (args.resume or args.resume_from):  # --init_from: a student's weights
        teacher = cli.teacher_path(args.teacher or train_cfg.teacher_checkpoint, args.task)
    resume_path = (
        cli.find_checkpoint(train_cfg.experiment_name, args.load_run, args.checkpoint) if args.resume else None
    )
    if args.resume_from:
        resume_path = Path(args.resume_from)
    cli.announce_build(args.task, args.num_envs, args.device)
    device = args.device
    if world > 1 and (device is None or device.startswith("cuda")):
        device = f"cuda:{int(os.environ.get('LOCAL_RANK', 0))}"  # one GPU per process
    env = make_env(args.task, env_cfg, num_envs=args.num_envs, device=device)
    if world > 1:
        print(
            f"rank {rank} of {world}: {env.num_envs} worlds on {env.device}; global batch "
            f"{world} x {env.num_envs} x {train_cfg.num_steps_per_env} = "
            f"{world * env.num_envs * train_cfg.num_steps_per_env} steps per iteration",
            flush=True,
        )
    log_dir = cli.new_run_dir(train_cfg.experiment_name, train_cfg.run_name)
    if rank > 0:  # only rank 0 writes logs and checkpoints (rsl-rl's logger, our saves)
        return _train_follower(args, env, train_cfg, resume_path, teacher)
    log_dir.mkdir(parents=True, exist_ok=True)
    (log_dir / "config.json").write_text(
        json.dumps(
            {
                "task": args.task,
                "env": to_dict(env_cfg),
                "train": to_dict(train_cfg),
                "teacher": str(teacher) if teacher else None,
                "resumed_from": str(resume_path) if resume_path else None,
                "init_from": args.init_from,
            },
            indent=2,
        )
    )
    runner = make_runner(env, train_cfg, str(log_dir))
    runner.checkpoint_info = {"task": args.task}
    runner.add_git_repo_to_log(__file__)
    _load_start(runner, args, resume_path, teacher, report=True)
    print(f"training {args.task} with {env.num_envs} envs on {env.device}; logging to {log_dir}")
    previous = signal.getsignal(signal.SIGTERM)
    if world > 1:
        _stop_together(runner)
    else:
        signal.signal(signal.SIGTERM, _raise_terminated)  # kill, timeout, schedulers: save as on Ctrl-C
    try:
        # random episode lengths on --resume too, or the worlds (most of whose episodes time out) would end
        # theirs in step every 10 s from then on; the cut first episodes move no level (LeggedEnv._end_episodes)
        runner.learn(num_learning_iterations=train_cfg.max_iterations, init_at_random_ep_len=True)
    except (KeyboardInterrupt, Terminated) as stop:
        path = _save_on_stop(runner, log_dir)
        print(f"\n{'terminated (SIGTERM)' if isinstance(stop, Terminated) else 'interrupted'}: saved {path}")
    except Exception:
        runner.write_slim = False  # keep slim.pt, the last good state, from weights an error may have spoilt
        path = _save_on_stop(runner, log_dir)  # training cannot go on: keep what it learned, then show the error
        print(
            f"\ntraining stopped by an error: saved {path} (slim.pt kept from the last regular save)", file=sys.stderr
        )
        raise
    finally:
        signal.signal(signal.SIGTERM, previous)
        if world > 1 and torch.distributed.is_initialized():
            torch.distributed.destroy_process_group()
    return log_dir


def _load_start(runner, args, resume_path, teacher, report: bool) -> None:
    """What the run starts from: the checkpoint to resume, or --init_from's weights, and a student's teacher."""
    device = str(runner.env.device)
    if resume_path is not None:
        infos = runner.load(str(resume_path), map_location=device)  # a GPU checkpoint resumes on CPU too
        runner.current_learning_iteration += 1  # the checkpoint's iteration is done: go on with the next
        if report:
            print(f"resumed from {resume_path} at iteration {runner.current_learning_iteration}")
            warn_ladder_ranges(infos, runner.env, resume_path)
    elif args.init_from:
        runner.load(args.init_from, map_location=device, weights_only=True)
        if report:
            print(f"initialized the networks from {args.init_from}")
    if teacher is not None:
        infos = runner.load_teacher(str(teacher), map_location=device)
        if report:
            print(f"distilling the teacher {teacher} (and starting on its terrain curriculum)")
            warn_ladder_ranges(infos, runner.env, teacher)


def warn_ladder_ranges(infos: dict, env, path) -> list[str]:
    """Says on stderr, and returns, the ``terrain.ladder`` overrides under which the checkpoint's restored
    curriculum levels were trained where this run's config differs: a level is a share of the ranges, so
    resumed under others (a run trained with ``terrain.ladder.theta_deg=(60.0, 90.0)`` resumed without it)
    the levels draw other ladders, silently."""
    from legged_ladder.terrain.generator import ladder_range_changes

    terrain = ((infos or {}).get("env_state") or {}).get("terrain")
    ladder = getattr(getattr(getattr(env, "cfg", None), "terrain", None), "ladder", None)
    if terrain is None or ladder is None:
        return []
    changes = ladder_range_changes(terrain, ladder)
    if changes:
        given = " ".join(f"'{c}'" for c in changes)
        print(
            f"warning: {path}'s curriculum levels were trained with {given}, and this run's config differs: "
            f"its levels now draw other ladders. To continue that curriculum, pass {given}",
            file=sys.stderr,
        )
    return changes


def distributed_rank(args) -> tuple[int, int]:
    """(global rank, world size) under --distributed, else (0, 1)."""
    if not args.distributed:
        return 0, 1
    return int(os.environ.get("RANK", 0)), int(os.environ["WORLD_SIZE"])


def _train_follower(args, env, train_cfg, resume_path, teacher) -> None:
    """A rank other than 0: the same start (checkpoint, teacher) and training loop, without a log folder
    (rsl-rl writes nothing without one; gradients, KL and IPO's cost rates are all-reduced in the update)."""
    runner = make_runner(env, train_cfg, log_dir=None)
    _load_start(runner, args, resume_path, teacher, report=False)
    _stop_together(runner)
    try:
        runner.learn(num_learning_iterations=train_cfg.max_iterations, init_at_random_ep_len=True)
    except KeyboardInterrupt:
        pass  # every rank stopped after the same iteration; rank 0 saves
    torch.distributed.destroy_process_group()
    return None


def _stop_together(runner) -> None:
    """Under torch.distributed, Ctrl-C and SIGTERM (torchrun forwards them to every rank) only ask to stop:
    all ranks end after the same iteration (one all-reduce of the request), none is left in a collective."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: runner.request_stop())


def _save_on_stop(runner, log_dir: Path) -> Path:
    """The checkpoint of the iteration reached; a second SIGTERM (schedulers often send one) waits."""
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    path = log_dir / f"model_{runner.current_learning_iteration}.pt"
    runner.save(str(path))
    return path


def logger_cfg(name: str, project: str):
    """rsl-rl 5.5's writer config for --logger (its plain "wandb"/"neptune" strings are deprecated)."""
    writers = {"wandb": "WandbLogWriter", "neptune": "NeptuneLogWriter"}
    return name if name == "tensorboard" else {"class_name": writers[name], "project_name": project}


class Terminated(Exception):
    """SIGTERM arrived."""


def _raise_terminated(signum, frame):
    raise Terminated()


if __name__ == "__main__":
    cli.run_main(main)
