import dataclasses
import re

import pytest
import torch
from tensordict import TensorDict

from legged_ladder.envs import LeggedEnv, LeggedEnvCfg
from legged_ladder.utils.config import apply_overrides
from legged_ladder.utils.registry import get_cfgs, get_task, make_env, register


def test_observation_groups_match_the_documented_layout(rough_env):
    obs = rough_env.get_observations()
    assert isinstance(obs, TensorDict)
    layout = rough_env.observation_layout()
    for group, rows in layout.items():
        name, start, size = rows[-1]
        assert obs[group].shape == (8, start + size)
        assert obs[group].dtype == torch.float32
    assert [r[0] for r in layout["policy"][:3]] == ["goal_direction", "goal_distance", "heading_error"]


def test_step_contract_and_auto_reset(rough_env):
    env = rough_env
    obs, rew, dones, extras = env.step(torch.zeros(8, 12))
    assert rew.shape == (8,) and rew.dtype == torch.float32
    assert dones.shape == (8,) and dones.dtype == torch.bool
    assert extras["time_outs"].shape == (8,)
    assert set(obs.keys()) == {"policy", "privileged"}
    # push worlds 2 and 5 to the last step of their episode: they time out and restart at length 0
    env.episode_length_buf[[2, 5]] = env.max_episode_length - 1
    before = env.episode_length_buf.clone()
    _, _, dones, extras = env.step(torch.zeros(8, 12))
    assert dones[[2, 5]].all() and extras["time_outs"][[2, 5]].all()
    assert (env.episode_length_buf[[2, 5]] == 0).all()
    others = [i for i in range(8) if i not in (2, 5) and not dones[i]]
    assert (env.episode_length_buf[others] == before[others] + 1).all()
    assert "Episode_Reward/position_tracking" in extras["log"]
    assert "Metrics/goal_reached" in extras["log"]


def test_tipping_over_terminates_without_time_out(rough_env):
    env = rough_env
    qpos = env.sim.qpos[3].clone()
    qpos[3:7] = torch.tensor([0.0, 1.0, 0.0, 0.0])  # upside down (180 deg roll)
    qpos[2] = 1.0
    env.sim.reset(torch.tensor([3]), qpos)
    _, _, dones, extras = env.step(torch.zeros(8, 12))
    assert dones[3] and not extras["time_outs"][3]


def test_wrong_action_shape_is_a_clear_error(rough_env):
    with pytest.raises(ValueError, match=r"actions must have shape \(8, 12\), got \(8, 3\)"):
        rough_env.step(torch.zeros(8, 3))


def test_stalling_marks_slow_bases_away_from_the_goal():
    """stalling (ours): 1 where the base is slower than rewards.stall_speed_m_s (0.1 m/s) and farther than
    stall_goal_distance_m (0.5 m) from its goal; off (scale 0) in every task unless asked for."""
    from types import SimpleNamespace

    from legged_ladder.envs.base_config import RewardsSection
    from legged_ladder.envs.mdp.rewards import REWARDS

    vel = torch.tensor([[0.0, 0.0, 0.0], [0.05, 0.0, 0.05], [0.3, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.2]])
    env = SimpleNamespace(
        robot=SimpleNamespace(base_lin_vel_b=vel),
        goal_dist=torch.tensor([2.0, 2.0, 2.0, 0.3, 2.0]),
        cfg=SimpleNamespace(rewards=RewardsSection()),
    )
    # standing far away, creeping (0.07 m/s), walking, standing near the goal, climbing straight up
    assert REWARDS["stalling"](env).tolist() == [1.0, 1.0, 0.0, 0.0, 0.0]
    for task in ("anymal_d_rough", "ladder_teacher", "ladder_student"):
        assert get_cfgs(task)[0].rewards.scales.stalling == 0.0, task


