"""Where the student falls short of its teacher on the evaluation ladders (#20 diagnostics, CPU or GPU).

Two measurements on the evaluation protocol's ladders (``legged_ladder/evaluate.py``'s worlds and outcomes):
1. The action gap: the student acts; its frozen teacher (the one its checkpoint carries) labels every step
   on the same state, as in DAgger. The mean squared action difference is split by where the robot is:
   ``approach`` (base more than ``FOOT_ZONE_M`` before rung 1), ``foot`` (within it, base not yet risen by
   the first rung's height), ``ladder`` (risen).
2. Handover: the student acts for the first ``--handover_s`` seconds of each episode, then the teacher takes
   over. If the teacher climbs from where the student stalled, the student's gap is in imitation (more or
   better distillation); if it does not, the student leads itself into states the teacher cannot leave.

    OMP_NUM_THREADS=1 python scripts/student_gap.py --policy resources/policies/ladder_student/latest.pt \\
        --device cpu --radii 2.5 --ladders 8 --lengths 0.5 0.9 --num_envs 64 --thetas 20 25 30 35 \\
        --noise_free --handover_s 0 6 12

``--bank FILE`` also saves, at each handover time of the student's own run, the states of the agents still in
their first episode and not yet risen by the first rung's height, with their ladders: a start bank
(``legged_ladder/envs/start_bank.py``) for training a teacher from where the student stalls
(``ladder_starts.bank_file=FILE ladder_starts.bank_prob=P``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from legged_ladder import evaluate, evaluation  # noqa: E402
from legged_ladder.envs.start_bank import StartBank  # noqa: E402
from legged_ladder.utils import cli  # noqa: E402
from rsl_rl_ext.runners import read_checkpoint  # noqa: E402

FOOT_ZONE_M = 0.6  # base within this distance (x) before rung 1's near edge: the robot is at the foot
PHASES = ("approach", "foot", "ladder")


class GapPolicy:
    """The student acts (or, from ``handover_step`` on, the teacher); both act on every step, and the squared
    action difference is summed per phase of each agent's position."""

    def __init__(self, env, student, teacher, handover_step: int | None, record_steps: tuple[int, ...] = ()):
        self.env, self.student, self.teacher = env, student, teacher
        self.handover_step = handover_step
        self.record_steps = set(record_steps)  # steps at which the stalled agents' states go into a start bank
        self.banks: list[StartBank] = []
        self.t = 0
        self.gap = torch.zeros(len(PHASES), device=env.device)
        self.count = torch.zeros(len(PHASES), device=env.device)
        self.handover_state: dict[str, torch.Tensor] | None = None  # each agent's state where the teacher took over

    def _measure_ladders(self) -> None:
        """Rung 1 and the start heights of the protocol's worlds (run_protocol fixes and resets them first)."""
        lad = self.env.terrain.ladder
        self.rung1_x = lad.params.rung1_near_x()
        self.first_rung_z = lad.params.first_rung_top_z()
        self.start_z = self.env.robot.base_pos[:, 2].clone()

    def phase(self) -> torch.Tensor:
        base = self.env.robot.base_pos
        risen = base[:, 2] - self.start_z >= self.first_rung_z
        near = base[:, 0] > self.rung1_x - FOOT_ZONE_M
        return torch.where(risen, 2, torch.where(near, 1, 0))

    def state(self) -> dict[str, torch.Tensor]:
        """Where each agent stands relative to rung 1's near edge [m]: the base, the deeper front foot (x) and
        the higher front sole (above the floor), whether a front foot is under rung 1 (LadderEnv.front_feet_in_trap),
        and the base's planar speed [m/s]."""
        env = self.env
        feet = env.sim.xpos[:, env.foot_ids]
        sole_z = feet[..., 2] - env.sole_offset_m
        return {
            "base_past_rung1_m": env.robot.base_pos[:, 0] - self.rung1_x,
            "front_foot_past_rung1_m": feet[:, :2, 0].max(-1).values - self.rung1_x,
            "front_sole_up_m": sole_z[:, :2].max(-1).values,
            "front_foot_under_rung1": env.front_feet_in_trap().float(),
            "base_speed_m_s": env.sim.qvel[:, :2].norm(dim=-1),
            "in_first_episode": (env.episode_steps == self.t).float(),  # 0: it ended (and restarted) before
        }

    def __call__(self, obs) -> torch.Tensor:
        if self.t == 0:
            self._measure_ladders()
        if self.t == self.handover_step:
            self.handover_state = {k: v.cpu() for k, v in self.state().items()}
        if self.t in self.record_steps:
            self._record()
        a_student = self.student(obs)
        a_teacher = self.teacher(obs)
        err = (a_student - a_teacher).pow(2).mean(-1)
        phase = self.phase()
        self.gap.index_add_(0, phase, err)
        self.count.index_add_(0, phase, torch.ones_like(err))
        self.t += 1
        if self.handover_step is not None and self.t > self.handover_step:
            return a_teacher
        return a_student

    def _record(self) -> None:
        """The states of the agents in their first episode that have not risen by the first rung's height."""
        env = self.env
        below = (self.phase() < 2) & (env.episode_steps == self.t) & ~env.goal_reached_ever
        rows = below.nonzero().flatten()
        if len(rows):
            self.banks.append(StartBank.record(env, rows, time_s=round(self.t * env.dt, 3)))

    def reset(self, dones: torch.Tensor) -> None:
        evaluation.reset_ended(self.student, dones)
        evaluation.reset_ended(self.teacher, dones)

    def gap_by_phase(self) -> dict:
        mean = (self.gap / self.count.clamp(min=1)).tolist()
        share = (self.count / self.count.sum().clamp(min=1)).tolist()
        return {p: {"action_mse": round(m, 4), "step_share": round(s, 3)} for p, m, s in zip(PHASES, mean, share)}


