"""The paper's simulation protocol ("Simulation Results", Fig. 5): success over a grid of ladder
inclination x rung radius, with the failure that ended each unsuccessful climb and the climbing speed.

Per cell, ``ladders_per_cell`` ladders with L_len U(1, 3) m, L_width U(1.0, 1.25) m, L_space U(27.5, 32.5) cm
and cylindrical rungs; the agents of a cell share its ladders round-robin. An agent succeeds when its base
reaches the goal on the platform (within the task's goal radius) before it tips over and within
``time_limit_s`` (15 s). The protocol adds pushes, planar base velocity offsets drawn from N(0, 1 m/s) every
5 s, and keeps the task's observation noise model (none for the noiseless teacher); ``noise_free`` removes
both. Same seed, same ladders and pushes.

Failures: ``tipped_over`` (terminated without having risen above the first rung), ``fell_off_ladder``
(terminated after rising above it), ``timed_out_below_first_rung`` and ``timed_out_on_ladder``.
Climbing speed of a success: ladder length over the time from the first foot contact above the floor to
the last foot's first landing on the platform. Shares of each agent's time before it was resolved say
how a failure looked: ``front_feet_under_rung1_share`` (the trap at the foot) and ``stalled_share``, the base
within STALL_DISTANCE_M of where it was STALL_WINDOW_S before (standing still before or on the ladder: how
the iteration-2922 teacher fails on long ladders, docs/TRAINING_LOG.md); ``front_foot_up_share`` and
``hind_foot_up_share``, a front (hind) foot in contact higher than FLOOR_CLEARANCE_M above the floor (on a rung or
the platform): which step of the climb a failure never made. ``climb_height_m`` is the most its
base rose above its start, and ``violation_<limit>_share`` (one per IPO constraint, ``COST_NAMES``) the share
of that time spent beyond the limit: do the soft joint ranges bind where a climb stops? With
``reward_terms_from_s``, ``reward_per_s_<term>`` and ``reward_per_s_total``: what each agent earned per second.
"""

from __future__ import annotations

import itertools
import math
import sys
from dataclasses import dataclass

import torch

from legged_ladder.envs.mdp.costs import COST_NAMES
from legged_ladder.terrain.ladder import (
    MAX_PLATFORM_GAP_M,
    PAPER_MIN_LENGTH_M,
    LadderBatch,
    LadderRanges,
    check_ladder_fits,
    front_feet_under_rung,
    min_platform_clearance_m,
    num_rungs,
)

FAILURES = ("tipped_over", "fell_off_ladder", "timed_out_below_first_rung", "timed_out_on_ladder")
OUTCOMES = ("success",) + FAILURES
FLOOR_CLEARANCE_M = 0.05  # a foot higher than this above the floor stands on the ladder or the platform
# a base that moved less than this in the last window stands still (a climb at 0.4 m/s moves 0.4 m; a robot
# standing under zero actions sways at up to 0.1 m/s, so a speed threshold per step would not do)
STALL_DISTANCE_M, STALL_WINDOW_S = 0.05, 1.0
# Joint-target offset in action units (LEGS order, HAA HFE KFE per leg) that, added to the held targets of a rung
# start with pocket holds and flipped knees, makes it hang still on a 60-90 deg ladder under the PD alone (no
# teacher has found such a hang). Found by a cross-entropy search (docs/TRAINING_LOG.md, 2026-12-24, sixth
# session): 64 such starts on one 90 deg ladder, 14 rounds of 64 offsets, each scored by how far the base sank in
# 3 s without tipping. With it 32 of 32 starts on 16 other ladders hang 6 s at 90 deg (the base sinks 0.07 m as the
# hooks seat), 4 s at 75 and 60 deg, and 70-88% of the rung starts on 128 ladders hang 2 s (scripts/hang_bank.py,
# the start bank of such hangs); held without it they slide down a rung in 3 s. Used by HoldWithOffset and the
# protocol's hang_s.
HANG_OFFSET = (-0.06, 2.35, 1.58, 0.18, 0.27, 1.78, -0.32, 1.8, 1.4, 0.37, 0.82, 0.65)


