import numpy as np
import pytest
import torch

from legged_ladder.sim import SimConfig, Simulator, resolve_device
from legged_ladder.sim.bench import standing_qpos


def test_stands_under_pd_for_two_seconds(sim4, stand):
    heights, base_contact = [], []
    steps = int(round(2.0 / sim4.dt))
    for _ in range(steps):
        health = sim4.step()
        assert not health.bad.any()
        assert sim4.joint_torque.abs().max() <= 80.0 + 1e-4
        heights.append(sim4.qpos[:, 2].clone())
        base_contact.append(sim4.sensor("base_contact")[:, 0].clone())
    heights = torch.stack(heights)
    settled = heights[-10:].mean(0)
    assert (settled > 0.4).all(), settled
    assert ((heights[int(0.5 / sim4.dt) :] - settled).abs() < 0.03).all()
    assert torch.stack(base_contact).sum() == 0
    # all four feet carry the weight (contact force on the foot is minus the sensor's force)
    fz = torch.stack([-sim4.sensor(f"{leg}_foot_contact")[:, 3] for leg in ("LF", "RF", "LH", "RH")], 1)
    np.testing.assert_allclose(fz.sum(1).numpy(), sim4.mjm.body_mass.sum() * 9.81, rtol=0.05)


def test_masked_reset_touches_only_selected_worlds(sim4, stand):
    for _ in range(5):
        sim4.step()
    before_qpos, before_qvel = sim4.qpos.clone(), sim4.qvel.clone()
    new = standing_qpos(sim4.mjm)
    new[0] = 3.0
    sim4.reset(torch.tensor([False, True, False, True]), new, torch.full((sim4.nv,), 0.5))
    for w in (0, 2):
        assert torch.equal(sim4.qpos[w], before_qpos[w]) and torch.equal(sim4.qvel[w], before_qvel[w])
    for w in (1, 3):
        assert torch.allclose(sim4.qpos[w], new) and torch.allclose(sim4.qvel[w], torch.full((sim4.nv,), 0.5))
        assert sim4.xpos[w, sim4.body_id("base"), 0] == pytest.approx(3.0)  # derived poses recomputed


def test_per_world_mass_and_friction(sim4, stand):
    mass, friction = sim4.model_field("body_mass"), sim4.model_field("geom_friction")
    base, ground = sim4.body_id("base"), sim4.geom_id("ground")
    mass0, friction0 = mass.clone(), friction.clone()
    try:
        mass[1, base] += 15.0  # world 1 carries a payload
        # world 2 stands on ice (MuJoCo takes the larger friction of the two geoms: lower both)
        for geom in [ground] + [sim4.geom_id(f"{leg}_foot") for leg in ("LF", "RF", "LH", "RH")]:
            friction[2, geom, 0] = 0.05
        sim4.set_const()
        for _ in range(50):
            sim4.step()
        h = sim4.qpos[:, 2]
        assert torch.allclose(sim4.qpos[3], sim4.qpos[0], atol=1e-4)  # untouched worlds agree
        assert h[1] < h[0] - 0.01  # heavier robot sags more
        feet = [sim4.body_id(f"{leg}_FOOT") for leg in ("LF", "RF", "LH", "RH")]
        spread = lambda w: (sim4.xpos[w, feet, :2] - sim4.xpos[w, base, :2]).norm(dim=-1).mean()
        assert spread(2) > spread(0) + 0.02  # feet splay on low friction
    finally:
        mass.copy_(mass0)
        friction.copy_(friction0)
        sim4.set_const()


def test_unbatched_field_is_a_clear_error(sim4):
    with pytest.raises(ValueError, match="geom_size.*batched_fields"):
        sim4.model_field("geom_size")


def test_nonfinite_state_is_reported_and_resettable(sim4, stand):
    sim4.qvel[1, 0] = float("nan")
    health = sim4.step()
    assert health.nonfinite.tolist() == [False, True, False, False]
    assert health.bad.tolist() == [False, True, False, False]
    assert torch.isfinite(sim4.qpos[[0, 2, 3]]).all()
    sim4.reset(health.bad, stand)
    assert not sim4.step().bad.any()


def test_constraint_overflow_is_reported_per_world(ball_model):
    # 4 foot contacts need 12 rows (elliptic, condim 3); 8 rows overflow on the ground but not in the air
    sim = Simulator(ball_model, SimConfig(num_envs=3, device="cpu", njmax=8))
    on_ground, in_air = standing_qpos(sim.mjm), standing_qpos(sim.mjm)
    on_ground[2], in_air[2] = 0.58, 5.0  # feet 1 cm into the ground / far above it
    sim.reset(torch.arange(3), on_ground)
    sim.reset(torch.tensor([0]), in_air)
    sim.q_target[:] = on_ground[7:]
    health = sim.step()
    assert health.lost_state.tolist() == [False, True, True]
    assert health.bad.tolist() == [False, True, True]
    assert int(sim.total_bad) == 2
    sim.reset(health.bad, in_air)  # the caller resets them
    assert not sim.step().bad.any()


