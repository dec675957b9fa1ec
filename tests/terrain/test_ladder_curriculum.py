"""The ladder curriculum's easy end: sampled ladders per level, risers (a staircase on the first levels),
promotion on height climbed, and curriculum state that follows the configured world split."""

import dataclasses
import itertools
import math

import pytest
import torch

from legged_ladder.envs.goals import sample_goals
from legged_ladder.envs.ladder_config import LadderEnvCfg
from legged_ladder.robots import anymal_d
from legged_ladder.terrain.curriculum import TerrainCurriculum
from legged_ladder.terrain.generator import TerrainSection
from legged_ladder.terrain.height_scan import HeightScanner
from legged_ladder.terrain.ladder import LadderParams, LadderRanges, sample_ladders, stack_params


def _sample(p: float, n: int = 4000, ranges: LadderRanges | None = None):
    return sample_ladders(ranges or LadderRanges(), torch.full((n,), p), torch.Generator().manual_seed(0))


def test_level_zero_is_a_low_one_rung_ladder_with_risers():
    b = _sample(0.0)
    assert torch.allclose(b.theta_deg, torch.tensor(5.0)) and torch.allclose(b.length_m, torch.tensor(0.4))
    assert ((b.spacing_m >= 0.25) & (b.spacing_m <= 0.28)).all()
    assert (b.num_rungs == 1).all() and b.risers.all()
    platform = b.top()[:, 2]
    assert torch.allclose(platform, torch.tensor(0.4 * math.sin(math.radians(5.0))), atol=1e-5)  # 3.5 cm
    rung_top = b.first_rung_top_z()
    assert ((rung_top > 0.045) & (rung_top < 0.05)).all()  # a 5 cm first step


@pytest.mark.parametrize("p", [0.25, 0.6, 1.0])
def test_harder_levels_widen_angle_length_and_spacing_and_fade_the_risers(p):
    r = LadderRanges(riser_fade="drop")
    b = _sample(p, ranges=r)
    lerp = lambda lo_hi: lo_hi[0] + (lo_hi[1] - lo_hi[0]) * p
    assert (b.theta_deg >= r.theta_deg[0]).all() and (b.theta_deg <= lerp(r.theta_deg) + 1e-4).all()
    assert b.theta_deg.max() > lerp(r.theta_deg) - 2.0  # the range is used up to its bound
    assert (b.length_m >= r.length_m[0]).all() and (b.length_m <= lerp(r.length_m) + 1e-4).all()
    spacing_hi = r.spacing_easy_max_m + (r.spacing_m[1] - r.spacing_easy_max_m) * p
    assert (b.spacing_m >= r.spacing_m[0]).all() and (b.spacing_m <= spacing_hi + 1e-6).all()
    assert b.spacing_m.max() > spacing_hi - 0.005
    share = max(0.0, 1.0 - p / r.risers_until_progress)
    assert b.risers.float().mean().item() == pytest.approx(share, abs=0.03)


# a draw span's field, the quantity it draws, the other quantity (unchanged by it), its default, a tolerance
DRAW_SPANS = {
    "theta": ("theta_draw_span", "theta_deg", "length_m", 0.5, 1.0),
    "length": ("length_draw_span", "length_m", "theta_deg", 0.5, 0.05),
}


@pytest.mark.parametrize("quantity", list(DRAW_SPANS))
@pytest.mark.parametrize("span", [0.0, 0.3, 0.5])
def test_a_narrow_draw_span_puts_the_worlds_on_their_levels_hardest_ladders(quantity, span):
    field, name, other, default, tol = DRAW_SPANS[quantity]
    assert getattr(LadderRanges(), field) == default
    r, p = LadderRanges(**{field: span}), 0.8
    b, wide = _sample(p, ranges=r), _sample(p, ranges=LadderRanges(**{field: 1.0}))
    easy, hard = getattr(r, name)
    hardest, lowest = easy + (hard - easy) * p, easy + (hard - easy) * p * (1 - span)
    drawn = getattr(b, name)
    assert (drawn >= lowest - 1e-4).all() and (drawn <= hardest + 1e-4).all()
    if span > 0:
        assert drawn.min() < lowest + tol and drawn.max() > hardest - tol  # the span is used
    assert getattr(wide, name).min() < easy + tol  # span 1 draws from the easy end
    assert torch.equal(getattr(b, other), getattr(wide, other))  # only this quantity's draw changes


@pytest.mark.parametrize("p", [0.25, 0.5, 5 / 9, 0.8])
def test_rungs_can_reach_their_hard_size_before_the_end_of_the_curriculum(p):
    """rung_shrink_until_progress=0.5 (the default): the major semi-axis is lerp(easy, hard, min(1, p / 0.5)),
    so the rungs are 2.5 cm cylinders (they fit the hook's pocket) from level 5 of 0-9 on; 1 gives
    lerp(easy, hard, p) over the whole curriculum, and no other draw of the ladders changes."""
    assert LadderRanges().rung_shrink_until_progress == 0.5
    r = LadderRanges()
    b, paper = _sample(p, ranges=r), _sample(p, ranges=LadderRanges(rung_shrink_until_progress=1.0))
    (easy, hard), lerp = r.rung_major_m, lambda q: easy + (hard - easy) * q
    torch.testing.assert_close(paper.rung_major_m, torch.full((4000,), lerp(p)))
    torch.testing.assert_close(b.rung_major_m, torch.full((4000,), lerp(min(1.0, p / 0.5))))
    if p >= 0.5:
        assert torch.allclose(b.rung_major_m, b.rung_minor_m)  # a cylinder of the hard size
    for name in ("theta_deg", "length_m", "spacing_m", "width_m", "risers", "riser_open", "platform_gap_m", "foot_x_m"):
        assert torch.equal(getattr(b, name), getattr(paper, name))
    for bad in (0.0, 1.5):
        with pytest.raises(ValueError, match=rf"rung_shrink_until_progress={bad} must lie in \(0, 1\]"):
            LadderRanges(rung_shrink_until_progress=bad)


@pytest.mark.parametrize("p", [0.2, 0.35, 0.63, 0.9])
def test_lengths_can_reach_their_hard_end_before_the_angles(p):
    """length_grow_until_progress=0.7: the length is drawn at progress min(1, p / 0.7), so 3 m ladders come
    from level 6.3 of 0-9 on while the angle stays on p; 1 (the default) is the paper's one scale, and the
    angles, spacings and rungs do not change."""
    assert LadderRanges().length_grow_until_progress == 1.0
    r = LadderRanges(length_grow_until_progress=0.7, risers_until_progress=0.0)
    b, paper = _sample(p, ranges=r), _sample(p, ranges=LadderRanges(risers_until_progress=0.0))
    (easy, hard), q = r.length_m, min(1.0, p / 0.7)
    lerp = lambda x: easy + (hard - easy) * x
    assert (b.length_m >= lerp(q * (1 - r.length_draw_span)) - 1e-4).all() and (b.length_m <= lerp(q) + 1e-4).all()
    assert b.length_m.max() > lerp(q) - 0.05  # the range is used up to its new bound
    assert (paper.length_m <= lerp(p) + 1e-4).all() and paper.length_m.max() > lerp(p) - 0.05
    if p >= 0.7:
        assert b.length_m.max() > hard - 0.05  # 3 m ladders at a level whose angles end below 90 deg
    for name in ("theta_deg", "spacing_m", "width_m", "rung_major_m", "foot_x_m"):
        assert torch.equal(getattr(b, name), getattr(paper, name))
    for bad in (0.0, 1.5):
        with pytest.raises(ValueError, match=rf"length_grow_until_progress={bad} must lie in \(0, 1\]"):
            LadderRanges(length_grow_until_progress=bad)


@pytest.mark.parametrize("p", [0.0, 0.37, 1.0])
def test_free_angles_draw_the_whole_angle_range_at_any_level(p):
    """theta_free: where set, the angle is uniform over all of theta_deg whatever the level (the 80-90 deg
    ladders of the paper's range at the lengths of a low level); the other ladders, and every draw without it,
    are as before."""
    r = LadderRanges(theta_deg=(60.0, 90.0), risers_until_progress=0.0)
    n, gen = 4000, lambda: torch.Generator().manual_seed(0)
    free = torch.arange(n) % 2 == 0
    base = sample_ladders(r, torch.full((n,), p), gen())
    none = sample_ladders(r, torch.full((n,), p), gen(), None, torch.zeros(n, dtype=torch.bool))
    b = sample_ladders(r, torch.full((n,), p), gen(), None, free)
    assert torch.equal(none.theta_deg, base.theta_deg)  # none free: the level's angles
    assert torch.equal(b.theta_deg[~free], base.theta_deg[~free])
    for name in ("length_m", "spacing_m", "width_m", "rung_major_m", "foot_x_m"):  # drawn before the free angles
        assert torch.equal(getattr(b, name), getattr(base, name)), name
    t = b.theta_deg[free]
    assert (t >= 60.0).all() and (t <= 90.0).all()
    assert ((t >= 80.0).float().mean() - 1 / 3).abs() < 0.03  # uniform: a third at 80-90 deg
    if p == 0.0:
        assert (base.theta_deg == 60.0).all()  # the level alone never leaves the easy end
        staircase = sample_ladders(dataclasses.replace(r, risers_until_progress=0.4), torch.zeros(n), gen(), None, free)
        assert staircase.risers[~free].all() and not staircase.risers[free].any()  # free ones open: no wall at 90 deg
        assert not staircase.riser_open[free].any()
    assert LadderRanges().theta_free_share == 0.0  # off by default
    for bad in (-0.1, 1.5):
        with pytest.raises(ValueError, match=rf"theta_free_share={bad} must lie in \[0, 1\]"):
            LadderRanges(theta_free_share=bad)


