"""The simulation protocol of evaluate.py: protocol ladders, pushes, the success rule and failure
breakdown on scripted rollouts, the files a tiny evaluation writes, and clear errors for bad input."""

import json
import math

import pytest
import torch

from legged_ladder import evaluate, evaluation
from legged_ladder.evaluation import Protocol
from legged_ladder.terrain.ladder import front_feet_under_rung


def test_protocol_ladders_lie_in_the_paper_ranges_with_cylindrical_rungs():
    p = Protocol(ladders_per_cell=7, num_envs=20 * 9)
    lad, cell, idx = evaluation.sample_protocol_ladders(p, "cpu")
    assert len(cell) == 180 and p.agents_per_cell == 9
    for c, (theta, radius) in enumerate(p.cells):
        m = cell == c
        assert torch.allclose(lad.theta_deg[m], torch.tensor(theta))
        assert torch.allclose(lad.rung_major_m[m], torch.tensor(radius / 100))
    assert torch.equal(lad.rung_major_m, lad.rung_minor_m)  # cylinders
    assert ((lad.length_m >= 1.0) & (lad.length_m <= 3.0)).all()
    assert ((lad.width_m >= 1.0) & (lad.width_m <= 1.25)).all()
    assert ((lad.spacing_m >= 0.275) & (lad.spacing_m <= 0.325)).all()
    assert not lad.risers.any()
    assert idx.max() == 6  # 9 agents share 7 ladders round-robin
    again, _, _ = evaluation.sample_protocol_ladders(p, "cpu")
    assert torch.equal(again.length_m, lad.length_m)  # same seed, same ladders


def test_risers_flag_closes_or_narrows_the_boards_of_every_protocol_ladder():
    base = ["--task", "ladder_teacher", "--thetas", "10", "--radii", "2.5", "--num_envs", "4", "--ladders", "2"]
    for extra, open_ in ((["--risers"], 0.0), (["--risers", "0.5"], 0.5)):
        p = evaluate.protocol_from_args(evaluate.parse_args(base + extra))
        lad, _, _ = evaluation.sample_protocol_ladders(p, "cpu")
        assert lad.risers.all() and torch.allclose(lad.riser_open, torch.tensor(open_))
    assert not evaluate.protocol_from_args(evaluate.parse_args(base)).risers
    with pytest.raises(ValueError, match="riser_open=1.0 must be in"):
        Protocol(risers=True, riser_open=1.0)
    with pytest.raises(ValueError, match="nonzero only with risers"):
        Protocol(riser_open=0.5)


def test_push_schedule_every_five_seconds_with_one_meter_per_second_std():
    every, pushes = evaluation.push_schedule(Protocol(), 20000, 0.02)
    assert every == 250 and pushes.shape == (3, 20000, 2)  # at 5, 10 and 15 s
    assert pushes.std().item() == pytest.approx(1.0, abs=0.02) and pushes.mean().abs() < 0.02
    _, calm = evaluation.push_schedule(Protocol(noise_free=True), 10, 0.02)
    assert (calm == 0).all()
    _, same = evaluation.push_schedule(Protocol(), 20000, 0.02)
    assert torch.equal(same, pushes)


def test_outcomes_from_success_termination_and_height():
    success = torch.tensor([True, False, False, False, False])
    terminated = torch.tensor([False, True, True, False, False])
    rose = torch.tensor([True, False, True, False, True])
    names = [evaluation.OUTCOMES[i] for i in evaluation.classify(success, terminated, rose)]
    assert names == ["success", "tipped_over", "fell_off_ladder", "timed_out_below_first_rung", "timed_out_on_ladder"]


def test_invalid_protocols_are_named():
    with pytest.raises(ValueError, match=r"thetas \[95.0\] must lie in \(0, 90\]"):
        Protocol(thetas_deg=(95.0,))
    with pytest.raises(ValueError, match="radius 20.0 cm do not fit"):
        Protocol(radii_cm=(20.0,))
    with pytest.raises(ValueError, match="num_envs=3 must be at least the number of cells"):
        Protocol(num_envs=3)
    from legged_ladder.utils.registry import get_cfgs

    cfg, _ = get_cfgs("ladder_teacher")  # ladders longer than the model's rung slots and rails are refused
    with pytest.raises(ValueError, match=r"lengths \[1.0, 5.0\] m: ladders up to 5.0 m exceed"):
        evaluation.prepare_env_cfg(cfg, Protocol(lengths_m=(1.0, 5.0)))
    from legged_ladder.envs.ladder_config import LadderAssistSection

    cfg.ladder_assist = LadderAssistSection(into_ladder_fraction=0.3, world_share=0.5)  # helped agents not recorded
    with pytest.raises(ValueError, match=r"ladder_assist.world_share=0.5: an evaluation helps every agent or none"):
        evaluation.prepare_env_cfg(cfg, Protocol())
    cfg.ladder_assist = LadderAssistSection(into_ladder_fraction=0.3)  # every agent helped (the judge's mid_help)
    evaluation.prepare_env_cfg(cfg, Protocol())