def state_by_outcome(state: dict[str, torch.Tensor], outcome: torch.Tensor) -> dict:
    """The agents' states at the handover (``GapPolicy.state``), by whether the teacher then reached the goal:
    medians, and for the under-rung-1 flag the share; agents whose episode ended before the handover (a goal
    reached by the student) are counted apart."""
    won = outcome == evaluation.OUTCOMES.index("success")
    first = state["in_first_episode"] > 0
    summary = {"ended_before_handover": int((~first).sum())}
    for who, mask in (("success", won & first), ("failure", ~won & first)):
        row = {"agents": int(mask.sum())}
        for name, v in state.items():
            if name == "in_first_episode":
                continue
            stat = v[mask].float().mean() if name == "front_foot_under_rung1" else v[mask].median()
            row[name] = round(float(stat), 3) if mask.any() else None
        summary[who] = row
    return summary


def load_student_and_teacher(env, train_cfg, path: Path, teacher_path: Path | None = None):
    """The student's inference policy and its frozen teacher: the one its checkpoint carries, or the actor of
    the teacher checkpoint ``teacher_path`` (weights only: the protocol's worlds stay its own). ``evaluate.py``'s
    weights-only load restores the student alone and leaves the teacher random, so the teacher is loaded
    here."""
    device = str(env.device)
    runner = evaluate.load_runner(env, train_cfg, path)
    if teacher_path is not None:
        loaded = read_checkpoint(teacher_path, device)
        if "actor_state_dict" not in loaded:
            raise SystemExit(f"--teacher {teacher_path}: holds no teacher actor (keys {sorted(loaded)})")
        runner.check_observation_size(loaded, teacher_path)
        try:
            runner.alg.load({"actor_state_dict": loaded["actor_state_dict"]}, {"teacher": True}, strict=True)
        except RuntimeError as e:  # another architecture than the student's task builds its teacher with
            raise SystemExit(f"--teacher {teacher_path}: its actor does not fit this task's teacher: {e}") from e
        return runner.get_inference_policy(device=device), runner.alg.teacher.eval()
    loaded = read_checkpoint(path, device)
    if "teacher_state_dict" not in loaded:
        raise SystemExit(f"{path}: holds no teacher (keys {sorted(loaded)}); pass a student checkpoint")
    runner.alg.load(loaded, {"student": False, "teacher": True, "optimizer": False, "iteration": False}, True)
    return runner.get_inference_policy(device=device), runner.alg.teacher.eval()


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--handover_s", type=float, nargs="*", default=[], help="teacher takes over after these seconds")
    p.add_argument("--task", default="ladder_student")
    p.add_argument(
        "--teacher",
        metavar="FILE",
        help="a teacher checkpoint to label and take over with instead of the one the student's checkpoint carries",
    )
    p.add_argument("--json", metavar="FILE", help="write the results here")
    p.add_argument(
        "--bank",
        metavar="FILE",
        help="save the student's states at the handover times (agents below the first rung) as a start bank",
    )
    own, rest = p.parse_known_args(argv)
    args = evaluate.parse_args(["--task", own.task, *rest])
    if args.hang:
        p.error(f"--hang {args.hang}: not for student_gap.py (its rollouts hand the student's run to the teacher)")
    return own, args