def test_stalling_over_a_window_counts_swaying_in_place():
    """rewards.stall_window_s > 0: stalled where the base moved less than stall_speed_m_s x window over the last
    window, a full window into the episode, whatever its speed now; the env keeps the window's displacement,
    restarted at each episode's start position; a negative window is an error naming it."""
    from types import SimpleNamespace

    from legged_ladder.envs.base_config import RewardsSection
    from legged_ladder.envs.mdp.rewards import REWARDS

    env = SimpleNamespace(
        robot=SimpleNamespace(base_lin_vel_b=torch.tensor([[0.5, 0.0, 0.0]]).repeat(5, 1)),  # all fast now
        goal_dist=torch.tensor([2.0, 2.0, 2.0, 0.3, 2.0]),
        base_moved_window_m=torch.tensor([0.03, 0.3, 0.03, 0.03, 0.09]),
        episode_steps=torch.tensor([60, 60, 10, 60, 50]),
        stall_window_steps=50,
        cfg=SimpleNamespace(rewards=RewardsSection(stall_window_s=1.0)),
    )
    # swaying in place, climbing 0.3 m/s, a young episode, near the goal, 9 cm in the window (under 0.1 m)
    assert REWARDS["stalling"](env).tolist() == [1.0, 0.0, 0.0, 0.0, 1.0]
    with pytest.raises(ValueError, match="rewards.stall_window_s must be >= 0"):
        RewardsSection(stall_window_s=-1.0)

    cfg, _ = get_cfgs("anymal_d_rough")
    cfg.env.num_envs, cfg.sim.device = 2, "cpu"
    cfg.rewards.scales.stalling, cfg.rewards.stall_window_s = -1.0, 0.1  # 5 policy steps
    env = make_env("anymal_d_rough", cfg, device="cpu")
    assert env.stall_window_steps == 5
    positions = [env.robot.base_pos.clone()]
    for _ in range(8):
        _, _, dones, _ = env.step(torch.ones(2, 12) * 0.3)
        assert not dones.any()
        positions.append(env.robot.base_pos.clone())
    moved = (positions[-1] - positions[-6]).norm(dim=-1)
    assert torch.allclose(env.base_moved_window_m, moved, atol=1e-6) and (moved > 0).all()
    env.reset_worlds(torch.tensor([0]))
    fresh = env.robot.base_pos[0].clone()
    assert env.base_moved_window_m[0] == 0.0
    env.step(torch.zeros(2, 12))
    # one step on, world 0's window reaches back to its start position alone, world 1's still 5 steps
    assert env.base_moved_window_m[0].item() == pytest.approx((env.robot.base_pos[0] - fresh).norm().item(), abs=1e-6)
    assert env.base_moved_window_m[1].item() == pytest.approx((env.robot.base_pos[1] - positions[-5][1]).norm().item())