def test_episodes_on_free_angle_ladders_leave_the_levels_where_they_are(teacher_env):
    """terrain.ladder.theta_free_share: a ladder world resets to a free-angle ladder in that share of its fresh
    episodes that start on the floor (not the rung, trap or bank starts drawn with the terrain), and such an
    episode, when it ends, is not scored for the curriculum, nor counted among the level's open ladders."""
    env = teacher_env  # worlds 0-1 ladders, 2-3 rough
    lad, cur, cfg, starts = env.terrain.ladder, env.terrain.curriculum, env.cfg.terrain.ladder, env.cfg.ladder_starts
    saved = (cur.level.clone(), env.episode_steps.clone(), env.episode_length_buf.clone(), env.extras)
    saved_cfg = (cfg.theta_free_share, env.cfg.domain_rand.resume_previous_state_prob)
    saved_starts = (starts.open_prob, starts.rung_progress, starts.trap_prob, starts.trap_progress)
    gens = {id(g): g for g in (env.gen, env.terrain.gen, lad.gen)}.values()  # the later tests' random streams
    saved_gens = [(g, g.get_state()) for g in gens]
    try:
        env.cfg.domain_rand.resume_previous_state_prob = 0.0  # fresh episodes all: each takes a new ladder
        cfg.theta_free_share = 1.0
        env.episode_steps[:] = env.episode_length_buf[:] = 5  # simulated from their start: scored as a rule
        lad.theta_free[:2] = torch.tensor([True, False])
        assert env._scored(torch.arange(4)).tolist() == [False, True, True, True]
        assert lad.paper_masks(torch.arange(2))[0].tolist() == [False, not bool(lad.params.risers[1])]
        cfg.theta_free_share = 0.0  # off: every ladder is scored, whatever its flag
        assert env._scored(torch.arange(4)).all()
        cfg.theta_free_share = 1.0
        env.episode_steps[:] = 0  # the resets below score nothing
        cur.level[:2] = 0  # where the level alone gives the easy end's angle, theta_deg[0]
        env.reset_idx(torch.arange(4))
        assert lad.theta_free.tolist() == [True, True, False, False]  # the ladder worlds' new ladders, all free
        assert (lad.params.theta_deg[:2] != cfg.theta_deg[0]).all() and cur.level[:2].tolist() == [0, 0]
        assert not env.started_on_ladder[:2].any()  # floor starts (no staircase on a free ladder: it has no risers)
        # rung starts drawn with the terrain (rung_progress), then trap starts (trap_progress): no free angle
        for open_prob, trap_prob in ((1.0, 0.0), (0.0, 1.0)):
            starts.open_prob, starts.rung_progress, starts.trap_prob, starts.trap_progress = (
                open_prob,
                1.0,
                trap_prob,
                0.4,
            )
            env.reset_idx(torch.arange(4))
            assert not lad.theta_free.any() and not lad.free_ok[:2].any(), (open_prob, trap_prob)
        # rung starts drawn at spawn (no rung_progress): the free ladders take none, the level's ladders do
        saved_hold, starts.rung_hold = starts.rung_hold, "pocket"  # (held at any angle)
        starts.open_prob, starts.rung_progress, starts.trap_prob, starts.trap_progress = 1.0, None, 0.0, None
        cur.level[:2] = 6  # ladders with rungs enough for a rung start
        try:
            for share, on_rungs in ((1.0, False), (0.0, True)):
                cfg.theta_free_share = share
                env.reset_idx(torch.arange(4))
                assert env.started_on_rungs[:2].tolist() == [on_rungs] * 2, share
        finally:
            starts.rung_hold = saved_hold
        starts.open_prob, starts.rung_progress, starts.trap_prob, starts.trap_progress = saved_starts
        cfg.theta_free_share = 0.0
        env.reset_idx(torch.arange(4))
        assert not lad.theta_free.any()
    finally:
        cfg.theta_free_share = saved_cfg[0]
        starts.open_prob, starts.rung_progress, starts.trap_prob, starts.trap_progress = saved_starts
        env.episode_steps[:] = 0
        env.reset_idx(torch.arange(4))  # the fixture's worlds back on their levels' ladders, unscored
        cur.level[:], env.episode_steps[:], env.episode_length_buf[:], env.extras = saved
        env.cfg.domain_rand.resume_previous_state_prob = saved_cfg[1]
        lad.free_ok[:] = True
        for g, state in saved_gens:
            g.set_state(state)


def test_goals_on_ladders_of_80_deg_and_steeper_are_logged_apart(teacher_env):
    """Metrics/goal_reached_ladder_vertical: the goals of the full climbs at VERTICAL_MIN_THETA_DEG or steeper,
    of any length, staircases included; absent when none of them ended."""
    from legged_ladder.terrain.ladder import VERTICAL_MIN_THETA_DEG

    env, name = teacher_env, "Metrics/goal_reached_ladder_vertical"
    lad = env.terrain.ladder.params
    saved = (lad.theta_deg.clone(), lad.length_m.clone(), env.started_on_ladder.clone(), env.goal_reached_ever.clone())
    saved_extras = env.extras
    try:
        lad.theta_deg[:2], lad.length_m[:2] = VERTICAL_MIN_THETA_DEG + 5.0, 0.6  # short: no long or steep climb
        env.started_on_ladder[:], env.goal_reached_ever[:] = False, torch.tensor([True, False, True, True])
        env.extras = {"log": {}}
        env._log_episodes(torch.arange(4))
        assert env.extras["log"][name].item() == pytest.approx(0.5)  # the ladder worlds alone
        assert "Metrics/goal_reached_ladder_steep" not in env.extras["log"]
        env.started_on_ladder[0] = True  # a start on the ladder is no full climb
        env.extras = {"log": {}}
        env._log_episodes(torch.arange(4))
        assert env.extras["log"][name].item() == pytest.approx(0.0)
        lad.theta_deg[:2] = VERTICAL_MIN_THETA_DEG - 5.0
        env.extras = {"log": {}}
        env._log_episodes(torch.arange(4))
        assert name not in env.extras["log"]
    finally:
        lad.theta_deg[:], lad.length_m[:], env.started_on_ladder[:], env.goal_reached_ever[:] = saved
        env.extras = saved_extras


def test_risers_can_be_switched_off():
    r = LadderRanges(risers_until_progress=0.0)
    assert not r.has_risers and not _sample(0.0, ranges=r).risers.any()


@pytest.mark.parametrize("p", [0.0, 0.2, 0.3, 0.4, 0.6])
def test_narrowed_risers_open_the_gap_between_the_treads_with_the_levels(p):
    """riser_fade="narrow": every ladder that fits boards has them below risers_until_progress, each cut back
    from the next rung by p / risers_until_progress of the run; none from there on."""
    r = LadderRanges()
    assert r.riser_fade == "narrow"  # the default
    b = _sample(p, ranges=r)
    fits = b.num_rungs <= r.riser_rungs
    fade = p / r.risers_until_progress
    assert torch.equal(b.risers, fits & (fade < 1.0))
    expected = torch.where(b.risers, torch.tensor(min(fade, 1.0)), torch.tensor(0.0))
    torch.testing.assert_close(b.riser_open, expected)
    drop = _sample(p, ranges=LadderRanges(riser_fade="drop"))  # the other fade draws the same ladders otherwise
    torch.testing.assert_close(drop.length_m, b.length_m)
    torch.testing.assert_close(drop.width_m, b.width_m)
    assert not drop.riser_open.any()


def test_a_narrowed_riser_board_leaves_a_gap_before_the_next_tread(ladder_env):
    env, world = ladder_env, 0
    p = LadderParams(length_m=1.0, theta_deg=40.0, spacing_m=0.3, risers=True, riser_open=0.25)
    env.terrain.ladder.place(torch.tensor([world]), stack_params([p], "cpu"))
    board = int(env.terrain.ladder.risers[0])
    pos, size = env.sim.model_field("geom_pos")[world, board], env.sim.model_field("geom_size")[world, board]
    rungs = p.rung_centers()
    front, next_front = float(rungs[0][0] - p.rung_major_m), float(rungs[1][0] - p.rung_major_m)
    top = float(rungs[0][2] + p.rung_minor_m)
    assert float(pos[2] + size[2]) == pytest.approx(top, abs=1e-5)  # its top is the tread
    assert float(pos[2] - size[2]) == pytest.approx(0.0, abs=1e-5)  # down to the ground
    assert float(pos[0] - size[0]) == pytest.approx(front, abs=1e-5)  # from under the rung's front edge
    assert float(pos[0] + size[0]) == pytest.approx(front + 0.75 * (next_front - front), abs=1e-5)  # a gap
    with pytest.raises(ValueError, match="riser_open=1.0"):
        LadderParams(risers=True, riser_open=1.0)
    with pytest.raises(ValueError, match="riser_fade='up'"):
        LadderRanges(riser_fade="up")
    env.terrain.reset(torch.arange(env.num_envs), sample_goals(env.num_envs, (1.0, 5.0), 0.55, torch.rand))


def test_ladder_ranges_reject_impossible_values():
    with pytest.raises(ValueError, match=r"theta_deg=\(30.0, 95.0\) must lie in \(0, 90\]"):
        LadderRanges(theta_deg=(30.0, 95.0))
    with pytest.raises(ValueError, match="must exceed the largest spacing"):
        LadderRanges(length_m=(0.3, 3.0))
    with pytest.raises(ValueError, match="spacing_easy_max_m=0.4"):
        LadderRanges(spacing_easy_max_m=0.4)
    with pytest.raises(ValueError, match=r"theta_draw_span=1.5 must lie in \[0, 1\]"):
        LadderRanges(theta_draw_span=1.5)
    with pytest.raises(ValueError, match=r"length_draw_span=-0.1 must lie in \[0, 1\]"):
        LadderRanges(length_draw_span=-0.1)
    with pytest.raises(ValueError, match=r"spacing_m=\(0.35, 0.25\) must be a range 0 < lo <= hi"):
        LadderRanges(spacing_m=(0.35, 0.25))
    with pytest.raises(ValueError, match=r"width_m=\(-1.0, 1.0\) must be a range"):
        LadderRanges(width_m=(-1.0, 1.0))
    # a ladder needing more rung slots than the model holds would be built without its top rungs
    with pytest.raises(
        ValueError, match="a 3.2 m ladder at 0.25 m spacing has 12 rungs, more than the model's max_rungs=11"
    ):
        LadderRanges(length_m=(0.4, 3.2), max_rungs=11)
    with pytest.raises(ValueError, match="exceed the model's 3.2 m rails"):
        LadderRanges(length_m=(0.4, 3.5), max_rungs=20)
    LadderRanges(length_m=(0.4, 3.2), max_rungs=12)  # 3.2 m at 0.25 m: 12 rungs, every slot used


