"""The ladder_teacher task: Table I rewards against hand-computed values, observations, IMU history,
constraint costs, termination, randomization and a 2-iteration training run of both tasks."""

import math
from dataclasses import fields

import pytest
import torch

from legged_ladder.envs import mdp
from legged_ladder.envs.base_config import RewardScales
from legged_ladder.envs.state import RobotState
from legged_ladder.terrain.ladder import PAPER_MIN_LENGTH_M, PAPER_MIN_THETA_DEG
from legged_ladder.utils.math import wrap_to_pi


def test_table_one_coefficients_are_the_default_scales():
    s = RewardScales()
    assert (
        s.position_tracking,
        s.heading_tracking,
        s.base_motion,
        s.joints,
        s.action_rate,
        s.action_smoothness,
        s.foot_slippage,
        s.flat_orientation,
        s.stand_still,
        s.stand_still_contact,
        s.collision,
        s.base_collision,
    ) == (3, 0.5, 0.2, -0.001, -0.01, -0.01, -0.25, -1, -0.5, -0.5, -0.1, -1)


@pytest.fixture
def state(teacher_env):
    """A constructed state (the reward terms read these buffers), zeros unless a test sets them; restored
    afterwards."""
    env = teacher_env
    names = ["goal_dir_b", "at_goal", "heading_error", "goal_dist", "joint_acc", "foot_friction", "terrain_flat"]
    names += ["q_target", "last_q_target", "last_last_q_target"]
    saved = {n: getattr(env, n) for n in names}
    saved_robot = env.robot
    for n in names:
        setattr(env, n, torch.zeros_like(saved[n]))
    env.robot = RobotState(**{f.name: torch.zeros_like(getattr(saved_robot, f.name)) for f in fields(RobotState)})
    env.q_target = env.last_q_target = env.last_last_q_target = env.default_joint_pos.repeat(4, 1)
    yield env
    for n, v in saved.items():
        setattr(env, n, v)
    env.robot = saved_robot


def test_position_tracking(state):
    env = state
    env.goal_dir_b = torch.tensor([[1.0, 0, 0]] * 4)
    env.robot.base_lin_vel_b = torch.tensor([[1.0, 0, 0], [0, 1.2, 0], [0.5, 0, 0], [2.0, 0, 0]])
    env.at_goal = torch.tensor([False, False, False, True])
    # 1.0 toward the goal, 0.3 over speed; 1.2 sideways, 0.5 over; 0.5 under the limit; at the goal: 1.5
    torch.testing.assert_close(mdp.rewards.position_tracking(env), torch.tensor([1.0 - 0.09, -0.25, 0.5, 1.5]))


def test_heading_tracking_across_the_wrap(state):
    env = state
    err = wrap_to_pi(torch.tensor([3.1 - (-3.1), 0.0, 1.0, 0.0]))
    assert err[0].item() == pytest.approx(6.2 - 2 * math.pi, abs=1e-5)
    env.heading_error, env.goal_dist = err, torch.tensor([0.1, 0.0, 0.0, 1.0])
    expected = torch.exp(-10 * err**2) * torch.exp(-4 * env.goal_dist**2)
    torch.testing.assert_close(mdp.rewards.heading_tracking(env), expected)
    assert mdp.rewards.heading_tracking(env)[0] > 0.89  # nearly aligned across +-pi, not 2 pi apart


def test_base_motion_and_joints(state):
    env = state
    env.robot.base_lin_vel_b = torch.tensor([[0, 0, 1.0]] * 4)
    env.robot.base_ang_vel_b = torch.tensor([[1.0, 0, 5.0]] * 4)  # yaw rate is not penalized
    torch.testing.assert_close(mdp.rewards.base_motion(env)[0], torch.tensor(math.exp(-1) + math.exp(-0.5)))
    env.robot.joint_torque[0, 0], env.robot.joint_vel[0, 1], env.joint_acc[0, 2] = 10.0, 2.0, -5.0
    assert mdp.rewards.joints(env)[0].item() == pytest.approx(0.01 * 100 + 4 + 0.2 * 5)


def test_action_rate_and_smoothness(state):
    env = state
    q0 = env.default_joint_pos
    env.last_last_q_target = q0.repeat(4, 1)
    env.last_q_target = (q0 + 0.1).repeat(4, 1)
    env.q_target = (q0 + 0.3).repeat(4, 1)
    assert mdp.rewards.action_rate(env)[0].item() == pytest.approx(12 * 0.2**2)
    assert mdp.rewards.action_smoothness(env)[0].item() == pytest.approx(12 * (0.3 - 0.2) ** 2)


def test_foot_slippage_discounts_low_friction(state):
    env = state
    env.robot.foot_contact = torch.tensor([[True, True, False, False]] * 4)
    env.robot.foot_vel = torch.tensor([[[0.3, 0.4, 0.0]] * 4] * 4)  # 0.5 m/s each
    env.foot_friction = torch.tensor([[0.3, 1.0, 0.3, 1.0]] * 4)
    assert mdp.rewards.foot_slippage(env)[0].item() == pytest.approx(0.5 * 0.2 + 0.5)