@dataclass
class Protocol:
    thetas_deg: tuple[float, ...] = (70.0, 75.0, 80.0, 85.0, 90.0)
    radii_cm: tuple[float, ...] = (2.0, 2.5, 3.0, 3.5)
    ladders_per_cell: int = 50
    num_envs: int = 3072  # agents over all cells
    lengths_m: tuple[float, float] = (PAPER_MIN_LENGTH_M, 3.0)
    widths_m: tuple[float, float] = (1.0, 1.25)
    spacings_m: tuple[float, float] = (0.275, 0.325)
    time_limit_s: float = 15.0
    push_interval_s: float = 5.0
    push_std_m_s: float = 1.0
    noise_free: bool = False
    seed: int = 0
    risers: bool = False  # not the paper's: boards under the treads, as on the curriculum's first levels
    riser_open: float = 0.0  # with risers: share of each tread-to-tread run left open (riser_fade=narrow)
    # not the paper's: every agent starts mid-climb (LadderEnv.rung_starts) with this rung hold ("sole" or
    # "pocket", ladder_starts.rung_hold) instead of before the ladder; None: the paper's start
    rung_starts: str | None = None
    # with rung_starts: the hind feet's rung, as ladder_starts.rung_where (0: rung 1, 1: the highest that leaves
    # the front feet a rung); None: uniform
    rung_where: float | None = None
    # with rung_starts: every agent starts with its front feet on the platform and its hind feet on the rungs
    # below (ladder_starts.dismount_prob = 1), to measure the last step of the climb apart from the rest
    dismount: bool = False
    # not the paper's: every agent whose ladder leaves room starts in the trap at the foot (LadderEnv.trap_starts:
    # standing, the front feet under rung 1), to measure whether a policy gets out; the others start before it
    trap_starts: bool = False
    # not the paper's: with pocket rung starts, every agent first hangs this long (s) under the PD alone at its
    # start's targets plus HANG_OFFSET, knees flipped (the still hang of scripts/hang_bank.py's start bank), then
    # the policy acts for time_limit_s (HangHandover): does a policy climb from a hang it did not have to find?
    # The shares, pushes and climbing speed count from the handover, the climb height and the time to the goal from
    # the start; an agent lost during the hang fails (its cell's hang_lost counts them). 0: the policy acts at once
    hang_s: float = 0.0
    # diagnostics: from this many seconds of the policy's time on (rounded up to whole steps), sum each reward term
    # of the env's config (the task's scales plus the command's overrides: pass the training's) over each agent's
    # steps until it is resolved, the step that ends its episode included (a tip-over's termination term), as reward
    # per second: results' reward_per_s_<term> and reward_per_s_total (the sum of the terms, before any
    # only_positive_rewards clip), per cell the medians by outcome. What a behaviour earns: 15256's three-feet-up
    # stall on long 60 deg ladders, under the training's rewards, nets a median -0.64/s, the stalling term -0.90/s
    # (docs/TRAINING_LOG.md, fifteenth session). None: off
    reward_terms_from_s: float | None = None

    def __post_init__(self):
        errors = []
        if not self.thetas_deg or any(not 0.0 < t <= 90.0 for t in self.thetas_deg):
            errors.append(f"thetas {list(self.thetas_deg)} must lie in (0, 90] deg")
        if not self.radii_cm or any(r <= 0 for r in self.radii_cm):
            errors.append(f"radii {list(self.radii_cm)} must be positive (cm)")
        for name in ("lengths_m", "widths_m", "spacings_m"):
            lo, hi = getattr(self, name)
            if not 0 < lo <= hi:
                errors.append(f"{name}={getattr(self, name)} must be a range 0 < lo <= hi")
        if self.radii_cm and 2 * max(self.radii_cm) / 100 >= self.spacings_m[0]:
            errors.append(f"rungs of radius {max(self.radii_cm)} cm do not fit a spacing of {self.spacings_m[0]} m")
        if self.lengths_m[0] <= self.spacings_m[1]:
            errors.append(f"ladders of {self.lengths_m[0]} m hold no rung at a spacing of {self.spacings_m[1]} m")
        if self.ladders_per_cell < 1:
            errors.append(f"ladders_per_cell={self.ladders_per_cell} must be >= 1")
        if self.num_envs < self.num_cells:
            errors.append(f"num_envs={self.num_envs} must be at least the number of cells ({self.num_cells})")
        if self.time_limit_s <= 0 or self.push_interval_s <= 0 or self.push_std_m_s < 0:
            errors.append("time_limit_s and push_interval_s must be positive, push_std_m_s >= 0")
        if self.rung_starts is not None:
            from legged_ladder.envs.ladder_config import RUNG_HOLDS

            if self.rung_starts not in RUNG_HOLDS:
                errors.append(f"rung_starts={self.rung_starts!r} must be one of {RUNG_HOLDS} (or None)")
            if self.risers:
                errors.append("rung_starts start on open ladders: not with risers")
            if num_rungs(self.lengths_m[0], self.spacings_m[1]) < 2:
                errors.append(f"rung_starts need 2 rungs or more: ladders of {self.lengths_m[0]} m hold fewer")
        if self.rung_where is not None and (
            self.rung_starts is None
            or isinstance(self.rung_where, bool)
            or not isinstance(self.rung_where, (int, float))
            or not 0.0 <= self.rung_where <= 1.0
        ):
            errors.append(f"rung_where={self.rung_where} must lie in [0, 1], and only with rung_starts")
        if self.dismount and (self.rung_starts is None or self.rung_where is not None):
            errors.append("dismount starts are rung starts at the top: only with rung_starts and without rung_where")
        if self.trap_starts and (self.risers or self.rung_starts is not None):
            errors.append("trap_starts start under rung 1 of open ladders: not with risers or rung_starts")
        if self.reward_terms_from_s is not None and not 0.0 <= self.reward_terms_from_s < self.time_limit_s:
            errors.append(
                f"reward_terms_from_s={self.reward_terms_from_s} must lie in [0, time_limit_s={self.time_limit_s}) s"
            )
        if self.hang_s < 0 or (self.hang_s > 0 and (self.rung_starts != "pocket" or self.dismount)):
            errors.append(
                f"hang_s={self.hang_s} must be >= 0, and nonzero only with rung_starts='pocket' (HANG_OFFSET holds "
                f"pocket holds; rung_starts={self.rung_starts!r}) and without dismount"
            )
        if not 0.0 <= self.riser_open < 1.0 or (self.riser_open and not self.risers):
            errors.append(f"riser_open={self.riser_open} must be in [0, 1), and nonzero only with risers")
        if errors:
            raise ValueError("invalid evaluation protocol: " + "; ".join(errors))

    @property
    def cells(self) -> list[tuple[float, float]]:
        """(theta_deg, radius_cm) of every cell, theta major."""
        return list(itertools.product(self.thetas_deg, self.radii_cm))

    @property
    def mode(self) -> str:
        """The protocol's name in output folders and titles: noise_free or protocol, its start, and _rewards<S>s
        with reward_terms_from_s (a diagnostic run does not overwrite the plain one's folder)."""
        suffix = "" if self.reward_terms_from_s is None else f"_rewards{self.reward_terms_from_s:g}s"
        return self._start_mode() + suffix

    def _start_mode(self) -> str:
        base = "noise_free" if self.noise_free else "protocol"
        if self.trap_starts:
            return f"{base}_trap_starts"
        if self.rung_starts is None:
            return base
        at = "_dismount" if self.dismount else "" if self.rung_where is None else f"_at{self.rung_where:g}"
        hang = f"_hang{self.hang_s:g}s" if self.hang_s else ""
        return f"{base}_rung_starts_{self.rung_starts}{at}{hang}"

    @property
    def num_cells(self) -> int:
        return len(self.thetas_deg) * len(self.radii_cm)

    @property
    def agents_per_cell(self) -> int:
        return self.num_envs // self.num_cells