def _centre_line_heights(env, world: int, lo: float, hi: float) -> torch.Tensor:
    """Terrain heights under the ladder's centre line (y = 0) at x in [lo, hi], in order of x."""
    paper = LadderEnvCfg()  # the teacher's grid on this terrain env
    scanner = HeightScanner(env.sim, *paper.height_scan_size_m, paper.height_scan_resolution_m)
    row = scanner.points_b[:, 1].abs() < 1e-6
    xs, hs = [], []
    for x in torch.arange(lo, hi + 1.0, 1.0):
        base = torch.zeros(env.num_envs, 3)
        base[world, 0] = float(x) + 1.0
        xs.append(scanner.points_b[row, 0] + float(x) + 1.0)
        hs.append(scanner.scan(base, torch.zeros(env.num_envs))[world, row])
    xs, hs = torch.cat(xs), torch.cat(hs)
    keep = (xs >= lo) & (xs <= hi)
    order = xs[keep].argsort()
    return hs[keep][order]


@pytest.mark.parametrize("risers", [True, False])
def test_risers_turn_the_rungs_into_a_staircase(ladder_env, risers):
    """With risers the ground under the ladder's centre line rises in steps whose treads are the rung
    tops, up to the platform; without them the floor shows between the rungs."""
    env, world = ladder_env, 0
    p = LadderParams(
        length_m=1.0, theta_deg=40.0, spacing_m=0.3, rung_major_m=0.04, foot_x_m=1.0, platform_gap_m=0.1, risers=risers
    )
    ids = torch.tensor([world])
    env.terrain.ladder.place(ids, stack_params([p], "cpu"))
    env.sim.set_const()
    env.sim.sync_static_geoms(ids, env.terrain.geom_ids)
    centres = p.rung_centers()
    front, plat_edge = centres[0][0] - 0.04, p.top[0] + 0.1
    h = _centre_line_heights(env, world, front + 0.005, plat_edge - 0.005)
    tops = {round(float(c[2] + 0.025), 3) for c in centres}
    if risers:
        assert h.min() > min(tops) - 1e-3  # no hole between the rungs
        assert set(round(float(v), 3) for v in h.unique()) <= tops  # every tread is a rung top
        steps = h.diff()
        assert (steps >= -1e-4).all()  # rising only
    else:
        assert h.min() < 1e-3  # the floor between the rungs
    env.terrain.reset(torch.arange(env.num_envs), sample_goals(env.num_envs, (1.0, 5.0), 0.55, torch.rand))


def test_ladder_worlds_are_promoted_on_height_climbed(ladder_env):
    """Ladder worlds move up when the base rose by 60% of the platform height, down when it rose less
    than 0.1 m (or, with ladder_demote_below_fraction, than that share of the height); rough worlds keep the
    distance rule."""
    env = ladder_env
    terrain, cur = env.terrain, env.terrain.curriculum
    saved = cur.level.clone()
    p = LadderParams(length_m=1.0, theta_deg=60.0, spacing_m=0.3)  # platform top 0.866 m
    terrain.ladder.place(torch.tensor([0, 1]), stack_params([p, p], "cpu"))
    cur.level[:] = 3
    ids = torch.arange(4)
    reached = torch.zeros(4, dtype=torch.bool)
    final, start = torch.tensor([2.0, 2.0, 2.0, 0.5]), torch.full((4,), 2.5)  # rough: 2 fails, 3 does not
    gained = torch.tensor([0.6, 0.05, 0.0, 0.0])  # 0.6 > 0.6 x 0.866; 0.05 < 0.1
    terrain.end_episodes(ids, reached, final, start, gained, torch.ones(4, dtype=torch.bool))
    assert cur.level.tolist() == [4, 2, 2, 3]
    terrain.end_episodes(
        ids, reached, final, start, torch.tensor([0.4, 0.2, 0.0, 0.0]), torch.ones(4, dtype=torch.bool)
    )
    assert cur.level[:2].tolist() == [4, 2]  # climbed some but not enough: stays
    saved_frac = terrain.cfg.ladder_promote_height_fraction
    terrain.cfg.ladder_promote_height_fraction = 0.0  # goals alone promote
    try:
        terrain.end_episodes(
            ids[:1], reached[:1], final[:1], start[:1], torch.tensor([0.8]), torch.ones(1, dtype=torch.bool)
        )
    finally:
        terrain.cfg.ladder_promote_height_fraction = saved_frac
    assert cur.level[0] == 4
    # ladder_demote_below_fraction: also demoted below that share of the platform height (0.5 x 0.866 m)
    terrain.cfg.ladder_demote_below_fraction = 0.5
    try:
        terrain.end_episodes(
            ids, reached, final, start, torch.tensor([0.4, 0.45, 0.0, 0.0]), torch.ones(4, dtype=torch.bool)
        )
    finally:
        terrain.cfg.ladder_demote_below_fraction = 0.0
    assert cur.level[:2].tolist() == [3, 2]
    cur.level[:] = saved
    env.terrain.reset(torch.arange(env.num_envs), sample_goals(env.num_envs, (1.0, 5.0), 0.55, torch.rand))


def test_demotion_share_must_lie_below_the_promotion_share():
    assert TerrainSection(ladder_demote_below_fraction=0.3).ladder_demote_below_fraction == 0.3
    with pytest.raises(ValueError, match=r"ladder_demote_below_fraction must be in \[0, .* = 0.6\).*got 0.6"):
        TerrainSection(ladder_demote_below_fraction=0.6)
    with pytest.raises(ValueError, match=r"ladder_promote_height_fraction must be in \[0, 1\], got 1.5"):
        TerrainSection(ladder_promote_height_fraction=1.5)
    assert TerrainSection(ladder_promote_height_fraction=0.0, ladder_demote_below_fraction=0.8)  # goals alone promote


def test_a_new_ladder_fraction_takes_effect_on_resume():
    """Restoring a curriculum saved with another world split keeps this config's split; levels are drawn
    per type from the saved ones."""
    gen = torch.Generator().manual_seed(0)
    old = TerrainCurriculum(8, 10, {"rough": None, "ladder": 0.5}, 0, True, "cpu", gen)
    old.level[:] = torch.tensor([7, 7, 7, 7, 2, 2, 2, 2])  # ladder worlds 0-3 at 7, rough 4-7 at 2
    new = TerrainCurriculum(8, 10, {"rough": None, "ladder": 0.75}, 0, True, "cpu", gen)
    new.load_state_dict(old.state_dict(), gen)
    assert new.is_ladder.tolist() == [True] * 6 + [False] * 2
    assert new.level.tolist() == [7] * 6 + [2] * 2


def test_ladder_goal_lies_on_the_platform_past_its_edge(ladder_env):
    env = ladder_env
    env.reset_idx(torch.arange(4))
    lad = env.terrain.ladder.params
    edge = lad.top()[:, 0] + lad.platform_gap_m
    past = env.cfg.terrain.ladder_goal_past_edge_m
    torch.testing.assert_close(env.goal_pos_w[:2, 0], edge[:2] + past)
    torch.testing.assert_close(env.goal_pos_w[:2, 2], lad.top()[:2, 2] + env.goal_base_height_m)


def test_climb_metrics_are_logged_for_ladder_worlds(ladder_env):
    env = ladder_env
    env.reset_idx(torch.arange(4))
    first = env.terrain.ladder.params.first_rung_top_z()
    env.max_base_z[:2] = env.start_base_z[:2] + torch.stack([first[0] + 0.01, first[1] - 0.01])
    # the higher hind foot (LH, RH: the last two) rose 0.3 m in world 0 and 0.2 m in world 1
    env.foot_first_z[:2] = 0.0
    env.foot_best_z[:2] = torch.tensor([[0.5, 0.5, 0.3, 0.1], [0.5, 0.5, 0.0, 0.2]])
    env.extras = {"log": {}}
    env._log_episodes(torch.arange(4))
    log = env.extras["log"]
    assert log["Metrics/above_first_rung_ladder"].item() == pytest.approx(0.5)
    expected = 0.5 * (first[0] + first[1]).item()
    assert log["Metrics/climb_height_m_ladder"].item() == pytest.approx(expected, abs=1e-5)
    assert "Metrics/tipped_ladder" in log and "Metrics/tipped_rough" in log
    assert log["Metrics/hind_foot_rise_m_ladder"].item() == pytest.approx(0.25)
    env.reset_idx(torch.arange(4))


def test_the_hind_feet_rise_is_logged_on_the_paper_ladders_alone(teacher_env):
    """Metrics/hind_foot_rise_m_ladder_steep: the higher hind foot's rise over the full climbs on open ladders of
    >= 1 m at >= 60 deg (a front-foot climb tops only short ones); world 0's ladder made one, world 1's a 30 deg one."""
    env = teacher_env
    lad = env.terrain.ladder.params
    saved = lad.risers.clone(), lad.length_m.clone(), lad.theta_deg.clone(), env.started_on_ladder.clone()
    try:
        lad.risers[:2], lad.length_m[:2], lad.theta_deg[:2] = False, 1.5, torch.tensor([70.0, 30.0])
        env.started_on_ladder[:] = False
        env.foot_first_z[:2] = 0.0
        env.foot_best_z[:2] = torch.tensor([[0.5, 0.5, 0.3, 0.1], [0.5, 0.5, 0.0, 0.2]])
        env.extras = {"log": {}}
        env._log_episodes(torch.arange(4))
        assert env.extras["log"]["Metrics/hind_foot_rise_m_ladder_steep"].item() == pytest.approx(0.3)
        lad.theta_deg[0] = 50.0  # none of the paper's: not logged
        env.extras = {"log": {}}
        env._log_episodes(torch.arange(4))
        assert "Metrics/hind_foot_rise_m_ladder_steep" not in env.extras["log"]
    finally:
        lad.risers[:], lad.length_m[:], lad.theta_deg[:], env.started_on_ladder[:] = saved
        env.reset_idx(torch.arange(4))


@pytest.fixture(scope="module")
def staircase_env():
    """8 ladder worlds with risers (levels 0-3), no pushes or external wrenches: for start states."""
    from legged_ladder.utils.registry import get_cfgs, make_env

    cfg, _ = get_cfgs("ladder_teacher")
    cfg.terrain.ladder_fraction = 1.0
    cfg.ladder_starts.prob = 0.0  # episodes start before the ladder unless a test asks for ladder starts
    dr = cfg.domain_rand
    dr.push_robots, dr.external_force_base_n, dr.external_torque_base_nm, dr.external_force_feet_n = False, 0, 0, 0
    env = make_env("ladder_teacher", cfg, num_envs=8, device="cpu")
    ids = torch.arange(8)
    batch = sample_ladders(cfg.terrain.ladder, torch.linspace(0.0, 0.39, 8), torch.Generator().manual_seed(1))
    batch.risers[:] = True
    batch.riser_open[:] = 0.0  # closed boards (the narrowed ones of the default fade: a test below)
    env.terrain.ladder.place(ids, batch)
    env.sim.set_const()
    env.sim.sync_static_geoms(ids, env.terrain.geom_ids)
    return env