def test_orientation_stand_still_and_collisions(state):
    env = state
    env.robot.projected_gravity = torch.tensor([[0.1, 0.2, -0.97]] * 4)
    env.terrain_flat = torch.tensor([True, True, False, True])
    env.at_goal = torch.tensor([True, False, True, True])
    torch.testing.assert_close(mdp.rewards.flat_orientation(env), torch.tensor([0.05 * 9, 0.05, 0.0, 0.05 * 9]))
    env.q_target = env.default_joint_pos.repeat(4, 1)
    env.q_target[:, :2] += 0.1
    torch.testing.assert_close(mdp.rewards.stand_still(env), torch.tensor([0.2, 0.0, 0.0, 0.2]))
    env.robot.foot_contact = torch.tensor([[True, False, True, False]] * 4)
    torch.testing.assert_close(mdp.rewards.stand_still_contact(env), torch.tensor([2.0, 0.0, 2.0, 2.0]))
    env.robot.leg_contact = torch.zeros(4, 8, dtype=torch.bool)
    env.robot.leg_contact[0, :3] = True
    env.robot.base_contact = torch.tensor([True, False, False, False])
    torch.testing.assert_close(mdp.rewards.collision(env), torch.tensor([3.0, 0, 0, 0]))
    torch.testing.assert_close(mdp.rewards.base_collision(env), torch.tensor([1.0, 0, 0, 0]))


def test_observation_groups_sizes_and_documented_order(teacher_env):
    obs = teacher_env.get_observations()
    layout = teacher_env.observation_layout()
    sizes = {g: sum(r[2] for r in rows) for g, rows in layout.items()}
    assert sizes == {"policy": 94, "imu": 48, "height_scan": 231, "privileged": 74, "base_velocity": 6}
    assert {g: obs[g].shape[-1] for g in sizes} == sizes
    assert [r[0] for r in layout["policy"]] == [
        "goal_direction",
        "goal_distance",
        "heading_error",
        "projected_gravity",
        "joint_pos",
        "joint_vel_history",
        "tracking_error_history",
        "standing_mode",
    ]
    assert [r[0] for r in layout["privileged"]][-2:] == ["ladder_state", "ladder_pose"]


def test_imu_history_holds_eight_400hz_samples(teacher_env):
    env = teacher_env
    env.reset_idx(torch.arange(4))
    for _ in range(25):  # the robot spawns 1 cm above the ground: let it land (free fall reads no gravity)
        env.step(0.05 * torch.randn(4, 12))
    h = env.imu.samples  # [N, 8, 6]: acc, gyro per substep, oldest first
    assert h.shape == (4, 8, 6)
    for w in range(4):
        assert len({round(v, 6) for v in h[w, :, 3].tolist()}) == 8  # 8 distinct gyro samples
    assert (h[:, :, 2].mean(1) > 3.0).all()  # accelerometer carries gravity (+z) while upright


def test_constraint_costs_zero_inside_and_growing_outside(teacher_env):
    env = teacher_env
    saved = env.robot.joint_pos, env.robot.joint_vel, env.q_target
    demand = env.sim.actuator.peak_demand
    saved_demand = demand.clone()
    try:
        demand.zero_()
        env.robot.joint_pos = env.default_joint_pos.repeat(4, 1)
        env.robot.joint_vel = torch.zeros(4, 12)
        env.q_target = env.robot.joint_pos.clone()
        assert (mdp.costs.constraint_costs(env) == 0).all()
        env.robot.joint_pos = env.robot.joint_pos.clone()
        env.robot.joint_pos[1, 1] = env.soft_pos_upper[1] + 0.1
        env.robot.joint_pos[2, 1] = env.soft_pos_upper[1] + 0.3
        env.q_target = env.robot.joint_pos.clone()
        env.robot.joint_vel[3, 4] = -9.5
        costs = mdp.costs.constraint_costs(env)
        torch.testing.assert_close(costs[1:3, 0], torch.tensor([0.1, 0.3]))
        assert costs[3, 1].item() == pytest.approx(1.0)
        demand[0] = 96.0  # the actuator asked for 96 Nm on every joint (it applies at most 80)
        demand[1, 3] = 79.0
        costs = mdp.costs.constraint_costs(env)
        assert costs[0, 2].item() == pytest.approx(12 * (96.0 - 80.0), rel=1e-5)
        assert (costs[1:, 2] == 0).all()
    finally:
        env.robot.joint_pos, env.robot.joint_vel, env.q_target = saved
        demand[:] = saved_demand


def test_peak_demand_is_the_largest_unclipped_torque_of_the_step(sim4, stand):
    """The PD actuator records |kp (q* - q) - kd qd| before its 80 Nm clip, the largest over the step."""
    act = sim4.actuator
    sim4.q_target[:] = torch.as_tensor(stand[7:], dtype=torch.float32) + 1.2  # kp 1.2 rad = 96 Nm at first
    sim4.step()
    assert (act.peak_demand[:, :] > 80.0).all() and (sim4.ctrl.abs() <= 80.0 + 1e-4).all()
    first = act.cfg.stiffness_nm_per_rad * 1.2
    assert act.peak_demand.max().item() == pytest.approx(first, rel=0.05)
    sim4.q_target[:] = sim4.qpos[:, 7:]  # targets at the joints: this step's peak, not the last one's 96 Nm
    sim4.step()
    assert (act.peak_demand < 80.0).all()