def test_bad_input_errors(ball_model, sim4):
    with pytest.raises(ValueError, match="unknown device 'tpu'"):
        resolve_device("tpu")
    with pytest.raises(ValueError, match="unknown device 'tpu'"):
        Simulator(ball_model, SimConfig(num_envs=2, device="tpu"))
    with pytest.raises(ValueError, match="num_envs must be >= 1, got 0"):
        Simulator(ball_model, SimConfig(num_envs=0, device="cpu"))
    with pytest.raises(ValueError, match="qpos must have 19 columns"):
        sim4.reset(torch.tensor([0]), torch.zeros(5))
    with pytest.raises(ValueError, match=r"env ids must lie in \[0, 4\)"):
        sim4.reset(torch.tensor([7]), standing_qpos(sim4.mjm))
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="CUDA device"):
            resolve_device("cuda:0")


def test_a_batch_with_all_hooks_on_rungs_fits_the_contact_pool():
    """Four hooks seated on two round rungs in every world: the env's pool (SimSection) holds that batch
    with half again as much room for pairs, and no world loses contacts or constraints."""
    from legged_ladder.envs.base_config import SimSection
    from legged_ladder.sim.bench import contact_demand

    demand = contact_demand(4, "cpu", 5, SimSection.nconmax, SimSection.njmax)
    assert demand["lost_state_world_steps"] == 0
    assert demand["max_contacts_per_world"] >= 8  # the hooks are on their rungs (>= 2 contacts each)
    assert demand["base_height_m"] > 0.9  # hanging from them, not fallen through
    assert 1.5 * demand["max_pairs_per_world"] <= SimSection.nconmax
    assert 1.5 * demand["max_constraint_rows"] <= SimSection.njmax


def _c_and_warp(model, qpos, targets):
    """qpos [nq] after the policy steps ``targets`` [steps, 12] (8 substeps each, the sim's PD law) in
    classic MuJoCo (float64) and in mujoco_warp on warp's CPU device (float32), from the same state."""
    import mujoco
    import numpy as np

    from legged_ladder.actuators.pd import PDConfig

    pd = PDConfig()  # the simulator's default actuator
    sim = Simulator(model, SimConfig(num_envs=1, device="cpu", nconmax=64, njmax=256, use_graph=False))
    sim.reset(torch.arange(1), qpos[None])
    d = mujoco.MjData(model)
    d.qpos[:] = qpos.numpy()
    for target in targets:
        sim.q_target[:] = target
        sim.step()
        for _ in range(sim.decimation):
            tau = pd.stiffness_nm_per_rad * (target.numpy() - d.qpos[7:]) - pd.damping_nms_per_rad * d.qvel[6:]
            d.ctrl[:] = np.clip(tau, -pd.torque_limit_nm, pd.torque_limit_nm)
            mujoco.mj_step(model, d)
    return torch.as_tensor(d.qpos, dtype=torch.float32), sim.qpos[0].clone()


@pytest.mark.parametrize("case", ["standing", "walking", "hooks_on_rungs"])
def test_mujoco_warp_matches_the_c_engine_for_0_1_s(case, ball_model):
    """Sim-to-sim on the same compiled model: flat ground (ball foot) to float32 precision; the hook
    robot hanging on two round rungs by its four hooks to 0.1 mm (contact-heavy, not bitwise)."""
    from legged_ladder.sim.bench import hooks_on_rungs_model

    if case == "hooks_on_rungs":
        model, qpos = hooks_on_rungs_model()
    else:
        model, qpos = ball_model, standing_qpos(ball_model)
    steps = 5  # 0.1 s
    phase = torch.arange(steps, dtype=torch.float32)[:, None] * 0.6 + torch.arange(12)[None]
    swing = 0.3 * torch.sin(phase) if case == "walking" else torch.zeros(steps, 12)
    c, w = _c_and_warp(model, qpos, qpos[7:] + swing)
    # measured: standing 1e-9 m / 1.2e-7 rad, walking 2.4e-7 m / 2.5e-6 rad, hooks on rungs 1.2e-5 m / 5.7e-4 rad
    tol_base, tol_joint = (1e-4, 2e-3) if case == "hooks_on_rungs" else (1e-6, 2e-5)
    assert (c[:3] - w[:3]).abs().max() < tol_base
    assert (c[7:] - w[7:]).abs().max() < tol_joint


def test_importing_the_library_leaves_warps_settings_alone_and_cpu_init_is_quiet():
    """Importing legged_ladder (and the simulator) changes no warp setting; resolving the CPU device on a
    machine without an NVIDIA driver initializes warp without the missing-driver line."""
    import os
    import subprocess
    import sys

    code = (
        "import warp as wp; before = wp.config.log_level; "
        "import legged_ladder, legged_ladder.sim, legged_ladder.envs; "
        "assert wp.config.log_level == before, (before, wp.config.log_level); "
        "from legged_ladder.sim import resolve_device; print(resolve_device('cpu'))"
    )
    env = {k: v for k, v in os.environ.items() if k != "CUDA_VISIBLE_DEVICES"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("cpu")
    from legged_ladder.utils.warp_init import NO_DRIVER_LINE

    assert NO_DRIVER_LINE not in out.stdout + out.stderr