def test_staircase_starts_are_collision_free_and_settle(staircase_env):
    """Starts spread from "front feet on the first tread" to "hind feet on the platform": at spawn only
    air under the feet and no body touches the ladder; held at their joint targets for 1.5 s they stand
    on their treads without tipping or touching the ladder with the base."""
    env = staircase_env
    ids = torch.arange(8)
    qpos, qvel = env.staircase_starts(ids, torch.linspace(0.0, 1.0, 8))
    env.sim.reset(ids, qpos, qvel)
    env._update_state()
    assert not env.robot.leg_contact.any() and not env.robot.base_contact.any() and not env.robot.foot_contact.any()
    lad = env.terrain.ladder
    feet_x = env.sim.xpos[:, env.foot_ids, 0]
    ground = lad.staircase_height(ids, feet_x)
    above = env.sim.xpos[:, env.foot_ids, 2] - ground  # foot centres over their treads (a leg out of
    assert ((above > env.sole_offset_m) & (above < env.sole_offset_m + 0.04)).all()  # reach hangs <= 4 cm)
    tipped, base_hit = torch.zeros(8, dtype=torch.bool), torch.zeros(8, dtype=torch.bool)
    for _ in range(75):
        env.sim.q_target[:] = qpos[:, 7:]
        env.sim.step()
        env._update_state()
        tipped |= env.robot.inclination > math.radians(60)
        base_hit |= env.robot.base_contact
    assert not tipped.any() and not base_hit.any()
    assert (env.robot.foot_contact.sum(-1) >= 2).all()
    assert env.robot.base_pos[-1, 2] > env.robot.base_pos[0, 2] + 0.15  # the last start stands high up the staircase


def test_staircase_starts_keep_the_feet_off_the_gaps_of_narrowed_boards(staircase_env):
    """With boards cut back by half the run (riser_fade="narrow"), every foot of a start stands above a
    board (from a rung's front edge to its board's back), the floor before the ladder or the platform."""
    env, ids = staircase_env, torch.arange(8)
    lad = env.terrain.ladder
    full = lad.params.take(ids)
    narrowed = dataclasses.replace(full, riser_open=torch.full((8,), 0.5))
    lad.place(ids, narrowed)
    try:
        qpos, qvel = env.staircase_starts(ids, torch.linspace(0.0, 1.0, 8))
        env.sim.reset(ids, qpos, qvel)
        env._update_state()
        x = env.sim.xpos[:, env.foot_ids, 0]  # [8, 4]
        front, _, plat_edge, _ = lad.tread_edges(ids)
        n = narrowed.num_rungs
        nxt = torch.where(torch.arange(front.shape[1])[None] + 1 >= n[:, None], plat_edge[:, None], front.roll(-1, 1))
        back = front + 0.5 * (nxt - front)
        on_board = ((x[..., None] >= front[:, None]) & (x[..., None] <= back[:, None])).any(-1)
        assert (on_board | (x < front[:, :1]) | (x >= plat_edge[:, None])).all()
        assert on_board.any()
    finally:
        lad.place(ids, full)


def test_ladder_starts_are_drawn_on_riser_worlds_and_logged_apart(staircase_env):
    """With ladder_starts.prob = 1 every fresh reset of a riser world starts on the staircase; such
    episodes log their goal rate apart and move no curriculum level."""
    env = staircase_env
    cur = env.terrain.curriculum
    saved_prob, saved_levels = env.cfg.ladder_starts.prob, cur.level.clone()
    env.cfg.ladder_starts.prob = 1.0
    cur.level[:] = 0  # level 0: every ladder has risers
    try:
        env.reset_idx(torch.arange(8))
        assert env.started_on_ladder.all() and env.started_on_stairs.all() and not env.started_on_rungs.any()
        lad = env.terrain.ladder
        front, _, _, _ = lad.tread_edges(torch.arange(8))
        assert (env.sim.qpos[:, 0] > front[:, 0] - 0.6).all()  # on the ladder, not before it
        env.episode_steps[:] = env.episode_length_buf[:] = 100
        env.goal_reached_ever[:] = True
        env.extras = {"log": {}}
        env._end_episodes(torch.arange(8))
        log = env.extras["log"]
        assert log["Metrics/goal_reached_ladder_start"].item() == 1.0
        assert "Metrics/goal_reached_ladder" not in log  # full climbs only
        assert (cur.level == 0).all()  # reached, but not promoted
    finally:
        env.cfg.ladder_starts.prob = saved_prob
        cur.level[:] = saved_levels
        env.reset_idx(torch.arange(8))
    assert not env.started_on_ladder.any()


@pytest.fixture
def open_ladder_env(staircase_env):
    """The staircase worlds with open ladders of the paper's rungs (1.8 m, 0.3 m spacing, 2.5 cm cylinders)
    at 30-90 deg, for one test."""
    env, ids = staircase_env, torch.arange(8)
    lad = env.terrain.ladder
    full = lad.params.take(ids)
    fill = lambda v: torch.full((8,), v)
    open_ = dataclasses.replace(
        full,
        theta_deg=torch.linspace(30.0, 90.0, 8),
        length_m=fill(1.8),
        spacing_m=fill(0.3),
        rung_major_m=fill(0.025),
        rung_minor_m=fill(0.025),
        risers=torch.zeros(8, dtype=torch.bool),
        riser_open=fill(0.0),
    )
    for batch in (open_, full):
        lad.place(ids, batch)
        env.sim.set_const()
        env.sim.sync_static_geoms(ids, env.terrain.geom_ids)
        if batch is open_:
            yield env


def test_rung_starts_put_the_feet_over_rungs_clear_of_the_ladder(open_ladder_env):
    """From the lowest to the highest hind rung, 30-90 deg: no contact at spawn; each foot over a rung
    (within 3.5 cm of its axis along x, its sole 0-4 cm above the rung's top: the IK reaches), the front
    feet higher than the hind ones; the hooks catch their rungs within 0.2 s. (No standing-target test: on
    a steep ladder the stance holds only while the policy pulls.)"""
    env, ids = open_ladder_env, torch.arange(8)
    lad = env.terrain.ladder
    rungs = lad.params.rung_centers(lad.max_rungs)  # [8, R, 3]
    used = torch.arange(lad.max_rungs)[None] < lad.params.num_rungs[:, None]
    for where in (0.0, 0.5, 1.0):
        qpos, qvel = env.rung_starts(ids, torch.full((8,), where))
        env.sim.reset(ids, qpos, qvel)
        env._update_state()
        r = env.robot
        assert not (r.leg_contact.any() or r.base_contact.any() or r.foot_contact.any()), where
        feet = env.sim.xpos[:, env.foot_ids]  # [8, 4, 3]
        sole_above_top = (feet[..., 2, None] - env.sole_offset_m) - (rungs[:, None, :, 2] + 0.025)
        over = (feet[..., 0, None] - rungs[:, None, :, 0]).abs() <= 0.035
        on_rung = (over & (sole_above_top >= 0) & (sole_above_top <= 0.04) & used[:, None]).any(-1)
        assert on_rung.all(), where
        assert (feet[:, :2, 2].mean(-1) > feet[:, 2:, 2].mean(-1) + 0.2).all()
    caught = torch.zeros(8, dtype=torch.bool)
    for _ in range(10):
        env.sim.q_target[:] = qpos[:, 7:]
        env.sim.step()
        env._update_state()
        caught |= env.robot.foot_contact.any(-1)
    assert caught.all()
    with pytest.raises(ValueError, match=r"2 rungs or more; worlds \[0\]"):
        short = dataclasses.replace(lad.params.take(ids[:1]), length_m=torch.tensor([0.5]))
        lad.place(ids[:1], short)
        env.rung_starts(ids[:1])


def test_pocket_holds_hang_the_hooks_on_their_rungs(open_ladder_env):
    """rung_hold="pocket": each hook's pocket centre on its rung's axis (within 1 mm), nothing touching at spawn,
    and held at the start's joint targets for 0.5 s the hind feet stay within 4 cm of where they started on
    30-90 deg ladders (sole-held ones slide 8-36 cm there); rungs wider than the pocket keep sole holds."""
    from legged_ladder.robots.hook import variant

    env, ids = open_ladder_env, torch.arange(8)
    s, lad = env.cfg.ladder_starts, env.terrain.ladder
    saved = s.rung_hold
    s.rung_hold = "pocket"
    try:
        assert env.pocket_holds(ids).all()  # 2.5 cm rungs in a 2.75 cm pocket
        qpos, qvel = env.rung_starts(ids, torch.full((8,), 0.5))
        env.sim.reset(ids, qpos, qvel)
        env._update_state()
        r = env.robot
        assert not (r.leg_contact.any() or r.base_contact.any() or r.foot_contact.any())
        pocket = torch.tensor(variant(env.cfg.asset.foot).pocket_centre_m, dtype=torch.float32)
        centre = env.sim.xpos[:, env.foot_ids] + env.sim.xmat[:, env.foot_ids] @ pocket  # [8, 4, 3]
        axes = lad.params.rung_centers(lad.max_rungs)[:, None]  # [8, 1, R, 3]
        off = (centre[:, :, None, [0, 2]] - axes[..., [0, 2]]).norm(dim=-1).min(-1).values
        assert (off < 1e-3).all(), off
        start = env.sim.xpos[:, env.foot_ids].clone()
        for _ in range(25):
            env.sim.q_target[:] = qpos[:, 7:]
            env.sim.step()
        moved = (env.sim.xpos[:, env.foot_ids] - start).norm(dim=-1)  # [8, 4]: LF RF LH RH
        assert (moved[:, 2:] < 0.04).all(), moved
        wide = lad.params.rung_major_m.clone()
        lad.params.rung_major_m[:4] = 0.03  # wider than the pocket: sole holds
        assert env.pocket_holds(ids).tolist() == [False] * 4 + [True] * 4
        lad.params.rung_major_m[:] = wide
    finally:
        s.rung_hold = saved