def test_step_up_pays_each_foots_new_heights_standing_once():
    """step_up (ours): a standing foot gains what it rose above the highest it stood on this episode (the start's
    heights after a reset); a rise in the air, a step down and back up earn nothing; the env keeps that height per
    foot while the term is on, pays it as the term's reward, and forgets it with the episode; scale 0 in every task."""
    from legged_ladder.envs.mdp.rewards import foot_height_gain

    best = torch.full((1, 4), float("nan"))
    steps = [  # the four feet's heights (m) and whether each stands on something
        ([0.0, 0.0, 0.0, 0.5], [1, 1, 1, 0]),  # the start's heights, foot 3 in the air: no gain
        ([0.3, 0.0, 0.0, 0.8], [0, 1, 1, 1]),  # foot 0 lifted a rung (in the air: nothing); foot 3 lands 0.3 higher
        ([0.3, 0.0, 0.0, 0.8], [1, 1, 1, 1]),  # foot 0 lands on the next rung: 0.3
        ([0.0, 0.0, 0.0, 0.8], [1, 1, 1, 1]),  # steps back down: nothing
        ([0.3, 0.0, 0.0, 0.8], [1, 1, 1, 1]),  # and up again: nothing (the ratchet)
        ([0.6, 0.3, 0.0, 0.8], [1, 1, 1, 1]),  # two feet a rung higher each: 0.6
    ]
    gains = []
    for z, standing in steps:
        gain, best = foot_height_gain(best, torch.tensor([z]), torch.tensor([standing], dtype=torch.bool))
        gains.append(round(float(gain[0]), 5))
    assert gains == [0.0, 0.3, 0.3, 0.0, 0.0, 0.6]
    assert torch.allclose(best, torch.tensor([[0.6, 0.3, 0.0, 0.8]]))
    # rewards.step_up_hind_weight: the hind feet's (the last two) gains count that many times
    weight = torch.tensor([1.0, 1.0, 3.0, 3.0])
    gain, _ = foot_height_gain(best, torch.tensor([[0.7, 0.3, 0.2, 0.9]]), torch.ones(1, 4, dtype=torch.bool), weight)
    assert gain.item() == pytest.approx(0.1 + 3 * 0.2 + 3 * 0.1)
    for task in ("anymal_d_rough", "ladder_teacher", "ladder_student"):
        assert get_cfgs(task)[0].rewards.scales.step_up == 0.0, task
    cfg, _ = get_cfgs("anymal_d_rough")
    cfg.env.num_envs, cfg.sim.device = 2, "cpu"
    assert cfg.rewards.step_up_hind_weight == 1.0  # the default: all feet alike
    cfg.rewards.scales.step_up, cfg.rewards.step_up_hind_weight = 2.0, 3.0
    env = make_env("anymal_d_rough", cfg, device="cpu")
    column = list(env.reward_scales).index("step_up")
    for _ in range(10):
        env.step(torch.zeros(2, 12))
        feet_z = env.sim.xpos[:, env.foot_ids, 2]
        assert not env.foot_best_z.isnan().any() and (env.foot_best_z >= feet_z - 0.02).all()
    # the hind feet's rise over where they first stood (logged per world type): a few cm settling at the start; as if
    # they had first stood 0.25 m lower, 0.25
    assert not env.foot_first_z.isnan().any()
    assert (env.hind_foot_rise_m(torch.arange(2)) < 0.06).all()
    env.foot_first_z[1, 2:] = env.foot_best_z[1, 2:] - 0.25
    assert env.hind_foot_rise_m(torch.tensor([1])).item() == pytest.approx(0.25, abs=1e-5)
    # as if every foot had stood 10 cm lower so far: the standing feet gain about that in the next step (a hind foot's
    # 3 times), paid
    env.foot_best_z[:] = env.sim.xpos[:, env.foot_ids, 2] - 0.1
    before = env._episode_sum_table[:, column].clone()
    env.step(torch.zeros(2, 12))
    standing = (env.robot.foot_contact_force[..., 2] >= 20.0).float()
    assert (standing.sum(-1) >= 2).all(), standing
    expected = 0.1 * standing @ torch.tensor([1.0, 1.0, 3.0, 3.0])
    assert torch.allclose(env.foot_step_up_m, expected, atol=0.02 * 8), (env.foot_step_up_m, standing)
    assert torch.allclose(env._episode_sum_table[:, column] - before, 2.0 * env.foot_step_up_m, atol=1e-5)
    env.reset_idx(torch.tensor([0]))
    assert env.foot_best_z[0].isnan().all() and not env.foot_best_z[1].isnan().any()
    cfg.rewards.step_up_hind_weight = -1.0
    with pytest.raises(ValueError, match=r"rewards.step_up_hind_weight must be >= 0, got -1.0"):
        make_env("anymal_d_rough", cfg, device="cpu")
    assert env.foot_first_z[0].isnan().all() and env.hind_foot_rise_m(torch.tensor([0])).item() == 0.0


def test_misspelled_reward_scale_fails_at_start_up():
    env_cfg, _ = get_cfgs("anymal_d_rough")
    with pytest.raises(KeyError, match="position_trackin"):
        apply_overrides(env_cfg, ["rewards.scales.position_trackin=2.0"])
    env_cfg.rewards.scales = dict(dataclasses.asdict(env_cfg.rewards.scales), position_trackin=2.0)
    env_cfg.env.num_envs, env_cfg.sim.device = 2, "cpu"
    with pytest.raises(ValueError, match="reward scale 'position_trackin' names no term of envs/mdp/rewards.py"):
        LeggedEnv(env_cfg)