def main(argv=None) -> dict:
    own, args = parse_args(argv)
    protocol = evaluate.protocol_from_args(args)
    _, train_cfg = cli.task_cfgs(args)
    path = cli.policy_path(args, train_cfg)
    if own.bank and not own.handover_s:
        raise SystemExit("--bank FILE records the student's states at the --handover_s times: give at least one")
    teacher_path = Path(own.teacher) if own.teacher else None
    if teacher_path is not None and not teacher_path.is_file():
        raise SystemExit(f"--teacher {teacher_path}: no such file")
    load = lambda env, cfg, p: load_student_and_teacher(env, cfg, p, teacher_path)  # noqa: E731
    env, (student, teacher) = evaluate.protocol_env(args.task, path, protocol, args, load)
    report = {"policy": str(path), "teacher": str(teacher_path or path), "noise_free": protocol.noise_free, "runs": []}
    # every run starts from the same random state (spawn yaw, joint offsets, the terrain's draws), so that the runs
    # differ by the handover alone: with the generators running on, 64 agents gave 27 and 37 goals for one handover
    generators = [env.gen, env.terrain.gen]
    states = [g.get_state() for g in generators]
    for handover in [None, *own.handover_s]:
        for g, state in zip(generators, states):
            g.set_state(state)
        steps = None if handover is None else round(handover / env.dt)
        record = tuple(round(h / env.dt) for h in own.handover_s) if own.bank and handover is None else ()
        policy = GapPolicy(env, student, teacher, steps, record)
        start = time.time()
        results = evaluation.run_protocol(env, policy, protocol, progress=False)
        outcome = results["outcome"]
        goals = int((outcome == evaluation.OUTCOMES.index("success")).sum())
        run = {
            "handover_s": handover,
            "goals": goals,
            "agents": len(outcome),
            "outcomes": {name: int((outcome == i).sum()) for i, name in enumerate(evaluation.OUTCOMES)},
            "gap_by_phase": policy.gap_by_phase(),
            # the trap at the foot (docs/CLIMBING_ANALYSIS.md): share of each agent's steps, mean over agents
            "front_feet_under_rung1_share": round(float(results["front_feet_under_rung1_share"].mean()), 3),
            "stalled_share": round(float(results["stalled_share"].mean()), 3),
            "wall_s": round(time.time() - start, 1),
        }
        if policy.handover_state is not None:
            run["handover_state"] = state_by_outcome(policy.handover_state, outcome)
        report["runs"].append(run)
        if record:
            if not policy.banks:
                raise SystemExit(f"--bank {own.bank}: no agent stood below the first rung at {own.handover_s} s")
            bank = StartBank.cat(policy.banks, policy=str(path), task=args.task, handover_s=list(own.handover_s))
            bank.save(own.bank)
            report["bank"] = {"file": own.bank, "states": len(bank)}
            print(f"start bank: {len(bank)} states at {own.handover_s} s -> {own.bank}")
        who = "student throughout" if handover is None else f"teacher after {handover:g} s"
        print(
            f"{who}: {goals}/{len(outcome)} goals, outcomes {run['outcomes']}, gap {run['gap_by_phase']}, "
            f"front feet under rung 1 {run['front_feet_under_rung1_share']:.0%} of steps, "
            f"stalled {run['stalled_share']:.0%}"
        )
        if "handover_state" in run:
            print(f"  state at the handover, medians by outcome: {run['handover_state']}")
    if own.json:
        Path(own.json).write_text(json.dumps(report, indent=2))
    return report


if __name__ == "__main__":
    main()