def test_flipped_knees_hang_rung_starts_that_the_standing_knees_drop(open_ladder_env):
    """ladder_starts.rung_knees: "front_flipped" / "flipped" bend those knees the other way (KFE sign), the
    pockets still on their rungs' axes, nothing touching at spawn; held at the start's joint targets for 1 s on
    the 30-90 deg ladders, fewer robots tip (beyond 100 deg) with all knees flipped than with the standing ones
    (the front hooks' mouths then face away from the ladder); "mixed" bends each world's knees as "stance" or
    "flipped" and records which; a bad choice is named."""
    from legged_ladder.envs.ladder_config import LadderStartSection
    from legged_ladder.robots.hook import variant

    env, ids = open_ladder_env, torch.arange(8)
    s, lad = env.cfg.ladder_starts, env.terrain.ladder
    saved = s.rung_hold, s.rung_knees
    pocket = torch.tensor(variant(env.cfg.asset.foot).pocket_centre_m, dtype=torch.float32)
    axes = lad.params.rung_centers(lad.max_rungs)[:, None]  # [8, 1, R, 3]
    stance_sign = torch.sign(torch.tensor(anymal_d.default_joint_pos()).reshape(4, 3)[:, 2]).float()
    tipped = {}
    try:
        s.rung_hold = "pocket"
        for knees, flip in (("stance", (1, 1, 1, 1)), ("front_flipped", (-1, -1, 1, 1)), ("flipped", (-1,) * 4)):
            s.rung_knees = knees
            qpos, qvel = env.rung_starts(ids, torch.full((8,), 0.5))
            kfe = qpos[:, 7:].reshape(8, 4, 3)[..., 2]
            assert (torch.sign(kfe) == stance_sign * torch.tensor(flip)).all(), knees
            env.sim.reset(ids, qpos, qvel)
            env._update_state()
            r = env.robot
            assert not (r.leg_contact.any() or r.base_contact.any() or r.foot_contact.any()), knees
            centre = env.sim.xpos[:, env.foot_ids] + env.sim.xmat[:, env.foot_ids] @ pocket
            off = (centre[:, :, None, [0, 2]] - axes[..., [0, 2]]).norm(dim=-1).min(-1).values
            assert (off < 1e-3).all(), (knees, off)
            if knees == "front_flipped":
                continue
            worst = torch.zeros(8)
            for _ in range(50):
                env.sim.q_target[:] = qpos[:, 7:]
                env.sim.step()
                env._update_state()
                worst = torch.maximum(worst, env.robot.inclination)
            tipped[knees] = int((worst > math.radians(100.0)).sum())
        assert tipped["flipped"] < tipped["stance"], tipped
        # "mixed": each world's start bends all four knees one way or the other, as it records
        s.rung_knees = "mixed"
        qpos, _ = env.rung_starts(ids, torch.full((8,), 0.5))
        signs = torch.sign(qpos[:, 7:].reshape(8, 4, 3)[..., 2]) * stance_sign
        flipped = env.rung_knees_flipped[ids]
        assert torch.equal(signs, torch.where(flipped[:, None], -1.0, 1.0).expand(8, 4)), (signs, flipped)
        assert 0 < int(flipped.sum()) < 8  # both kinds among 8 (seeded)
    finally:
        s.rung_hold, s.rung_knees = saved
    match = r"rung_knees='bent': choose one of \('stance', 'front_flipped', 'flipped', 'mixed'\)"
    with pytest.raises(ValueError, match=match):
        LadderStartSection(rung_knees="bent")


def test_dismount_starts_stand_the_front_feet_on_the_platform(open_ladder_env):
    """Dismount starts (rung_starts with dismount): the front soles 0-4 cm above the platform's top, their centres
    dismount_past_edge_m past its edge, the hind feet on the highest rung a body length down the ladder from its
    top (the pockets on its axis), the base pitched as the ladder, nothing touching at spawn on 30-90 deg ladders
    with either knees; a front knee whose drawn bend would put its shank across the platform's edge (the standing
    bend on steep ladders) takes the other bend, the others keep the drawn one; the flag says which starts are
    dismounts; bad settings are named."""
    from legged_ladder.envs.ladder_config import LadderStartSection
    from legged_ladder.robots.hook import variant

    env, ids = open_ladder_env, torch.arange(8)
    s, lad = env.cfg.ladder_starts, env.terrain.ladder
    p = lad.params
    saved = s.rung_hold, s.rung_knees, s.dismount_past_edge_m
    pocket = torch.tensor(variant(env.cfg.asset.foot).pocket_centre_m, dtype=torch.float32)
    stance_sign = torch.sign(torch.tensor(anymal_d.default_joint_pos()).reshape(4, 3)[:, 2]).float()
    edge, top = p.platform_edge_x(), p.top()[:, 2]
    n = p.num_rungs
    # the highest rung a body length (the stance's front-hind foot distance) down the ladder from its top
    hind = ((p.length_m - env.stance_span_m) / p.spacing_m).floor().long() - 1
    assert (hind >= 0).all() and (hind < n - 1).all()  # (1.8 m at 0.3 m: rung 2 of 5)
    hind_axis = p.rung_centers(lad.max_rungs)[torch.arange(8), hind][:, [0, 2]]  # [8, 2]
    draws = env.gen.get_state()  # (restored: the later tests of the module env keep their seeded draws)
    try:
        s.rung_hold = "pocket"
        for knees, past_m in itertools.product(("stance", "flipped"), (0.05, 0.125, 0.2)):
            s.rung_knees, s.dismount_past_edge_m = knees, (past_m, past_m)
            env.rung_dismount[:] = False
            qpos, qvel = env.rung_starts(ids, dismount=torch.ones(8, dtype=torch.bool))
            assert env.rung_dismount.all()
            env.sim.reset(ids, qpos, qvel)
            env._update_state()
            r = env.robot
            assert not (r.leg_contact.any() or r.base_contact.any() or r.foot_contact.any()), (knees, past_m)
            feet = env.sim.xpos[:, env.foot_ids]  # [8, 4, 3]: LF RF LH RH
            sole = feet[:, :2, 2] - env.sole_offset_m - top[:, None]
            # (the standing foot's sole offset, and the foot turns with the shank: up to 1 cm either way; a stretched
            # front leg ends up to 3 cm above)
            assert ((sole > -0.01) & (sole < 0.04)).all(), sole
            past = feet[:, :2, 0] - edge[:, None]
            assert ((past > 0.01) & (past < past_m + 0.01)).all(), past  # (no yaw: pocket holds; short out of reach)
            pitch = torch.rad2deg(env.robot.inclination)
            assert (pitch - p.theta_deg.clamp(max=s.rung_max_pitch_deg)).abs().max() < 0.5, pitch
            centre = feet[:, 2:] + env.sim.xmat[:, env.foot_ids[2:]] @ pocket
            off = (centre[..., [0, 2]] - hind_axis[:, None]).norm(dim=-1)
            assert (off < 1e-3).all(), off
            bend = torch.sign(qpos[:, 7:].reshape(8, 4, 3)[..., 2]) * stance_sign  # +1: as standing
            drawn = 1 if knees == "stance" else -1
            assert (bend[:, 2:] == drawn).all() and (bend[0, :2] == drawn).all()  # 30 deg: the drawn bend clears
            if knees == "stance":
                assert (bend[-1, :2] == -1).all()  # 90 deg: the front knees bend forward
        # dismount_hind_rung=1: the hind pockets on the top rung instead
        s.dismount_hind_rung = 1
        qpos, qvel = env.rung_starts(ids, dismount=True)
        env.sim.reset(ids, qpos, qvel)
        env._update_state()
        top_rung = p.rung_centers(lad.max_rungs)[torch.arange(8), n - 1][:, [0, 2]]
        centre = env.sim.xpos[:, env.foot_ids[2:]] + env.sim.xmat[:, env.foot_ids[2:]] @ pocket
        assert ((centre[..., [0, 2]] - top_rung[:, None]).norm(dim=-1) < 1e-3).all()
        assert not (env.robot.leg_contact.any() or env.robot.base_contact.any())
        s.dismount_hind_rung = None
        # sole holds the same way (the hind soles on the rung's top)
        s.rung_hold, s.rung_knees = "sole", "stance"
        qpos, qvel = env.rung_starts(ids, dismount=True)
        env.sim.reset(ids, qpos, qvel)
        env._update_state()
        r = env.robot
        assert not (r.leg_contact.any() or r.base_contact.any() or r.foot_contact.any())
        hind_sole = env.sim.xpos[:, env.foot_ids[2:], 2] - env.sole_offset_m - (hind_axis[:, 1:] + 0.025)
        assert ((hind_sole > 0) & (hind_sole < 0.01)).all(), hind_sole
        # without the flag the rung starts are the usual ones: the front feet on a rung below the top
        qpos, _ = env.rung_starts(ids, torch.full((8,), 1.0), dismount=False)
        assert not env.rung_dismount.any()
    finally:
        s.rung_hold, s.rung_knees, s.dismount_past_edge_m = saved
        s.dismount_hind_rung = None
        env.gen.set_state(draws)
    with pytest.raises(ValueError, match=r"ladder_starts.dismount_prob=1.5: must be a share in \[0, 1\]"):
        LadderStartSection(dismount_prob=1.5)
    with pytest.raises(ValueError, match=r"dismount_past_edge_m=\(0.2, 0.1\) must be 0 <= lo <= hi"):
        LadderStartSection(dismount_past_edge_m=(0.2, 0.1))
    for bad in (0, 1.5, True):
        with pytest.raises(ValueError, match=rf"dismount_hind_rung={bad!r}: None or a rung counted from the top"):
            LadderStartSection(dismount_hind_rung=bad)


def test_trap_starts_stand_under_rung_1_clear_of_the_ladder(open_ladder_env):
    """Trap starts on the 30-90 deg ladders: at spawn no contact, the front feet under rung 1
    (LadderEnv.front_feet_in_trap) at a depth within ladder_starts.trap_depth_m and the soles just above the
    floor; held at the standing targets for 1.5 s they stand on four feet without tipping, the front feet
    still under the rung. The clearance check is what keeps them clear: a depth it refuses does touch the
    ladder at spawn."""
    env, ids = open_ladder_env, torch.arange(8)
    s = env.cfg.ladder_starts
    depth, fits = env.trap_placements(ids)
    assert fits.all() and ((depth >= s.trap_depth_m[0]) & (depth <= s.trap_depth_m[1])).all()
    qpos, qvel = env.trap_starts(ids, depth)
    env.sim.reset(ids, qpos, qvel)
    env._update_state()
    r = env.robot
    assert not (r.leg_contact.any() or r.base_contact.any() or r.foot_contact.any())
    assert env.front_feet_in_trap().all()
    sole_z = env.sim.xpos[:, env.foot_ids, 2] - env.sole_offset_m
    assert ((sole_z > 0) & (sole_z < 0.02)).all()
    tipped = torch.zeros(8, dtype=torch.bool)
    for _ in range(75):
        env.sim.q_target[:] = env.default_joint_pos
        env.sim.step()
        env._update_state()
        tipped |= env.robot.inclination > math.radians(20)
    assert not tipped.any() and (env.robot.foot_contact.sum(-1) == 4).all() and env.front_feet_in_trap().all()
    # a refused depth: the feet 10 cm past the near edge of the 30 deg ladder put their shanks through rung 1
    saved = s.trap_depth_m
    try:
        s.trap_depth_m = (0.1, 0.1)
        _, fits = env.trap_placements(ids)
    finally:
        s.trap_depth_m = saved
    assert not fits[0]
    qpos, qvel = env.trap_starts(ids[:1], 0.1)
    env.sim.reset(ids[:1], qpos, qvel)
    env._update_state()
    assert env.robot.leg_contact[0, 4:6].all()  # both front shanks


