"""Goal-reaching legged env on the batched MuJoCo-Warp sim, implementing rsl-rl 5.5's VecEnv.

Every world spawns its robot at its own origin (worlds never interact, so no env grid is needed) and
commands a random goal position and heading; the terrain sample of each world lives in batched model
fields. Rewards are the functions of ``envs/mdp/rewards.py`` enabled by a non-zero ``cfg.rewards.scales.<name>``
and multiplied by the policy dt; observation terms are the functions of ``envs/mdp/observations.py``, listed
with their sizes in the class's ``POLICY_OBS``/``PRIVILEGED_OBS``/... (the documented order of each group).
"""

from __future__ import annotations

import dataclasses
import math
import types
import warnings

import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from legged_ladder.actuators import PDActuator, PDConfig
from legged_ladder.envs import domain_rand
from legged_ladder.envs.base_config import LeggedEnvCfg
from legged_ladder.envs.goals import sample_goals
from legged_ladder.envs.mdp import OBSERVATIONS, REWARDS
from legged_ladder.envs.mdp.rewards import STEP_UP_MIN_SUPPORT_N, foot_height_gain
from legged_ladder.envs.state import RobotSensors, RobotState
from legged_ladder.robots import anymal_d
from legged_ladder.sim import SimConfig, Simulator
from legged_ladder.terrain.generator import GEOM_FIELDS, TerrainGenerator
from legged_ladder.utils.config import revalidate
from legged_ladder.utils.math import (
    quat_from_yaw,
    quat_rotate_inverse,
    wrap_to_pi,
)

TERMINATION_ANGLE_RAD = math.radians(100.0)