def test_rung_starts_protocol_puts_every_agent_on_its_rungs():
    """--rung_starts: every agent starts mid-climb on its protocol ladder (70 and 90 deg, pocket holds), the
    output folders say so; bad choices are named."""
    from legged_ladder.utils.registry import get_cfgs, make_env

    p = Protocol(thetas_deg=(70.0, 90.0), radii_cm=(2.5,), ladders_per_cell=2, num_envs=4, rung_starts="pocket")
    assert p.mode == "protocol_rung_starts_pocket"
    cfg, _ = get_cfgs("ladder_teacher")
    evaluation.prepare_env_cfg(cfg, p)
    env = make_env("ladder_teacher", cfg, device="cpu")
    ladders, _, _ = evaluation.sample_protocol_ladders(p, "cpu")
    env.terrain.fix_ladders(ladders)
    env.reset_worlds(torch.arange(4))
    assert env.started_on_rungs.all() and env.pocket_holds(torch.arange(4)).all()
    assert (env.robot.base_pos[:, 2] > env.terrain.ladder.params.first_rung_top_z() + 0.3).all()
    # held at their start targets for 0.4 s, the hind hooks stay on their rungs: a hind foot up from the step it
    # lands (they spawn 5 mm above; measured 90-95% of the steps)
    short = Protocol(
        thetas_deg=(70.0, 90.0), radii_cm=(2.5,), ladders_per_cell=2, num_envs=4, rung_starts="pocket", time_limit_s=0.4
    )
    res = evaluation.run_protocol(env, evaluation.HoldStartTargets(env), short, progress=False)
    assert (res["hind_foot_up_share"] > 0.8).all(), res["hind_foot_up_share"]
    assert (res["feet_up_at_end"] >= 2).all(), res["feet_up_at_end"]  # the hind hooks still on their rungs
    with pytest.raises(ValueError, match="rung_starts='hook' must be one of"):
        Protocol(rung_starts="hook")
    with pytest.raises(ValueError, match="rung_starts need 2 rungs or more: ladders of 0.5 m"):
        Protocol(rung_starts="sole", lengths_m=(0.5, 0.9))


def test_trap_starts_protocol_asks_every_open_ladder_world_for_a_trap_start():
    """--trap_starts: the env config asks every ladder world for a trap start (LadderEnv.trap_starts, tested
    with the curriculum) and no other ladder start, the output folders say so; risers or rung starts with it
    are refused by name."""
    from legged_ladder.utils.registry import get_cfgs

    p = Protocol(thetas_deg=(30.0,), radii_cm=(2.5,), ladders_per_cell=2, num_envs=2, trap_starts=True, noise_free=True)
    assert p.mode == "noise_free_trap_starts"
    cfg, _ = get_cfgs("ladder_teacher")
    cfg.ladder_starts.prob = cfg.ladder_starts.open_prob = cfg.ladder_starts.bank_prob = 0.3
    evaluation.prepare_env_cfg(cfg, p)
    s = cfg.ladder_starts
    assert (s.trap_prob, s.prob, s.open_prob, s.bank_prob) == (1.0, 0.0, 0.0, 0.0)
    evaluation.prepare_env_cfg(cfg, Protocol())
    assert cfg.ladder_starts.trap_prob == 0.0  # a training config's trap starts do not carry into the protocol
    for bad in ({"risers": True}, {"rung_starts": "pocket", "lengths_m": (1.0, 3.0)}):
        with pytest.raises(ValueError, match="trap_starts start under rung 1 of open ladders"):
            Protocol(trap_starts=True, **bad)
    # a cell's trap starts are counted, and their success is given apart from the agents that had no room
    res = {
        "cell": torch.zeros(4, dtype=torch.long),
        "started_in_trap": torch.tensor([True, True, True, False]),
        "outcome": torch.tensor([0, 3, 3, 0]),
        "climb_speed_m_s": torch.tensor([0.2, math.nan, math.nan, 0.2]),
    }
    (cell,) = evaluation.summarize(res, Protocol(thetas_deg=(30.0,), radii_cm=(2.5,), num_envs=4))["cells"]
    assert cell["trap_starts"] == 3 and cell["trap_success_rate"] == pytest.approx(1 / 3, abs=1e-3)  # (rounded)
    assert cell["success_rate"] == 0.5


def _teacher_on_protocol_ladders(p: Protocol):
    """A CPU ladder_teacher env prepared for protocol ``p``, on its ladders."""
    from legged_ladder.utils.registry import get_cfgs, make_env

    cfg, _ = get_cfgs("ladder_teacher")
    evaluation.prepare_env_cfg(cfg, p)
    env = make_env("ladder_teacher", cfg, device="cpu")
    ladders, _, _ = evaluation.sample_protocol_ladders(p, "cpu")
    env.terrain.fix_ladders(ladders)
    return env