def test_violation_rates_count_the_steps_beyond_each_limit(teacher_env):
    env = teacher_env
    before = env.violation_steps.clone()
    env.step(torch.full((4, 12), 10.0))  # targets far from the joints: commanded torque beyond 80 Nm
    steps = env.violation_steps - before
    ended = env.episode_length_buf == 0  # worlds that reset in this step start a new count
    assert (steps[~ended, 2] == 1).all()
    env.violation_steps[0] = torch.tensor([0.0, 3.0, 6.0])
    env.episode_steps[0] = env.episode_length_buf[0] = 12
    env._log_episodes(torch.tensor([0]))
    log = env.extras["log"]
    assert (
        log["Metrics/violation_joint_position"].item(),
        log["Metrics/violation_joint_velocity"].item(),
        log["Metrics/violation_joint_torque"].item(),
    ) == (0.0, 0.25, 0.5)
    assert log["Metrics/violation_joint_torque_ladder"].item() == 0.5  # world 0 is a ladder world
    env.violation_steps[2] = torch.tensor([12.0, 0.0, 0.0])  # a rough world
    env.episode_steps[2] = env.episode_length_buf[2] = 12
    env.extras = {"log": {}}
    env._log_episodes(torch.tensor([0, 2]))
    log = env.extras["log"]
    assert log["Metrics/violation_joint_position"].item() == 0.5  # both worlds
    assert log["Metrics/violation_joint_position_ladder"].item() == 0.0  # the ladder world alone
    env.extras = {"log": {}}
    env._log_episodes(torch.tensor([2]))
    assert "Metrics/violation_joint_position_ladder" not in env.extras["log"]
    env.reset_idx(torch.arange(4))
    assert (env.violation_steps == 0).all()


def test_goal_reached_is_also_logged_per_world_type(teacher_env):
    env = teacher_env
    ladder = env.terrain.is_ladder
    assert ladder.any() and (~ladder).any()  # the fixture's 4 worlds hold both types
    saved = env.goal_reached_ever.clone()
    try:
        env.goal_reached_ever[:] = ladder  # every ladder world reached its goal, no rough world did
        env._log_episodes(torch.arange(4))
        log = env.extras["log"]
        assert log["Metrics/goal_reached_ladder"].item() == 1.0
        assert log["Metrics/goal_reached_rough"].item() == 0.0
        risers = env.terrain.ladder.params.risers
        saved_risers = risers.clone()
        risers[:] = False
        risers[0] = True  # world 0 has risers, world 1 is open: only world 1 counts
        env.goal_reached_ever[:] = False
        env.goal_reached_ever[1] = True
        env.extras = {"log": {}}
        env._log_episodes(torch.arange(4))
        assert env.extras["log"]["Metrics/goal_reached_ladder_open"].item() == 1.0
        lengths = env.terrain.ladder.params.length_m
        saved_lengths = lengths.clone()
        for length, logged in ((PAPER_MIN_LENGTH_M + 0.2, True), (PAPER_MIN_LENGTH_M - 0.2, False)):
            lengths[1] = length  # the open world that reached its goal: a long ladder, then a short one
            env.extras = {"log": {}}
            env._log_episodes(torch.arange(4))
            long_rate = env.extras["log"].get("Metrics/goal_reached_ladder_long")
            assert (long_rate.item() == 1.0) if logged else long_rate is None  # world 0 has risers: not open
        angles = env.terrain.ladder.params.theta_deg
        saved_angles = angles.clone()
        lengths[1] = PAPER_MIN_LENGTH_M + 0.2
        for theta, logged in ((PAPER_MIN_THETA_DEG, True), (PAPER_MIN_THETA_DEG - 1.0, False)):
            angles[1] = theta  # the long open ladder that was climbed: at the paper's steepest, then below
            env.extras = {"log": {}}
            env._log_episodes(torch.arange(4))
            steep_rate = env.extras["log"].get("Metrics/goal_reached_ladder_steep")
            assert (steep_rate.item() == 1.0) if logged else steep_rate is None
        angles[:] = saved_angles
        lengths[:] = saved_lengths
        risers[:] = True
        env.extras = {"log": {}}
        env._log_episodes(torch.arange(4))
        assert "Metrics/goal_reached_ladder_open" not in env.extras["log"]
        risers[:] = saved_risers
        env.goal_reached_ever[:] = ladder
        assert log["Metrics/goal_reached"].item() == pytest.approx(ladder.float().mean().item())
        env.extras = {"log": {}}
        env._log_episodes(torch.nonzero(~ladder).flatten())  # only rough worlds ended: no ladder key
        assert "Metrics/goal_reached_ladder" not in env.extras["log"]
    finally:
        env.goal_reached_ever[:] = saved