def test_a_ladder_without_room_takes_no_trap_start(open_ladder_env):
    """A 0.4 m ladder at 20 deg (one rung, 10 cm up) leaves no depth at which the front legs clear both rung 1
    and the platform: it is reported as not fitting, and a trap start on it is refused by name."""
    env, ids = open_ladder_env, torch.arange(8)
    lad = env.terrain.ladder
    short = dataclasses.replace(
        lad.params.take(ids[:1]),
        theta_deg=torch.tensor([20.0]),
        length_m=torch.tensor([0.4]),
    )
    lad.place(ids[:1], short)
    _, fits = env.trap_placements(ids)
    assert not fits[0] and fits[1:].all()
    with pytest.raises(ValueError, match=r"no trap start clears the rungs and platform of worlds \[0\]"):
        env.trap_starts(ids[:2])


def test_trap_starts_are_drawn_on_open_ladder_worlds_and_logged_apart(staircase_env):
    """ladder_starts.trap_prob = 1: every fresh reset of an open ladder world with room for it starts in the
    trap (none on the staircases of riser worlds), as a ladder start kept out of the curriculum, its goals,
    climb and tip-overs logged apart as Metrics/*_ladder_trap_start."""
    env = staircase_env
    cur, s = env.terrain.curriculum, env.cfg.ladder_starts
    saved, saved_levels, saved_tipped = (s.prob, s.trap_prob), cur.level.clone(), env.tipped_buf.clone()
    s.prob, s.trap_prob = 0.0, 1.0
    cur.level[:] = torch.tensor([0, 0, 6, 6, 6, 6, 6, 6])  # two staircases, six open ladders of 33-62 deg
    drawn = []
    placements = env.trap_placements

    def placements_seen(ids):  # the depths that the reset draws are the ones its starts stand at
        depth, fits = placements(ids)
        drawn.append((ids, depth))
        return depth, fits

    try:
        env.trap_placements = placements_seen
        env.reset_idx(torch.arange(8))
        del env.trap_placements  # (the method again)
        assert len(drawn) == 1  # once per reset
        ids, depth = drawn[0]
        front_x = env.sim.qpos[ids, 0] + env.default_stance_xz[env.front_legs, 0].mean()
        stood = front_x - env.terrain.ladder.params.rung1_near_x()[ids]
        trapped = env.started_in_trap[ids]
        assert torch.allclose(stood[trapped], depth[trapped], atol=1e-4), (stood, depth)
        lad = env.terrain.ladder
        risers = lad.params.risers
        assert risers[:2].all() and not risers[2:].any()
        _, fits = env.trap_placements(torch.arange(8))
        traps = ~risers & fits
        assert traps.sum() >= 4 and torch.equal(env.started_in_trap, traps)
        assert torch.equal(env.started_on_ladder, traps) and not env.started_on_rungs.any()
        env._update_state()
        assert env.front_feet_in_trap()[traps].all() and not env.front_feet_in_trap()[~traps].any()
        env.episode_steps[:] = env.episode_length_buf[:] = 100
        env.goal_reached_ever[:] = False
        first = torch.nonzero(traps)[0]
        env.goal_reached_ever[first] = True
        env.max_base_z[:] = env.start_base_z + 0.1
        env.max_base_z[first] += 0.6
        env.tipped_buf[:] = ~traps  # the others tipped: not counted in the trap starts' rate
        env.extras = {"log": {}}
        env._end_episodes(torch.arange(8))
        log = env.extras["log"]
        share = 1.0 / traps.sum().item()
        assert log["Metrics/goal_reached_ladder_trap_start"].item() == pytest.approx(share)
        assert log["Metrics/climb_height_m_ladder_trap_start"].item() == pytest.approx(0.1 + 0.6 * share)
        assert log["Metrics/tipped_ladder_trap_start"].item() == 0.0
        assert "Metrics/goal_reached_ladder_rung_start" not in log
        assert (cur.level[traps] == 6).all()  # failed, but not demoted
        assert log["Metrics/ended_in_trap_ladder"] == 0.0  # the full climbs (the others) stand before rung 1
        # the same end states taken as full climbs (from the paper's start): the share that ends in the trap
        env.started_on_ladder[:] = False
        env.extras = {"log": {}}
        env._log_episodes(torch.arange(8))
        on_ladder = env.terrain.is_ladder
        expected = (traps & on_ladder).sum().item() / on_ladder.sum().item()
        assert env.extras["log"]["Metrics/ended_in_trap_ladder"] == pytest.approx(expected)
    finally:
        env.__dict__.pop("trap_placements", None)
        s.prob, s.trap_prob = saved
        cur.level[:] = saved_levels
        env.tipped_buf[:] = saved_tipped
        env.reset_idx(torch.arange(8))
    assert not env.started_on_ladder.any() and not env.started_in_trap.any()


def test_trap_progress_gives_the_trap_starts_ladders_of_their_own_and_keeps_the_levels(staircase_env):
    """ladder_starts.trap_progress: the worlds drawn for a trap start get a ladder of that progress whatever their
    level (here 0.4 on level-9 worlds: up to 39 deg, where level 9 draws 47.5-90), the others their level's;
    the trap episodes, and those whose ladder left no room (started before it), move no level."""
    env = staircase_env
    cur, s, ranges = env.terrain.curriculum, env.cfg.ladder_starts, env.cfg.terrain.ladder
    saved, saved_levels = (s.prob, s.trap_prob, s.trap_progress), cur.level.clone()
    s.prob, s.trap_prob, s.trap_progress = 0.0, 0.5, 0.4
    top = cur.num_levels - 1
    cur.level[:] = top
    lerp = lambda lo_hi, p: lo_hi[0] + (lo_hi[1] - lo_hi[0]) * p
    ids = torch.arange(8)
    try:
        env.reset_idx(ids)
        p = env.terrain.ladder.params
        drawn = env._trap_drawn(env.start_draw)
        assert drawn.any() and (~drawn).any(), env.start_draw  # (seeded)
        assert (p.theta_deg[drawn] <= lerp(ranges.theta_deg, 0.4) + 1e-4).all(), p.theta_deg
        assert (p.length_m[drawn] <= lerp(ranges.length_m, 0.4) + 1e-4).all(), p.length_m
        level_theta = lerp(ranges.theta_deg, 1.0 - ranges.theta_draw_span)  # the lowest angle of the top level
        assert (p.theta_deg[~drawn] >= level_theta - 1e-4).all(), p.theta_deg
        assert not p.risers.any()
        assert torch.equal(env.started_on_ladder, drawn)  # in the trap, or started before a ladder without room
        assert env.started_in_trap.any() and not (env.started_in_trap & ~drawn).any()
        assert not env.started_unplaced.any()  # (the rung starts' flag: it demotes their angle levels)
        env.episode_steps[:] = env.episode_length_buf[:] = 100
        env.goal_reached_ever[:] = False
        env.max_base_z[:] = env.start_base_z  # nothing climbed: the scored episodes are demoted
        env._end_episodes(ids)
        assert torch.equal(cur.level, torch.where(drawn, top, top - 1)), (cur.level, drawn)
        # the riser ladders of the worlds not drawn for a trap keep their staircase starts, with prob = trap_prob
        # as well (the same slice of the draw would give none)
        s.prob = 0.5
        candidates = staircases = 0
        for _ in range(4):
            cur.level[:] = 0  # riser ladders, where not drawn for a trap
            env.reset_idx(ids)
            drawn, risers = env._trap_drawn(env.start_draw), env.terrain.ladder.params.risers
            assert not risers[drawn].any() and not (env.started_on_stairs & ~(risers & ~drawn)).any()
            candidates += int((risers & ~drawn).sum())
            staircases += int(env.started_on_stairs.sum())
        assert 0 < staircases < candidates, (staircases, candidates)
        # a trap ladder that leaves no room: the episode starts before it, unscored, not in the trap
        env.trap_placements = lambda w: (torch.zeros(len(w)), torch.zeros(len(w), dtype=torch.bool))
        env.reset_idx(ids)
        drawn = env._trap_drawn(env.start_draw)
        assert drawn.any() and not env.started_in_trap.any() and not env.started_unplaced.any()
        assert torch.equal(env.started_on_ladder & drawn, drawn)
    finally:
        env.__dict__.pop("trap_placements", None)
        s.prob, s.trap_prob, s.trap_progress = saved
        cur.level[:] = saved_levels
        env.reset_idx(ids)


def test_trap_progress_must_draw_open_ladders():
    from legged_ladder.utils.config import revalidate

    cfg = LadderEnvCfg()
    cfg.ladder_starts.trap_prob, cfg.ladder_starts.trap_progress = 0.3, 0.2
    with pytest.raises(ValueError, match=r"trap_progress=0.2 draws ladders with risers .* use a trap_progress >= 0.4"):
        revalidate(cfg)
    with pytest.raises(ValueError, match=r"ladder_starts.trap_progress=1.5: must be None or in \[0, 1\]"):
        type(cfg.ladder_starts)(trap_progress=1.5)


def test_trap_and_start_shares_are_checked():
    with pytest.raises(ValueError, match=r"ladder_starts.trap_prob=1.5: must be a share in \[0, 1\]"):
        LadderEnvCfg().ladder_starts.__class__(trap_prob=1.5)
    with pytest.raises(ValueError, match=r"trap_depth_m=\(0.3, 0.1\) must be a range"):
        LadderEnvCfg().ladder_starts.__class__(trap_depth_m=(0.3, 0.1))


