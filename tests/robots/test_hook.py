import pytest
import torch
import trimesh

from legged_ladder.robots import build_model
from legged_ladder.robots import hook as H
from legged_ladder.sim import SimConfig, Simulator
from legged_ladder.sim.bench import standing_qpos


@pytest.mark.parametrize("name", sorted(H.HOOK_VARIANTS))
def test_hook_mesh_is_watertight_with_the_requested_opening(name):
    p = H.HOOK_VARIANTS[name]
    mesh = H.hook_mesh(p)
    assert mesh.is_watertight and mesh.volume > 0
    assert abs(H.opening_radius(mesh, p) - p.opening_radius_m) < 1e-3
    assert len(H.HOOK_VARIANTS) >= 4 and H.HOOK_VARIANTS["hook"].opening_radius_m == pytest.approx(0.0275)


def test_invalid_hook_parameters():
    with pytest.raises(ValueError, match="opening_radius_m=-0.01 must be positive"):
        H.HookParams(opening_radius_m=-0.01)


def test_decomposition_is_convex_and_fills_the_mesh_and_is_cached(tmp_path, monkeypatch):
    p = H.HookParams(thickness_m=0.013)  # a design with no cached hulls
    paths = H.convex_hulls(p, cache_dir=tmp_path)
    hulls = [trimesh.load(path, force="mesh") for path in paths]
    assert 1 < len(hulls) <= 8
    assert all(h.is_convex and len(h.vertices) <= 32 for h in hulls)
    union = trimesh.boolean.union(hulls, engine="manifold")
    assert abs(union.volume / H.hook_mesh(p).volume - 1) < 0.10

    import coacd

    def no_coacd(*args, **kwargs):
        raise AssertionError("CoACD ran although the hulls are cached")

    monkeypatch.setattr(coacd, "run_coacd", no_coacd)
    assert H.convex_hulls(p, cache_dir=tmp_path) == paths


def test_shipped_variants_need_no_coacd(monkeypatch):
    import coacd

    monkeypatch.setattr(coacd, "run_coacd", lambda *a, **k: (_ for _ in ()).throw(AssertionError("not cached")))
    for p in H.HOOK_VARIANTS.values():
        assert H.convex_hulls(p)


def test_hook_robot_mass_from_mesh_volume():
    ball, hook = build_model("ball"), build_model("hook")
    expected = 4 * H.hook_mesh(H.HOOK_VARIANTS["hook"]).volume * H.HOOK_DENSITY_KG_M3
    assert hook.body_mass.sum() - ball.body_mass.sum() == pytest.approx(expected, rel=1e-3)


def test_hook_robot_stands_like_the_ball_robot(ball_model):
    heights = {}
    for foot, model in (("ball", ball_model), ("hook", build_model("hook"))):
        sim = Simulator(model, SimConfig(num_envs=2, device="cpu"))
        qpos = standing_qpos(sim.mjm)
        sim.reset(torch.arange(2), qpos)
        sim.q_target[:] = qpos[7:]
        for _ in range(75):  # 1.5 s
            assert not sim.step().bad.any()
        assert sim.sensor("base_contact").sum() == 0
        heights[foot] = sim.qpos[:, 2].mean().item()
    assert heights["hook"] > 0.45 and abs(heights["hook"] - heights["ball"]) < 0.05


def test_screening_hook_grips_rungs_that_fit_its_opening_only():
    """Hook: grips a 2.5 cm rung (fits its 2.75 cm opening), loses the grip on a 3.5 cm one; ball: neither."""
    from legged_ladder.robots.hook_screen import grips, required_tension_n, screen, summary

    required = required_tension_n()
    assert 240.0 < required < 280.0  # half of a ~52 kg robot's weight
    kw = dict(radii=(0.025, 0.035), tests=("tension",))
    hook, ball = screen("hook", **kw), screen("ball", **kw)
    assert grips(hook, 0.025, required)
    assert not grips(hook, 0.035, required)
    assert summary(hook, 0.035, "tension") > 2 * summary(ball, 0.035, "tension")  # weaker, but still a hook
    assert not grips(ball, 0.025, required) and not grips(ball, 0.035, required)
    assert summary(ball, 0.025, "tension") < 60.0  # the ball only has its 20 N seat to lose