def test_step_shares_say_how_much_experience_each_kind_of_start_takes(teacher_env):
    """LadderEnv.start_kinds gives each world one kind of start; Metrics/step_share_ladder_<kind> is the share of the
    ladder worlds of each kind, logged every step (the rough worlds do not count)."""
    from legged_ladder.envs.ladder_env import START_KINDS

    env = teacher_env
    assert env.terrain.is_ladder.tolist() == [True, True, False, False]
    flags = ("started_on_ladder", "started_in_trap", "started_on_rungs", "started_on_stairs", "started_from_bank")
    saved = {name: getattr(env, name).clone() for name in flags}
    try:
        for name in flags:
            getattr(env, name)[:] = False
        env.started_on_ladder[[0, 2]] = env.started_in_trap[[0, 2]] = True  # world 0 from the trap, 1 from the floor
        kinds = env.start_kinds()
        assert (kinds.sum(0) == 1).all()  # one kind per world
        assert kinds[START_KINDS.index("trap_start"), 0] and kinds[START_KINDS.index("full"), 1]
        log = {}
        env._log_start_kinds(log)
        shares = {k.removeprefix("Metrics/step_share_ladder_"): v.item() for k, v in log.items()}
        assert shares == dict.fromkeys(START_KINDS, 0.0) | {"trap_start": 0.5, "full": 0.5}  # world 2 is rough
        env.started_in_trap[0] = False  # a ladder start of no kind: unplaced
        env.started_on_rungs[1] = env.started_on_ladder[1] = True
        env._log_start_kinds(log)
        assert (
            log["Metrics/step_share_ladder_unplaced"].item(),
            log["Metrics/step_share_ladder_rung_start"].item(),
        ) == (
            0.5,
            0.5,
        )
    finally:
        for name, value in saved.items():
            getattr(env, name)[:] = value
    env.step(torch.zeros(4, 12))  # every step logs them, summing to 1 over the kinds
    log = env.extras["log"]
    assert sum(log[f"Metrics/step_share_ladder_{k}"].item() for k in START_KINDS) == pytest.approx(1.0)


@pytest.mark.parametrize(
    "axis, deg, terminated", [(1, 92.0, False), (1, 108.0, True), (2, 95.0, False), (2, 105.0, True), (2, -105.0, True)]
)
def test_termination_beyond_100_degrees(teacher_env, axis, deg, terminated):
    env = teacher_env  # axis 1: roll, 2: pitch (a vertical ladder is 90 deg of pitch: no termination)
    qpos = env.sim.qpos[1].clone()
    half = math.radians(deg) / 2
    qpos[:3] = torch.tensor([0.0, 0.0, 2.0])  # in the air: nothing touches during the step
    qpos[3:7] = torch.tensor([math.cos(half), 0.0, 0.0, 0.0])
    qpos[3 + axis] = math.sin(half)
    qpos[7:] = env.default_joint_pos  # legs at their targets: no reaction spin during the step
    env.sim.reset(torch.tensor([1]), qpos)
    env.q_target[1] = env.default_joint_pos
    env.episode_length_buf[1] = 3
    _, _, dones, extras = env.step(torch.zeros(4, 12))
    assert bool(dones[1]) == terminated and not extras["time_outs"][1]
    assert mdp.rewards.termination(env)[1].item() == float(terminated)  # the tip-over penalty's indicator


def test_time_outs_are_not_penalized_as_tip_overs(teacher_env):
    env = teacher_env
    env.episode_length_buf[:] = env.max_episode_length - 1
    _, _, dones, extras = env.step(torch.zeros(4, 12))
    assert dones.all() and extras["time_outs"].all()
    assert (mdp.rewards.termination(env) == 0).all()
    assert env.reward_scales["termination"] == pytest.approx(-5.0)  # the ladder tasks' default per tip-over


def test_termination_on_ladders_scales_the_tip_over_on_ladder_worlds_only(teacher_env):
    env = teacher_env  # worlds 0-1 ladders, 2-3 rough
    saved = {k: getattr(env, k) for k in ("reward_scales", "reward_functions", "_scale_row", "_scale_table")}
    saved_sums, saved_tipped = env._episode_sum_table.clone(), env.tipped_buf.clone()
    saved_violations = env.violation_steps.clone()
    shared_scale = env.cfg.rewards.scales.termination
    try:
        env.cfg.rewards.termination_on_ladders = -50.0  # -1 per tip-over on ladders, -5 on rough ground
        env._prepare_rewards()
        env.tipped_buf[:] = True
        env._compute_rewards()
        per_tip = env.reward_terms["termination"]
        assert per_tip.tolist() == pytest.approx([-1.0, -1.0, -5.0, -5.0])
        column = list(env.reward_scales).index("termination")  # the episode sums (Episode_Reward/termination),
        logged = env._episode_sum_table[:, column]  # zeroed by _prepare_rewards: this step's alone
        assert logged.tolist() == pytest.approx([-1.0, -1.0, -5.0, -5.0])
        assert env.reward_scales["termination"] == pytest.approx(-5.0)  # the shared scale is left as it was
        env.cfg.rewards.scales.termination = 0.0  # nothing to replace: a clear error, not a silent no-op
        with pytest.raises(ValueError, match="termination_on_ladders=-50.0.*rewards.scales.termination is 0"):
            env._prepare_rewards()
    finally:
        env.cfg.rewards.termination_on_ladders = None
        env.cfg.rewards.scales.termination = shared_scale
        for k, v in saved.items():
            setattr(env, k, v)
        env._episode_sum_table, env.tipped_buf[:] = saved_sums, saved_tipped
        env.violation_steps[:] = saved_violations


def test_randomization_stays_in_its_ranges(teacher_env):
    env, dr = teacher_env, teacher_env.cfg.domain_rand
    lo, hi = dr.friction_range
    assert ((env.foot_friction >= lo) & (env.foot_friction <= hi)).all()
    lo, hi = dr.added_mass_range_kg
    assert ((env.added_base_mass >= lo) & (env.added_base_mass <= hi)).all()
    assert (env.external_wrench_base[:, :3].abs() <= dr.external_force_base_n).all()
    assert (env.external_wrench_base[:, 3:].abs() <= dr.external_torque_base_nm).all()
    assert (env.external_force_feet.abs() <= dr.external_force_feet_n).all()