def sample_protocol_ladders(p: Protocol, device) -> tuple[LadderBatch, torch.Tensor, torch.Tensor]:
    """One ladder per agent (``agents_per_cell`` x cells agents): (ladders, cell index, ladder index)."""
    gen = torch.Generator(device="cpu").manual_seed(p.seed)
    u = lambda *s: torch.rand(*s, generator=gen)
    n_cell, n_lad, per = p.num_cells, p.ladders_per_cell, p.agents_per_cell
    # per cell and ladder: the protocol's ranges
    lerp = lambda lo_hi, x: lo_hi[0] + (lo_hi[1] - lo_hi[0]) * x
    length, width, spacing = (
        lerp(p.lengths_m, u(n_cell, n_lad)),
        lerp(p.widths_m, u(n_cell, n_lad)),
        lerp(p.spacings_m, u(n_cell, n_lad)),
    )
    foot_x = lerp(LadderRanges().foot_x_m, u(n_cell, n_lad))
    theta = torch.tensor([c[0] for c in p.cells])[:, None].expand(n_cell, n_lad)
    radius = torch.tensor([c[1] / 100.0 for c in p.cells])[:, None].expand(n_cell, n_lad)
    gap_lo = min_platform_clearance_m(theta)
    gap = gap_lo + (MAX_PLATFORM_GAP_M - gap_lo) * u(n_cell, n_lad)
    cell = torch.arange(n_cell).repeat_interleave(per)
    ladder = torch.arange(per).remainder(n_lad).repeat(n_cell)
    pick = lambda t: t[cell, ladder].float().contiguous().to(device)
    batch = LadderBatch(
        length_m=pick(length),
        theta_deg=pick(theta),
        width_m=pick(width),
        spacing_m=pick(spacing),
        rung_major_m=pick(radius),
        rung_minor_m=pick(radius),
        platform_gap_m=pick(gap),
        foot_x_m=pick(foot_x),
        risers=torch.full((len(cell),), p.risers, dtype=torch.bool, device=device),
        riser_open=torch.full((len(cell),), p.riser_open, device=device),
    )
    if (num_rungs(batch.length_m, batch.spacing_m) < 1).any():
        raise ValueError("a protocol ladder has no rung")
    return batch, cell.to(device), ladder.to(device)


def prepare_env_cfg(env_cfg, p: Protocol) -> None:
    """The task's env config for the protocol: ladder worlds only, no curriculum, no starts from earlier
    states or on the ladder (unless ``rung_starts`` or ``trap_starts``), episodes longer than the time limit,
    the protocol's pushes instead of the task's and no constant random forces, the task's observation noise
    model (none for the teacher) unless noise-free."""
    check_ladder_fits(
        p.lengths_m[1], p.spacings_m[0], env_cfg.terrain.ladder.max_rungs, f"lengths {list(p.lengths_m)} m"
    )
    assist = getattr(env_cfg, "ladder_assist", None)
    if assist is not None and assist.split:  # the results do not say which agents had the help
        raise ValueError(
            f"ladder_assist.world_share={assist.world_share}: an evaluation helps every agent or none; give "
            "ladder_assist.world_share=1 (with the into_ladder_fraction / lift_fraction to test) or no help"
        )
    env_cfg.env.num_envs = p.agents_per_cell * p.num_cells
    env_cfg.env.seed = p.seed
    env_cfg.env.episode_length_s = p.hang_s + p.time_limit_s + 1.0
    env_cfg.terrain.ladder_fraction = 1.0
    env_cfg.terrain.curriculum = False
    env_cfg.domain_rand.push_robots = False
    if hasattr(env_cfg.domain_rand, "resume_previous_state_prob"):
        env_cfg.domain_rand.resume_previous_state_prob = 0.0
    if hasattr(env_cfg, "ladder_starts"):
        s = env_cfg.ladder_starts
        s.prob, s.open_prob, s.rung_progress, s.trap_progress = 0.0, 0.0, None, None  # the protocol's ladders
        if p.rung_starts is not None:  # every agent on the rungs, whatever the angle
            s.open_prob, s.rung_hold, s.rung_max_theta_deg = 1.0, p.rung_starts, 90.0
            s.rung_where = None if p.rung_where is None else float(p.rung_where)
            s.dismount_prob = 1.0 if p.dismount else 0.0
            if p.hang_s:
                s.rung_knees = "flipped"  # the knees HANG_OFFSET was searched on (the standing knees found no hang)
        s.trap_prob = 1.0 if p.trap_starts else 0.0
        s.bank_prob = 0.0  # no start bank either: each agent on its cell's ladder
    env_cfg.noise.add_noise = env_cfg.noise.add_noise and not p.noise_free  # the teacher's is off
    if p.noise_free and hasattr(env_cfg, "student_noise"):  # the student's own observation noise
        env_cfg.student_noise.noise_level = 0.0
    dr = env_cfg.domain_rand  # the protocol perturbs by pushes alone: no constant random forces
    dr.external_force_base_n = dr.external_torque_base_nm = dr.external_force_feet_n = 0.0