def test_cached_hook_builds_without_the_boolean_engine(monkeypatch):
    """The GPU image has no manifold3d: a cached design must not need it (mesh and hulls from disk)."""
    import legged_ladder.robots.hook as hook
    from legged_ladder.robots.anymal_d import build_model

    def no_booleans(*args, **kwargs):
        raise RuntimeError("boolean engine unavailable")

    monkeypatch.setattr(hook, "hook_mesh", no_booleans)
    assert (hook.MESH_CACHE / f"hook_{hook.HOOK_VARIANTS['hook'].key()}" / "visual.obj").is_file()
    model = build_model(foot="hook")
    assert 52.0 < model.body_subtreemass[0] < 52.7  # 51.75 kg ball robot + 4 x 144 g hooks


@pytest.mark.parametrize("trim", [True, False])
def test_a_seated_rung_loads_the_hook_not_the_shank(trim, monkeypatch):
    """Rungs of 2.5 cm pressed 0.5 mm into the pockets' roofs touch the hooks' hulls only. Without the
    shank trim (free_the_pocket) the ball-foot capsule reaches into the pocket and takes the rung."""
    import mujoco

    from legged_ladder.sim.bench import hooks_on_rungs_model

    if not trim:
        monkeypatch.setattr(H, "free_the_pocket", lambda *a, **k: 0.0)
    m, qpos = hooks_on_rungs_model(press_m=0.0005)
    d = mujoco.MjData(m)
    d.qpos[:] = qpos.numpy()
    mujoco.mj_forward(m, d)
    rungs = {m.geom("rung_LF").id, m.geom("rung_LH").id}
    touched = {m.geom(int(g)).name for c in d.contact[: d.ncon] for g in (c.geom1, c.geom2) if g not in rungs}
    if trim:
        assert {name[:2] for name in touched} == {"LF", "RF", "LH", "RH"}  # every hook on its rung
        assert all("_foot" in name for name in touched)
    else:
        assert {"LF_SHANK", "RF_SHANK", "LH_SHANK", "RH_SHANK"} <= touched


def test_hull_count_keeps_the_cached_designs_folders_and_sets_the_collision_geoms():
    """collision_hulls (#17) enters the cache key only when it is not 8: the trained hook keeps its folder
    (and so its hulls); the 6-hull variant has 6 collision geoms per foot and the same mass."""
    assert H.HOOK_VARIANTS["hook"].key() == "23e168d8c4db"
    assert H.HOOK_VARIANTS["hook_6hulls"].key() != H.HOOK_VARIANTS["hook"].key()
    with pytest.raises(ValueError, match="collision_hulls=0 must be >= 1"):
        H.HookParams(collision_hulls=0)
    import mujoco

    counts = {}
    for foot in ("hook", "hook_6hulls"):
        m = build_model(foot)
        lf = m.body("LF_FOOT").id
        counts[foot] = sum(
            1
            for g in range(m.ngeom)
            if m.geom_bodyid[g] == lf and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH and m.geom_contype[g]
        )
        counts[foot + "_mass"] = float(m.body_subtreemass[0])
    assert counts["hook"] == 8 and counts["hook_6hulls"] == 6
    assert counts["hook_6hulls_mass"] == pytest.approx(counts["hook_mass"], rel=1e-6)


def test_six_hull_hook_holds_what_the_eight_hull_hook_holds():
    """The screen's tension at the 2.5 and 3.5 cm rungs (worst of the fan, mean over angles) within 10%."""
    from legged_ladder.robots.hook_screen import screen, summary

    kw = dict(radii=(0.025, 0.035), tests=("tension",))
    eight, six = screen("hook", **kw), screen("hook_6hulls", **kw)
    for r in (0.025, 0.035):
        assert summary(six, r, "tension") == pytest.approx(summary(eight, r, "tension"), rel=0.10)