def test_rung_hold_names_its_choices_and_needs_a_hook():
    from legged_ladder.envs.ladder_config import LadderStartSection
    from legged_ladder.utils.registry import get_cfgs, make_env

    with pytest.raises(ValueError, match=r"rung_hold='claw': choose one of \('sole', 'pocket'\)"):
        LadderStartSection(rung_hold="claw")
    cfg, _ = get_cfgs("ladder_teacher_ball")
    cfg.ladder_starts.rung_hold = "pocket"
    with pytest.raises(ValueError, match="needs a hook foot .* asset.foot='ball' has no pocket"):
        make_env("ladder_teacher_ball", cfg, num_envs=2, device="cpu")


def test_rung_starts_are_drawn_on_open_ladder_worlds_and_logged_apart(staircase_env):
    """With ladder_starts.open_prob = 1 (and no staircase starts) every fresh reset of an open ladder world up
    to rung_max_theta_deg starts on its rungs, above the ground, as a ladder start: logged apart, kept out
    of the curriculum; steeper ladders start before the ladder. With rung_knees="mixed" the rung starts are
    logged by their knees as well."""
    env = staircase_env
    cur, s = env.terrain.curriculum, env.cfg.ladder_starts
    saved, saved_levels, saved_tipped = (s.prob, s.open_prob, s.rung_knees), cur.level.clone(), env.tipped_buf.clone()
    s.prob, s.open_prob = 0.0, 1.0
    cur.level[:] = 6  # open ladders of 33-62 deg: some up to rung_max_theta_deg (50), some steeper
    try:
        env.reset_idx(torch.arange(8))
        lad = env.terrain.ladder
        fits = lad.params.theta_deg <= s.rung_max_theta_deg
        assert not lad.params.risers.any() and fits.any() and (~fits).any()  # (58% each, seeded)
        assert torch.equal(env.started_on_ladder, fits) and torch.equal(env.started_on_rungs, fits)
        assert (env.sim.qpos[fits, 2] > 0.6).all()  # up on the rungs
        env.episode_steps[:] = env.episode_length_buf[:] = 100
        env.goal_reached_ever[:] = False
        first = torch.nonzero(fits)[0]
        env.goal_reached_ever[first] = True  # one of the rung starts
        env.max_base_z[:] = env.start_base_z + 0.1  # every base rose 0.1 m, the first rung start 0.7 m
        env.max_base_z[first] += 0.6
        env.tipped_buf[:] = ~fits  # the others tipped (a rung start's rate must not count them)
        env.tipped_buf[first] = True
        env.extras = {"log": {}}
        env._end_episodes(torch.arange(8))
        log = env.extras["log"]
        share = 1.0 / fits.sum().item()
        assert log["Metrics/goal_reached_ladder_rung_start"].item() == pytest.approx(share)
        assert log["Metrics/tipped_ladder_rung_start"].item() == pytest.approx(share)
        assert log["Metrics/climb_height_m_ladder_rung_start"].item() == pytest.approx(0.1 + 0.6 * share)
        assert "Metrics/goal_reached_ladder_start" not in log  # the staircase starts' rate (none here)
        assert (cur.level[fits] == 6).all()  # the rung starts failed, but are not demoted
        assert not any(key.endswith("_knees") for key in log)  # apart by knees only when mixed
        assert "Metrics/goal_reached_ladder_rung_start_steep" not in log  # (all at most 50 deg here)
        # a rung start on a ladder of 60 deg or steeper is logged apart as well (the angle set by hand)
        theta = lad.params.theta_deg
        saved_theta = theta[first].clone()
        theta[first] = 75.0
        env.extras = {"log": {}}
        env._end_episodes(torch.arange(8))
        log = env.extras["log"]
        theta[first] = saved_theta
        assert log["Metrics/goal_reached_ladder_rung_start_steep"].item() == pytest.approx(1.0)
        assert log["Metrics/climb_height_m_ladder_rung_start_steep"].item() == pytest.approx(0.7)
        assert log["Metrics/tipped_ladder_rung_start_steep"].item() == pytest.approx(1.0)
        assert log["Metrics/goal_reached_ladder_rung_start"].item() == pytest.approx(share)
        # rung_knees="mixed": the same episodes, the rung starts also by their knees (flags set by hand here)
        s.rung_knees = "mixed"
        flipped = fits.clone()
        flipped[first] = False  # the successful start with the standing knees, the other rung starts flipped
        env.rung_knees_flipped[:] = flipped | ~fits  # (a flag on a world that is no rung start must not count)
        env.extras = {"log": {}}
        env._end_episodes(torch.arange(8))
        log = env.extras["log"]
        assert flipped.any()  # (seeded: several rung starts)
        assert log["Metrics/goal_reached_ladder_rung_start"].item() == pytest.approx(share)
        assert log["Metrics/goal_reached_ladder_rung_start_stance_knees"].item() == pytest.approx(1.0)
        assert log["Metrics/climb_height_m_ladder_rung_start_stance_knees"].item() == pytest.approx(0.7)
        assert log["Metrics/tipped_ladder_rung_start_stance_knees"].item() == pytest.approx(1.0)
        assert log["Metrics/goal_reached_ladder_rung_start_flipped_knees"].item() == 0.0
        assert log["Metrics/climb_height_m_ladder_rung_start_flipped_knees"].item() == pytest.approx(0.1)
        assert log["Metrics/tipped_ladder_rung_start_flipped_knees"].item() == 0.0
        assert not any(key.endswith("_dismount") for key in log)  # apart only with dismount_prob > 0
        # dismount_prob > 0: the dismount starts among them apart as well (the successful one, flagged by hand)
        s.dismount_prob = 0.5
        env.rung_dismount[:] = False
        env.rung_dismount[first] = True
        env.rung_dismount[~fits] = True  # (a flag on a world that is no rung start must not count)
        env.extras = {"log": {}}
        env._end_episodes(torch.arange(8))
        log = env.extras["log"]
        assert log["Metrics/goal_reached_ladder_rung_start_dismount"].item() == pytest.approx(1.0)
        assert log["Metrics/climb_height_m_ladder_rung_start_dismount"].item() == pytest.approx(0.7)
        assert log["Metrics/goal_reached_ladder_rung_start"].item() == pytest.approx(share)
        # and drawn at the resets, among the rung starts alone: the front feet then stand on the platform
        drawn = []
        for _ in range(4):
            env.reset_idx(torch.arange(8))
            rungs, flags = env.started_on_rungs, env.rung_dismount
            assert not flags[~rungs].any()
            front_z = env.sim.xpos[:, env.foot_ids[:2], 2].mean(-1) - env.sole_offset_m
            top_z = env.terrain.ladder.params.top()[:, 2]
            assert ((front_z[flags] - top_z[flags]).abs() < 0.05).all()  # (legs out of reach: up to 4.3 cm above)
            drawn += flags[rungs].tolist()
        assert 0 < sum(drawn) < len(drawn), drawn  # both kinds (seeded)
        s.dismount_prob = 0.0
        # and drawn at the resets: each rung start's flag says which way its knees bend, no other world's is set
        stance_sign = torch.sign(torch.tensor(anymal_d.default_joint_pos()).reshape(4, 3)[:, 2]).float()
        kinds = []
        for _ in range(4):
            env.rung_knees_flipped[:] = True
            env.reset_idx(torch.arange(8))
            rungs, flags = env.started_on_rungs, env.rung_knees_flipped
            signs = torch.sign(env.sim.qpos[:, 7:].reshape(8, 4, 3)[..., 2]) * stance_sign
            assert not flags[~rungs].any()
            assert torch.equal(signs[rungs], torch.where(flags[rungs, None], -1.0, 1.0).expand(-1, 4)), (signs, flags)
            kinds += flags[rungs].tolist()
        assert 0 < sum(kinds) < len(kinds), kinds  # both kinds drawn (seeded)
    finally:
        s.prob, s.open_prob, s.rung_knees = saved
        s.dismount_prob = 0.0
        cur.level[:] = saved_levels
        env.tipped_buf[:] = saved_tipped
        env.reset_idx(torch.arange(8))
    assert not env.started_on_ladder.any() and not env.started_on_rungs.any()


def test_rung_progress_puts_rung_starts_on_the_hardest_ladders_whatever_the_level(staircase_env):
    """ladder_starts.rung_progress = 1: the worlds drawn for a rung start (all, with open_prob = 1) get the
    curriculum's hardest ladders (47.5-90 deg, 1.7-3 m, 2.5 cm cylinders, no risers) at level 3, start on their
    rungs with pocket holds, and their episodes move no level; without it the ladders are the level's again."""
    env = staircase_env
    cur, s, lad = env.terrain.curriculum, env.cfg.ladder_starts, env.terrain.ladder
    saved, saved_levels = (s.prob, s.open_prob, s.rung_hold, s.rung_progress), cur.level.clone()
    s.prob, s.open_prob, s.rung_hold, s.rung_progress = 0.0, 1.0, "pocket", 1.0
    cur.level[:] = 3  # ladders up to 33 deg at this level
    ids = torch.arange(8)
    try:
        env.reset_idx(ids)
        p = lad.params
        assert (p.theta_deg >= 47.5 - 1e-3).all() and (p.theta_deg > 60).any(), p.theta_deg
        assert (p.length_m >= 1.7 - 1e-3).all() and not p.risers.any()
        assert torch.allclose(p.rung_major_m, torch.full((8,), 0.025))
        assert env.started_on_rungs.all() and env.started_on_ladder.all()
        assert (env.sim.qpos[:, 2] > 0.5).all()  # up on the rungs
        env.episode_steps[:] = env.episode_length_buf[:] = 100
        env.goal_reached_ever[:] = False
        env.extras = {"log": {}}
        env._end_episodes(ids)  # nothing climbed: scored episodes of level 3 would be demoted
        assert (cur.level == 3).all()
        s.rung_progress = None
        env.reset_idx(ids)
        assert (lad.params.theta_deg <= 5 + 85 * 3 / (cur.num_levels - 1) + 1e-3).all()
    finally:
        s.prob, s.open_prob, s.rung_hold, s.rung_progress = saved
        cur.level[:] = saved_levels
        env.reset_idx(ids)
    assert not env.started_on_ladder.any()
    with pytest.raises(ValueError, match=r"rung_progress=1.5: must be None or in \[0, 1\]"):
        type(s)(rung_progress=1.5)