def test_resets_can_resume_the_previous_episode(teacher_env, resume_world):
    env = teacher_env
    env.snapshot.qpos[0] = env.sim.qpos[0]
    env.snapshot.qpos[0, 0] += 0.3  # a recognizable snapshot
    env.episode_length_buf[0] = 5
    goal = env.goal_pos_w[0].clone()
    resume_world(env, 0)
    torch.testing.assert_close(env.sim.qpos[0], env.snapshot.qpos[0])
    torch.testing.assert_close(env.goal_pos_w[0], goal)  # same terrain and goal
    assert env.episode_length_buf[0] == 0 and not env.snapshot.valid[0]


@pytest.mark.parametrize("task", ["ladder_teacher", "ladder_teacher_ball"])
def test_both_tasks_train_two_iterations(task, tiny_training):
    run = tiny_training(task, iterations=2)
    assert (run / "model_1.pt").is_file()


def test_observation_scales_come_from_the_normalization_section(teacher_env):
    """The fixed scales of the terms (rung count, IMU accelerations, forces, the scan's clip) are config values,
    so that an exported policy.json carries every one a robot-side runtime needs."""
    from types import SimpleNamespace

    from legged_ladder.envs.base_config import NormalizationSection
    from legged_ladder.envs.mdp import observations as obs

    env = teacher_env
    raw = env.terrain.ladder_state()
    unit = SimpleNamespace(
        terrain=env.terrain, cfg=SimpleNamespace(normalization=NormalizationSection(ladder_rungs=1.0))
    )
    torch.testing.assert_close(obs.ladder_state(unit)[:, 5], raw[:, 5])  # the rung count itself
    torch.testing.assert_close(obs.ladder_state(env)[:, 5], raw[:, 5] * env.cfg.normalization.ladder_rungs)
    assert (raw[:, 5][raw[:, 0] > 0] >= 1).all()  # ladder worlds hold rungs: the scale is seen
    clip = SimpleNamespace(
        terrain_z=env.terrain_z,
        robot=env.robot,
        cfg=SimpleNamespace(normalization=NormalizationSection(height_scan_clip_m=0.05)),
    )
    assert obs.height_scan(clip).abs().max() <= 0.05 and obs.height_scan(env).abs().max() > 0.05


def test_base_velocity_group_is_exact_and_can_feed_the_critic(teacher_env, tiny_training):
    env = teacher_env
    env.step(0.3 * torch.randn(4, 12))
    obs = env.get_observations()["base_velocity"]
    torch.testing.assert_close(obs[:, :3], env.robot.base_lin_vel_b * env.cfg.normalization.lin_vel)
    torch.testing.assert_close(obs[:, 3:], env.robot.base_ang_vel_b * env.cfg.normalization.ang_vel)
    groups = "['policy', 'imu', 'height_scan', 'privileged', 'base_velocity']"
    run = tiny_training("ladder_teacher", f"train.obs_groups.critic={groups}")
    model = torch.load(run / "model_0.pt", map_location="cpu", weights_only=False)
    sizes = {k: v.shape for k, v in model["critic_state_dict"].items() if k.endswith("mlp.0.weight")}
    actor = {k: v.shape for k, v in model["actor_state_dict"].items() if k.endswith("mlp.0.weight")}
    assert list(sizes.values())[0][1] == list(actor.values())[0][1] + 6  # the critic's input has 6 more


def test_histories_advance_once_per_step_while_other_worlds_reset(teacher_env, monkeypatch):
    """Joint velocity and tracking-error histories of a world that does not reset hold its values at 0,
    -0.02 and -0.04 s also in steps where another world resets, and its foot air time grows by one dt."""
    env = teacher_env
    env.reset_idx(torch.arange(4))
    env._update_state()
    env._advance_state(torch.arange(4))
    gen = torch.Generator().manual_seed(3)
    qd, err, contact, advance = [], [], [], env._advance_state

    def advance_recording(env_ids=None):
        """The contacts that the step's own advance reads (the reset's forward pass may move a foot at the
        contact threshold before the observations are read)."""
        if env_ids is None:
            contact.append(env.robot.foot_contact[3].clone())
        return advance(env_ids)

    monkeypatch.setattr(env, "_advance_state", advance_recording)
    for k in range(4):
        if k == 3:
            env.episode_length_buf[0] = env.max_episode_length - 1  # world 0 times out in this step
        air_before = env.foot_air_time[3].clone()
        _, _, dones, _ = env.step(0.3 * torch.randn(4, 12, generator=gen))
        qd.append(env.sim.joint_vel[3].clone())
        err.append((env.q_target[3] - env.sim.joint_pos[3]).clone())
    monkeypatch.undo()
    assert bool(dones[0]) and not bool(dones[3]) and len(contact) == 4
    torch.testing.assert_close(env.joint_vel_hist[3], torch.stack([qd[3], qd[2], qd[1]]))
    torch.testing.assert_close(env.tracking_err_hist[3], torch.stack([err[3], err[2], err[1]]))
    air = env.foot_air_time[3]
    grew = ~contact[-1]
    torch.testing.assert_close(air[grew], air_before[grew] + env.dt)
    assert (air[~grew] == 0).all()
    # the reset world starts its history from its fresh state
    torch.testing.assert_close(env.joint_vel_hist[0, 0], env.sim.joint_vel[0])
    assert (env.joint_vel_hist[0, 1:] == 0).all()
    env.reset_idx(torch.arange(4))