def test_rung_where_starts_every_agent_on_the_same_share_of_its_ladder():
    """--rung_where: 0 puts the hind feet on rung 1, 1 on the highest rung that leaves the front feet one (the
    base higher up the same ladders); the output folder names it; bad values are named."""

    low = Protocol(
        thetas_deg=(45.0,), radii_cm=(2.5,), ladders_per_cell=2, num_envs=2, rung_starts="pocket", rung_where=0.0
    )
    assert low.mode == "protocol_rung_starts_pocket_at0"
    env = _teacher_on_protocol_ladders(low)
    assert env.cfg.ladder_starts.rung_where == 0.0
    ids, lad = torch.arange(2), env.terrain.ladder
    hind_z = {}
    for where in (0.0, 1.0):
        env.cfg.ladder_starts.rung_where = where
        env.reset_worlds(ids)
        assert env.started_on_rungs.all()
        hind_z[where] = env.sim.xpos[:, env.foot_ids][:, 2:, 2].mean(-1)  # LEGS order: the hind feet last
    rungs_z = lad.params.rung_centers(lad.max_rungs)[..., 2]  # [2, R]
    first, n = rungs_z[:, 0], lad.params.num_rungs
    assert (n >= 5).all()  # the protocol's 1-3 m ladders: 3 rungs or more between the two
    assert ((hind_z[0.0] - first).abs() < 0.08).all()  # on rung 1 (its sole a few cm above the axis)
    gap = (env.stance_span_m / lad.params.spacing_m).round().long().clamp(min=1)
    top_hind = rungs_z[torch.arange(2), n - 1 - gap]
    assert ((hind_z[1.0] - top_hind).abs() < 0.08).all()  # on the highest rung that leaves the front feet one
    from legged_ladder.envs.ladder_config import LadderStartSection

    with pytest.raises(ValueError, match=r"ladder_starts.rung_where=2.0: must be None or in \[0, 1\]"):
        LadderStartSection(rung_where=2.0)
    for bad in (
        {"rung_where": 1.5, "rung_starts": "pocket"},
        {"rung_where": True, "rung_starts": "pocket"},
        {"rung_where": 0.5},
    ):
        with pytest.raises(ValueError, match="rung_where=.* must lie in \\[0, 1\\], and only with rung_starts"):
            Protocol(**bad)


def test_dismount_protocol_starts_every_agent_with_its_front_feet_on_the_platform():
    """--dismount (with --rung_starts): every agent's front feet stand on the platform, its hind feet on the
    rungs below; the output folder names it; it needs rung starts and no rung_where."""

    p = Protocol(
        thetas_deg=(60.0,), radii_cm=(2.5,), ladders_per_cell=2, num_envs=2, rung_starts="pocket", dismount=True
    )
    assert p.mode == "protocol_rung_starts_pocket_dismount"
    env = _teacher_on_protocol_ladders(p)
    assert env.cfg.ladder_starts.dismount_prob == 1.0
    env.reset_worlds(torch.arange(2))
    assert env.started_on_rungs.all() and env.rung_dismount.all()
    lad = env.terrain.ladder.params
    feet = env.sim.xpos[:, env.foot_ids]
    assert ((feet[:, :2, 2] - env.sole_offset_m - lad.top()[:, 2:3]).abs() < 0.01).all()  # front: on the top
    assert (feet[:, :2, 0] > lad.platform_edge_x()[:, None]).all()
    assert (feet[:, 2:, 2] < lad.top()[:, 2:3] - 0.1).all()  # hind: on the rungs below
    plain = Protocol(thetas_deg=(60.0,), radii_cm=(2.5,), num_envs=2, rung_starts="pocket")
    cfg = env.cfg
    evaluation.prepare_env_cfg(cfg, plain)
    assert cfg.ladder_starts.dismount_prob == 0.0
    for bad in ({"dismount": True}, {"dismount": True, "rung_starts": "pocket", "rung_where": 1.0}):
        with pytest.raises(ValueError, match="dismount starts are rung starts at the top: only with rung_starts"):
            Protocol(**bad)


def test_a_cell_counts_its_time_outs_on_the_ladder_by_feet_up():
    """The failures that timed out on the ladder, by how many feet were off the floor at the end (0-4); the
    other outcomes do not count, and a summary without the column has no such entry."""
    on_ladder = 1 + evaluation.FAILURES.index("timed_out_on_ladder")
    below = 1 + evaluation.FAILURES.index("timed_out_below_first_rung")
    res = {
        "cell": torch.zeros(6, dtype=torch.long),
        "outcome": torch.tensor([0, on_ladder, on_ladder, on_ladder, below, on_ladder]),
        "feet_up_at_end": torch.tensor([4, 3, 3, 4, 0, 2]),
        "climb_speed_m_s": torch.full((6,), math.nan),
    }
    p = Protocol(thetas_deg=(60.0,), radii_cm=(2.5,), num_envs=6)
    (cell,) = evaluation.summarize(res, p)["cells"]
    assert cell["timed_out_on_ladder_by_feet_up"] == [0, 0, 1, 2, 1]
    del res["feet_up_at_end"]
    assert "timed_out_on_ladder_by_feet_up" not in evaluation.summarize(res, p)["cells"][0]