class LeggedEnv(VecEnv):
    """ANYmal D walking to goals on flat ground and rough boxes/slopes (task ``anymal_d_rough``)."""

    # (name, size): concatenated in this order into the "policy" and "privileged" observation groups
    POLICY_OBS = (
        ("goal_direction", 3),  # unit vector base -> goal, base frame
        ("goal_distance", 1),  # |p_goal| (m), clipped to normalization.goal_distance_clip_m
        ("heading_error", 2),  # sin, cos of (psi_goal - psi_b)
        ("projected_gravity", 3),  # unit gravity direction, base frame
        ("base_lin_vel", 3),  # base velocity, base frame (m/s) x normalization.lin_vel
        ("base_ang_vel", 3),  # base angular velocity, base frame (rad/s) x normalization.ang_vel
        ("joint_pos", 12),  # q - q_default (rad)
        ("joint_vel", 12),  # qd (rad/s) x normalization.joint_vel
        ("actions", 12),  # last actions
        ("standing_mode", 1),  # 1 within goal_radius_m of the goal
    )
    PRIVILEGED_OBS = (
        ("foot_contact", 4),
        ("foot_contact_force", 12),  # N x normalization.contact_force, world frame, on the foot
        ("leg_contact", 8),  # thighs then shanks
        ("base_contact", 1),
        ("foot_friction", 4),
        ("added_base_mass", 1),  # kg
        ("external_wrench_base", 6),  # N, Nm x normalization.external_force, world frame
        ("terrain_flat", 1),
    )
    GROUPS = (("policy", "POLICY_OBS"), ("privileged", "PRIVILEGED_OBS"))  # (group, its term list)

    def __init__(self, cfg: LeggedEnvCfg):
        # the config's own checks again: a config edited in code after it was built skips the override path's
        revalidate(cfg)
        self.cfg = cfg
        self.num_envs = int(cfg.env.num_envs)
        if self.num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {self.num_envs}")
        self.num_actions = 12
        self._build_sim()
        self.device = self.sim.device
        self.gen = torch.Generator(device=self.device).manual_seed(int(cfg.env.seed))
        self.dt = self.sim.dt
        self.max_episode_length = int(math.ceil(cfg.env.episode_length_s / self.dt))
        after = cfg.env.end_after_goal_s
        self.end_after_goal_steps = None if after is None else max(1, round(after / self.dt))
        self._init_buffers()
        self._prepare_rewards()
        domain_rand.randomize_model_params(self)
        self.reset_worlds(torch.arange(self.num_envs, device=self.device))

    # ------------------------------------------------------------------------------------- building
    def _build_spec(self):
        """The MjSpec of robot + terrain geoms; subclasses add their own terrain here."""
        spec = anymal_d.build_spec(self.cfg.asset.foot, ground=True)
        self.terrain.add_geoms(spec)
        return spec

    def _sim_config(self) -> SimConfig:
        s = self.cfg.sim
        batched = ("geom_friction", "body_mass") + GEOM_FIELDS
        return SimConfig(
            num_envs=self.num_envs,
            device=s.device,
            decimation=self.cfg.control.decimation,
            nconmax=s.nconmax,
            njmax=s.njmax,
            batched_fields=batched,
            use_graph=s.use_graph,
            broadphase=s.broadphase,
        )

    def _build_sim(self) -> None:
        c = self.cfg.control
        if c.actuator == "pd":
            actuator = PDActuator(PDConfig(c.stiffness_nm_per_rad, c.damping_nms_per_rad, anymal_d.TORQUE_LIMIT_NM))
        elif c.actuator == "net":
            from legged_ladder.actuators.net import DEFAULT_NET, NetActuator

            actuator = NetActuator(c.actuator_net_path or DEFAULT_NET, anymal_d.TORQUE_LIMIT_NM)
        else:
            raise ValueError(f"unknown control.actuator {c.actuator!r}; available: ['pd', 'net']")
        self.terrain = TerrainGenerator(self.cfg.terrain, self.num_envs, int(self.cfg.env.seed))
        self.mjm = self._build_spec().compile()
        self.sim = Simulator(self.mjm, self._sim_config(), actuator=actuator)
        init, cmd = self.cfg.init_state, self.cfg.commands
        self.standing_base_height_m = anymal_d.standing_base_height_m(self.mjm)
        self.spawn_base_height_m = (
            self.standing_base_height_m + init.spawn_clearance_m if init.base_height_m is None else init.base_height_m
        )
        self.goal_base_height_m = (
            self.standing_base_height_m if cmd.goal_base_height_m is None else cmd.goal_base_height_m
        )
        sim = self.sim
        self.sensors = RobotSensors(sim)
        self.base_id, self.foot_ids = self.sensors.base_id, self.sensors.foot_ids
        self.foot_geom_ids = [i for i in range(self.mjm.ngeom) if self.mjm.geom_bodyid[i] in self.foot_ids.tolist()]
        self.foot_geom_body = torch.tensor(
            [self.foot_ids.tolist().index(self.mjm.geom_bodyid[i]) for i in self.foot_geom_ids], device=sim.device
        )
        self.terrain.bind(sim, torch.Generator(device=sim.device).manual_seed(int(self.cfg.env.seed) + 1))

    def _init_buffers(self) -> None:
        n, dev = self.num_envs, self.device
        z = lambda *s: torch.zeros(*s, device=dev)
        self.default_joint_pos = torch.tensor(anymal_d.default_joint_pos(), dtype=torch.float32, device=dev)
        self.actions = z(n, 12)
        self.q_target = self.default_joint_pos.repeat(n, 1)
        self.last_q_target = self.q_target.clone()
        self.last_last_q_target = self.q_target.clone()
        self.last_joint_vel = z(n, 12)
        self.joint_acc = z(n, 12)
        self.episode_length_buf = torch.zeros(n, dtype=torch.long, device=dev)
        # steps simulated in this episode; less than episode_length_buf when the runner started the episode
        # at a random length (rsl-rl's init_at_random_ep_len): such a cut episode is not scored by the curriculum
        self.episode_steps = torch.zeros(n, dtype=torch.long, device=dev)
        self.reset_buf = torch.ones(n, dtype=torch.bool, device=dev)
        self.bad_buf = torch.zeros(n, dtype=torch.bool, device=dev)
        self.tipped_buf = torch.zeros(n, dtype=torch.bool, device=dev)
        self.time_out_buf = torch.zeros(n, dtype=torch.bool, device=dev)
        self.goal_pos_w = z(n, 3)
        self.goal_yaw = z(n)
        self.goal_reached_ever = torch.zeros(n, dtype=torch.bool, device=dev)
        self.steps_since_goal = torch.zeros(n, dtype=torch.long, device=dev)  # 1 in the step it was reached
        self.goal_dist = z(n)
        self.start_goal_dist = z(n)
        self.start_base_z = z(n)  # base height at the episode's start (m)
        self.max_base_z = z(n)  # highest base height so far this episode (m): the climb the curriculum scores
        # each foot's highest height standing this episode (NaN: the next state read, the start's, sets it; the step_up
        # term's ratchet, rewards.py), its first standing height (the hind feet's rise is logged: do they mount?) and
        # the height the feet gained in this step (m); followed while something reads them (_track_foot_heights)
        self.foot_best_z = torch.full((n, 4), math.nan, device=dev)
        self.foot_first_z = torch.full((n, 4), math.nan, device=dev)
        # FOOT_BODIES follow LEGS; a tensor index (a Python list index is a host copy with a wait, per call on CUDA)
        self.hind_feet = torch.tensor([anymal_d.LEGS.index(leg) for leg in ("LH", "RH")], device=dev)
        self.step_up_foot_weight = torch.ones(4, device=dev)
        self.step_up_foot_weight[self.hind_feet] = self.cfg.rewards.step_up_hind_weight
        self.foot_step_up_m = z(n)
        # rewards.stall_window_s > 0: the base positions of the last window's steps (a ring, refilled with the start
        # position on reset) and how far the base moved over that window (m), which the stalling term reads
        window_s = self.cfg.rewards.stall_window_s
        self.stall_window_steps = max(1, round(window_s / self.dt)) if window_s > 0 else 0
        self._stall_ring = z(self.stall_window_steps, n, 3) if window_s > 0 else None
        self._stall_slot = 0  # the ring's oldest entry (a Python int: no device read)
        self.base_moved_window_m = z(n)
        self.foot_friction = torch.ones(n, 4, device=dev)
        self.added_base_mass = z(n)
        self.external_wrench_base = z(n, 6)
        self.external_force_feet = z(n, 4, 3)
        self.bad_world_resets = torch.zeros((), dtype=torch.long, device=dev)
        self._bad_check = [0, 0]  # steps since the last check, bad_world_resets then
        self.keep_final_observations = False  # also observe finished episodes before auto-reset (costs a pass)
        self.extras: dict = {"log": {}}

    def _prepare_rewards(self) -> None:
        scales = (
            dataclasses.asdict(self.cfg.rewards.scales)
            if dataclasses.is_dataclass(self.cfg.rewards.scales)
            else dict(self.cfg.rewards.scales)
        )
        self.reward_scales, self.reward_functions = {}, {}
        for name, scale in scales.items():
            if scale == 0:
                continue
            if name not in REWARDS:
                raise ValueError(
                    f"reward scale {name!r} names no term of envs/mdp/rewards.py; known: {sorted(REWARDS)}"
                )
            self.reward_scales[name] = float(scale) * self.dt
            self.reward_functions[name] = REWARDS[name]
        # the terms side by side ([num_envs, terms], columns in the order of reward_scales): a step adds, logs
        # and clears all of them in one op each (a GPU step is bound by the host's kernel launches)
        self._scale_row = torch.tensor(list(self.reward_scales.values()), device=self.device)
        self.reward_scales = types.MappingProxyType(self.reward_scales)  # read-only: the row above is what acts
        self._episode_sum_table = torch.zeros(self.num_envs, len(self.reward_scales), device=self.device)
        # the standing feet's heights are followed only where something reads them: the step_up term, and the hind
        # feet's rise logged on ladder worlds (hind_foot_rise_m); a rough-only run without the term skips the ops
        self._track_foot_heights = "step_up" in self.reward_scales or self.terrain.has_ladders

    # -------------------------------------------------------------------------------------- VecEnv
    def get_observations(self) -> TensorDict:
        return self.obs

    def step(self, actions: torch.Tensor):
        clip = self.cfg.normalization.clip_actions
        if actions.shape != (self.num_envs, self.num_actions):
            raise ValueError(
                f"actions must have shape ({self.num_envs}, {self.num_actions}), got {tuple(actions.shape)}"
            )
        self.actions = actions.to(self.device).clamp(-clip, clip)
        self.last_last_q_target = self.last_q_target
        self.last_q_target = self.q_target
        self.q_target = self.default_joint_pos + self.cfg.control.action_scale * self.actions
        self.sim.q_target[:] = self.q_target
        self._apply_forces()
        health = self.sim.step()
        self.bad_buf = health.bad  # worlds whose state overflowed or went NaN: they earn 0 and are reset
        self.episode_length_buf += 1
        self.episode_steps += 1
        self._update_state()
        self._advance_state()
        domain_rand.push_robots(self)
        self._check_termination(health.bad)
        self._warn_on_bad_worlds()
        rewards = self._compute_rewards()
        self.extras = {"log": {}}
        env_ids = self.reset_buf.nonzero(as_tuple=False).flatten()
        if len(env_ids):
            if self.keep_final_observations:  # the last observation of the finished episodes (gymnasium)
                self._compute_observations()
                self.extras["final_obs"] = self.obs.clone()
            self.reset_idx(env_ids)
            self._update_state()  # re-read the sim (idempotent for the worlds that did not reset)
            self._advance_state(env_ids)  # the others advanced their histories once already this step
        self._compute_observations()
        self.extras["time_outs"] = self.time_out_buf.clone()
        return self.obs, rewards, self.reset_buf.clone(), self.extras

    def _apply_forces(self) -> None:
        """Writes this step's applied forces (world frame) into the sim before it steps."""
        domain_rand.apply_external_wrenches(self)

    # ------------------------------------------------------------------------------- state & resets
    def _update_state(self) -> None:
        """Reads the robot's state (``self.robot``, see ``envs/state.py`` for which fields are live views of
        the sim's memory) and the goal in its frame. Idempotent: it runs again after resets, for all worlds;
        whatever accumulates over steps belongs in ``_advance_state``. (Not quite for the contacts: the reset's
        forward pass recomputes every world's contacts and sensors at its state after the step, so a foot at
        the contact threshold can read otherwise than in the step's last substep, which the air times used.)"""
        self.robot = r = RobotState.read(self.sim, self.sensors, self.cfg.env.base_yaw)
        self.p_goal_b = quat_rotate_inverse(r.base_quat, self.goal_pos_w - r.base_pos)
        self.goal_dist = self.p_goal_b.norm(dim=-1)
        self.goal_dir_b = self.p_goal_b / self.goal_dist.clamp(min=1e-6)[:, None]
        self.heading_error = wrap_to_pi(self.goal_yaw - r.base_yaw)
        self.at_goal = self.goal_dist < self.cfg.commands.goal_radius_m
        self.goal_reached_ever |= self.at_goal
        self._update_terrain_flat()

    def _update_terrain_flat(self) -> None:
        """delta_f: here the world's flag (rough-type worlds without boxes); LadderEnv makes it local."""
        self.terrain_flat = self.terrain.flat

    def _advance_state(self, env_ids: torch.Tensor | None = None) -> None:
        """Advances what accumulates over policy steps (finite differences, histories, episode maxima) by
        one step: for all worlds after the sim step (``env_ids`` None), and once more for the worlds that
        were just reset, to start their histories from the fresh state."""
        ids = slice(None) if env_ids is None else env_ids
        self.joint_acc[ids] = (self.robot.joint_vel[ids] - self.last_joint_vel[ids]) / self.dt
        self.last_joint_vel[ids] = self.robot.joint_vel[ids]
        higher = torch.fmax(self.max_base_z[ids], self.robot.base_pos[ids, 2])
        self.max_base_z[ids] = torch.where(self.bad_buf[ids], self.max_base_z[ids], higher)  # a blown-up world's
        # state is garbage (or NaN): it must not count as climbing
        if self._track_foot_heights:
            z_feet = self.sim.xpos[:, self.foot_ids, 2][ids]
            standing = self.robot.foot_contact_force[ids][..., 2] >= STEP_UP_MIN_SUPPORT_N
            gain, best = foot_height_gain(self.foot_best_z[ids], z_feet, standing, self.step_up_foot_weight)
            ok = ~self.bad_buf[ids]
            self.foot_step_up_m[ids] = torch.where(ok, gain, 0.0)
            self.foot_best_z[ids] = torch.where(ok[:, None], best, self.foot_best_z[ids])
            first = self.foot_first_z[ids]
            self.foot_first_z[ids] = torch.where(first.isnan() & standing & ok[:, None], z_feet, first)
        if self._stall_ring is not None:
            if env_ids is None:  # one step on: the displacement over the window, then this step replaces the oldest
                oldest = self._stall_ring[self._stall_slot]
                self.base_moved_window_m = (self.robot.base_pos - oldest).norm(dim=-1)
                self._stall_ring[self._stall_slot] = self.robot.base_pos
                self._stall_slot = (self._stall_slot + 1) % self.stall_window_steps
            else:  # a fresh episode: its window starts at the start position
                self._stall_ring[:, env_ids] = self.robot.base_pos[env_ids]
                self.base_moved_window_m[env_ids] = 0.0
        if self.end_after_goal_steps is not None:  # counted only where env.end_after_goal_s reads it
            since = self.steps_since_goal[ids]
            self.steps_since_goal[ids] = torch.where(self.goal_reached_ever[ids], since + 1, 0)

    def _check_termination(self, bad_worlds: torch.Tensor) -> None:
        tipped = self.robot.inclination > TERMINATION_ANGLE_RAD  # beyond 100 deg of pitch or roll
        self.time_out_buf = self.episode_length_buf >= self.max_episode_length
        if self.end_after_goal_steps is not None:
            self.time_out_buf |= self.steps_since_goal > self.end_after_goal_steps
        self.bad_world_resets += bad_worlds.sum()
        self.reset_buf = tipped | self.time_out_buf | bad_worlds
        self.time_out_buf &= ~(tipped | bad_worlds)
        self.tipped_buf = tipped

    BAD_WORLD_CHECK_STEPS = 50

    def _warn_on_bad_worlds(self) -> None:
        """Every 50 steps: a warning when more than sim.bad_world_warn_share of the world-steps blew up
        (their state overflowed or went NaN; they are reset and earn nothing, but training suffers)."""
        self._bad_check[0] += 1
        if self._bad_check[0] < self.BAD_WORLD_CHECK_STEPS:
            return
        total = int(self.bad_world_resets)
        new, steps = total - self._bad_check[1], self._bad_check[0]
        self._bad_check[:] = [0, total]
        share = new / (steps * self.num_envs)
        if share > self.cfg.sim.bad_world_warn_share:
            warnings.warn(
                f"{new} worlds blew up (state overflow or NaN) in the last {steps} steps, {share:.2%} of "
                f"world-steps: they were reset; check pushes, external forces, gains and sim.njmax/nconmax",
                RuntimeWarning,
                stacklevel=2,
            )

    def _spawn_states(self, env_ids: torch.Tensor, yaw: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        s, m = self.cfg.init_state, len(env_ids)
        rand = lambda *sh: torch.rand(*sh, device=self.device, generator=self.gen) * 2 - 1
        qpos = torch.zeros(m, self.sim.nq, device=self.device)
        qpos[:, 2] = self.spawn_base_height_m
        if not s.random_yaw:
            yaw = torch.zeros(m, device=self.device)
        qpos[:, 3:7] = quat_from_yaw(yaw)
        qpos[:, 7:] = self.default_joint_pos + s.joint_pos_noise_rad * rand(m, 12)
        qvel = torch.zeros(m, self.sim.nv, device=self.device)
        qvel[:, :3] = s.base_lin_vel_noise_m_s * rand(m, 3)
        qvel[:, 3:6] = s.base_ang_vel_noise_rad_s * rand(m, 3)
        return qpos, qvel

    def reset_idx(self, env_ids: torch.Tensor) -> None:
        """Logs the finished episodes of ``env_ids``, then samples new goals, terrain and spawn states."""
        if len(env_ids) == 0:
            return
        self._end_episodes(env_ids)
        self._begin_episodes(env_ids)
        self.sim.apply_staged_resets()

    def _begin_episodes(self, env_ids: torch.Tensor) -> None:
        """New goals, terrain and spawn states for ``env_ids`` (their episodes were ended already)."""
        # from the terrain's random stream, as the terrain samples: a world's terrain and goal share one seed
        c = self.cfg.commands
        goals = sample_goals(len(env_ids), c.goal_distance_m, self.goal_base_height_m, self.terrain.uniform)
        self.terrain.reset(env_ids, goals, self._terrain_progress(env_ids))  # a world's type may move its goal
        self.goal_pos_w[env_ids], self.goal_yaw[env_ids] = goals.pos_w, goals.yaw
        qpos, qvel = self._spawn_states(env_ids, goals.spawn_yaw)
        self._start_episodes(env_ids, qpos, qvel)

    def _terrain_progress(self, env_ids: torch.Tensor) -> torch.Tensor:
        """The difficulty in [0, 1] of the terrain that new episodes of ``env_ids`` get: their curriculum levels."""
        return self.terrain.curriculum.progress(env_ids)

    def reset_worlds(self, env_ids: torch.Tensor) -> None:
        """Resets ``env_ids`` outside ``step`` (new episodes, terrain and goals) and brings their state,
        histories and the observations up to date, as ``step`` does after its auto-reset."""
        self.reset_idx(env_ids)
        self._update_state()
        self._advance_state(env_ids)
        self._compute_observations()

    def _end_episodes(self, env_ids: torch.Tensor) -> None:
        """Logs the finished episodes and scores them for the curriculum."""
        self._log_episodes(env_ids)
        # the very first reset ends no episode; a cut one (started at a random length) does not say how
        # well the robot does at its level, so promoting or demoting on it would undo a resumed curriculum
        scored = self._scored(env_ids)
        self.terrain.end_episodes(
            env_ids,
            self.goal_reached_ever[env_ids],
            self.goal_dist[env_ids],
            self.start_goal_dist[env_ids],
            self.height_gained(env_ids),
            scored,
        )

    def _from_the_start(self, env_ids: torch.Tensor) -> torch.Tensor:
        """Which ending episodes began at the task's start (the per-type metrics count only these)."""
        return torch.ones(len(env_ids), dtype=torch.bool, device=self.device)

    def _scored(self, env_ids: torch.Tensor) -> torch.Tensor:
        """Which ending episodes the curriculum scores: those simulated from their start."""
        steps = self.episode_steps[env_ids]
        return (steps > 0) & (steps == self.episode_length_buf[env_ids]) & ~self.bad_buf[env_ids]

    def height_gained(self, env_ids: torch.Tensor) -> torch.Tensor:
        """The most the base rose above its start height in the current episode of ``env_ids`` (m)."""
        return self.max_base_z[env_ids] - self.start_base_z[env_ids]

    def hind_foot_rise_m(self, env_ids: torch.Tensor) -> torch.Tensor:
        """How far the higher hind foot stood above where it first stood this episode (m; 0 if it never stood):
        on a ladder, whether the hind legs mount (a teacher can top short ladders on its front feet alone)."""
        rise = self.foot_best_z[env_ids][:, self.hind_feet] - self.foot_first_z[env_ids][:, self.hind_feet]
        return rise.nan_to_num(0.0).amax(-1)

    def _start_episodes(
        self, env_ids: torch.Tensor, qpos: torch.Tensor, qvel: torch.Tensor, start_z: torch.Tensor | None = None
    ) -> None:
        """Puts the worlds into their start states (staged: ``reset_idx`` applies all of a step's resets
        at once) and clears the per-episode buffers. ``start_z`` [m]: the base height their climbs count from
        (default: the start state's)."""
        self.sim.stage_reset(env_ids, qpos, qvel)
        domain_rand.sample_external_wrenches(self, env_ids)
        self.actions[env_ids] = 0.0
        for buf in (self.q_target, self.last_q_target, self.last_last_q_target):
            buf[env_ids] = qpos[:, 7:]
        self.last_joint_vel[env_ids] = qvel[:, 6:]
        self.episode_length_buf[env_ids] = 0
        self.episode_steps[env_ids] = 0
        self.goal_reached_ever[env_ids] = False
        self.steps_since_goal[env_ids] = 0
        self.start_goal_dist[env_ids] = (self.goal_pos_w[env_ids, :2] - qpos[:, :2]).norm(dim=-1)
        self.start_base_z[env_ids] = qpos[:, 2] if start_z is None else start_z
        self.max_base_z[env_ids] = qpos[:, 2]
        self.foot_best_z[env_ids] = math.nan  # the fresh state's foot heights set it (step_up)
        self.foot_first_z[env_ids] = math.nan
        self._episode_sum_table[env_ids] = 0.0

    def _log_episodes(self, env_ids: torch.Tensor) -> None:
        log = self.extras.setdefault("log", {})
        means = self._episode_sum_table[env_ids].mean(0) / self.cfg.env.episode_length_s
        for name, mean in zip(self.reward_scales, means.unbind()):
            log[f"Episode_Reward/{name}"] = mean
        reached = self.goal_reached_ever[env_ids].float()
        log["Metrics/goal_reached"] = reached.mean()
        if len(self.terrain.built) > 1:  # the same split by world type (a key is absent when none ended)
            full = self._from_the_start(env_ids)
            ended, reached = env_ids[full], reached[full]
            rates = {  # per type, in the same split
                "goal_reached": reached,
                "tipped": self.tipped_buf[ended].float(),
                "hind_foot_rise_m": self.hind_foot_rise_m(ended),
            }
            for key, value in self.terrain.episode_metrics(ended, reached, self.height_gained(ended), rates).items():
                log[f"Metrics/{key}"] = value
        log["Metrics/final_goal_distance_m"] = self.goal_dist[env_ids].mean()
        log.update(self.terrain.stats())
        log["Sim/bad_world_resets"] = self.bad_world_resets.float()

    # ---------------------------------------------------------------------------- rewards & obs
    def _reward_scales_now(self) -> torch.Tensor:
        """The scales (times dt) that multiply the raw terms: [terms], or [num_envs, terms] where they differ
        by world (LadderEnv)."""
        return self._scale_row

    def _compute_rewards(self) -> torch.Tensor:
        if not self.reward_functions:  # every scale 0
            self.reward_terms = {}
            return torch.zeros(self.num_envs, device=self.device)
        raw = torch.stack([fn(self) for fn in self.reward_functions.values()], 1)
        terms = torch.where(self.bad_buf[:, None], 0.0, raw * self._reward_scales_now())  # a bad world's state is NaN
        self._episode_sum_table += terms
        self.reward_terms = dict(zip(self.reward_functions, terms.unbind(1)))  # this step's scaled terms by name
        total = terms.sum(1)
        if self.cfg.rewards.only_positive_rewards:
            total.clamp_(min=0.0)
        return total

    def _noise_per_term(self) -> dict[str, float]:
        """Uniform noise amplitude of the noisy policy terms (in observation units, i.e. scaled)."""
        nz, nm = self.cfg.noise, self.cfg.normalization
        return {
            "projected_gravity": nz.gravity,
            "base_lin_vel": nz.lin_vel * nm.lin_vel,
            "base_ang_vel": nz.ang_vel * nm.ang_vel,
            "joint_pos": nz.joint_pos * nm.joint_pos,
            "joint_vel": nz.joint_vel * nm.joint_vel,
        }

    def _noise_scales(self) -> torch.Tensor:
        """Noise amplitude per policy observation entry."""
        per_term = self._noise_per_term()
        return (
            torch.cat([torch.full((size,), per_term.get(name, 0.0)) for name, size in self.POLICY_OBS]).to(self.device)
            * self.cfg.noise.noise_level
        )

    def _group(self, terms) -> torch.Tensor:
        parts = []
        for name, size in terms:
            term = OBSERVATIONS.get(name)
            if term is None:
                raise KeyError(
                    f"observation term {name!r} is not in envs/mdp/observations.py; known: {sorted(OBSERVATIONS)}"
                )
            value = term(self)
            if value.shape[-1] != size:
                raise RuntimeError(f"observation term {name!r} has size {value.shape[-1]}, documented {size}")
            parts.append(value)
        return torch.cat(parts, -1)

    def _compute_observations(self) -> None:
        """One TensorDict group per entry of GROUPS; noise on the "policy" group only."""
        clip = self.cfg.normalization.clip_observations
        groups = self._observation_groups()
        if self.cfg.noise.add_noise:
            if not hasattr(self, "_noise_vec"):
                self._noise_vec = self._noise_scales()
            u = torch.rand(groups["policy"].shape, device=self.device, generator=self.gen)  # seeded with the env
            groups["policy"] = groups["policy"] + (u * 2 - 1) * self._noise_vec
        self.obs = TensorDict(
            {k: v.clamp(-clip, clip) for k, v in groups.items()}, batch_size=[self.num_envs], device=self.device
        )

    def _observation_groups(self) -> dict[str, torch.Tensor]:
        """Every group of GROUPS from its terms (a subclass may derive some groups from others)."""
        return {group: self._group(getattr(self, attr)) for group, attr in self.GROUPS}

    def observation_layout(self) -> dict[str, list[tuple[str, int, int]]]:
        """{group: [(term, start, size), ...]}: the documented order of every observation group (of this env: a
        size can follow its config, e.g. the height scan's grid)."""
        layout = {}
        for group, attr in self.GROUPS:
            start, rows = 0, []
            for name, size in getattr(self, attr):
                rows.append((name, start, size))
                start += size
            layout[group] = rows
        return layout

    # ------------------------------------------------------------------------ checkpointed state
    def state_dict(self) -> dict:
        """Env state that must survive --resume: the terrain curriculum."""
        return {"terrain": self.terrain.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        """Restores the curricula, then starts every world's episode anew on its restored level: the terrain
        drawn when the env was built is that of levels 0..terrain.initial_max_level, on which a resumed run's
        first episodes, play.py and the benches would otherwise go on. The episodes this cuts are not scored
        (the restored levels stay) and none restarts from its previous state."""
        self._load_curricula(state)
        self.episode_steps[:] = 0  # unscored (_scored)
        self.episode_length_buf[:] = 0  # a first reset: no "previous episode" starts
        self.reset_worlds(torch.arange(self.num_envs, device=self.device))

    def _load_curricula(self, state: dict) -> None:
        self.terrain.load_state_dict(state["terrain"])