def test_foot_positions_come_from_one_instant(teacher_env):
    """A robot flying at 3 m/s with its legs held still: the base-frame foot positions equal the legs'
    forward kinematics (mixing the base position after the step with feet one substep older would put
    them 3 m/s x 2.5 ms = 7.5 mm off)."""
    import mujoco

    env = teacher_env
    qpos = env.sim.qpos[1].clone()
    qpos[:3] = torch.tensor([0.0, 0.0, 2.0])
    qpos[3:7] = torch.tensor([1.0, 0.0, 0.0, 0.0])
    qpos[7:] = env.default_joint_pos
    qvel = torch.zeros(env.sim.nv)
    qvel[0] = 3.0
    env.sim.reset(torch.tensor([1]), qpos, qvel)
    env.q_target[1] = env.default_joint_pos
    env.step(env.actions.clone() * 0)
    data = mujoco.MjData(env.mjm)
    data.qpos[:] = env.sim.qpos[1].numpy()
    data.qpos[:7] = [0, 0, 0, 1, 0, 0, 0]  # base at the origin: body positions are base-frame positions
    mujoco.mj_kinematics(env.mjm, data)
    fk = torch.tensor(data.xpos[env.foot_ids.numpy()], dtype=torch.float32)
    assert (env.foot_pos_b[1] - fk).abs().max() < 1e-3
    env.reset_idx(torch.arange(4))


def test_teacher_observations_are_noiseless(teacher_env):
    env = teacher_env
    assert not env.cfg.noise.add_noise
    env._compute_observations()
    first = env.obs["policy"].clone()
    env._compute_observations()
    torch.testing.assert_close(env.obs["policy"], first, rtol=0, atol=0)


def test_flat_terrain_flag_is_local_to_the_robot(teacher_env):
    """delta_f on a ladder world: flat on the floor before the ladder and on the platform at the goal, not with
    the ladder under the robot, nor with the robot above the floor (as it hangs on a steep ladder, the rays
    between the rungs reaching the floor), nor rearing up on its hind feet (as onto a ladder)."""
    from legged_ladder.terrain.ladder import LadderParams, stack_params

    env = teacher_env
    world = int(torch.nonzero(env.terrain.is_ladder)[0])
    p = LadderParams(length_m=1.2, theta_deg=60.0, spacing_m=0.3, foot_x_m=1.2, platform_gap_m=0.05)
    ids = torch.tensor([world])
    env.terrain.ladder.place(ids, stack_params([p], "cpu"))
    env.sim.set_const()
    env.sim.sync_static_geoms(ids, env.terrain.geom_ids)
    top = p.top
    qpos = env.sim.qpos[world].clone()
    qpos[7:] = env.default_joint_pos

    def flag(x: float, ground_z: float, pitch_deg: float = 0.0) -> bool:
        """The robot in its default joint pose at x, pitched nose-up by pitch_deg, its lowest sole 2 mm above
        ground_z."""
        half = math.radians(-pitch_deg) / 2  # a positive rotation about y lowers the nose
        qpos[3:7] = torch.tensor([math.cos(half), 0.0, math.sin(half), 0.0])
        qpos[:3] = torch.tensor([x, 0.0, 2.0])
        env.sim.reset(ids, qpos)
        lowest = float(env.sim.xpos[world, env.foot_ids, 2].min()) - env.sole_offset_m
        qpos[2] += ground_z + 0.002 - lowest
        env.sim.reset(ids, qpos)
        env._update_state()
        env._compute_observations()
        return bool(env.terrain_flat[world])

    try:
        assert flag(0.0, 0.0)  # standing on the floor
        assert not flag(p.foot_x_m + 0.3, 0.3)  # over the ladder's rungs
        assert flag(top[0] + 0.05 + 0.75, top[2])  # standing on the platform
        assert not flag(-0.6, 0.4)  # 0.4 m above open floor
        assert not flag(-0.6, 0.0, pitch_deg=30.0)  # rearing: the hind soles on the floor, the front ones up
        env.cfg.flat_needs_feet = False  # the footprint alone: both of the last two read flat
        assert flag(-0.6, 0.4) and flag(-0.6, 0.0, pitch_deg=30.0)
    finally:
        env.cfg.flat_needs_feet = True
        env.episode_steps[:] = 0  # the moved episodes are not scored by the curriculum (_scored)
        env.reset_idx(torch.arange(4))
        env._update_state()
        env._compute_observations()


def test_ppo_baseline_task_is_the_teacher_with_ppo_and_the_costs_as_a_penalty():
    from legged_ladder.utils.registry import get_cfgs

    env_cfg, train_cfg = get_cfgs("ladder_teacher_ppo")
    teacher_env_cfg, teacher_train = get_cfgs("ladder_teacher")
    assert train_cfg.algorithm.class_name == "PPO" and teacher_train.algorithm.class_name.endswith("IPO")
    assert train_cfg.algorithm.learning_rate == teacher_train.algorithm.learning_rate
    assert env_cfg.rewards.scales.joint_limits < 0
    assert teacher_env_cfg.rewards.scales.joint_limits == 0
    assert train_cfg.obs_groups == teacher_train.obs_groups