def test_an_angle_progress_draws_the_angle_alone_at_another_level():
    """sample_ladders(..., angle_progress): the angle from that progress' range, the rest of the ladder (length,
    rung size) from the world's progress; NaN keeps the world's progress and the same draws."""
    r, n = LadderRanges(), 2000
    hard = torch.ones(n)
    plain = sample_ladders(r, hard, torch.Generator().manual_seed(3))
    same = sample_ladders(r, hard, torch.Generator().manual_seed(3), torch.full((n,), math.nan))
    for name in plain.__dataclass_fields__:
        assert torch.equal(getattr(plain, name), getattr(same, name)), name
    angle = torch.where(torch.arange(n) < n // 2, 0.3, math.nan)
    mixed = sample_ladders(r, hard, torch.Generator().manual_seed(3), angle)
    low, top = mixed.theta_deg[: n // 2], mixed.theta_deg[n // 2 :]
    assert low.min() >= 5 + 85 * 0.15 - 1e-3 and low.max() <= 5 + 85 * 0.3 + 1e-3  # the upper half of [0, 0.3]
    assert torch.equal(top, plain.theta_deg[n // 2 :])
    assert torch.equal(mixed.length_m, plain.length_m) and torch.equal(mixed.rung_major_m, plain.rung_major_m)


def test_the_rung_start_angle_curriculum_moves_on_rung_starts_alone(staircase_env):
    """ladder_starts.rung_angle_curriculum: rung starts take rung_progress ladders (2.5 cm cylinders, 1.7-3 m) at
    their world's rung-start level's angles; a goal promotes that level, a base that rose less than
    terrain.ladder_demote_below_m demotes it, a climb without a goal or a cut episode keeps it, and the terrain
    levels stay. The levels start at the ladder levels, are logged, saved and restored."""
    env = staircase_env
    assert env.rung_curriculum is None and "rung_curriculum" not in env.state_dict()  # off by default
    cur, s, lad = env.terrain.curriculum, env.cfg.ladder_starts, env.terrain.ladder
    assert lad.angle_progress is None  # every ladder's angle at its world's progress
    saved = (s.prob, s.open_prob, s.rung_hold, s.rung_progress, s.rung_angle_curriculum)
    saved_levels = cur.level.clone()
    s.prob, s.open_prob, s.rung_hold, s.rung_progress, s.rung_angle_curriculum = 0.0, 1.0, "pocket", 1.0, True
    cur.level[:] = 3
    ids = torch.arange(8)
    try:
        env.rung_curriculum = env._make_rung_curriculum()
        rungs = env.rung_curriculum
        assert (rungs.level == 3).all()  # from the ladder levels
        rungs.level[:] = torch.tensor([2, 2, 2, 2, 7, 7, 7, 7])
        env.reset_idx(ids)
        p, top = lad.params, 5 + 85 * rungs.level.float() / (cur.num_levels - 1)
        assert (p.theta_deg <= top + 1e-3).all() and (p.theta_deg >= 5 + (top - 5) / 2 - 1e-3).all(), p.theta_deg
        assert (p.length_m >= 1.7 - 1e-3).all() and torch.allclose(p.rung_major_m, torch.full((8,), 0.025))
        assert env.started_on_rungs.all()
        env.episode_steps[:] = env.episode_length_buf[:] = 100
        env.episode_steps[3] = 40  # a cut episode (started at a random length): not scored
        env.goal_reached_ever[:] = False
        env.goal_reached_ever[[0, 4]] = True
        gained = torch.tensor([0.5, 0.05, 0.3, 0.0, 0.6, 0.02, 0.2, 0.0])
        env.max_base_z[:] = env.start_base_z + gained
        env.extras = {"log": {}}
        env._end_episodes(ids)
        assert rungs.level.tolist() == [3, 1, 2, 2, 8, 6, 7, 6]
        assert (cur.level == 3).all()
        # logged with the episodes, before they move the levels (as Terrain/mean_level_ladder)
        assert env.extras["log"]["Terrain/mean_level_ladder_rung_start"].item() == pytest.approx(4.5)
        state = env.state_dict()
        assert state["rung_curriculum"]["level"].tolist() == [3, 1, 2, 2, 8, 6, 7, 6]
        rungs.level[:] = 0
        env.load_state_dict(state)
        assert rungs.level.tolist() == [3, 1, 2, 2, 8, 6, 7, 6]
        del state["rung_curriculum"]  # a checkpoint from before: its ladder levels
        env.load_state_dict(state)
        assert (rungs.level == 3).all()
        # sole holds take no rung start beyond rung_max_theta_deg: those worlds start before the ladder, and
        # their levels move down (else a level whose ladders take none would never move)
        s.rung_hold = "sole"
        rungs.level[:] = 6  # 33-62 deg
        env.episode_steps[:] = 0  # (the episodes that this reset ends are not scored)
        env.reset_idx(ids)
        placed = lad.params.theta_deg <= s.rung_max_theta_deg
        assert torch.equal(env.started_on_rungs, placed) and env.started_on_ladder.all()
        assert placed.any() and (~placed).any(), lad.params.theta_deg  # (seeded)
        env.episode_steps[:] = env.episode_length_buf[:] = 100
        env.goal_reached_ever[:] = False
        env.max_base_z[:] = env.start_base_z + 0.3  # a climb without a goal: the placed ones stay
        env._end_episodes(ids)
        assert torch.equal(rungs.level, torch.where(placed, 6, 5)), (rungs.level, placed)
        # trap starts (on the draws not taken for a rung start) say nothing of the rung starts: a trap episode
        # that rose nothing leaves its world's rung-start level where it was, a rung start's is demoted
        s.rung_hold, s.open_prob, s.trap_prob = "pocket", 0.5, 1.0
        cur.level[:] = 6  # open ladders of the worlds' own level, with room for a trap start
        rungs.level[:] = 4
        env.episode_steps[:] = 0
        env.reset_idx(ids)
        traps, on_rungs = env.started_in_trap.clone(), env.started_on_rungs.clone()
        assert traps.any() and on_rungs.any() and not (traps & on_rungs).any(), (traps, on_rungs)  # (seeded)
        env.episode_steps[:] = env.episode_length_buf[:] = 100
        env.max_base_z[:] = env.start_base_z
        env._end_episodes(ids)
        assert torch.equal(rungs.level, torch.where(on_rungs, 3, 4)), (rungs.level, on_rungs, traps)
        # terrain.ladder_demote_below_fraction: a rung start whose base rose less than that share of its climb
        # from its rung to the goal is demoted too, one that rose more keeps its level
        s.open_prob, s.trap_prob = 1.0, 0.0
        env.cfg.terrain.ladder_demote_below_fraction = 0.5
        rungs.level[:] = 4
        env.episode_steps[:] = 0
        env.reset_idx(ids)
        assert env.started_on_rungs.all()
        climb = env.goal_pos_w[ids, 2] - env.start_base_z[ids]
        assert (climb > 0.3).all(), climb
        short = torch.arange(8) % 2 == 0
        env.episode_steps[:] = env.episode_length_buf[:] = 100
        env.max_base_z[:] = env.start_base_z + torch.where(short, 0.4, 0.6) * climb
        env._end_episodes(ids)
        assert torch.equal(rungs.level, torch.where(short, 3, 4)), (rungs.level, climb)
    finally:
        env.cfg.terrain.ladder_demote_below_fraction = 0.0
        s.prob, s.open_prob, s.rung_hold, s.rung_progress, s.rung_angle_curriculum = saved
        s.trap_prob = 0.0
        env.rung_curriculum = lad.angle_progress = None
        cur.level[:] = saved_levels
        env.reset_idx(ids)
    with pytest.raises(ValueError, match=r"rung_angle_curriculum=True needs .*rung_progress set \(got None"):
        type(s)(open_prob=0.3, rung_angle_curriculum=True)


def test_risers_only_where_a_board_fits_under_every_rung():
    r = LadderRanges(risers_until_progress=1.0, riser_rungs=3, length_draw_span=1.0)  # short ladders too
    b = _sample(0.9, ranges=r)
    assert b.risers.any() and (b.num_rungs[b.risers] <= 3).all()
    with pytest.raises(ValueError, match="riser_rungs=12 in"):
        LadderRanges(riser_rungs=12)


def test_overrides_are_checked_by_the_ladder_ranges():
    from legged_ladder.utils.config import apply_overrides
    from legged_ladder.utils.registry import get_cfgs

    cfg, _ = get_cfgs("ladder_teacher")
    with pytest.raises(ValueError, match="must lie in"):
        apply_overrides(cfg, ["terrain.ladder.theta_deg=(0.0, 90.0)"])
    cfg, _ = get_cfgs("ladder_teacher")
    with pytest.raises(ValueError, match="expected 3 values"):
        apply_overrides(cfg, ["constraints.joint_pos_lower_rad=(-0.7, -1.6)"])


def test_a_resumed_episode_measures_its_climb_from_the_original_start(staircase_env, resume_world):
    env = staircase_env
    env.reset_worlds(torch.arange(8))
    start = env.start_base_z[0].item()
    env.snapshot.qpos[0] = env.sim.qpos[0]
    env.snapshot.qpos[0, 2] = start + 0.5  # the snapshot is half a metre up the ladder
    env.episode_length_buf[0] = env.episode_steps[0] = 5
    resume_world(env, 0)
    assert env.start_base_z[0].item() == pytest.approx(start)
    assert env.height_gained(torch.tensor([0])).item() == pytest.approx(0.5, abs=1e-5)
    env.reset_worlds(torch.arange(8))


def test_blown_up_worlds_are_not_scored(staircase_env):
    env = staircase_env
    env.episode_length_buf[:] = env.episode_steps[:] = 10
    env.bad_buf[:] = False
    env.bad_buf[3] = True
    assert env._scored(torch.arange(8)).tolist() == [True] * 3 + [False] + [True] * 4
    env.bad_buf[:] = False
    env.reset_worlds(torch.arange(8))


def test_training_with_the_rung_start_angle_curriculum_saves_its_levels(tiny_training):
    """The train.py overrides of the rung-start angle curriculum run one iteration and its levels reach the
    slim checkpoint (a resumed run continues them)."""
    run = tiny_training(
        "ladder_teacher",
        "ladder_starts.open_prob=0.5",
        "ladder_starts.rung_hold=pocket",
        "ladder_starts.rung_progress=1",
        "ladder_starts.rung_angle_curriculum=True",
    )
    env_state = torch.load(run / "slim.pt", weights_only=False)["infos"]["env_state"]
    levels = env_state["rung_curriculum"]["level"]
    assert levels.shape == (8,) and 0 <= int(levels.min()) and int(levels.max()) <= 9