def test_a_cell_gives_its_success_per_ladder_length():
    """Bins of 0.5 m from the shortest length rounded down cover the protocol's range (the last one holds its
    upper edge); each gives its agents and their success rate, None where a bin has no agent."""
    assert evaluation.length_bins((1.0, 3.0)) == [(1.0, 1.5), (1.5, 2.0), (2.0, 2.5), (2.5, 3.0)]
    assert evaluation.length_bins((0.5, 0.9)) == [(0.5, 1.0)]
    assert evaluation.length_bins((1.2, 1.2)) == [(1.0, 1.5)]
    res = {
        "cell": torch.zeros(6, dtype=torch.long),
        "outcome": torch.tensor([0, 0, 3, 0, 3, 3]),
        "length_m": torch.tensor([1.1, 1.4, 1.5, 2.4, 3.0, 2.9]),  # 1.5: an inner edge, in the upper bin
        "climb_speed_m_s": torch.tensor([0.2, 0.2, math.nan, 0.2, math.nan, math.nan]),
    }
    (cell,) = evaluation.summarize(res, Protocol(thetas_deg=(45.0,), radii_cm=(2.5,), num_envs=6))["cells"]
    rows = [(r["from_m"], r["to_m"], r["agents"], r["success_rate"]) for r in cell["success_by_length"]]
    assert sum(r["agents"] for r in cell["success_by_length"]) == 6
    assert rows == [(1.0, 1.5, 2, 1.0), (1.5, 2.0, 1, 0.0), (2.0, 2.5, 1, 1.0), (2.5, 3.0, 2, 0.0)]
    res["length_m"] = torch.tensor([1.1, 1.2, 1.3, 1.4, 1.45, 1.49])
    (cell,) = evaluation.summarize(res, Protocol(thetas_deg=(45.0,), radii_cm=(2.5,), num_envs=6))["cells"]
    assert [r["success_rate"] for r in cell["success_by_length"]] == [0.5, None, None, None]


@pytest.fixture(scope="module")
def eval_env():
    """A ladder_teacher env prepared for a 2-cell protocol with 2 agents per cell."""
    from legged_ladder.utils.registry import get_cfgs, make_env

    p = Protocol(thetas_deg=(70.0, 90.0), radii_cm=(2.5,), ladders_per_cell=2, num_envs=4, time_limit_s=0.4)
    cfg, _ = get_cfgs("ladder_teacher")
    evaluation.prepare_env_cfg(cfg, p)
    return make_env("ladder_teacher", cfg, device="cpu"), p


def _tip_and_carry_to_goal(env):
    """A scripted policy of zero actions that, before the third step, flips agent 0 upside down (a tip-over) and
    puts agent 1's base at its goal, standing on the platform (a success); agents 2-3 stand."""
    zero = torch.zeros(env.num_envs, 12)
    calls = [0]

    def scripted(obs):
        calls[0] += 1
        if calls[0] == 3:
            q = env.sim.qpos[0].clone()
            q[3:7] = torch.tensor([0.0, 1.0, 0.0, 0.0])  # upside down
            q[2] = 1.0
            env.sim.reset(torch.tensor([0]), q)
            q = env.sim.qpos[1].clone()
            q[:3] = env.goal_pos_w[1] + torch.tensor([0.0, 0.0, 0.02])
            q[3:7] = torch.tensor([1.0, 0.0, 0.0, 0.0])
            q[7:] = env.default_joint_pos
            env.sim.reset(torch.tensor([1]), q)
        return zero

    return scripted


def test_success_rule_on_scripted_rollouts(eval_env):
    """Agent 0 is flipped over (a tip-over), agent 1 is carried up beside its goal (a success with its
    time), agents 2-3 stand still until the time limit (timed out below the first rung)."""
    env, p = eval_env
    res = evaluation.run_protocol(env, _tip_and_carry_to_goal(env), p, progress=False)
    names = [evaluation.OUTCOMES[i] for i in res["outcome"]]
    assert names == ["tipped_over", "success", "timed_out_below_first_rung", "timed_out_below_first_rung"]
    assert res["time_to_goal_s"][1].item() == pytest.approx(3 * env.dt)
    assert math.isfinite(res["climb_speed_m_s"][1].item())  # its feet landed on the platform after the goal
    assert res["time_to_goal_s"][[0, 2, 3]].isnan().all()
    assert (res["front_feet_under_rung1_share"][2:] == 0).all()  # standing before the ladder
    assert res["climb_height_m"][1].item() > 1.0  # carried up to its goal on the platform
    assert (res["climb_height_m"][2:] < 0.05).all()
    assert (res["front_foot_up_share"][2:] == 0).all() and (res["hind_foot_up_share"][2:] == 0).all()  # on the floor
    assert (res["feet_up_at_end"][2:] == 0).all() and res["feet_up_at_end"][1].item() == 4  # carried up: all four
    for name in evaluation.VIOLATION_SHARES:  # the standing stance is inside every limit
        assert (res[name][2:] == 0).all(), name
    summary = evaluation.summarize(res, p)
    assert [c["success_rate"] for c in summary["cells"]] == [0.5, 0.0]
    assert summary["cells"][0]["failures"]["tipped_over"] == 1
    assert summary["cells"][1]["failures"]["timed_out_below_first_rung"] == 2
    assert env.terrain.ladder.fixed is None  # training's sampling is back


def test_time_beyond_a_joint_limit_is_counted_per_agent(eval_env):
    """Agent 0 drives its left-front hip flexion far past the soft range (+10 rad of target): it spends most
    of the 0.4 s beyond the joint-position limit, demanding more than the drive's peak torque on the way; the
    others stand inside every limit. The cell summary gives the agents' mean."""
    env, p = eval_env
    actions = torch.zeros(env.num_envs, 12)
    actions[0, 1] = 10.0 / env.cfg.control.action_scale  # LF_HFE (JOINT_NAMES order)
    res = evaluation.run_protocol(env, lambda obs: actions, p, progress=False)
    position, _, torque = (res[name] for name in evaluation.VIOLATION_SHARES)
    assert position[0] > 0.5 and torque[0] > 0
    for name in evaluation.VIOLATION_SHARES:
        assert (res[name][1:] == 0).all(), name
    cell = evaluation.summarize(res, p)["cells"][0]
    mean = position[res["cell"] == 0].mean().item()
    assert cell["violation_joint_position_share"] == pytest.approx(mean, abs=1e-3)