def test_an_undeclared_observation_term_is_named_in_the_error(rough_env, monkeypatch):
    monkeypatch.setattr(type(rough_env), "POLICY_OBS", (*rough_env.POLICY_OBS, ("joint_jerk", 12)))
    with pytest.raises(KeyError, match="observation term 'joint_jerk' is not in envs/mdp/observations.py"):
        rough_env._group(rough_env.POLICY_OBS)


def test_registry_errors():
    with pytest.raises(KeyError, match="unknown task 'ladder_teacherr'.*anymal_d_rough"):
        get_task("ladder_teacherr")
    with pytest.raises(ValueError, match="already registered"):
        register("anymal_d_rough", LeggedEnv, LeggedEnvCfg(), None)
    with pytest.raises(TypeError, match="unexpected arguments"):
        make_env("anymal_d_rough", num_env=3)


@pytest.mark.parametrize(
    "override, message",
    [
        ("rewards.scales.joints=abc", "rewards.scales.joints='abc': expected a number"),
        ("commands.goal_distance_m=5", "commands.goal_distance_m=5: expected a sequence"),
        ("commands.goal_distance_m=(1.0, 2.0, 3.0)", "expected 2 values"),
        ("terrain.curriculum=1", "terrain.curriculum=1: expected True or False"),
        ("env.num_envs=2.5", "env.num_envs=2.5: expected an integer"),
        ("env.episode_length_s=0", "env.episode_length_s=0.0: the episode length must be positive"),
        ("env.end_after_goal_s=-1", "env.end_after_goal_s=-1.0: the time after the goal (None: full episodes) must"),
        ("train.num_steps_per_env=0", "num_steps_per_env=0: the steps per env must be positive"),
        ("train.algorithm.learning_rate=abc", "learning_rate='abc': expected a number"),
        ("commands.goal_base_height_m=abc", "goal_base_height_m='abc': expected a number or None"),
        ("terrain.ladder_fraction=1.5", "terrain.ladder_fraction=1.5: a probability or share must lie in [0, 1]"),
        ("env.base_yaw=sideways", "env.base_yaw='sideways': use 'twist' or 'heading'"),
        ("rewards.step_up_hind_weight=-1", "rewards.step_up_hind_weight must be >= 0, got -1.0"),
    ],
)
def test_bad_overrides_are_named_before_anything_is_built(override, message, log_root):
    from legged_ladder import train

    with pytest.raises(ValueError, match=re.escape(message)):
        train.main(["--task=anymal_d_rough", "--num_envs", "8", "--device", "cpu", override])
    assert not log_root.exists()  # no half-made run folder


def test_a_training_key_without_its_prefix_is_pointed_to_it():
    import argparse

    from legged_ladder.utils import cli

    args = argparse.Namespace(task="anymal_d_rough", list_tasks=False, overrides=["algorithm.learning_rate=3e-4"])
    with pytest.raises(KeyError, match=r"take the prefix train.: train.algorithm.learning_rate=3e-4"):
        cli.task_cfgs(args)
    args.overrides = ["train.obs_groups.critc=['policy']"]
    with pytest.raises(KeyError, match=r"obs_groups has no 'critc' \(has \['actor', 'critic'\]\)"):
        cli.task_cfgs(args)


def test_good_overrides_convert_losslessly():
    from legged_ladder.utils.registry import get_cfgs

    cfg, train_cfg = get_cfgs("ladder_teacher")
    apply_overrides(cfg, ["terrain.ladder.theta_deg=(45, 90)", "rewards.scales.joints=-1", "height_scan_bvh=False"])
    apply_overrides(train_cfg, ["algorithm.learning_rate=3e-4", "obs_groups.critic=['policy']"])
    assert cfg.terrain.ladder.theta_deg == (45.0, 90.0) and isinstance(cfg.terrain.ladder.theta_deg[0], float)
    assert cfg.rewards.scales.joints == -1.0 and cfg.height_scan_bvh is False
    assert train_cfg.obs_groups["critic"] == ["policy"]
    apply_overrides(cfg, ["commands.goal_base_height_m=1", "ladder_starts.prob=1"])  # optional and share fields
    assert cfg.commands.goal_base_height_m == 1.0 and isinstance(cfg.commands.goal_base_height_m, float)
    fresh, _ = get_cfgs("ladder_teacher")
    apply_overrides(fresh, ["commands.goal_base_height_m=None"])
    assert fresh.commands.goal_base_height_m is None


