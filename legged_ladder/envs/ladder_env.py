"""The paper's ladder teacher env: goal reaching on rough terrain and ladders with privileged observations.

Observation groups (the documented order is ``LadderEnv.POLICY_OBS`` etc.; sizes checked at run time):
  policy      o_p: goal direction and distance, heading error, gravity, joint positions, joint velocity
              and joint position tracking error at 0, -0.02, -0.04 s, standing-mode flag
  imu         o_i^H: the last 8 IMU samples at 400 Hz (linear acceleration, angular velocity), oldest first
  height_scan o_e: 2 x 1 m at 10 cm around the robot, terrain height relative to the base
  privileged  s_p: contacts, foot forces, friction, external wrenches, added mass, foot air time, foot
              positions, ladder state s_l and ladder pose p_l
  base_velocity  exact base linear and angular velocity: not in the paper and not used by the default
              teacher; add it to ``train.obs_groups`` for ablations
Per-step IPO constraint costs (joint position, velocity, torque limit violations) are returned in
``extras["costs"]`` ([num_envs, 3], column names in ``COST_NAMES``).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import torch

from legged_ladder.envs import domain_rand
from legged_ladder.envs.components import EpisodeSnapshot, ImuHistory
from legged_ladder.envs.ladder_config import RUNG_KNEE_FLIPS
from legged_ladder.envs.legged_env import LeggedEnv
from legged_ladder.envs.mdp.costs import COST_NAMES, constraint_costs
from legged_ladder.envs.start_bank import StartBank
from legged_ladder.robots import anymal_d
from legged_ladder.robots.leg_ik import SagittalLegIK
from legged_ladder.terrain.curriculum import TerrainCurriculum
from legged_ladder.terrain.height_scan import HeightScanner
from legged_ladder.terrain.ladder import (
    LONG_CLIMB_MIN_LENGTH_M,
    PAPER_MIN_THETA_DEG,
    VERTICAL_MIN_THETA_DEG,
    climbed_too_little,
    front_feet_under_rung,
)
from legged_ladder.utils.math import quat_from_yaw_pitch, quat_rotate_inverse

# the kinds of start of an episode (LadderEnv.start_kinds): from the paper's start (the full climbs), a staircase,
# the rungs, the trap at the foot, a start bank, or unplaced (a ladder drawn for a rung or trap start that took none)
START_KINDS = ("full", "start", "rung_start", "trap_start", "bank_start", "unplaced")


class LadderEnv(LeggedEnv):
    POLICY_OBS = (
        ("goal_direction", 3),
        ("goal_distance", 1),
        ("heading_error", 2),
        ("projected_gravity", 3),
        ("joint_pos", 12),
        ("joint_vel_history", 36),  # qd at 0, -0.02, -0.04 s (x normalization.joint_vel)
        ("tracking_error_history", 36),  # q* - q at 0, -0.02, -0.04 s
        ("standing_mode", 1),
    )
    IMU_OBS = (("imu_history", 48),)  # 8 x (acc m/s^2 x normalization.imu_acc, gyro rad/s x .ang_vel)
    # terrain z - base z (m), clipped to +-normalization.height_scan_clip_m; 231 points on the paper's grid, an env
    # of another grid (height_scan_size_m, height_scan_resolution_m) documents its own count
    HEIGHT_OBS = (("height_scan", 231),)
    PRIVILEGED_OBS = (
        ("body_contact", 13),  # base, 4 thighs, 4 shanks, 4 feet
        ("foot_contact_force", 12),
        ("foot_friction", 4),
        ("external_wrench_base", 6),
        ("external_force_feet", 12),  # N x normalization.external_force
        ("added_base_mass", 1),
        ("foot_air_time", 4),  # s
        ("foot_pos_base", 12),  # m, base frame
        ("ladder_state", 6),  # present, L_theta, L_width, L_radius, L_space, rungs x normalization.ladder_rungs
        ("ladder_pose", 4),  # bottom rung position (base frame), relative yaw
    )
    # not in the paper (its teacher sees no base velocity): exact base velocities for ablations, used by no
    # network unless added to train.obs_groups (e.g. the critic's, for an asymmetric actor-critic)
    BASE_VELOCITY_OBS = (("base_lin_vel", 3), ("base_ang_vel", 3))  # base frame, x normalization.lin/ang_vel
    GROUPS = (
        ("policy", "POLICY_OBS"),
        ("imu", "IMU_OBS"),
        ("height_scan", "HEIGHT_OBS"),
        ("privileged", "PRIVILEGED_OBS"),
        ("base_velocity", "BASE_VELOCITY_OBS"),
    )

    # ------------------------------------------------------------------------------- building
    def _build_sim(self) -> None:
        super()._build_sim()
        self.imu = ImuHistory(self.sim)  # one sample per 400 Hz substep: control.decimation of them
        cfg = self.cfg
        self.height_scanner = HeightScanner(
            self.sim, *cfg.height_scan_size_m, cfg.height_scan_resolution_m, use_bvh=cfg.height_scan_bvh
        )
        self.HEIGHT_OBS = (("height_scan", self.height_scanner.num_rays),)  # documented by the config's grid
        hx, hy = self.cfg.flat_footprint_half_m
        pts = self.height_scanner.points_b
        self._footprint = ((pts[:, 0].abs() <= hx + 1e-6) & (pts[:, 1].abs() <= hy + 1e-6)).nonzero().flatten()
        c = self.cfg.constraints
        lower, upper = anymal_d.soft_joint_limits(c.joint_pos_lower_rad, c.joint_pos_upper_rad)
        self.soft_pos_lower = torch.tensor(lower, dtype=torch.float32, device=self.sim.device)
        self.soft_pos_upper = torch.tensor(upper, dtype=torch.float32, device=self.sim.device)
        self.leg_ik = SagittalLegIK(self.mjm, self.sim.device)
        self.sole_offset_m = self._sole_offset_m()
        self.hook_pocket = self._hook_pocket()
        self.trap_profile = self._trap_profile()
        shanks = [i for i in range(self.mjm.ngeom) if self.mjm.body(self.mjm.geom_bodyid[i]).name.endswith("_SHANK")]
        collide = [i for i in shanks if self.mjm.geom_contype[i] or self.mjm.geom_conaffinity[i]]
        self.shank_radius_m = float(max(self.mjm.geom_size[i][0] for i in collide))  # (capsules: size[0])

    def front_feet_in_trap(self, env_ids: torch.Tensor | None = None) -> torch.Tensor:
        """[m] whether a front foot is under rung 1 now (``front_feet_under_rung``: the trap at the foot); only
        meaningful on ladder worlds."""
        ids = slice(None) if env_ids is None else env_ids
        lad = self.terrain.ladder.params
        feet = self.sim.xpos[ids][:, self.foot_ids]
        near_x, bottom_z = lad.rung1_near_x()[ids], lad.rung1_bottom_z()[ids]
        return front_feet_under_rung(feet[..., 0], feet[..., 2] - self.sole_offset_m, near_x, bottom_z)

    def _sole_offset_m(self) -> float:
        """How far the lowest point of the foot geoms lies below the foot centre in the default stance (a
        ray cast up at each foot, on CPU MuJoCo): the foot centre's height above the ground it stands on."""
        mjm = self.mjm
        data = mujoco.MjData(mjm)
        data.qpos[:7] = [0.0, 0.0, 5.0, 1.0, 0.0, 0.0, 0.0]
        data.qpos[7:] = anymal_d.default_joint_pos()
        mujoco.mj_forward(mjm, data)
        offsets, geom = [], np.zeros(1, dtype=np.int32)
        for body in self.foot_ids.tolist():
            below = data.xpos[body] - np.array([0.0, 0.0, 0.3])
            dist = mujoco.mj_ray(mjm, data, below, np.array([0.0, 0.0, 1.0]), None, 0, -1, geom)
            if dist < 0 or mjm.geom_bodyid[geom[0]] != body:
                raise RuntimeError(f"no foot geom found below foot body {mjm.body(body).name}")
            offsets.append(0.3 - dist)
        return float(max(offsets))

    def _trap_profile(self) -> tuple[torch.Tensor, torch.Tensor, float]:
        """The collision geoms of the base and the front legs in the default pose as sagittal capsules (base
        frame x, z; the base at the origin), for placing trap starts clear of the rungs: (ends [P, 2, 2], radii
        [P], the geoms' largest |y| (m)). A capsule is itself, a box its x extent thickened by its half height
        (its x-z section lies inside), any other geom (the hook's hulls, the ball) a point thickened by its
        bounding radius. The hind legs stand a body length behind rung 1 and are not checked."""
        mjm = self.mjm
        data = mujoco.MjData(mjm)
        data.qpos[:7] = [0.0, 0.0, 5.0, 1.0, 0.0, 0.0, 0.0]
        data.qpos[7:] = anymal_d.default_joint_pos()
        mujoco.mj_forward(mjm, data)
        front = {i for i in range(mjm.nbody) if mjm.body(i).name[:2] in ("LF", "RF")} | {self.base_id}
        ends, radii, y_max = [], [], 0.0
        for g in range(mjm.ngeom):
            if mjm.geom_bodyid[g] not in front or not (mjm.geom_contype[g] or mjm.geom_conaffinity[g]):
                continue
            pos, rot, size = data.geom_xpos[g] - [0.0, 0.0, 5.0], data.geom_xmat[g].reshape(3, 3), mjm.geom_size[g]
            kind = mjm.geom_type[g]
            if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
                half, radius = rot[:, 2] * size[1], size[0]
            elif kind == mujoco.mjtGeom.mjGEOM_BOX and abs(rot[2, 2]) > 1 - 1e-6:
                half, radius = rot[:, 0] * size[0], size[2]
            else:
                half, radius = np.zeros(3), mjm.geom_rbound[g]
            ends.append([(pos - half)[[0, 2]], (pos + half)[[0, 2]]])
            radii.append(radius)
            y_max = max(y_max, abs(pos[1]) + np.abs(half[1]) + radius)
        t = lambda v: torch.tensor(np.array(v), dtype=torch.float32, device=self.sim.device)
        return t(ends), t(radii), y_max

    def _init_buffers(self) -> None:
        super()._init_buffers()
        default = self.default_joint_pos.reshape(4, 3)  # the default stance's foot centres (base x, z) [4, 2]
        self.default_stance_xz = self.leg_ik.forward(default[:, 1], default[:, 2])
        n, dev = self.num_envs, self.device
        # made once, not at each rung start: a host list copied to the GPU, or a boolean mask used as an index,
        # waits for the queued kernels
        self.front_legs = torch.tensor([leg[1] == "F" for leg in anymal_d.LEGS], device=dev)  # [4], LEGS order
        stance_x = self.default_stance_xz[:, 0]
        self.stance_span_m = stance_x[self.front_legs].mean() - stance_x[~self.front_legs].mean()  # front - hind feet
        # a trap start's stance (_trap_base_x, trap_starts), read to the host once: the front feet's mean x in the
        # base frame, and the foot centres' and the base's heights standing on the floor
        self.trap_front_x_m = float(stance_x[self.front_legs].mean())
        self.trap_foot_z_m = self.sole_offset_m + self.cfg.ladder_starts.foot_clearance_m
        self.trap_base_z_m = self.trap_foot_z_m - float(self.default_stance_xz[:, 1].mean())
        self._rung_knee_signs = {
            name: self.leg_ik.knee_sign
            * torch.tensor([-1.0 if leg in legs else 1.0 for leg in anymal_d.LEGS], device=dev)
            for name, legs in RUNG_KNEE_FLIPS.items()
        }
        self.joint_vel_hist = torch.zeros(n, 3, 12, device=dev)  # [:, 0] now, [:, 1] -0.02 s, [:, 2] -0.04 s
        self.tracking_err_hist = torch.zeros(n, 3, 12, device=dev)
        self.foot_air_time = torch.zeros(n, 4, device=dev)
        self.snapshot = EpisodeSnapshot(n, self.sim.nq, self.sim.nv, self.max_episode_length, dev, self.gen)
        self.costs = torch.zeros(n, len(COST_NAMES), device=dev)
        self.terrain_flat = torch.zeros(n, dtype=torch.bool, device=dev)  # set with each height scan
        self.started_on_ladder = torch.zeros(n, dtype=torch.bool, device=dev)  # this episode: a ladder start
        self.started_on_stairs = torch.zeros(n, dtype=torch.bool, device=dev)  # of them, a staircase start
        self.started_on_rungs = torch.zeros(n, dtype=torch.bool, device=dev)  # of them, a rung start
        self.rung_knees_flipped = torch.zeros(n, dtype=torch.bool, device=dev)  # of them, with all knees flipped
        self.rung_dismount = torch.zeros(n, dtype=torch.bool, device=dev)  # of them, a dismount start
        self.started_in_trap = torch.zeros(n, dtype=torch.bool, device=dev)  # of them, a trap start
        # of them, drawn for a rung start on a ladder of rung_progress that takes none: started before it
        self.started_unplaced = torch.zeros(n, dtype=torch.bool, device=dev)
        self.start_draw = torch.ones(n, device=dev)  # with rung/trap_progress: the draw that picks a start kind
        # of them, a bank start (ladder_starts.bank_prob), and the base height its recorded episode began at
        self.started_from_bank = torch.zeros(n, dtype=torch.bool, device=dev)
        self.bank_start_z = torch.zeros(n, device=dev)
        self.assisted = self._draw_assisted(n)  # this episode: the helping hand may act (ladder_assist.world_share)
        self.start_bank = None
        s = self.cfg.ladder_starts
        if s.bank_prob > 0 and self.terrain.has_ladders:
            self.start_bank = StartBank.load(s.bank_file, dev, self.sim.nq, self.sim.nv)
            self.terrain.ladder.bank_ladders = self.start_bank.ladders
        self.rung_curriculum = self._make_rung_curriculum()
        cur = self.terrain.curriculum  # the world types are fixed and their sizes known on the host
        self.num_ladder_worlds = cur.type_counts[cur.names.index("ladder")] if self.terrain.has_ladders else 0
        self.violation_steps = torch.zeros(n, len(COST_NAMES), device=dev)  # this episode's steps with cost > 0

    def _make_rung_curriculum(self) -> TerrainCurriculum | None:
        """The rung starts' angle levels (ladder_starts.rung_angle_curriculum), one per world, the terrain
        curriculum's split and bounds, starting at each world's ladder level; None when off."""
        if not (self.cfg.ladder_starts.rung_angle_curriculum and self.terrain.has_ladders):
            return None
        self.terrain.ladder.angle_progress = torch.full((self.num_envs,), math.nan, device=self.device)
        return self.terrain.curriculum.with_own_levels()

    # --------------------------------------------------------------------------------- state
    def _update_state(self) -> None:
        super()._update_state()
        # feet and base from the same instant: xpos/xquat come from the last substep's kinematics, one
        # substep older than qpos (base_pos), so mixing them would offset the feet by up to ~6 mm
        base = self.base_id
        foot_pos = self.sim.xpos[:, self.foot_ids] - self.sim.xpos[:, base, None]
        self.foot_pos_b = quat_rotate_inverse(self.sim.xquat[:, base, None].expand(-1, 4, -1), foot_pos)

    def _advance_state(self, env_ids: torch.Tensor | None = None) -> None:
        super()._advance_state(env_ids)
        ids = slice(None) if env_ids is None else env_ids
        qd = self.robot.joint_vel[ids]
        self.joint_vel_hist[ids] = torch.cat([qd[:, None], self.joint_vel_hist[ids, :2]], 1)
        err = (self.q_target[ids] - self.robot.joint_pos[ids])[:, None]
        self.tracking_err_hist[ids] = torch.cat([err, self.tracking_err_hist[ids, :2]], 1)
        contact = self.robot.foot_contact[ids]
        air = self.foot_air_time[ids]
        self.foot_air_time[ids] = torch.where(contact, torch.zeros_like(air), air + self.dt)
        if env_ids is not None:
            return  # fresh episodes: no snapshot at step 0
        # one state per episode (at a random step) for the paper's "start from the previous episode"
        self.snapshot.maybe_take(self.episode_length_buf, self.robot.base_contact, self.sim.qpos, self.sim.qvel)

    def _apply_forces(self) -> None:
        super()._apply_forces()
        if self.cfg.ladder_assist.active:
            self.sim.xfrc_applied[:, self.base_id, :3] += self.ladder_assist_force()

    def ladder_assist_force(self) -> torch.Tensor:
        """[N, 3] the helping hand of ``cfg.ladder_assist`` on the base now (world frame, N; LadderAssistSection),
        zero where it does not act: rough worlds, ladders shallower than its min_theta_deg, the robot before or
        mounting the ladder (fewer than min_feet_up foot centres min_foot_height_m above the floor, z = 0), past
        it (the base beyond the platform's near edge: on the platform the pull toward the ladder would push it to
        the goal) and episodes not drawn for it (world_share)."""
        a = self.cfg.ladder_assist
        if not self.terrain.has_ladders:
            return torch.zeros(self.num_envs, 3, device=self.device)
        lad = self.terrain.ladder
        d = lad.params.direction  # (cos theta, 0, sin theta): up the ladder
        into = torch.stack([d[:, 2], d[:, 1], -d[:, 0]], -1)  # -n: that direction turned down 90 deg about y
        mass_kg = float(self.mjm.body_subtreemass[self.base_id]) + self.added_base_mass
        weight_n = mass_kg * -float(self.mjm.opt.gravity[2])
        force = weight_n[:, None] * a.into_ladder_fraction * into
        force[:, 2] += weight_n * a.lift_fraction
        on_ladder = (self.sim.xpos[:, self.foot_ids, 2] >= a.min_foot_height_m).sum(1) >= a.min_feet_up
        on_ladder &= self.sim.qpos[:, 0] < lad.params.platform_edge_x()
        acts = self.terrain.is_ladder & lad.present & (lad.params.theta_deg >= a.min_theta_deg) & on_ladder
        return torch.where((acts & self.assisted)[:, None], force, 0.0)

    def _draw_assisted(self, m: int) -> torch.Tensor:
        """[m] which of m fresh episodes the helping hand may act in: ladder_assist.world_share of them (all, and no
        random draw, unless the share splits them). An episode resumed from its world's earlier state keeps that
        episode's draw, so an unhelped episode never starts where a helped one climbed to."""
        if not self.cfg.ladder_assist.split:
            return torch.ones(m, dtype=torch.bool, device=self.device)
        return torch.rand(m, device=self.device, generator=self.gen) < self.cfg.ladder_assist.world_share

    def step(self, actions: torch.Tensor):
        obs, rew, dones, extras = super().step(actions)
        extras["costs"] = self._step_costs
        extras["cost_names"] = COST_NAMES
        self._log_start_kinds(extras["log"])
        return obs, rew, dones, extras

    def start_kinds(self) -> torch.Tensor:
        """[len(START_KINDS), num_envs] bool: how each world's episode began, one kind per world (rough worlds:
        "full"). "unplaced": a ladder of rung_progress or trap_progress that took no such start (begun before it)."""
        special = torch.stack(
            [self.started_on_stairs, self.started_on_rungs, self.started_in_trap, self.started_from_bank]
        )
        unplaced = self.started_on_ladder & ~special.any(0)
        return torch.cat([(~self.started_on_ladder)[None], special, unplaced[None]])

    def _log_start_kinds(self, log: dict) -> None:
        """Metrics/step_share_ladder_<kind>: the share of the ladder worlds whose episode began as START_KINDS
        says, each step; rsl-rl's logger averages a key over the iteration's steps, so it logs the share of the
        iteration's ladder steps that each kind of start takes (the ladder worlds are fixed). No host wait."""
        if not self.num_ladder_worlds:
            return
        shares = (self.start_kinds() & self.terrain.is_ladder).sum(-1) / self.num_ladder_worlds
        for name, share in zip(START_KINDS, shares):
            log[f"Metrics/step_share_ladder_{name}"] = share

    def _prepare_rewards(self) -> None:
        super()._prepare_rewards()
        self._scale_table = None  # the scales per world where ladder worlds' differ (rewards.termination_on_ladders)
        on_ladders = self.cfg.rewards.termination_on_ladders
        if on_ladders is None:
            return
        if "termination" not in self.reward_scales:
            raise ValueError(
                f"rewards.termination_on_ladders={on_ladders} replaces the tip-over term's scale on ladder worlds, "
                "but rewards.scales.termination is 0 (the term is off): give rewards.scales.termination a "
                "non-zero scale for the rough worlds"
            )
        row = self._scale_row.clone()
        row[list(self.reward_scales).index("termination")] = float(on_ladders) * self.dt
        # [num_envs, terms], made once: the world types never change (TerrainCurriculum.load_state_dict)
        self._scale_table = torch.where(self.terrain.is_ladder[:, None], row, self._scale_row)

    def _reward_scales_now(self) -> torch.Tensor:
        return self._scale_row if self._scale_table is None else self._scale_table

    def _compute_rewards(self) -> torch.Tensor:
        # the step's costs, once per step from the state after the sim step (before the auto-reset: the
        # next step's are computed from that one); none for a bad (NaN) world
        self.costs = constraint_costs(self)
        self._step_costs = torch.where(self.bad_buf[:, None], 0.0, self.costs)
        self.violation_steps += (self._step_costs > 0).float()
        return super()._compute_rewards()

    def _log_episodes(self, env_ids: torch.Tensor) -> None:
        """Adds Metrics/violation_<cost>: the share of the ended episodes' steps that violate each limit (and
        on ladder worlds alone); with ladders, the staircase, rung and trap starts' goals apart and
        Metrics/ended_in_trap_ladder, the full climbs that end with a front foot under rung 1."""
        super()._log_episodes(env_ids)
        steps = self.episode_steps[env_ids].clamp(min=1).float()[:, None]  # simulated steps (violations counted)
        share = self.violation_steps[env_ids] / steps  # [m, costs]
        log = self.extras["log"]
        for name, r in zip(COST_NAMES, share.mean(0)):
            log[f"Metrics/violation_{name}"] = r
        if not self.terrain.has_ladders:
            return
        # the ladder worlds, the staircase starts and the rung starts among the ended: masked sums, their
        # counts read once (one host wait instead of two per group)
        rung_started = self.started_on_rungs[env_ids]
        masks = [self.terrain.is_ladder[env_ids], self.started_on_stairs[env_ids], rung_started]
        mixed = self.cfg.ladder_starts.rung_knees == "mixed"
        if mixed:  # the rung starts by their knees as well
            flipped = self.rung_knees_flipped[env_ids]
            masks += [rung_started & ~flipped, rung_started & flipped]
        # the rung starts on ladders of the paper's angles (60 deg and steeper), where no full climb has a goal yet
        masks.append(rung_started & (self.terrain.ladder.params.theta_deg[env_ids] >= PAPER_MIN_THETA_DEG))
        dismounts = self.cfg.ladder_starts.dismount_prob > 0
        if dismounts:  # the rung starts with the front feet on the platform
            masks.append(rung_started & self.rung_dismount[env_ids])
        trapped = self.cfg.ladder_starts.trap_prob > 0
        if trapped:  # the trap starts
            masks.append(self.started_in_trap[env_ids])
        banks = self.start_bank is not None
        if banks:  # the bank starts, last
            masks.append(self.started_from_bank[env_ids])
        # the full climbs (from the paper's start), those of them that end in the trap at the foot and those on
        # the paper's ladders (open, >= 1 m, >= 60 deg)
        full = masks[0] & self._from_the_start(env_ids)
        steep = full & self.terrain.ladder.paper_masks(env_ids)[2]
        ends = [full, full & self.front_feet_in_trap(env_ids), steep]
        help_ = self.cfg.ladder_assist
        unhelped = steep & ~self.assisted[env_ids] if help_.active else steep
        # the unhelped climbs that the platform cannot be reached on from the lowest rungs (LONG_CLIMB_MIN_LENGTH_M)
        ends.append(unhelped & (self.terrain.ladder.params.length_m[env_ids] >= LONG_CLIMB_MIN_LENGTH_M))
        # the unhelped full climbs at VERTICAL_MIN_THETA_DEG or steeper, of any length and staircases included
        vertical = full & (self.terrain.ladder.params.theta_deg[env_ids] >= VERTICAL_MIN_THETA_DEG)
        ends.append(vertical & ~self.assisted[env_ids] if help_.active else vertical)
        if help_.split:  # and those of the paper's ladders without the helping hand (ladder_assist.world_share)
            ends.append(unhelped)
        groups = torch.stack(masks + ends).float()  # [9-15, m]
        sums = groups.sum(-1).tolist()
        full_count, trapped_count, steep_count, long_count = sums[len(masks) : len(masks) + 4]
        if full_count:  # is the trap at the foot what the frontier fails on?
            log["Metrics/ended_in_trap_ladder"] = trapped_count / full_count
        if steep_count:  # do the hind legs mount the paper's ladders? (a front-foot climb tops only short ones)
            rise = groups[len(masks) + 2] @ self.hind_foot_rise_m(env_ids)
            log["Metrics/hind_foot_rise_m_ladder_steep"] = rise / steep_count
        goals = groups[len(masks) + 3 :] @ self.goal_reached_ever[env_ids].float()  # long, vertical (and unhelped)
        vertical_count = sums[len(masks) + 4]
        if not help_.active or help_.split:  # unhelped climbs exist: with the help split or off
            if long_count:
                log["Metrics/goal_reached_ladder_steep_long"] = goals[0] / long_count
            if vertical_count:
                log["Metrics/goal_reached_ladder_vertical"] = goals[1] / vertical_count
        if help_.split and sums[-1]:  # the climb the judge sees, while the help is taken away
            log["Metrics/goal_reached_ladder_steep_unhelped"] = goals[-1] / sums[-1]
        groups = groups[: len(masks)]
        on_ladder, started, *counts = sums[: len(masks)]
        reached = groups[1:] @ self.goal_reached_ever[env_ids].float()
        if on_ladder:  # do the soft joint ranges bind the climbing stances?
            for name, r in zip(COST_NAMES, groups[0] @ share / on_ladder):
                log[f"Metrics/violation_{name}_ladder"] = r
        if started:  # the staircase starts, apart from the full climbs (and from the rung starts)
            log["Metrics/goal_reached_ladder_start"] = reached[0] / started
        if self.cfg.ladder_starts.open_prob > 0 or trapped or banks:
            # the rung starts alone (and by knees, if mixed) and the trap starts: goals, and how they climb
            # before any goal comes: the most the base rose (m), the tip-over share
            outcome = torch.stack([self.height_gained(env_ids), self.tipped_buf[env_ids].float()], 1)  # [m, 2]
            names = ["rung_start"] + (["rung_start_stance_knees", "rung_start_flipped_knees"] if mixed else [])
            names += ["rung_start_steep"] + (["rung_start_dismount"] if dismounts else [])
            names += (["trap_start"] if trapped else []) + (["bank_start"] if banks else [])
            sums = groups[2:] @ outcome  # [groups, 2]: each start group's summed climb and tip-overs
            for name, count, goals, (climb, tipped) in zip(names, counts, reached[1:], sums):
                if count:
                    log[f"Metrics/goal_reached_ladder_{name}"] = goals / count
                    log[f"Metrics/climb_height_m_ladder_{name}"] = climb / count
                    log[f"Metrics/tipped_ladder_{name}"] = tipped / count
        if self.rung_curriculum is not None:
            log["Terrain/mean_level_ladder_rung_start"] = self.rung_curriculum.stats()["Terrain/mean_level_ladder"]

    def _start_episodes(self, env_ids, qpos, qvel, start_z=None) -> None:
        if start_z is None and self.start_bank is not None:  # a bank start's climb counts from its recorded start
            start_z = torch.where(self.started_from_bank[env_ids], self.bank_start_z[env_ids], qpos[:, 2])
        super()._start_episodes(env_ids, qpos, qvel, start_z)
        self.violation_steps[env_ids] = 0.0

    # -------------------------------------------------------------------------------- resets
    def reset_idx(self, env_ids: torch.Tensor) -> None:
        if len(env_ids) == 0:
            return
        dr = self.cfg.domain_rand
        first = self.episode_length_buf[env_ids].max() == 0
        resume = torch.zeros(len(env_ids), dtype=torch.bool, device=self.device)
        if not first and dr.resume_previous_state_prob > 0:
            resume = torch.rand(len(env_ids), device=self.device, generator=self.gen) < dr.resume_previous_state_prob
            resume &= self.snapshot.valid[env_ids]
        self._end_episodes(env_ids)  # once for all (logging the two groups apart overwrote the first's metrics)
        fresh, cont = env_ids[~resume], env_ids[resume]
        if self.cfg.ladder_assist.split:  # after the ended episodes were logged with theirs; a resumed one goes on
            self.assisted[fresh] = self._draw_assisted(len(fresh))  # with its draw (its state may be a helped one's)
        if len(fresh):
            self._begin_episodes(fresh)
        if len(cont):
            self._resume_previous_state(cont)
        self.sim.apply_staged_resets()  # fresh and resumed worlds in one reset
        self.snapshot.rearm(env_ids)
        self.joint_vel_hist[env_ids] = 0.0
        self.tracking_err_hist[env_ids] = 0.0
        self.foot_air_time[env_ids] = 0.0
        self.imu.clear(env_ids)

    def _starts_off_level(self) -> tuple[bool, bool]:
        """Whether rung starts (ladder_starts.rung_progress) and trap starts (trap_progress) get ladders of their
        own progress instead of their world's level: then the draw that picks a world's start kind is made with
        its terrain (``_terrain_progress``) and kept in start_draw for ``_spawn_states``."""
        s = self.cfg.ladder_starts
        return s.rung_progress is not None and s.open_prob > 0, s.trap_progress is not None and s.trap_prob > 0

    def _terrain_progress(self, env_ids: torch.Tensor) -> torch.Tensor:
        """The ladder worlds drawn for a rung start get a ladder of ladder_starts.rung_progress (when set)
        instead of their level's, those drawn for a trap start one of trap_progress (when set): their episodes
        are not scored, so their levels stay where they were."""
        progress = super()._terrain_progress(env_ids)
        s = self.cfg.ladder_starts
        rung_off, trap_off = self._starts_off_level()
        drawn_here = []  # the starts drawn with the terrain: they keep their ladders (no free angle)
        if (rung_off or trap_off) and self.terrain.has_ladders:
            draw = torch.rand(len(env_ids), device=self.device, generator=self.gen)
            self.start_draw[env_ids] = draw
            ladder = self.terrain.is_ladder[env_ids]
            if rung_off:
                chosen = ladder & (draw < s.open_prob)
                progress = torch.where(chosen, torch.full_like(progress, s.rung_progress), progress)
                if self.rung_curriculum is not None:  # their angle from their rung-start level
                    angle = self.rung_curriculum.progress(env_ids)
                    self.terrain.ladder.angle_progress[env_ids] = torch.where(chosen, angle, math.nan)
                drawn_here.append(chosen)
            if trap_off:
                trap = ladder & self._trap_drawn(draw)
                progress = torch.where(trap, torch.full_like(progress, s.trap_progress), progress)
                drawn_here.append(trap)
        if self.start_bank is not None:  # bank starts: the bank row whose ladder (and state) the world takes
            m = len(env_ids)
            banked = self.terrain.is_ladder[env_ids] & (
                torch.rand(m, device=self.device, generator=self.gen) < s.bank_prob
            )
            row = torch.randint(len(self.start_bank), (m,), device=self.device, generator=self.gen)
            self.terrain.ladder.bank_pick[env_ids] = torch.where(banked, row, -1)
            drawn_here.append(banked)
        if self.terrain.has_ladders and self.cfg.terrain.ladder.theta_free_share > 0:
            # free angles for the floor starts alone (the starts drawn at spawn skip free ladders: _spawn_states)
            ok = torch.ones(len(env_ids), dtype=torch.bool, device=self.device)
            for starts in drawn_here:
                ok &= ~starts
            self.terrain.ladder.free_ok[env_ids] = ok
        return progress

    def _rest_draw(self, draw: torch.Tensor) -> torch.Tensor:
        """The start draws (uniform in [0, 1)) of no rung start (draw >= open_prob) rescaled to [0, 1)."""
        open_prob = self.cfg.ladder_starts.open_prob
        return (draw - open_prob) / max(1.0 - open_prob, 1e-9)

    def _trap_drawn(self, draw: torch.Tensor) -> torch.Tensor:
        """Which start draws pick a trap start: of those that pick no rung start, the first trap_prob share."""
        s = self.cfg.ladder_starts
        return (draw >= s.open_prob) & (self._rest_draw(draw) < s.trap_prob)

    def _spawn_states(self, env_ids: torch.Tensor, yaw: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        qpos, qvel = super()._spawn_states(env_ids, yaw)
        pick = stairs = rungs = traps = unplaced = banked = torch.zeros(
            len(env_ids), dtype=torch.bool, device=self.device
        )
        s = self.cfg.ladder_starts
        if (s.prob > 0 or s.open_prob > 0 or s.trap_prob > 0 or s.bank_prob > 0) and self.terrain.has_ladders:
            lad = self.terrain.ladder
            on_ladder = self.terrain.is_ladder[env_ids] & lad.present[env_ids] & ~lad.theta_free[env_ids]  # (floor)
            if self.start_bank is not None:  # drawn with the terrain (_terrain_progress); no other start for them
                bank_row = lad.bank_pick[env_ids]
                banked = on_ladder & (bank_row >= 0)
                on_ladder = on_ladder & ~banked
            p = lad.params
            risers = p.risers[env_ids]
            rung_off, trap_off = self._starts_off_level()
            if rung_off or trap_off:  # drawn with the terrain (_terrain_progress): below open_prob a rung start
                draw = self.start_draw[env_ids]
            else:
                draw = torch.rand(len(env_ids), device=self.device, generator=self.gen)
            trap_drawn = self._trap_drawn(draw)
            if trap_off:  # the trap draws took open ladders: the riser ladders of the others draw their staircases anew
                stair_draw = torch.rand(len(env_ids), device=self.device, generator=self.gen)
                rung_drawn = (draw < s.open_prob) & rung_off  # (ladders of rung_progress: no staircase either)
                on_stairs = (stair_draw < s.prob) & ~trap_drawn & ~rung_drawn
            elif rung_off:  # below open_prob ladders of rung_progress; staircases from the rest
                on_stairs = (draw >= s.open_prob) & (self._rest_draw(draw) < s.prob)
            else:  # rung and trap starts need open ladders, staircases riser ones: the same draws serve all
                on_stairs = draw < s.prob
            stairs = on_ladder & risers & on_stairs
            steep_ok = (p.theta_deg[env_ids] <= s.rung_max_theta_deg) | self.pocket_holds(env_ids)
            fits = (p.num_rungs[env_ids] >= 2) & steep_ok
            rungs = on_ladder & ~risers & fits & (draw < s.open_prob)
            # a ladder of rung_progress that takes no rung start: its episode starts before it, unscored too
            unplaced = on_ladder & (draw < s.open_prob) & ~rungs & rung_off
            depth = None
            if s.trap_prob > 0:  # open ladders (of the world's level, or of trap_progress) where a trap start fits
                depth, fits_trap = self.trap_placements(env_ids)
                traps = on_ladder & ~risers & fits_trap & trap_drawn
            # a ladder of trap_progress that takes no trap start (risers, or no room): started before it, unscored
            trap_unplaced = on_ladder & trap_drawn & ~traps & trap_off
            self.rung_knees_flipped[env_ids] = self.rung_dismount[env_ids] = False  # (rung_starts sets its own)
            kinds = (stairs, rungs, traps)
            counts = torch.stack([k.sum() for k in kinds]).tolist()  # one host wait for every kind of start
            starts = (self.staircase_starts, self.rung_starts, self.trap_starts)
            extras = ((), (), (depth,))  # per-world arguments of each kind's start: the traps' drawn depths
            for count, chosen, start, extra in zip(counts, kinds, starts, extras):
                if count:
                    rows = torch.argsort((~chosen).byte(), stable=True)[:count]  # chosen's positions, in order
                    qpos[rows], qvel[rows] = start(env_ids[rows], *(a[rows] for a in extra))
            if self.start_bank is not None:
                row = bank_row.clamp(min=0)
                qpos = torch.where(banked[:, None], self.start_bank.qpos[row], qpos)
                qvel = torch.where(banked[:, None], self.start_bank.qvel[row], qvel)
                self.bank_start_z[env_ids] = self.start_bank.start_base_z[row]
                lad.bank_pick[env_ids] = -1
            pick = stairs | rungs | unplaced | traps | trap_unplaced | banked
        self.started_on_ladder[env_ids] = pick
        self.started_from_bank[env_ids] = banked
        self.started_on_stairs[env_ids], self.started_on_rungs[env_ids] = stairs, rungs
        self.started_in_trap[env_ids], self.started_unplaced[env_ids] = traps, unplaced
        return qpos, qvel

    def staircase_starts(self, env_ids: torch.Tensor, where: torch.Tensor | None = None):
        """Start states (qpos, qvel) on the staircases of riser ladder worlds ``env_ids``: the base at
        ``where`` in [0, 1] (default uniform) of the way from "front feet on the first tread" to "hind feet
        on the platform", pitched along the steps, each foot above its tread (see LadderStartSection), on its
        board where narrowed boards leave gaps."""
        s, m, dev = self.cfg.ladder_starts, len(env_ids), self.device
        rand = lambda: torch.rand(m, device=dev, generator=self.gen)
        lad = self.terrain.ladder
        treads = lad.tread_edges(env_ids)
        front, _, plat_edge, end = treads
        # the edges a foot keeps clear of: the first tread's, then where each tread's run ends (the next
        # tread, the platform), each with the gap that a narrowed board (riser_fade="narrow") leaves before it
        used = torch.isfinite(front)
        edges = torch.cat([front[:, :1], end], -1)  # [m, r + 1]
        riser_open = lad.params.riser_open[env_ids, None]
        open_run = torch.where(used, riser_open * (end - front), torch.zeros_like(end))
        gap = torch.cat([torch.zeros_like(front[:, :1]), open_run], -1)
        stance = self.default_stance_xz
        reach = stance[:, 0].max()
        lo = front[:, 0] - reach + s.edge_margin_m  # front feet on the first tread
        hi = plat_edge + reach + s.edge_margin_m  # hind feet on the platform
        u = rand() if where is None else where.to(dev).expand(m)
        base_x = lo + (hi - lo) * u
        pitch = torch.zeros(m, device=dev)
        max_pitch = math.radians(s.max_pitch_deg)
        for _ in range(3):  # the default stance's feet under the pitched base, then the pitch of their treads
            foot_x = base_x[:, None] + stance[None, :, 0] * torch.cos(pitch)[:, None]
            near = foot_x[..., None] - edges[:, None, :]  # [m, 4, r + 1]: foot x minus each edge x
            close = (near > -s.riser_gap_m - gap[:, None]) & (near < s.edge_margin_m)  # edge, gap or shank at riser
            shift = torch.where(close, s.edge_margin_m - near, torch.zeros_like(near)).sum(-1)
            foot_x = foot_x + shift  # onto the upper tread, clear of the edge
            h = lad.staircase_height(env_ids, foot_x, treads)
            rise = h[:, :2].mean(-1) - h[:, 2:].mean(-1)
            run = foot_x[:, :2].mean(-1) - foot_x[:, 2:].mean(-1)
            pitch = (s.pitch_fraction * torch.atan2(rise, run)).clamp(-max_pitch, max_pitch)
        foot_z = h + self.sole_offset_m + s.foot_clearance_m
        base_z = (foot_z - stance[None, :, 1]).mean(-1)
        return self._stance_state(base_x, base_z, pitch, foot_x, foot_z)

    def _pitched_leg_ik(self, base_x, base_z, c, sn, foot_x, foot_z, knee_sign=None):
        """(HFE, KFE) [..., m, 4] that put each leg's foot centre at the world (foot_x, foot_z) [m, 4] from a base at
        (base_x, base_z) [m] pitched nose up by the angle of cosine ``c``, sine ``sn`` [m, 1] (sagittal leg IK: the
        world offsets turned by -pitch about y into the base frame), knees bent as ``knee_sign`` says."""
        dx, dz = foot_x - base_x[:, None], foot_z - base_z[:, None]
        return self.leg_ik.inverse(torch.stack([dx * c + dz * sn, dz * c - dx * sn], -1), knee_sign=knee_sign)

    def _stance_state(
        self, base_x, base_z, pitch, foot_x, foot_z, yaw_deg=None, knee_sign=None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(qpos, qvel) at rest: the base at (base_x, base_z), pitched nose up by ``pitch`` (rad), each [m]; its
        yaw drawn within +-``yaw_deg`` (a number or [m]; default ladder_starts.yaw_deg), each leg's foot centre
        at (foot_x, foot_z) [m, 4] by sagittal leg IK (feet out of reach as close as the leg gets), the knees
        bent as ``knee_sign`` [4] or [m, 4] says (default: as standing)."""
        m, dev = len(base_x), self.device
        c, sn = torch.cos(pitch)[:, None], torch.sin(pitch)[:, None]
        hfe, kfe = self._pitched_leg_ik(base_x, base_z, c, sn, foot_x, foot_z, knee_sign)
        qpos = torch.zeros(m, self.sim.nq, device=dev)
        qpos[:, 0], qpos[:, 2] = base_x, base_z
        yaw_deg = self.cfg.ladder_starts.yaw_deg if yaw_deg is None else yaw_deg
        # a number or [m] (not torch.as_tensor of a number: on a GPU that copies from the host and waits)
        amp = torch.deg2rad(yaw_deg) if isinstance(yaw_deg, torch.Tensor) else math.radians(yaw_deg)
        yaw = (torch.rand(m, device=dev, generator=self.gen) * 2 - 1) * amp
        qpos[:, 3:7] = quat_from_yaw_pitch(yaw, -pitch)
        joints = torch.zeros(m, 4, 3, device=dev)
        joints[..., 1], joints[..., 2] = hfe, kfe
        qpos[:, 7:] = joints.flatten(1)
        return qpos, torch.zeros(m, self.sim.nv, device=dev)

    def rung_starts(self, env_ids: torch.Tensor, where: torch.Tensor | None = None, dismount=None):
        """Start states (qpos, qvel) in a mid-climb stance on open ladders ``env_ids`` (2 rungs or more):
        hind feet on a rung, front feet ``gap`` rungs higher (the rung spacing nearest the default stance's
        front-hind foot distance, at most the rungs above); ``where`` in [0, 1] (default:
        ladder_starts.rung_where, else uniform) picks the hind rung from the first to the highest that leaves
        the front feet a rung. A dismount start (``dismount`` [m] bool, default: drawn at
        ladder_starts.dismount_prob, recorded in ``rung_dismount``) puts the front feet on the platform's top
        instead, the hind feet on the highest rung a body length down the ladder from its top (or on the
        ladder_starts.dismount_hind_rung-th rung from the top), the base pitched as the ladder. Each sole sits
        ``foot_clearance_m`` above its rung's top (a hook drops onto it) or the platform, the base pitched
        ``rung_pitch_fraction`` of the slope between the footholds (sagittal leg IK), the knees bent as
        ``rung_knees`` says (on the platform, a front knee whose shank would meet its edge takes the other bend;
        ``rung_knees_flipped`` keeps the drawn one)."""
        s, m, dev = self.cfg.ladder_starts, len(env_ids), self.device
        sub = self.terrain.ladder.params.take(env_ids)
        n = sub.num_rungs
        if (n < 2).any():
            raise ValueError(f"rung starts need ladders of 2 rungs or more; worlds {env_ids[n < 2].tolist()} have 1")
        if dismount is None:
            dismount = torch.rand(m, device=dev, generator=self.gen) < s.dismount_prob if s.dismount_prob > 0 else False
        dismounts = dismount is not False  # (a Python False: no dismount, no draws or ops for one)
        dismount = torch.as_tensor(dismount, dtype=torch.bool, device=dev).expand(m)
        self.rung_dismount[env_ids] = dismount
        stance = self.default_stance_xz
        gap = torch.minimum((self.stance_span_m / sub.spacing_m).round().clamp(min=1).long(), n - 1)  # hind to front
        if where is None and s.rung_where is not None:
            where = torch.full((m,), s.rung_where, device=dev)
        u = torch.rand(m, device=dev, generator=self.gen) if where is None else where.to(dev).expand(m)
        hind = (u * (n - gap)).floor().long().clamp(max=n - 1 - gap)  # 0-based rungs; front = hind + gap < n
        if dismounts:  # the hind feet on the highest rung a body length (stance_span_m) down the ladder from its top
            body = ((sub.length_m - self.stance_span_m) / sub.spacing_m).floor().long() - 1  # 0-based
            top_hind = body if s.dismount_hind_rung is None else n - s.dismount_hind_rung
            hind = torch.where(dismount, torch.minimum(top_hind.clamp(min=0), n - 1), hind)
        axes = sub.rung_centers(self.terrain.ladder.max_rungs)[..., ::2]  # [m, R, 2] rung axes (x, z)
        rows = torch.arange(m, device=dev)
        hold_front, hold_hind = axes[rows, (hind + gap).clamp(max=axes.shape[1] - 1)], axes[rows, hind]
        if dismounts:
            lo, hi = s.dismount_past_edge_m
            past = lo + (hi - lo) * torch.rand(m, device=dev, generator=self.gen)
            on_top = torch.stack([sub.platform_edge_x() + past, sub.top()[:, 2]], -1)  # the front feet's platform spot
            hold_front = torch.where(dismount[:, None], on_top, hold_front)
        holds = torch.where(self.front_legs[None, :, None], hold_front[:, None], hold_hind[:, None])  # [m, 4, 2]
        rise = hold_front - hold_hind
        slope = torch.atan2(rise[:, 1], rise[:, 0])
        if dismounts:  # pitched as the ladder is (the line to the platform is flatter), as the top-outs land
            slope = torch.where(dismount, torch.deg2rad(sub.theta_deg), slope)
        pitch = (s.rung_pitch_fraction * slope).clamp(max=math.radians(s.rung_max_pitch_deg))
        (mx, mz), c, sn = stance.mean(0), torch.cos(pitch)[:, None], torch.sin(pitch)[:, None]

        def base_over(foot_x, foot_z):  # the base where the default stance's mean foot lands on the holds' mean
            return foot_x.mean(-1) - (mx * c[:, 0] - mz * sn[:, 0]), foot_z.mean(-1) - (mx * sn[:, 0] + mz * c[:, 0])

        knees = self.rung_knee_signs(env_ids)
        on_platform = dismount[:, None] & self.front_legs[None]  # [m, 4]: soles on the platform's top
        lift = sub.rung_minor_m[:, None] * ~on_platform + self.sole_offset_m + s.foot_clearance_m  # sole above
        foot_x, foot_z = holds[..., 0], holds[..., 1] + lift
        hooked = self.pocket_holds(env_ids)[:, None] & ~on_platform  # [m, 4]
        if hooked.any():  # (a host sync: only with rung_hold="pocket")
            # the foot centre where the hook's pocket centre (fixed in the foot frame, which turns with the shank:
            # base pitch and the leg's HFE + KFE) lies on the rung axis; two IK passes settle the shank angle
            (px, pz), _ = self.hook_pocket
            hook_x, hook_z = holds[..., 0], holds[..., 1]
            for _ in range(2):
                base_x, base_z = base_over(torch.where(hooked, hook_x, foot_x), torch.where(hooked, hook_z, foot_z))
                hfe, kfe = self._pitched_leg_ik(base_x, base_z, c, sn, hook_x, hook_z, knees)
                turn = hfe + kfe - pitch[:, None]  # foot frame -> world, about y (SagittalLegIK's convention)
                hook_x = holds[..., 0] - (px * torch.cos(turn) + pz * torch.sin(turn))
                hook_z = holds[..., 1] - (pz * torch.cos(turn) - px * torch.sin(turn))
            foot_x = torch.where(hooked, hook_x, foot_x)
            foot_z = torch.where(hooked, hook_z, foot_z)
        # no yaw on pocket holds: it would turn the feet's sideways offsets (~0.25 m) into errors along x far
        # beyond the pocket's few mm of clearance around the rung
        yaw_deg = torch.where(hooked.any(-1), 0.0, s.yaw_deg)
        base_x, base_z = base_over(foot_x, foot_z)
        # on steep ladders a front knee bent back (the standing pose's) lies below the platform's top, its shank
        # across the platform's near edge: a front knee whose shank comes closer than DISMOUNT_SHANK_CLEARANCE_M to
        # the platform bends the other way where that keeps it farther off
        if dismounts:
            bends = torch.stack([knees, -knees])  # both bends in one pass (half the host's launches)
            clear, other = self._shank_platform_clearance(sub, base_x, base_z, pitch, foot_x, foot_z, bends)
            flip = on_platform & (clear < self.DISMOUNT_SHANK_CLEARANCE_M) & (other > clear)
            knees = torch.where(flip, -knees, knees)
        return self._stance_state(base_x, base_z, pitch, foot_x, foot_z, yaw_deg=yaw_deg, knee_sign=knees)

    DISMOUNT_SHANK_CLEARANCE_M = 0.01  # a dismount start's front shanks keep this far from the platform
    SHANK_SAMPLES = 32  # points along a shank for its clearance (~1 cm apart)

    def _shank_platform_clearance(self, sub, base_x, base_z, pitch, foot_x, foot_z, knees) -> torch.Tensor:
        """[..., m, 4] how far (m; < 0: into it) each leg's shank keeps from the platform's box of ladders ``sub``
        in the sagittal plane: the segment knee -> foot centre (the foot targets [m, 4] reached by sagittal IK from
        the pitched base, knees bent as ``knees`` [..., m, 4]) at SHANK_SAMPLES points, less the shank capsule's
        radius."""
        c, sn = torch.cos(pitch)[:, None], torch.sin(pitch)[:, None]
        hfe, _ = self._pitched_leg_ik(base_x, base_z, c, sn, foot_x, foot_z, knees)
        knee_b = self.leg_ik.knee(hfe)  # base frame
        kx = base_x[:, None] + knee_b[..., 0] * c - knee_b[..., 1] * sn  # world (base frame nose up by pitch)
        kz = base_z[:, None] + knee_b[..., 0] * sn + knee_b[..., 1] * c
        t = torch.linspace(0.0, 1.0, self.SHANK_SAMPLES, device=self.device)
        x = (kx[..., None] + t * (foot_x - kx)[..., None]) - sub.platform_edge_x()[:, None, None]  # past the edge
        z = (kz[..., None] + t * (foot_z - kz)[..., None]) - sub.top()[:, 2, None, None]  # above the top
        outside = torch.hypot((-x).clamp(min=0), z.clamp(min=0))
        inside = -torch.minimum(x, -z)  # (negative depth: points in the box)
        dist = torch.where((x >= 0) & (z <= 0), inside, outside)
        return dist.min(-1).values - self.shank_radius_m

    # rungs that a trap start checks for clearance: the lowest four (higher ones lie above the base's top or
    # ahead of the front feet at every angle and spacing of LadderRanges)
    TRAP_RUNGS = 4
    TRAP_DEPTH_STEP_M = 0.01  # the depths tried per world: ladder_starts.trap_depth_m at this step

    def trap_placements(self, env_ids: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Where the trap starts of worlds ``env_ids`` can stand: (depth [m] m, fits [m] bool). depth is how
        far the front feet's centres lie past rung 1's near edge, drawn uniformly among the depths of
        ladder_starts.trap_depth_m (TRAP_DEPTH_STEP_M apart) at which the base's and front legs' capsules
        (``trap_profile``, default pose on the floor, yawed by up to ladder_starts.yaw_deg) clear the lowest
        TRAP_RUNGS rungs and the platform by trap_clearance_m; fits is False where no depth does."""
        s, dev = self.cfg.ladder_starts, self.device
        sub = self.terrain.ladder.params.take(env_ids)
        slots = min(self.TRAP_RUNGS, self.terrain.ladder.max_rungs)
        rungs = sub.rung_centers(slots)[..., ::2]  # [m, R, 2]: (x, z)
        used = torch.arange(slots, device=dev)[None] < sub.num_rungs[:, None]
        rung_r = sub.rung_major_m  # (>= the minor semi-axis: the rung's section lies within it)
        ends, radii, y_max = self.trap_profile
        margin = s.trap_clearance_m + y_max * math.sin(math.radians(s.yaw_deg))  # a yawed leg moves along x
        lo, hi = s.trap_depth_m
        depth = torch.linspace(lo, hi, round((hi - lo) / self.TRAP_DEPTH_STEP_M) + 1, device=dev)
        base_x = self._trap_base_x(sub.rung1_near_x()[:, None], depth[None])  # [m, K]
        origin = torch.stack([base_x, torch.full_like(base_x, self.trap_base_z_m)], -1)  # [m, K, 2]
        a = origin[:, :, None] + ends[None, None, :, 0]  # [m, K, P, 2] capsule ends in the world
        b = origin[:, :, None] + ends[None, None, :, 1]
        ab = b - a
        ap = rungs[:, None, None] - a[..., None, :]  # [m, K, P, R, 2]
        t = ((ap * ab[..., None, :]).sum(-1) / (ab * ab).sum(-1).clamp(min=1e-12)[..., None]).clamp(0, 1)
        dist = (ap - t[..., None] * ab[..., None, :]).norm(dim=-1)  # rung axis to capsule axis
        gap = dist - radii[None, None, :, None] - rung_r[:, None, None, None]
        clear = ((gap > margin) | ~used[:, None, None]).all(-1).all(-1)  # [m, K]
        # the platform's box: a capsule ahead of its near edge or above its top
        front_x = torch.maximum(a[..., 0], b[..., 0]) + radii
        low_z = torch.minimum(a[..., 1], b[..., 1]) - radii
        edge, top = sub.platform_edge_x()[:, None, None], sub.top()[:, 2, None, None]
        clear &= ((front_x < edge - margin) | (low_z > top + margin)).all(-1)
        draw = torch.rand(clear.shape, device=dev, generator=self.gen)
        pick = torch.where(clear, draw, -1.0).argmax(-1)
        return depth[pick], clear.any(-1)

    def _trap_base_x(self, rung1_near_x: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
        """Base x of the default pose with its front feet's centres ``depth`` past ``rung1_near_x`` (the two
        broadcast); standing on the floor, the base at trap_base_z_m and the feet at trap_foot_z_m."""
        return rung1_near_x + depth - self.trap_front_x_m

    def trap_starts(self, env_ids: torch.Tensor, depth: torch.Tensor | None = None):
        """Start states (qpos, qvel) in the trap at the foot of open ladders ``env_ids``: the default pose on the
        floor, the front feet's centres ``depth`` [m] (or a number) past rung 1's near edge (default: drawn by
        ``trap_placements``), yawed within +-ladder_starts.yaw_deg."""
        m, dev = len(env_ids), self.device
        if depth is None:
            depth, fits = self.trap_placements(env_ids)
            if not fits.all():
                bad = env_ids[~fits].tolist()
                raise ValueError(f"no trap start clears the rungs and platform of worlds {bad}")
        near = self.terrain.ladder.params.take(env_ids).rung1_near_x()
        base_x = self._trap_base_x(near, torch.as_tensor(depth, device=dev).expand(m))
        foot_x = base_x[:, None] + self.default_stance_xz[None, :, 0]
        base_z, foot_z = torch.full_like(base_x, self.trap_base_z_m), torch.full_like(foot_x, self.trap_foot_z_m)
        return self._stance_state(base_x, base_z, torch.zeros_like(base_x), foot_x, foot_z)

    def rung_knee_signs(self, env_ids: torch.Tensor) -> torch.Tensor:
        """[m, 4] +-1: which way each knee of the rung starts of worlds ``env_ids`` bends (ladder_starts.rung_knees;
        LEGS order); "mixed" draws "stance" or "flipped" per world and records it (``rung_knees_flipped``)."""
        knees, m = self.cfg.ladder_starts.rung_knees, len(env_ids)
        if knees != "mixed":
            self.rung_knees_flipped[env_ids] = knees == "flipped"
            return self._rung_knee_signs[knees].expand(m, 4)
        flipped = torch.rand(m, device=self.device, generator=self.gen) < 0.5
        self.rung_knees_flipped[env_ids] = flipped
        return torch.where(flipped[:, None], self._rung_knee_signs["flipped"], self._rung_knee_signs["stance"])

    def _hook_pocket(self) -> tuple[tuple[float, float], float] | None:
        """The hook's pocket: its centre in the foot frame (x, z) and its radius; None for a foot without one
        (then ladder_starts.rung_hold must be "sole")."""
        from legged_ladder.robots import hook

        foot = self.cfg.asset.foot
        if foot not in hook.HOOK_VARIANTS:
            if self.cfg.ladder_starts.rung_hold == "pocket":
                raise ValueError(
                    f"ladder_starts.rung_hold='pocket' needs a hook foot (asset.foot one of "
                    f"{sorted(hook.HOOK_VARIANTS)}); asset.foot={foot!r} has no pocket: use rung_hold='sole'"
                )
            return None
        p = hook.variant(foot)
        x, _, z = p.pocket_centre_m
        return (float(x), float(z)), p.opening_radius_m

    def pocket_holds(self, env_ids: torch.Tensor) -> torch.Tensor:
        """Which of the worlds ``env_ids`` hold their rung starts by the hook's pocket (rung_hold="pocket" and
        a rung that fits it with ladder_starts.pocket_clearance_m to spare); the others by the sole."""
        if self.cfg.ladder_starts.rung_hold != "pocket":
            return torch.zeros(len(env_ids), dtype=torch.bool, device=self.device)
        _, radius = self.hook_pocket
        rung = self.terrain.ladder.params.rung_major_m[env_ids]  # >= the minor semi-axis
        return rung + self.cfg.ladder_starts.pocket_clearance_m <= radius

    def _from_the_start(self, env_ids: torch.Tensor) -> torch.Tensor:
        return ~self.started_on_ladder[env_ids]

    def state_dict(self) -> dict:
        """Also the rung starts' angle levels, when on."""
        state = super().state_dict()
        if self.rung_curriculum is not None:
            state["rung_curriculum"] = self.rung_curriculum.state_dict()
        return state

    def _load_curricula(self, state: dict) -> None:
        """A checkpoint saved without rung-start levels starts them at its ladder levels."""
        super()._load_curricula(state)
        if self.rung_curriculum is None:
            return
        if "rung_curriculum" in state:
            self.rung_curriculum.load_state_dict(state["rung_curriculum"], self.terrain.gen)
        else:
            self.rung_curriculum.level[:] = self.terrain.curriculum.level

    def _end_episodes(self, env_ids: torch.Tensor) -> None:
        """Also scores the rung starts for their angle curriculum: a goal promotes the world's rung-start level,
        a base that rose too little (``climbed_too_little``, and no goal) demotes it, and so does a ladder
        that took no rung start (sole holds beyond rung_max_theta_deg), lest a level stay where none is placed."""
        super()._end_episodes(env_ids)
        if self.rung_curriculum is None:
            return
        full = LeggedEnv._scored(self, env_ids)  # simulated from their start
        rung = self.started_on_rungs[env_ids] & full
        reached = rung & self.goal_reached_ever[env_ids]
        stalled = rung & self.climbed_too_little(env_ids)
        unplaced = self.started_unplaced[env_ids]  # (not the trap starts: they say nothing of the rung starts)
        self.rung_curriculum.update(env_ids, reached, stalled | (unplaced & full))

    def climbed_too_little(self, env_ids: torch.Tensor) -> torch.Tensor:
        """Whether the current episodes of ``env_ids`` rose too little for their rung-start level (it demotes
        one that missed the goal): ``terrain.ladder.climbed_too_little`` of the climb from their start to the goal."""
        climb = self.goal_pos_w[env_ids, 2] - self.start_base_z[env_ids]
        return climbed_too_little(self.cfg.terrain, self.height_gained(env_ids), climb)

    def _scored(self, env_ids: torch.Tensor) -> torch.Tensor:
        """Episodes that started on the ladder say nothing about the full climb, and those on a ladder whose angle
        was drawn off the world's level (terrain.ladder.theta_free_share) nothing about that level: not scored."""
        scored = super()._scored(env_ids) & self._from_the_start(env_ids)
        if self.terrain.has_ladders and self.cfg.terrain.ladder.theta_free_share > 0:
            scored &= ~self.terrain.ladder.theta_free[env_ids]  # (False where no ladder stands: park)
        return scored

    def _resume_previous_state(self, env_ids: torch.Tensor) -> None:
        """Same terrain and goal; the robot restarts from its snapshot with randomized base and joint
        velocities (its episode was ended and scored already). The climb is still measured from where the
        original episode started, so a robot resumed high on a ladder is not taken for one that climbed
        nothing."""
        qpos, qvel = self.snapshot.qpos[env_ids].clone(), self.snapshot.qvel[env_ids].clone()
        domain_rand.perturb_resumed_velocities(self, qvel)
        self._start_episodes(env_ids, qpos, qvel, start_z=self.start_base_z[env_ids])

    # ---------------------------------------------------------------------------- observations
    def _update_terrain_flat(self) -> None:
        """delta_f is local here (see ``_compute_observations``), not a flag of the world."""

    def _compute_observations(self) -> None:
        # one height scan per observation; it also gives delta_f: the ground under the robot's footprint
        # (flat_footprint_half_m around the base) is flat when its heights spread less than flat_max_spread_m,
        # and the robot stands on it when a front and a hind sole are within flat_max_sole_height_m of it (not
        # when it hangs on a steep ladder above the floor the rays reach between the rungs, nor while it rears
        # up onto one). The sole offset is the default stance's, the front hooks' lowest point lies 1.4-2.7 cm
        # above it (a front hook on the floor reads that far below it, inside the tolerance). On ladder worlds that is
        # the floor before the ladder and the platform where the goal is; rewards read it one policy step later
        # (the scan of the state the action was taken in)
        self.terrain_z = self.height_scanner.scan(self.robot.base_pos, self.robot.base_yaw)
        foot = self.terrain_z[:, self._footprint]
        self.terrain_flat = (foot.amax(-1) - foot.amin(-1)) < self.cfg.flat_max_spread_m
        if self.cfg.flat_needs_feet:
            sole_z = self.sim.xpos[:, self.foot_ids, 2] - self.sole_offset_m
            on_it = (sole_z - foot.mean(-1, keepdim=True)).abs() < self.cfg.flat_max_sole_height_m
            self.terrain_flat &= (on_it & self.front_legs).any(-1) & (on_it & ~self.front_legs).any(-1)
        super()._compute_observations()

    def _noise_per_term(self) -> dict[str, float]:
        nz, nm = self.cfg.noise, self.cfg.normalization
        return {
            "projected_gravity": nz.gravity,
            "joint_pos": nz.joint_pos * nm.joint_pos,
            "joint_vel_history": nz.joint_vel * nm.joint_vel,
        }