def test_standing_still_counts_as_stalled():
    """Under zero actions the robots stand before their ladders: stalled for most of the time after the first
    window (they settle from the spawn for another half second), and the cell summary gives the failures'
    mean."""
    from legged_ladder.utils.registry import get_cfgs, make_env

    p = Protocol(thetas_deg=(70.0,), radii_cm=(2.5,), ladders_per_cell=2, num_envs=2, time_limit_s=4.0)
    cfg, _ = get_cfgs("ladder_teacher")
    evaluation.prepare_env_cfg(cfg, p)
    env = make_env("ladder_teacher", cfg, device="cpu")
    res = evaluation.run_protocol(env, lambda obs: torch.zeros(env.num_envs, 12), p, progress=False)
    assert (res["outcome"] == evaluation.OUTCOMES.index("timed_out_below_first_rung")).all()
    unwatched = evaluation.STALL_WINDOW_S / p.time_limit_s  # the first window: nothing to compare with yet
    share = res["stalled_share"]
    assert ((share > 0.5) & (share <= 1.0 - unwatched + 0.01)).all()  # measured: 0.63 of at most 0.75
    cell = evaluation.summarize(res, p)["cells"][0]
    assert cell["stalled_share_failures"] == pytest.approx(share.mean().item(), abs=1e-3)


def test_reward_terms_per_second_from_a_time_on(eval_env):
    """reward_terms_from_s: each agent's reward per second by term over its unresolved steps from that time on
    (here all four stand to the time limit), with the total; per cell the medians by outcome. Off by default; an
    agent with no counted step gets NaN."""
    import dataclasses

    env, p = eval_env
    zero = torch.zeros(env.num_envs, 12)
    off = evaluation.run_protocol(env, lambda o: zero, p, progress=False)
    assert not any(k.startswith(evaluation.REWARD_PREFIX) for k in off)
    seen = []
    q = dataclasses.replace(p, reward_terms_from_s=0.2)
    res = evaluation.run_protocol(
        env, lambda o: zero, q, progress=False, on_step=lambda: seen.append(dict(env.reward_terms))
    )
    assert (res["outcome"] == evaluation.OUTCOMES.index("timed_out_below_first_rung")).all()
    counted = seen[round(0.2 / env.dt) :]  # from 0.2 s on (the protocol ends the episodes, not the env)
    assert len(counted) == 10 and set(env.reward_terms) == set(seen[0])
    total = torch.zeros(env.num_envs)
    for name in env.reward_terms:
        want = torch.stack([s[name] for s in counted]).sum(0) / (len(counted) * env.dt)
        assert torch.allclose(res[f"reward_per_s_{name}"], want, atol=1e-5), name
        total += want
    assert torch.allclose(res["reward_per_s_total"], total, atol=1e-5)
    assert (res["reward_per_s_total"] != 0).all()  # the terms act on a standing robot (joints, Base Motion, ...)
    cell = evaluation.summarize(res, q)["cells"][1]
    rates = cell["reward_per_s_by_outcome"]["timed_out_below_first_rung"]
    assert list(cell["reward_per_s_by_outcome"]) == ["timed_out_below_first_rung"] and rates["agents"] == 2
    assert rates["total"] == pytest.approx(res["reward_per_s_total"][2:].mean().item(), abs=1e-4)  # of two: their mean
    assert q.mode == "protocol_rewards0.2s"  # a diagnostic run has its own default folder
    late = dataclasses.replace(p, reward_terms_from_s=0.39)  # from step 20 (rounded up) of 20
    with pytest.raises(ValueError, match=r"reward_terms_from_s=0.39 starts at step 20: the policy acts for 20 steps"):
        evaluation.run_protocol(env, lambda o: zero, late, progress=False)


def test_reward_terms_count_each_agent_to_the_step_that_resolves_it(eval_env):
    """The scripted rollout of _tip_and_carry_to_goal: agent 0 tips over and agent 1 reaches its
    goal on the third step, which still counts (the tip-over's termination term with it); agents 2-3 stand to the
    time limit. From 0.1 s on, the first two have no counted step (NaN) and their cell no medians."""
    import dataclasses

    env, p = eval_env

    def rollout(from_s):
        seen, q = [], dataclasses.replace(p, reward_terms_from_s=from_s)
        grab = lambda: seen.append(dict(env.reward_terms))
        res = evaluation.run_protocol(env, _tip_and_carry_to_goal(env), q, progress=False, on_step=grab)
        return res, seen, q

    res, seen, q = rollout(0.0)
    names = [evaluation.OUTCOMES[i] for i in res["outcome"]]
    assert names == ["tipped_over", "success", "timed_out_below_first_rung", "timed_out_below_first_rung"]
    steps = torch.tensor([3, 3, len(seen), len(seen)])
    for name in env.reward_terms:
        per_step = torch.stack([s[name] for s in seen])  # [steps, agents]
        want = torch.stack([per_step[: steps[i], i].sum() for i in range(4)]) / (steps * env.dt)
        assert torch.allclose(res[f"reward_per_s_{name}"], want, atol=1e-5), name
    if "termination" in env.reward_terms:
        assert res["reward_per_s_termination"][0] < 0 and (res["reward_per_s_termination"][1:] == 0).all()
    assert list(evaluation.reward_medians(res)) == ["success", "tipped_over", "timed_out_below_first_rung"]
    late, _, q = rollout(0.1)
    assert late["reward_per_s_total"][:2].isnan().all() and not late["reward_per_s_total"][2:].isnan().any()
    cells = evaluation.summarize(late, q)["cells"]
    assert cells[0]["reward_per_s_by_outcome"] == {} and cells[1]["reward_per_s_by_outcome"]


