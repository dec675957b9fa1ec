import mujoco
import numpy as np
import pytest
import torch

from legged_ladder.robots import JOINT_NAMES, build_model
from legged_ladder.robots.anymal_d import BALL_FOOT_RADIUS_M, FOOT_BODIES, default_joint_pos


def test_total_mass(ball_model):
    assert abs(ball_model.body_mass.sum() - 51.8) / 51.8 < 0.01
    assert ball_model.body("LF_FOOT").mass[0] == 0  # the shank's mass includes the ball foot


def test_zero_configuration_foot_centres(ball_model):
    d = mujoco.MjData(ball_model)
    d.qpos[:] = 0
    d.qpos[3] = 1
    mujoco.mj_kinematics(ball_model, d)
    expected = {"LF": (0.473, 0.318), "RF": (0.473, -0.318), "LH": (-0.473, 0.318), "RH": (-0.473, -0.318)}
    for body in FOOT_BODIES:
        x, y = expected[body[:2]]
        np.testing.assert_allclose(d.xpos[ball_model.body(body).id], [x, y, -0.6775], atol=1e-3)


def test_joint_ranges_as_published(ball_model):
    haa = {"LF": (-0.785, 0.611), "LH": (-0.785, 0.611), "RF": (-0.611, 0.785), "RH": (-0.611, 0.785)}
    for name in JOINT_NAMES:
        lo, hi = ball_model.joint(name).range
        if name.endswith("HAA"):
            assert (lo, hi) == pytest.approx(haa[name[:2]])
        else:
            assert (lo, hi) == pytest.approx((-3 * np.pi, 3 * np.pi), abs=1e-4)


def test_drives_and_ball_foot(ball_model):
    assert ball_model.nu == 12
    np.testing.assert_allclose(ball_model.actuator_ctrlrange, [[-80, 80]] * 12)
    for leg in ("LF", "RF", "LH", "RH"):
        geom = ball_model.geom(f"{leg}_foot")
        assert geom.type == mujoco.mjtGeom.mjGEOM_SPHERE
        assert geom.size[0] == pytest.approx(BALL_FOOT_RADIUS_M)


def test_names_the_env_addresses(ball_model):
    for leg in ("LF", "RF", "LH", "RH"):
        for body in ("HIP", "THIGH", "SHANK", "FOOT"):
            assert ball_model.body(f"{leg}_{body}").id > 0
        assert ball_model.site(f"{leg}_foot").id >= 0
    assert ball_model.site("imu").id >= 0
    assert {ball_model.sensor(i).name for i in range(ball_model.nsensor)} >= {"imu_acc", "imu_gyro", "base_contact"}


def test_unknown_foot_is_a_clear_error():
    with pytest.raises(ValueError, match=r"unknown foot 'flipper'.*ball"):
        build_model("flipper")


def test_sagittal_leg_ik_matches_mujoco_and_inverts():
    """The IK's forward kinematics equal MuJoCo's foot positions (base frame, HAA = 0) for random legs,
    and its inverse recovers joint angles that put the feet back there, knees bent as in the stance."""
    import mujoco

    from legged_ladder.robots.leg_ik import SagittalLegIK

    m = build_model("ball")
    ik = SagittalLegIK(m)
    gen = torch.Generator().manual_seed(0)
    data = mujoco.MjData(m)
    default = torch.tensor(default_joint_pos(), dtype=torch.float32).reshape(4, 3)
    for _ in range(5):
        q = default.clone()
        q[:, 1:] += 0.4 * (torch.rand(4, 2, generator=gen) * 2 - 1)
        data.qpos[:7] = [0, 0, 0, 1, 0, 0, 0]
        data.qpos[7:] = q.flatten().numpy()
        mujoco.mj_kinematics(m, data)
        feet = torch.tensor([data.xpos[m.body(b).id][[0, 2]] for b in FOOT_BODIES], dtype=torch.float32)
        torch.testing.assert_close(ik.forward(q[:, 1], q[:, 2]), feet, atol=1e-5, rtol=0)
        hfe, kfe = ik.inverse(feet, margin_m=0.0)
        torch.testing.assert_close(torch.stack([hfe, kfe], -1), q[:, 1:], atol=1e-4, rtol=0)


@pytest.mark.parametrize("foot", ["ball", "hook"])
def test_every_foot_spawns_clear_of_the_ground(foot, ball_model):
    """The spawn height comes from the foot in use: the default pose touches the ground at the standing
    height, starts 1 cm above it without contact, and lands softly (the hook used to start 12.7 mm deep)."""
    from legged_ladder.actuators.pd import PDConfig
    from legged_ladder.robots.anymal_d import lowest_robot_point_z, standing_base_height_m
    from legged_ladder.sim.bench import standing_qpos

    pd = PDConfig()
    model = ball_model if foot == "ball" else build_model(foot)
    h = standing_base_height_m(model)
    assert 0.55 < h < 0.7
    qpos = standing_qpos(model).numpy().astype(np.float64)
    assert abs(lowest_robot_point_z(model, np.r_[qpos[:2], h, qpos[3:]])) < 1e-6
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    assert data.ncon == 0  # clear of the ground at spawn
    weight = model.body_subtreemass[0] * 9.81
    peak = 0.0
    for _ in range(200):  # 0.5 s of falling 1 cm and standing, joints held by the PD law
        data.ctrl[:] = 0.0
        data.qfrc_applied[6:] = (
            pd.stiffness_nm_per_rad * (qpos[7:] - data.qpos[7:]) - pd.damping_nms_per_rad * data.qvel[6:]
        )
        mujoco.mj_step(model, data)
        force = np.zeros(6)
        total = 0.0
        for i in range(data.ncon):
            mujoco.mj_contactForce(model, data, i, force)
            total += force[0]
        peak = max(peak, total)
    assert peak < 4 * weight


def test_the_hook_robot_stands_taller_than_the_ball_robot(ball_model):
    from legged_ladder.robots.anymal_d import standing_base_height_m

    assert standing_base_height_m(build_model("hook")) > standing_base_height_m(ball_model) + 0.01