@pytest.mark.parametrize(
    "flags, message",
    [
        (["--max_iterations", "0"], "--max_iterations 0: train at least one iteration"),
        (["--max_iterations", "-1"], "--max_iterations -1"),
        (["--load_run", "x"], "--load_run/--checkpoint choose the checkpoint of --resume"),
    ],
)
def test_train_flags_that_would_do_nothing_are_errors(flags, message, capsys):
    from legged_ladder import train

    with pytest.raises(SystemExit):
        train.parse_args(["--task=anymal_d_rough", *flags])
    assert message in capsys.readouterr().err


def test_a_warning_says_when_worlds_keep_blowing_up():
    cfg, _ = get_cfgs("anymal_d_rough")
    apply_overrides(cfg, ["domain_rand.max_push_vel_m_s=1e30", "domain_rand.push_interval_s=0.02"])
    env = make_env("anymal_d_rough", cfg, num_envs=2, device="cpu")
    with pytest.warns(RuntimeWarning, match="worlds blew up"):
        for _ in range(env.BAD_WORLD_CHECK_STEPS):
            obs, rew, _, _ = env.step(torch.zeros(2, 12))
    assert torch.isfinite(rew).all() and torch.isfinite(obs["policy"]).all()


def test_the_documented_live_views_share_the_sims_memory(rough_env):
    from dataclasses import fields

    from legged_ladder.envs.state import LIVE_FIELDS

    env, sim = rough_env, rough_env.sim
    sim_memory = {t.untyped_storage().data_ptr() for t in (sim.qpos, sim.qvel, sim.joint_torque)}
    for f in fields(env.robot):
        shares = getattr(env.robot, f.name).untyped_storage().data_ptr() in sim_memory
        assert shares == (f.name in LIVE_FIELDS), f.name


def test_episode_rewards_are_logged_as_the_sum_of_the_episodes_terms(rough_env):
    """Episode_Reward/<term>: the term summed over the ended episode, per second of the episode length."""
    env = rough_env
    env.episode_length_buf[:] = 1
    for _ in range(2):  # sums to clear
        env.step(torch.zeros(8, 12))
    env.reset_worlds(torch.tensor([2]))
    totals = dict.fromkeys(env.reward_scales, 0.0)
    for step in range(4):
        if step == 3:
            env.episode_length_buf[2] = env.max_episode_length - 1  # world 2 alone times out in this step
        _, _, dones, extras = env.step(torch.zeros(8, 12))
        for name, term in env.reward_terms.items():
            totals[name] += term[2].item()
    assert dones.nonzero().flatten().tolist() == [2]
    for name, total in totals.items():
        logged = extras["log"][f"Episode_Reward/{name}"]
        assert logged.item() == pytest.approx(total / env.cfg.env.episode_length_s, rel=1e-5, abs=1e-7), name


def test_end_after_goal_s_times_an_episode_out_that_long_after_its_goal(rough_env):
    """env.end_after_goal_s: the episode ends (a time-out, not a failure) N steps after the goal was first
    reached; without the option (the default) standing at the goal goes on."""
    env = rough_env
    assert env.cfg.env.end_after_goal_s is None and env.end_after_goal_steps is None
    try:
        for limit in (None, 3):
            env.end_after_goal_steps = limit
            env.reset_worlds(torch.arange(8))
            env.episode_length_buf[:] = 0
            env.goal_pos_w[4] = env.sim.qpos[4, :3]  # world 4 stands on its goal from the first step
            ended = []
            for step in range(5):
                _, _, dones, extras = env.step(torch.zeros(8, 12))
                if dones[4]:
                    ended.append(step)
                    assert extras["time_outs"][4]
            # reached in step 0: with a limit of 3 steps it ends in step 3 (0.06 s later), once
            assert ended == ([] if limit is None else [3]), limit
    finally:
        env.end_after_goal_steps = None
        env.reset_worlds(torch.arange(8))