def test_evaluate_prints_what_standing_earns_under_the_given_reward_overrides(tmp_path, capsys):
    out = tmp_path / "hold"
    args = ["--task=ladder_teacher", "--hold_start", "--thetas", "90", "--radii", "2.5", "--ladders", "1"]
    args += ["--num_envs", "1", "--time_limit", "0.6", "--device", "cpu", "--out", str(out)]
    summary = evaluate.main(args + ["--reward_terms_from", "0.1", "rewards.scales.stalling=-1.0"])
    printed = capsys.readouterr().out
    assert "reward per second from 0.1 s on" in printed and "timed_out_below_first_rung (1 agent): total" in printed
    header = (out / "agents.csv").read_text().splitlines()[0].split(",")
    assert "reward_per_s_stalling" in header and "reward_per_s_total" in header
    assert header[-3:] == ["outcome", "time_to_goal_s", "climb_speed_m_s"]
    rates = summary["cells"][0]["reward_per_s_by_outcome"]["timed_out_below_first_rung"]
    assert "stalling" in rates and rates["stalling"] <= 0  # charged, never paid
    assert summary["mode"] == "protocol_rewards0.1s"
    with pytest.raises(ValueError, match=r"reward_terms_from_s=0.6 must lie in \[0, time_limit_s=0.6\) s"):
        evaluate.main(args + ["--reward_terms_from", "0.6"])
    with pytest.raises(SystemExit, match="--reward_terms_from 1.0 sums a protocol's rewards: not with --perturb"):
        evaluate.main(["--task=ladder_teacher", "--perturb", "--reward_terms_from", "1"])


def test_tiny_evaluation_writes_csv_json_png(tmp_path, tiny_training):
    run = tiny_training("ladder_teacher")
    out = tmp_path / "eval"
    summary = evaluate.main(
        [
            "--task=ladder_teacher",
            "--policy",
            str(run / "slim.pt"),
            "--thetas",
            "70",
            "90",
            "--radii",
            "2.5",
            "--ladders",
            "2",
            "--num_envs",
            "4",
            "--time_limit",
            "0.2",
            "--device",
            "cpu",
            "--noise_free",
            "--out",
            str(out),
        ]
    )
    assert sorted(p.name for p in out.iterdir()) == ["agents.csv", "success.png", "summary.json"]
    rows = (out / "agents.csv").read_text().splitlines()
    assert rows[0].split(",") == [
        "cell",
        "ladder",
        "theta_deg",
        "radius_cm",
        "length_m",
        "width_m",
        "spacing_m",
        "front_feet_under_rung1_share",
        "stalled_share",
        "front_foot_up_share",
        "hind_foot_up_share",
        "started_in_trap",
        "ended_in_hang",
        "climb_height_m",
        *evaluation.VIOLATION_SHARES,
        "feet_up_at_end",
        "outcome",
        "time_to_goal_s",
        "climb_speed_m_s",
    ]
    assert len(rows) == 5 and all(r.split(",")[18] in evaluation.OUTCOMES for r in rows[1:])
    assert all(r.split(",")[11] == r.split(",")[12] == "0" for r in rows[1:])  # the paper's start: no trap, no hang
    saved = json.loads((out / "summary.json").read_text())
    assert saved["mode"] == "noise_free" and len(saved["cells"]) == 2 and saved == {**saved, **summary}
    assert 0.0 <= saved["mean_success_rate"] <= 1.0 and math.isfinite(saved["wall_time_s"])


def test_hold_start_holds_each_agents_start_targets(tmp_path, eval_env):
    """HoldStartTargets: each agent's joint targets are those of the state its episode started in, taken again
    when it resets; evaluate.py --hold_start runs the protocol with it (no checkpoint) and refuses a --policy."""
    env, p = eval_env
    hold = evaluation.HoldStartTargets(env)
    env.reset_worlds(torch.arange(env.num_envs))
    start = env.sim.qpos[:, 7:].clone()
    for _ in range(3):
        env.step(hold(None))
        assert torch.allclose(env.q_target, start, atol=1e-5)
    env.reset_worlds(torch.tensor([1]))
    start[1] = env.sim.qpos[1, 7:]
    env.step(hold(None))
    assert torch.allclose(env.q_target, start, atol=1e-5)
    out = tmp_path / "hold"
    args = ["--task=ladder_teacher", "--hold_start", "--rung_starts", "pocket", "--thetas", "90", "--radii", "2.5"]
    args += ["--ladders", "1", "--num_envs", "1", "--time_limit", "0.1", "--device", "cpu", "--out", str(out)]
    summary = evaluate.main(args)
    assert summary["checkpoint"] == "hold_start" and summary["mode"] == "protocol_rung_starts_pocket"
    assert (out / "summary.json").is_file()
    with pytest.raises(SystemExit, match="--hold_start .* no --policy"):
        evaluate.main(args + ["--policy", "x.pt"])


