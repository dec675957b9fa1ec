import numpy as np
import pytest
import torch

from legged_ladder.actuators.net import DEFAULT_NET, HISTORY_OFFSETS, NetActuator, load_net
from legged_ladder.actuators.train import excitation_data, read_log, rmse
from legged_ladder.actuators.train import main as train_main
from legged_ladder.sim import SimConfig, Simulator
from legged_ladder.sim.bench import standing_qpos


def test_shipped_net_reproduces_the_reference_drive_on_held_out_data():
    net = load_net()
    held_out = excitation_data(num_sequences=16, seconds=2.0, seed=123)  # not the training seed
    tau_rms = float(held_out["tau"].pow(2).mean().sqrt())
    error = rmse(net, held_out)
    assert error < 3.0 and error < 0.15 * tau_rms, (error, tau_rms)  # shipped net: ~1.7 Nm on 24 Nm RMS


def test_warp_kernel_matches_the_torch_net(ball_model):
    sim = Simulator(ball_model, SimConfig(num_envs=2, device="cpu", use_graph=False), actuator=NetActuator())
    qpos = standing_qpos(sim.mjm)
    sim.reset(torch.arange(2), qpos)
    gen = torch.Generator().manual_seed(0)
    for _ in range(3):
        sim.q_target[:] = qpos[7:] + 0.2 * (torch.rand(2, 12, generator=gen) - 0.5)
        sim.step()
    act = sim.actuator
    # the kernel wrote the last substep's torque from its history; recompute it with the torch net
    idx = list(HISTORY_OFFSETS)
    expected = act.net(act.err_hist[..., idx], act.vel_hist[..., idx]).clamp(-80, 80)
    torch.testing.assert_close(sim.ctrl, expected, atol=1e-4, rtol=1e-4)


def test_net_and_pd_stand_alike(ball_model):
    heights = {}
    for name, actuator in (("pd", None), ("net", NetActuator())):
        sim = Simulator(ball_model, SimConfig(num_envs=2, device="cpu"), actuator=actuator)
        qpos = standing_qpos(sim.mjm)
        sim.reset(torch.arange(2), qpos)
        sim.q_target[:] = qpos[7:]
        for _ in range(75):
            assert not sim.step().bad.any()
        heights[name] = sim.qpos[:, 2].mean().item()
    assert heights["net"] > 0.45 and abs(heights["net"] - heights["pd"]) < 0.03, heights


def test_history_is_cleared_on_reset(ball_model):
    sim = Simulator(ball_model, SimConfig(num_envs=3, device="cpu"), actuator=NetActuator())
    qpos = standing_qpos(sim.mjm)
    sim.reset(torch.arange(3), qpos)
    sim.q_target[:] = qpos[7:] + 0.1
    for _ in range(2):
        sim.step()
    act = sim.actuator
    assert act.err_hist.abs().sum() > 0
    sim.reset(torch.tensor([1]), qpos)
    assert act.err_hist[1].abs().sum() == 0 and act.vel_hist[1].abs().sum() == 0
    assert act.err_hist[0].abs().sum() > 0 and act.err_hist[2].abs().sum() > 0


def test_malformed_log_names_the_expected_columns(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time,position,torque\n0,0.1,2\n")
    with pytest.raises(ValueError, match=r"lacks columns \['sequence', 'joint_pos_error', 'joint_vel'\]"):
        read_log(bad)


def test_refit_from_a_log_file(tmp_path):
    data = excitation_data(num_sequences=8, seconds=1.0, seed=5)
    rows = ["sequence,joint_pos_error,joint_vel,torque"]
    for s in range(8):
        rows += [f"{s},{e:.6f},{v:.6f},{t:.6f}" for e, v, t in zip(data["err"][s], data["vel"][s], data["tau"][s])]
    log = tmp_path / "joints.csv"
    log.write_text("\n".join(rows) + "\n")
    loaded = read_log(log)
    np.testing.assert_allclose(loaded["tau"].numpy(), data["tau"].numpy(), atol=1e-5)
    out = tmp_path / "net.pt"
    train_main(["--log", str(log), "--out", str(out), "--epochs", "2"])
    assert out.is_file() and out.with_suffix(".png").is_file() and load_net(out) is not None
    with pytest.raises(FileNotFoundError, match="actuator net"):
        load_net(tmp_path / "missing.pt")
    assert DEFAULT_NET.stat().st_size < 100_000


def test_env_runs_with_the_net_and_rejects_unknown_actuators():
    from legged_ladder.envs import LeggedEnv
    from legged_ladder.utils.registry import get_cfgs

    cfg, _ = get_cfgs("anymal_d_rough")
    cfg.env.num_envs, cfg.sim.device, cfg.control.actuator = 2, "cpu", "net"
    env = LeggedEnv(cfg)
    assert isinstance(env.sim.actuator, NetActuator)
    _, rew, _, _ = env.step(torch.zeros(2, 12))
    assert torch.isfinite(rew).all()
    cfg.control.actuator = "lstm"
    with pytest.raises(ValueError, match="unknown control.actuator 'lstm'; available: \\['pd', 'net'\\]"):
        LeggedEnv(cfg)