@pytest.mark.parametrize("task", ["ladder_teacher", "ladder_teacher_ball", "ladder_teacher_ppo", "ladder_student"])
def test_teacher_tasks_lay_out_the_papers_batch_over_more_worlds(task):
    """The teachers' 8192 worlds x 24 steps is the paper's 4096 x 48 batch (README, Benchmarks); the student
    keeps the paper's 4096 worlds x 120 steps."""
    from legged_ladder.utils.registry import get_cfgs

    env_cfg, train_cfg = get_cfgs(task)
    layout = (env_cfg.env.num_envs, train_cfg.num_steps_per_env)
    assert layout == ((4096, 120) if task == "ladder_student" else (8192, 24))


def test_ladder_assist_pushes_the_base_toward_steep_ladders_only_while_on_them(teacher_env, monkeypatch):
    from legged_ladder.envs.ladder_config import LadderAssistSection

    env = teacher_env  # worlds 0-1 ladders, 2-3 rough
    theta = env.terrain.ladder.params.theta_deg
    saved_theta, saved_cfg, saved_x = theta.clone(), env.cfg.ladder_assist, env.sim.qpos[0, 0].clone()
    try:
        theta[:2] = torch.tensor([90.0, 45.0])
        edge = env.terrain.ladder.params.platform_edge_x()
        assert env.sim.qpos[0, 0] < edge[0]  # the episode starts before the ladder (ladder_starts.prob = 0)
        weight = (float(env.mjm.body_subtreemass[env.base_id]) + env.added_base_mass) * 9.81
        # min_foot_height_m=0: every foot centre counts as on the ladder; 10 m: none does
        env.cfg.ladder_assist = LadderAssistSection(into_ladder_fraction=0.5, lift_fraction=0.2, min_foot_height_m=0.0)
        force = env.ladder_assist_force()
        expected = torch.zeros(4, 3)
        expected[0] = weight[0] * torch.tensor([0.5, 0.0, 0.2])  # 90 deg: into the ladder is +x, lift +z
        torch.testing.assert_close(force, expected, atol=1e-3, rtol=0)  # 45 deg and rough worlds: none
        env.sim.qpos[0, 0] = edge[0] + 0.1  # the base past the platform's near edge: no help
        assert (env.ladder_assist_force() == 0).all()
        env.sim.qpos[0, 0] = saved_x
        theta[0] = 60.0  # into the plane of a 60 deg ladder: (sin, 0, -cos) of its angle
        env.cfg.ladder_assist = LadderAssistSection(into_ladder_fraction=0.5, min_foot_height_m=0.0)
        assert env.ladder_assist_force()[0].tolist() == pytest.approx(
            (0.5 * weight[0] * torch.tensor([math.sin(math.pi / 3), 0.0, -0.5])).tolist(), abs=1e-3
        )
        env.cfg.ladder_assist = LadderAssistSection(into_ladder_fraction=0.5, min_foot_height_m=10.0)
        assert (env.ladder_assist_force() == 0).all()
        # one or three feet on the ladder (their centres 20 m up for this check) are the robot on it only for a
        # min_feet_up of at most that many; every foot up counts for any min_feet_up
        foot_z = env.sim.xpos[0, env.foot_ids, 2].clone()
        for raised, cases in ((1, ((1, True), (2, False), (4, False))), (3, ((1, True), (3, True), (4, False)))):
            env.sim.xpos[0, env.foot_ids[:raised], 2] = 20.0
            for feet_up, acts in cases:
                env.cfg.ladder_assist = LadderAssistSection(0.5, min_foot_height_m=10.0, min_feet_up=feet_up)
                assert bool(env.ladder_assist_force()[0].any()) is acts, (raised, feet_up)
        env.sim.xpos[0, env.foot_ids, 2] = foot_z
        env.cfg.ladder_assist = LadderAssistSection(0.5, min_foot_height_m=0.0, min_feet_up=1)
        assert env.ladder_assist_force()[0].any()
        # a step hands the sim the episode's wrench plus the help (recorded as the physics starts)
        env.cfg.ladder_assist = LadderAssistSection(into_ladder_fraction=0.5, min_foot_height_m=0.0)
        help_now, wrench, seen, sim_step = env.ladder_assist_force(), env.external_wrench_base.clone(), [], env.sim.step
        monkeypatch.setattr(
            env.sim, "step", lambda: (seen.append(env.sim.xfrc_applied[:, env.base_id].clone()), sim_step())[1]
        )
        env.step(torch.zeros(4, 12))
        assert not env.reset_buf.any()  # no world took a new ladder (its theta is restored below)
        torch.testing.assert_close(seen[0][:, :3], wrench[:, :3] + help_now, atol=1e-3, rtol=0)
        env.cfg.ladder_assist = LadderAssistSection()  # the default: off, the sim gets the episode's wrench alone
        env.step(torch.zeros(4, 12))
        assert torch.equal(seen[1], env.external_wrench_base)
        with pytest.raises(ValueError, match=r"ladder_assist.lift_fraction=1.5"):
            LadderAssistSection(lift_fraction=1.5)
        with pytest.raises(ValueError, match=r"ladder_assist.min_feet_up=0"):
            LadderAssistSection(min_feet_up=0)
    finally:
        theta[:] = saved_theta
        env.cfg.ladder_assist = saved_cfg
        monkeypatch.undo()
        env._apply_forces()