def protocol_steps(p: Protocol, dt: float) -> int:
    """Policy steps of a protocol rollout (run_protocol): its hang and time limit, rounded up to whole steps of
    ``dt`` s."""
    return int(math.ceil((p.hang_s + p.time_limit_s) / dt))


def hang_steps(p: Protocol, dt: float) -> int:
    """Policy steps of the protocol's hang (HangHandover): the policy acts from this step of an episode on."""
    return round(p.hang_s / dt)


def push_schedule(p: Protocol, num_agents: int, dt: float) -> tuple[int, torch.Tensor]:
    """(steps between pushes, planar velocity offsets [pushes, agents, 2]) of the protocol, seeded."""
    every = max(1, int(round(p.push_interval_s / dt)))
    count = int(p.time_limit_s // p.push_interval_s)
    gen = torch.Generator(device="cpu").manual_seed(p.seed + 1)
    std = 0.0 if p.noise_free else p.push_std_m_s
    return every, torch.randn(count, num_agents, 2, generator=gen) * std


def foot_positions(env) -> tuple[torch.Tensor, torch.Tensor]:
    """The feet's world positions [n, 4, 3] and their soles' heights [n, 4] (m; a hooked foot's sole lies
    ``env.sole_offset_m`` below its body): ``sole_z > FLOOR_CLEARANCE_M`` is a foot off the floor."""
    feet = env.sim.xpos[:, env.foot_ids]
    sole_z = feet[..., 2] - env.sole_offset_m if hasattr(env, "sole_offset_m") else feet[..., 2]
    return feet, sole_z


def classify(success: torch.Tensor, terminated: torch.Tensor, rose: torch.Tensor) -> torch.Tensor:
    """Outcome index into OUTCOMES per agent from its success, termination and whether its base rose
    above the first rung."""
    out = torch.where(terminated, torch.where(rose, 2, 1), torch.where(rose, 4, 3))
    return torch.where(success, torch.zeros_like(out), out)


class HoldStartTargets:
    """A scripted policy for diagnosing start states (``evaluate.py --hold_start``): each agent holds the joint
    targets of the state its episode started in, so that the rollout shows what the PD alone makes of a start
    (does a rung start hang on its hooks or fall?). An agent's targets are taken at its episode's first step."""

    def __init__(self, env):
        self.env = env
        self.actions = torch.zeros(env.num_envs, 12, device=env.device)

    def __call__(self, obs) -> torch.Tensor:
        env = self.env
        fresh = env.episode_steps == 0
        start = (env.sim.qpos[:, 7:] - env.default_joint_pos) / env.cfg.control.action_scale
        self.actions = torch.where(fresh[:, None], start, self.actions)
        return self.actions


class HoldWithOffset(HoldStartTargets):
    """Each agent holds its start's joint targets plus a constant offset (action units; HANG_OFFSET: the hang)."""

    def __init__(self, env, offset=HANG_OFFSET):
        super().__init__(env)
        self.offset = torch.as_tensor(offset, dtype=torch.float32, device=env.device)

    def __call__(self, obs) -> torch.Tensor:
        return super().__call__(obs) + self.offset


class HangHandover:
    """The protocol's ``hang_s``: each agent hangs its episode's first ``hang_steps`` steps under HoldWithOffset,
    then ``policy`` acts. Both run every step (the hold takes each agent's targets at its episode's first step, a
    recurrent policy sees the hang), and the policy's ``reset`` is forwarded."""

    def __init__(self, env, policy, hang_steps: int, offset=HANG_OFFSET):
        self.env, self.policy, self.hang_steps = env, policy, hang_steps
        self.hold = HoldWithOffset(env, offset)

    def __call__(self, obs) -> torch.Tensor:
        held, acted = self.hold(obs), self.policy(obs)
        return torch.where((self.env.episode_steps < self.hang_steps)[:, None], held, acted)

    def reset(self, dones: torch.Tensor) -> None:
        reset_ended(self.policy, dones)


def reset_ended(policy, dones: torch.Tensor) -> None:
    """A recurrent student forgets the episodes that ended; MLPs and plain callables have nothing to reset."""
    reset = getattr(policy, "reset", None)
    if reset is not None:
        reset(dones)


def run_protocol(env, policy, p: Protocol, progress: bool = True, on_step=None) -> dict[str, torch.Tensor]:
    """Rolls every agent out once on its protocol ladder; returns per-agent results (CPU tensors).
    ``on_step()`` runs after every step (a video recorder's capture)."""
    dev, n = env.device, env.num_envs
    ladders, cell, ladder_idx = sample_protocol_ladders(p, dev)
    env.terrain.fix_ladders(ladders)
    env.reset_worlds(torch.arange(n, device=dev))
    reset_ended(policy, torch.ones(n, dtype=torch.bool, device=dev))  # a recurrent policy forgets any earlier run
    obs = env.get_observations()
    lad = env.terrain.ladder
    first_rung = lad.params.first_rung_top_z()
    plat_edge = lad.params.platform_edge_x()
    plat_top = lad.params.top()[:, 2]
    start_z = env.robot.base_pos[:, 2].clone()
    started_in_trap = env.started_in_trap.clone()
    # the trap at the foot (docs/CLIMBING_ANALYSIS.md): front feet under rung 1
    rung1_near_x, rung1_bottom_z = lad.params.rung1_near_x(), lad.params.rung1_bottom_z()
    under_steps = torch.zeros(n, device=dev)
    front = env.front_legs  # [4] LEGS order, as the feet of env.foot_ids
    up_steps = torch.zeros(n, 2, device=dev)  # steps with a front, a hind foot on the ladder or the platform
    stalled_steps = torch.zeros(n, device=dev)
    window = max(1, round(STALL_WINDOW_S / env.dt))
    past_pos = env.robot.base_pos[None].repeat(window, 1, 1)  # ring of the last window's positions (a copy)
    alive_steps = torch.zeros(n, device=dev)
    violated_steps = torch.zeros(n, len(COST_NAMES), device=dev)  # steps beyond each IPO limit
    climb = torch.zeros(n, device=dev)  # the most the base rose above its start (m)
    # feet off the floor at each agent's last unresolved step: where a stalled climb stands at the time-out (14704
    # stalled on long 60 deg ladders with three feet on the rungs and one on the floor; docs/TRAINING_LOG.md)
    feet_up_end = torch.zeros(n, dtype=torch.long, device=dev)
    # with p.reward_terms_from_s: each reward term (scaled, times dt) summed over the counted steps
    reward_sums: dict[str, torch.Tensor] = {}
    reward_steps = torch.zeros(n, device=dev)
    reward_from = None if p.reward_terms_from_s is None else math.ceil(p.reward_terms_from_s / env.dt - 1e-6)
    steps = protocol_steps(p, env.dt)
    every, pushes = push_schedule(p, n, env.dt)
    hang = hang_steps(p, env.dt)
    if reward_from is not None and reward_from >= steps - hang:
        raise ValueError(
            f"reward_terms_from_s={p.reward_terms_from_s} starts at step {reward_from}: the policy acts for "
            f"{steps - hang} steps of {env.dt} s (time_limit_s={p.time_limit_s})"
        )
    ended_in_hang = torch.zeros(n, dtype=torch.bool, device=dev)
    pushes = pushes.to(dev)
    active = torch.ones(n, dtype=torch.bool, device=dev)
    success = torch.zeros(n, dtype=torch.bool, device=dev)
    terminated = torch.zeros(n, dtype=torch.bool, device=dev)
    rose = torch.zeros(n, dtype=torch.bool, device=dev)
    time_to_goal = torch.full((n,), math.nan, device=dev)
    first_contact = torch.full((n,), math.nan, device=dev)
    foot_on = torch.full((n, 4), math.nan, device=dev)  # each foot's first landing on the platform (s)
    ended_ever = torch.zeros(n, dtype=torch.bool, device=dev)
    on_platform = torch.full((n,), math.nan, device=dev)
    with torch.no_grad():  # not inference_mode: the env stays usable (in place) afterwards
        for t in range(steps):
            tp = t - hang  # steps of the policy's time (pushes come in it)
            if tp > 0 and tp % every == 0 and tp // every <= len(pushes):
                env.sim.qvel[:, :2] += pushes[tp // every - 1] * active[:, None]
            obs, _, dones, extras = env.step(policy(obs))
            reset_ended(policy, dones)
            if on_step is not None:
                on_step()
            now = (t + 1) * env.dt
            ended = dones & active
            terminated |= ended & ~extras["time_outs"]
            ended_in_hang |= ended & (tp < 0)
            alive = active & ~dones
            scored = alive & (tp >= 0)  # the shares count the policy's steps alone
            # the state of this step (worlds that ended were reset already: skip them)
            feet, sole_z = foot_positions(env)
            off_floor = sole_z > FLOOR_CLEARANCE_M
            up = env.robot.foot_contact & off_floor
            ended_ever |= dones
            watch = alive | (success & ~ended_ever)  # successes are watched on until their feet land
            first_contact = torch.where(watch & (tp >= 0) & up.any(-1) & first_contact.isnan(), now, first_contact)
            landed = (
                env.robot.foot_contact
                & (feet[..., 0] > plat_edge[:, None])
                & (sole_z > plat_top[:, None] - FLOOR_CLEARANCE_M)
            )
            foot_on = torch.where(watch[:, None] & landed & foot_on.isnan(), now, foot_on)
            on_platform = foot_on.amax(-1)  # the last foot's first landing (NaN until all four landed)
            rose |= alive & (env.robot.base_pos[:, 2] - start_z >= first_rung)
            up_steps += (scored[:, None] & torch.stack([up[:, front].any(-1), up[:, ~front].any(-1)], -1)).float()
            under_steps += (scored & front_feet_under_rung(feet[..., 0], sole_z, rung1_near_x, rung1_bottom_z)).float()
            moved = (env.robot.base_pos - past_pos[t % window]).norm(dim=-1)
            stalled_steps += (scored & (tp >= window) & (moved < STALL_DISTANCE_M)).float()
            past_pos[t % window] = env.robot.base_pos
            alive_steps += scored.float()
            violated_steps += (scored[:, None] & (env.costs > 0)).float()  # costs of this step's state
            climb = torch.where(alive, torch.maximum(climb, env.robot.base_pos[:, 2] - start_z), climb)
            feet_up_end = torch.where(alive, off_floor.sum(-1), feet_up_end)
            if reward_from is not None:
                counted = active & (tp >= reward_from)  # unresolved before this step: its ending step counts
                reward_steps += counted.float()
                for name, term in env.reward_terms.items():  # this step's terms, computed before ended worlds reset
                    reward_sums[name] = reward_sums.get(name, 0.0) + torch.where(counted, term, 0.0)
            reached = alive & env.at_goal
            time_to_goal = torch.where(reached, now, time_to_goal)
            success |= reached
            active &= ~(ended | reached)
            watching = success & on_platform.isnan() & ~ended_ever
            if progress and (t % max(1, steps // 20) == 0 or t == steps - 1):
                done = n - int(active.sum())
                bar = "#" * int(20 * (t + 1) / steps)
                print(f"\r  [{bar:<20}] {t + 1}/{steps} steps, {done}/{n} agents resolved", end="", file=sys.stderr)
            if not (active.any() or watching.any()):
                break
    if progress:
        print(file=sys.stderr)
    env.terrain.fix_ladders(None)
    climb_time = on_platform - first_contact
    speed = torch.where(
        success & (climb_time > 0), ladders.length_m / climb_time, torch.full_like(climb_time, math.nan)
    )
    alive_n = alive_steps.clamp(min=1)  # the shares' denominator: each agent's unresolved steps
    out = {
        "cell": cell,
        "ladder": ladder_idx,
        "theta_deg": ladders.theta_deg,
        "radius_cm": ladders.rung_major_m * 100,
        "length_m": ladders.length_m,
        "width_m": ladders.width_m,
        "spacing_m": ladders.spacing_m,
        "front_feet_under_rung1_share": under_steps / alive_n,
        "stalled_share": stalled_steps / alive_n,
        "front_foot_up_share": up_steps[:, 0] / alive_n,
        "hind_foot_up_share": up_steps[:, 1] / alive_n,
        "started_in_trap": started_in_trap,
        "ended_in_hang": ended_in_hang,
        "climb_height_m": climb,
        **{f"violation_{name}_share": violated_steps[:, k] / alive_n for k, name in enumerate(COST_NAMES)},
        "feet_up_at_end": feet_up_end,
        **reward_rates(reward_sums, reward_steps, env.dt, reward_from is not None),
        "outcome": classify(success, terminated, rose),
        "time_to_goal_s": time_to_goal,
        "climb_speed_m_s": speed,
    }
    return {k: v.detach().cpu() for k, v in out.items()}


REWARD_PREFIX = "reward_per_s_"


def reward_rates(sums: dict[str, torch.Tensor], steps: torch.Tensor, dt: float, on: bool) -> dict:
    """Per agent ``reward_per_s_<term>`` and ``reward_per_s_total`` (NaN for an agent with no counted step);
    nothing when off."""
    if not on:
        return {}
    secs = steps * dt
    rate = lambda v: torch.where(steps > 0, v / secs.clamp(min=dt), torch.full_like(secs, math.nan))
    out = {f"{REWARD_PREFIX}{name}": rate(v) for name, v in sums.items()}
    total = sum(sums.values()) if sums else torch.zeros_like(secs)
    out[f"{REWARD_PREFIX}total"] = rate(total)
    return out


def _speed_stats(speed: torch.Tensor) -> dict:
    """Mean and std of climbing speeds (m/s, NaN = no climb) in m/s and in body lengths per second."""
    from legged_ladder.robots.anymal_d import BODY_LENGTH_M

    speed = speed[~speed.isnan()]
    mean = float(speed.mean()) if len(speed) else None
    std = float(speed.std()) if len(speed) > 1 else None
    per_body = lambda v: None if v is None else v / BODY_LENGTH_M
    return {
        "mean": mean,
        "std": std,
        "n": int(len(speed)),
        "mean_body_lengths_s": per_body(mean),
        "std_body_lengths_s": per_body(std),
    }


# per-agent shares of the unresolved time, summarized per cell over its failures (why a cell is low)
FAILURE_SHARES = ("front_feet_under_rung1_share", "stalled_share", "front_foot_up_share", "hind_foot_up_share")
# and those summarized per cell over every agent: the time beyond each IPO limit
VIOLATION_SHARES = tuple(f"violation_{name}_share" for name in COST_NAMES)
# each cell's success is also given per ladder length, in bins of this width (m) from the protocol's shortest
# length rounded down: a teacher whose curriculum has not drawn long ladders yet fails on them alone
LENGTH_BIN_M = 0.5


def length_bins(lengths_m: tuple[float, float]) -> list[tuple[float, float]]:
    """[(from, to)] bins of LENGTH_BIN_M that cover the protocol's length range."""
    lo = math.floor(lengths_m[0] / LENGTH_BIN_M + 1e-9) * LENGTH_BIN_M
    n = max(1, math.ceil((lengths_m[1] - lo) / LENGTH_BIN_M - 1e-9))
    return [(round(lo + k * LENGTH_BIN_M, 3), round(lo + (k + 1) * LENGTH_BIN_M, 3)) for k in range(n)]


def _by_length(success: torch.Tensor, length: torch.Tensor, p: Protocol) -> list[dict]:
    """A cell's agents and success rate per length bin (the last bin includes its upper edge)."""
    bins, rows = length_bins(p.lengths_m), []
    for k, (lo, hi) in enumerate(bins):
        last = k == len(bins) - 1
        inside = (length >= lo) & ((length <= hi) if last else (length < hi))
        rows.append(
            {
                "from_m": lo,
                "to_m": hi,
                "agents": int(inside.sum()),
                "success_rate": _mean_or_none(success[inside].float()),
            }
        )
    return rows


def summarize(results: dict[str, torch.Tensor], p: Protocol) -> dict:
    """Per-cell success rate (also per LENGTH_BIN_M of ladder length), failure counts, climbing speed and the
    failures' FAILURE_SHARES, and means."""
    cells, trap = [], results.get("started_in_trap")
    for c, (theta, radius) in enumerate(p.cells):
        mask = results["cell"] == c
        outcome = results["outcome"][mask]
        cell = {
            "theta_deg": theta,
            "radius_cm": radius,
            "agents": int(mask.sum()),
            "success_rate": float((outcome == 0).float().mean()),
            "failures": {name: int((outcome == k + 1).sum()) for k, name in enumerate(FAILURES)},
            # the agents that started in the trap (run_protocol's results say which) and their success alone
            "trap_starts": int(trap[mask].sum()) if trap is not None else 0,
            "trap_success_rate": _mean_or_none((outcome == 0)[trap[mask]].float()) if trap is not None else None,
            # with the protocol's hang_s: the agents that tipped over before the policy took over (they fail)
            "hang_lost": int(results["ended_in_hang"][mask].sum()) if "ended_in_hang" in results else 0,
            "climb_speed_m_s": _speed_stats(results["climb_speed_m_s"][mask]),
        }
        if "feet_up_at_end" in results:
            # the failures that timed out on the ladder by their feet off the floor at the end: [0, 1, 2, 3, 4]
            stood = results["feet_up_at_end"][mask][outcome == OUTCOMES.index("timed_out_on_ladder")]
            cell["timed_out_on_ladder_by_feet_up"] = torch.bincount(stood, minlength=5)[:5].tolist()
        if "length_m" in results:
            cell["success_by_length"] = _by_length(outcome == 0, results["length_m"][mask], p)
        for name in FAILURE_SHARES:
            cell[f"{name}_failures"] = _mean_or_none(results[name][mask][outcome != 0]) if name in results else None
        for name in VIOLATION_SHARES:
            cell[name] = _mean_or_none(results[name][mask]) if name in results else None
        if f"{REWARD_PREFIX}total" in results:
            cell["reward_per_s_by_outcome"] = reward_medians(results, mask)
        cells.append(cell)
    return {
        "mean_success_rate": sum(c["success_rate"] for c in cells) / len(cells),
        "cells": cells,
        "climb_speed_m_s": _speed_stats(results["climb_speed_m_s"]),
        "noise_free": p.noise_free,
    }


def reward_medians(results: dict[str, torch.Tensor], mask: torch.Tensor | None = None) -> dict:
    """{outcome: {"agents": k, term: median reward per second}} over the masked (default: all) agents with counted
    steps, for each outcome that occurs (run_protocol with reward_terms_from_s). Medians per column: the terms'
    need not add up to the total's."""
    names = [k for k in results if k.startswith(REWARD_PREFIX)]
    counted = ~results[f"{REWARD_PREFIX}total"].isnan()
    if mask is not None:
        counted &= mask
    out = {}
    for k, outcome in enumerate(OUTCOMES):
        sel = counted & (results["outcome"] == k)
        if sel.any():
            rates = {n[len(REWARD_PREFIX) :]: round(float(results[n][sel].quantile(0.5)), 4) for n in names}
            out[outcome] = {"agents": int(sel.sum()), **rates}
    return out


def _mean_or_none(x: torch.Tensor):
    return round(float(x.mean()), 3) if len(x) else None


def _grid(summary: dict, p: Protocol) -> torch.Tensor:
    return torch.tensor([c["success_rate"] for c in summary["cells"]]).reshape(len(p.thetas_deg), len(p.radii_cm))


def _draw(ax, grid: torch.Tensor, p: Protocol, title: str, signed: bool = False):
    """One theta x radius panel in percent (signed: a difference, on a diverging scale)."""
    vmin, cmap = (-100, "coolwarm") if signed else (0, "viridis")
    im = ax.imshow(100 * grid.numpy(), vmin=vmin, vmax=100, cmap=cmap, origin="lower", aspect="auto")
    for i in range(grid.shape[0]):
        for j in range(grid.shape[1]):
            dark = abs(grid[i, j]) < 0.6 if not signed else abs(grid[i, j]) > 0.6
            ax.text(
                j,
                i,
                f"{100 * grid[i, j]:+.0f}" if signed else f"{100 * grid[i, j]:.0f}",
                ha="center",
                va="center",
                color="w" if dark else "k",
            )
    ax.set_xticks(range(len(p.radii_cm)), [f"{r:g}" for r in p.radii_cm])
    ax.set_yticks(range(len(p.thetas_deg)), [f"{t:g}" for t in p.thetas_deg])
    ax.set_xlabel("rung radius (cm)")
    ax.set_ylabel("ladder inclination (deg)")
    ax.set_title(title, fontsize=9)
    return im


def _figure(ncols: int, p: Protocol):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    width = max(5.0, 1.2 * len(p.radii_cm) + 2)
    return plt, plt.subplots(1, ncols, figsize=(width * ncols, 0.8 * len(p.thetas_deg) + 1.5), squeeze=False)


def heatmap(summary: dict, p: Protocol, path, title: str = "") -> None:
    """Success rate per cell (theta x rung radius), as the paper's Fig. 5."""
    plt, (fig, axes) = _figure(1, p)
    im = _draw(
        axes[0, 0], _grid(summary, p), p, title or f"success (%), mean {100 * summary['mean_success_rate']:.1f}%"
    )
    fig.colorbar(im, ax=axes[0, 0], label="success (%)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def compare_heatmaps(a: dict, b: dict, p: Protocol, path, labels: tuple[str, str]) -> None:
    """Both grids and their difference (a - b, percentage points) side by side."""
    plt, (fig, axes) = _figure(3, p)
    ga, gb = _grid(a, p), _grid(b, p)
    for ax, grid, label, s in ((axes[0, 0], ga, labels[0], a), (axes[0, 1], gb, labels[1], b)):
        fig.colorbar(_draw(ax, grid, p, f"{label}: mean {100 * s['mean_success_rate']:.1f}%"), ax=ax)
    fig.colorbar(_draw(axes[0, 2], ga - gb, p, "difference (points)", signed=True), ax=axes[0, 2])
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


@dataclass
class Perturbation:
    """The paper's rope-pull test (Fig. 6-7): during a climb of one ladder, a pull on the front-left foot,
    then one on the base, each a constant force (world frame, N) over a window of time (s)."""

    theta_deg: float = 80.0
    radius_cm: float = 2.5
    length_m: float = 2.0
    duration_s: float = 12.0
    foot_force_n: tuple[float, float, float] = (-60.0, 0.0, 0.0)  # away from the ladder
    foot_window_s: tuple[float, float] = (3.0, 4.0)
    base_force_n: tuple[float, float, float] = (-150.0, 0.0, 0.0)
    base_window_s: tuple[float, float] = (7.0, 8.0)


PERTURB_COLUMNS = (
    "t_s",
    "pull_foot_x_n",
    "pull_base_x_n",
    "lf_contact_fx_n",
    "lf_contact_fy_n",
    "lf_contact_fz_n",
    "base_x_m",
    "base_y_m",
    "base_z_m",
    "roll_rad",
    "pitch_rad",
    "yaw_rad",
)


def run_perturbation(env, policy, q: Perturbation, progress: bool = True) -> torch.Tensor:
    """Rolls out agent 0 (all agents share the ladder) with the two pulls; returns [steps, PERTURB_COLUMNS]."""
    from legged_ladder.terrain.ladder import LadderParams, stack_params
    from legged_ladder.utils.math import quat_to_mat

    n, dev = env.num_envs, env.device
    r = q.radius_cm / 100.0
    lad = LadderParams(
        length_m=q.length_m,
        theta_deg=q.theta_deg,
        width_m=1.1,
        spacing_m=0.3,
        rung_major_m=r,
        rung_minor_m=r,
        platform_gap_m=max(min_platform_clearance_m(q.theta_deg), 0.1),
    )
    env.terrain.fix_ladders(stack_params([lad] * n, dev))
    env.reset_worlds(torch.arange(n, device=dev))
    reset_ended(policy, torch.ones(n, dtype=torch.bool, device=dev))  # a recurrent policy forgets any earlier run
    obs = env.get_observations()
    foot_f, base_f = torch.tensor(q.foot_force_n, device=dev), torch.tensor(q.base_force_n, device=dev)
    rows, steps = [], int(math.ceil(q.duration_s / env.dt))
    with torch.no_grad():  # not inference_mode: the env stays usable (in place) afterwards
        for t in range(steps):
            now = t * env.dt
            on_foot = q.foot_window_s[0] <= now < q.foot_window_s[1]
            on_base = q.base_window_s[0] <= now < q.base_window_s[1]
            env.external_force_feet[0, 0] = foot_f if on_foot else 0.0  # LF is the first foot
            env.external_wrench_base[0, :3] = base_f if on_base else 0.0
            env.external_wrench_base[0, 3:] = 0.0
            obs, _, dones, _ = env.step(policy(obs))
            reset_ended(policy, dones)
            m = quat_to_mat(env.robot.base_quat[:1])[0]
            roll, pitch = torch.atan2(m[2, 1], m[2, 2]), torch.asin(-m[2, 0].clamp(-1, 1))
            yaw = torch.atan2(m[1, 0], m[0, 0])
            rows.append(
                torch.stack(
                    [
                        torch.tensor(now + env.dt, device=dev),
                        foot_f[0] * on_foot,
                        base_f[0] * on_base,
                        *env.robot.foot_contact_force[0, 0],
                        *env.robot.base_pos[0],
                        roll,
                        pitch,
                        yaw,
                    ]
                ).cpu()
            )
            if progress and t % max(1, steps // 20) == 0:
                print(f"\r  perturbation: {t + 1}/{steps} steps", end="", file=sys.stderr)
            if bool(dones[0]):
                break
    if progress:
        print(file=sys.stderr)
    env.terrain.fix_ladders(None)
    return torch.stack(rows)


def perturbation_plots(series: torch.Tensor, q: Perturbation, out_dir) -> list:
    """foot_force.png (the front-left foot's contact force) and base.png (base position and orientation),
    the pull windows shaded; returns the paths."""
    import matplotlib

    matplotlib.use("Agg")
    from pathlib import Path

    import matplotlib.pyplot as plt

    out = Path(out_dir)
    col = {name: series[:, i].numpy() for i, name in enumerate(PERTURB_COLUMNS)}
    paths = []
    for name, groups in (
        ("foot_force.png", [("force on the LF foot (N)", ("lf_contact_fx_n", "lf_contact_fy_n", "lf_contact_fz_n"))]),
        (
            "base.png",
            [
                ("base position (m)", ("base_x_m", "base_y_m", "base_z_m")),
                ("base orientation (rad)", ("roll_rad", "pitch_rad", "yaw_rad")),
            ],
        ),
    ):
        fig, axes = plt.subplots(len(groups), 1, figsize=(8, 2.6 * len(groups)), squeeze=False)
        for ax, (label, names) in zip(axes[:, 0], groups):
            for key in names:
                ax.plot(col["t_s"], col[key], label=key)
            for lo, hi, what in ((*q.foot_window_s, "foot pull"), (*q.base_window_s, "base pull")):
                ax.axvspan(lo, hi, color="0.85", zorder=0)
                ax.text(lo, ax.get_ylim()[1], what, fontsize=7, va="top")
            ax.set_ylabel(label)
            ax.legend(fontsize=7, loc="lower right")
        axes[-1, 0].set_xlabel("time (s)")
        fig.suptitle(f"rope pulls during a {q.theta_deg:g} deg climb", fontsize=9)
        fig.tight_layout()
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        paths.append(out / name)
    return paths