def test_bad_inputs_get_clear_errors(tmp_path, tiny_training):
    with pytest.raises(KeyError, match="unknown task 'ladder_nope'"):
        evaluate.main(["--task=ladder_nope", "--policy", "x.pt", "--device", "cpu"])
    with pytest.raises(FileNotFoundError, match="missing.pt"):
        evaluate.main(["--task=ladder_teacher", "--policy", str(tmp_path / "missing.pt"), "--device", "cpu"])
    rough = tiny_training("anymal_d_rough")
    with pytest.raises(
        ValueError, match=r"trained for anymal_d_rough\) takes 52 actor observations; this task.s actor gets 447"
    ):
        evaluate.main(
            [
                "--task=ladder_teacher",
                "--policy",
                str(rough / "slim.pt"),
                "--thetas",
                "90",
                "--radii",
                "2.5",
                "--ladders",
                "1",
                "--num_envs",
                "1",
                "--device",
                "cpu",
                "--out",
                str(tmp_path / "e"),
            ]
        )


def test_evaluate_renders_headless_by_default():
    """evaluate.py --video needs no MUJOCO_GL from the user: importing it picks EGL (play.py does the same),
    and a backend the user set is kept."""
    import os
    import subprocess
    import sys

    code = "import os, legged_ladder.evaluate; print(os.environ['MUJOCO_GL'])"
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    picked = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert picked.stdout.split()[-1] == "egl"
    kept = subprocess.run(
        [sys.executable, "-c", code], env={**env, "MUJOCO_GL": "osmesa"}, capture_output=True, text=True, check=True
    )
    assert kept.stdout.split()[-1] == "osmesa"


def test_compare_two_checkpoints_on_the_same_ladders_with_a_video(tmp_path, tiny_training):
    pytest.importorskip("imageio")
    hook = tiny_training("ladder_teacher")
    ball = tiny_training("ladder_teacher_ball")
    out, video = tmp_path / "cmp", tmp_path / "climb.mp4"
    try:
        result = evaluate.main(
            [
                "--task=ladder_teacher",
                "--compare",
                str(hook / "slim.pt"),
                str(ball / "slim.pt"),
                "--thetas",
                "80",
                "--radii",
                "2.5",
                "3.0",
                "--ladders",
                "1",
                "--num_envs",
                "2",
                "--time_limit",
                "0.1",
                "--device",
                "cpu",
                "--noise_free",
                "--out",
                str(out),
                "--video",
                str(video),
            ]
        )
    except RuntimeError as err:
        if "offscreen rendering failed" in str(err):
            pytest.skip(str(err))
        raise
    assert result["a"]["task"] == "ladder_teacher" and result["b"]["task"] == "ladder_teacher_ball"  # from the files
    assert len(result["difference_per_cell"]) == 2
    assert (out / "compare.png").is_file() and (out / "compare.json").is_file()
    assert (out / "a" / "summary.json").is_file() and (out / "b" / "agents.csv").is_file()
    a = [r.split(",")[2:7] for r in (out / "a" / "agents.csv").read_text().splitlines()[1:]]
    b = [r.split(",")[2:7] for r in (out / "b" / "agents.csv").read_text().splitlines()[1:]]
    assert a == b  # the same ladders for both
    for tag in ("a", "b"):
        clip = tmp_path / f"climb_{tag}.mp4"
        assert clip.is_file() and clip.stat().st_size > 0


def test_rope_pulls_are_applied_in_their_windows_and_plotted(eval_env, tmp_path):
    env, _ = eval_env
    q = evaluation.Perturbation(duration_s=0.2, foot_window_s=(0.04, 0.1), base_window_s=(0.1, 0.16))
    zero = torch.zeros(env.num_envs, 12)
    series = evaluation.run_perturbation(env, lambda obs: zero, q, progress=False)
    col = {name: series[:, i] for i, name in enumerate(evaluation.PERTURB_COLUMNS)}
    t = col["t_s"] - env.dt  # the pull acts during the step that ends at t_s
    in_foot = (t >= 0.04 - 1e-6) & (t < 0.1 - 1e-6)
    assert (col["pull_foot_x_n"][in_foot] == -60).all() and (col["pull_foot_x_n"][~in_foot] == 0).all()
    in_base = (t >= 0.1 - 1e-6) & (t < 0.16 - 1e-6)
    assert (col["pull_base_x_n"][in_base] == -150).all() and (col["pull_base_x_n"][~in_base] == 0).all()
    assert len(series) == 10 and torch.isfinite(series).all()
    paths = evaluation.perturbation_plots(series, q, tmp_path)
    assert [p.name for p in paths] == ["foot_force.png", "base.png"] and all(p.is_file() for p in paths)
    assert env.terrain.ladder.fixed is None
    env.reset_worlds(torch.arange(env.num_envs))


def test_perturb_flag_writes_its_series(tmp_path, tiny_training):
    run = tiny_training("ladder_teacher")
    out = tmp_path / "pull"
    result = evaluate.main(
        [
            "--task=ladder_teacher",
            "--policy",
            str(run / "slim.pt"),
            "--perturb",
            "--time_limit",
            "0.1",
            "--device",
            "cpu",
            "--out",
            str(out),
        ]
    )
    assert result["steps"] == 5
    header = (out / "perturbation.csv").read_text().splitlines()[0].split(",")
    assert header == list(evaluation.PERTURB_COLUMNS)
    assert (out / "foot_force.png").is_file() and (out / "base.png").is_file()