def test_ladder_assist_world_share_helps_that_share_of_episodes_and_logs_the_unhelped_apart(teacher_env, resume_world):
    """ladder_assist.world_share: the help acts only in the episodes drawn for it (the share, redrawn for each
    fresh episode; a resumed one keeps its draw), and the full climbs on the paper's ladders without it log their
    goals apart."""
    from legged_ladder.envs.ladder_config import LadderAssistSection
    from legged_ladder.terrain.ladder import LONG_CLIMB_MIN_LENGTH_M

    env = teacher_env  # worlds 0-1 ladders, 2-3 rough
    lad = env.terrain.ladder.params
    saved = (lad.theta_deg.clone(), lad.risers.clone(), lad.length_m.clone(), env.started_on_ladder.clone())
    saved_cfg, saved_goals = env.cfg.ladder_assist, env.goal_reached_ever.clone()
    saved_resume = env.cfg.domain_rand.resume_previous_state_prob
    unhelped, long_ = "Metrics/goal_reached_ladder_steep_unhelped", "Metrics/goal_reached_ladder_steep_long"
    try:
        lad.theta_deg[:2], lad.risers[:2], lad.length_m[:2] = 70.0, False, 1.5  # two of the paper's ladders
        env.cfg.ladder_assist = LadderAssistSection(into_ladder_fraction=0.5, min_foot_height_m=0.0, world_share=0.5)
        env.assisted[:2] = torch.tensor([False, True])
        force = env.ladder_assist_force()
        assert not force[0].any() and force[1].any()
        assert env._draw_assisted(20000).float().mean().item() == pytest.approx(0.5, abs=0.02)
        # full climbs from the start on both: world 0 (unhelped) reached its goal, world 1 (helped) not
        env.started_on_ladder[:] = False
        env.goal_reached_ever[:2] = torch.tensor([True, False])
        env.extras = {"log": {}}
        env._log_episodes(torch.arange(4))
        log = env.extras["log"]
        assert log[unhelped].item() == pytest.approx(1.0)
        assert log[long_].item() == pytest.approx(1.0)  # 1.5 m: world 0 counts among the long unhelped climbs too
        assert log["Metrics/goal_reached_ladder_steep"].item() == pytest.approx(0.5)  # both kinds together
        lad.length_m[0] = LONG_CLIMB_MIN_LENGTH_M - 0.2  # too short to count as long: no long unhelped climb left
        env.extras = {"log": {}}
        env._log_episodes(torch.arange(4))
        assert long_ not in env.extras["log"] and env.extras["log"][unhelped].item() == pytest.approx(1.0)
        lad.length_m[0] = 1.5
        assert "Metrics/hind_foot_rise_m_ladder_steep" in log  # of the steep group, not the unhelped one
        env.assisted[:2] = True  # no unhelped climb among the ended: not logged
        env.extras = {"log": {}}
        env._log_episodes(torch.arange(4))
        assert unhelped not in env.extras["log"]
        env.cfg.ladder_assist = LadderAssistSection(into_ladder_fraction=0.5, world_share=1.0)  # no split: not logged
        env.assisted[:2] = torch.tensor([False, True])
        env.extras = {"log": {}}
        env._log_episodes(torch.arange(4))
        assert unhelped not in env.extras["log"] and long_ not in env.extras["log"]  # every episode is helped
        env.cfg.ladder_assist = LadderAssistSection()  # no help at all: every climb is unhelped, whatever its draw
        env.assisted[:2] = True
        env.extras = {"log": {}}
        env._log_episodes(torch.arange(4))
        assert env.extras["log"][long_].item() == pytest.approx(0.5) and unhelped not in env.extras["log"]
        env.assisted[:2] = torch.tensor([False, True])
        env.cfg.ladder_assist = LadderAssistSection(into_ladder_fraction=0.5, world_share=0.0)
        env.episode_steps[:] = 0  # unscored: the resets below leave the fixture's levels where they are
        env.cfg.domain_rand.resume_previous_state_prob = 0.0  # fresh episodes all
        env.extras = {"log": {}}
        env.reset_idx(torch.arange(4))  # each new episode drawn again: a share of 0 helps none ...
        assert not env.assisted.any()
        assert env.extras["log"][unhelped].item() == pytest.approx(1.0)  # ... after the ended ones were logged
        env.assisted[1] = True
        env.snapshot.qpos[1] = env.sim.qpos[1]  # a valid state to resume from, after an episode under way
        env.episode_length_buf[1] = 10  # (episode_steps 0: not scored)
        resume_world(env, 1)  # an episode resumed from its world's earlier state keeps that one's draw
        assert env.assisted[1]
        with pytest.raises(ValueError, match=r"ladder_assist.world_share=1.5"):
            LadderAssistSection(world_share=1.5)
    finally:
        lad.theta_deg[:], lad.risers[:], lad.length_m[:], env.started_on_ladder[:] = saved
        env.goal_reached_ever[:] = saved_goals
        env.cfg.ladder_assist = saved_cfg
        env.cfg.domain_rand.resume_previous_state_prob = saved_resume
        env.assisted[:] = True
        env.episode_steps[:] = 0
        env.reset_idx(torch.arange(4))