def test_front_feet_under_the_first_rung():
    near_x, bottom_z = torch.tensor([1.0, 1.0, 1.0, 1.0]), torch.tensor([0.25, 0.25, 0.25, 0.25])
    foot_x = torch.tensor(
        [
            [0.9, 0.9, 0.2, 0.2],  # before the rung
            [1.1, 0.9, 0.4, 0.4],  # LF past the near edge, on the floor: under it
            [1.1, 1.1, 0.4, 0.4],  # past it but up on the rung
            [0.9, 0.9, 1.2, 1.2],
        ]
    )  # hind feet past: not counted
    sole_z = torch.tensor([[0.0] * 4, [0.0] * 4, [0.3, 0.3, 0.0, 0.0], [0.0] * 4])
    assert front_feet_under_rung(foot_x, sole_z, near_x, bottom_z).tolist() == [False, True, False, False]


def test_climbing_speed_in_meters_and_body_lengths():
    p = Protocol(thetas_deg=(90.0,), radii_cm=(2.5,), ladders_per_cell=1, num_envs=3)
    res = {
        "cell": torch.zeros(3, dtype=torch.long),
        "outcome": torch.tensor([0, 0, 1]),
        "climb_speed_m_s": torch.tensor([0.43, 0.43, math.nan]),
    }
    speed = evaluation.summarize(res, p)["climb_speed_m_s"]
    assert speed["n"] == 2 and speed["mean"] == pytest.approx(0.43)
    assert speed["mean_body_lengths_s"] == pytest.approx(0.5)  # 0.43 m/s on a 0.86 m body


def test_hang_protocol_hangs_each_agent_then_hands_over_to_the_policy(eval_env):
    """--hang S: each agent holds its start's targets plus HANG_OFFSET for its episode's first S s, then the policy
    acts (its reset forwarded); the protocol runs S s longer with the knees flipped and names the hang in its
    folders; a hang without pocket rung starts, or with --hold_start, is refused."""
    from legged_ladder.utils.registry import get_cfgs

    env, _ = eval_env
    p = Protocol(thetas_deg=(90.0,), radii_cm=(2.5,), ladders_per_cell=1, num_envs=1, rung_starts="pocket", hang_s=2.0)
    assert p.mode == "protocol_rung_starts_pocket_hang2s" and evaluation.protocol_steps(p, 0.02) == 850
    cfg, _ = get_cfgs("ladder_teacher")
    evaluation.prepare_env_cfg(cfg, p)
    assert cfg.ladder_starts.rung_knees == "flipped" and cfg.env.episode_length_s == 18.0
    for bad in ({}, {"rung_starts": "sole"}, {"rung_starts": "pocket", "dismount": True}):
        with pytest.raises(ValueError, match="hang_s=1.0 must be >= 0, and nonzero only with rung_starts='pocket'"):
            Protocol(hang_s=1.0, **bad)
    with pytest.raises(ValueError, match="hang_s=-1.0 must be >= 0"):
        Protocol(hang_s=-1.0, rung_starts="pocket")
    scale = env.cfg.control.action_scale
    act = torch.full((env.num_envs, 12), 0.1)
    resets = []

    class Policy:
        def __call__(self, obs):
            return act

        def reset(self, dones):
            resets.append(dones.clone())

    handover = evaluation.HangHandover(env, Policy(), hang_steps=2)
    env.reset_worlds(torch.arange(env.num_envs))
    start = env.sim.qpos[:, 7:].clone()
    for _ in range(2):
        env.step(handover(None))
        assert torch.allclose(env.q_target, start + torch.tensor(evaluation.HANG_OFFSET) * scale, atol=1e-5)
    env.step(handover(None))
    assert torch.allclose(env.q_target, env.default_joint_pos + act * scale, atol=1e-5)
    evaluation.reset_ended(handover, torch.tensor([True, False, False, False]))
    assert len(resets) == 1 and resets[0].tolist() == [True, False, False, False]
    with pytest.raises(SystemExit, match="--hang 1.0 hands a policy the hang: not with --hold_start"):
        evaluate.main(["--task=ladder_teacher", "--hold_start", "--rung_starts", "pocket", "--hang", "1"])
    # evaluate.py's env hands its policy over after --hang s; the agents lost in the hang are counted apart
    args = ["--task=ladder_teacher", "--rung_starts", "pocket", "--hang", "0.1", "--thetas", "90", "--radii", "2.5"]
    args = evaluate.parse_args(args + ["--ladders", "1", "--num_envs", "2", "--time_limit", "0.1", "--device", "cpu"])
    short = evaluate.protocol_from_args(args)
    hang_env, policy = evaluate.protocol_env("ladder_teacher", None, short, args)
    assert isinstance(policy, evaluation.HangHandover) and policy.hang_steps == 5
    assert isinstance(policy.policy, evaluation.HoldStartTargets) and hang_env.cfg.ladder_starts.rung_knees == "flipped"
    res = evaluation.run_protocol(hang_env, policy, short, progress=False)
    assert res["ended_in_hang"].tolist() == [False, False]
    (cell,) = evaluation.summarize(res, short)["cells"]
    assert cell["hang_lost"] == 0 and cell["agents"] == 2
