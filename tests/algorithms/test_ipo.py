"""IPO on a constrained toy problem, its barrier gradient, thresholds and checkpoints; the teacher network."""

import sys
from pathlib import Path

import pytest
import torch
from rsl_rl.runners import OnPolicyRunner

sys.path.insert(0, str(Path(__file__).parent))
from toy_constrained_env import ToyConstrainedEnv, runner_cfg  # noqa: E402


def _train(algorithm: str, iterations: int):
    torch.manual_seed(0)
    env = ToyConstrainedEnv()
    runner = OnPolicyRunner(env, runner_cfg(algorithm), log_dir=None, device="cpu")
    runner.cost_history = []
    for _ in range(iterations):
        runner.learn(1)
        if hasattr(runner.alg, "cost_rate"):
            runner.cost_history.append(runner.alg.cost_rate[0].item())
    return runner, env


@pytest.fixture(scope="module")
def ipo_runner():
    return _train("rsl_rl_ext.algorithms:IPO", 300)


def test_ipo_keeps_the_cost_below_its_threshold_where_ppo_violates_it(ipo_runner):
    ipo, env = ipo_runner
    ppo, _ = _train("PPO", 300)
    obs = env.get_observations()
    ppo_action = ppo.alg.actor(obs).mean().item()
    ipo_action = ipo.alg.actor(obs).mean().item()
    assert ppo_action > 1.5  # PPO takes the reward and the violation (a > 0.5 costs 1.5 per step at a = 2)
    alg = ipo.alg
    assert alg.thresholds[0] <= 0.02 + 1e-6  # tightened from ~0.07 at the start down to the target
    recent = sum(ipo.cost_history[-50:]) / 50
    assert recent < 0.03  # the cost stays at its threshold (PPO's: ~1.5)
    assert 0.3 < ipo_action < 0.6  # near the constraint boundary a = 0.5, not at the origin


def test_thresholds_start_above_the_cost_and_only_tighten():
    torch.manual_seed(0)
    env = ToyConstrainedEnv()
    runner = OnPolicyRunner(env, runner_cfg("rsl_rl_ext.algorithms:IPO"), log_dir=None, device="cpu")
    history = []
    for _ in range(15):
        runner.learn(1)
        alg = runner.alg
        history.append((alg.cost_rate[0].item(), alg.thresholds[0].item()))
    first_cost, first_threshold = history[0]
    slack = max(runner.alg.slack_abs, runner.alg.slack_rel * first_cost)
    assert first_threshold >= first_cost + slack - 1e-6  # a feasible start by construction
    thresholds = [t for _, t in history]
    assert all(b <= a + 1e-7 for a, b in zip(thresholds, thresholds[1:]))
    assert all(t >= 0.02 - 1e-7 for t in thresholds)  # never below the target


def test_barrier_gradient_moves_the_policy():
    torch.manual_seed(0)
    env = ToyConstrainedEnv()
    runner = OnPolicyRunner(env, runner_cfg("rsl_rl_ext.algorithms:IPO"), log_dir=None, device="cpu")
    runner.learn(1)  # fills thresholds
    alg = runner.alg
    obs = env.get_observations()
    actions = alg.actor(obs, stochastic_output=True).detach()
    old_logp = alg.actor.get_output_log_prob(actions).detach()
    cost_adv = (actions[:, :1] - 0.5).clamp(min=0) - 0.1  # costly actions have positive cost advantage
    alg.actor.zero_grad()
    logp = alg.actor.get_output_log_prob(actions)
    j_hat = alg.cost_rate + (torch.exp(logp - old_logp)[:, None] * cost_adv).mean(0)
    alg.barrier(j_hat).sum().backward()
    grads = [p.grad.abs().sum() for p in alg.actor.parameters() if p.grad is not None]
    assert sum(grads) > 0
    # the barrier is finite and increasing also past the threshold (linear continuation)
    d = alg.thresholds
    vals = alg.barrier(torch.stack([d - 0.5 * d, d * 0.999, d + 0.1]).squeeze(-1)[:, None])
    assert torch.isfinite(vals).all() and vals[0] < vals[1] < vals[2]


def test_checkpoint_round_trip_restores_thresholds_and_cost_critic(ipo_runner, tmp_path):
    runner, _ = ipo_runner
    path = tmp_path / "model.pt"
    runner.save(str(path))
    torch.manual_seed(1)
    fresh = OnPolicyRunner(ToyConstrainedEnv(), runner_cfg("rsl_rl_ext.algorithms:IPO"), log_dir=None, device="cpu")
    fresh.load(str(path))
    torch.testing.assert_close(fresh.alg.thresholds, runner.alg.thresholds)
    for a, b in zip(fresh.alg.cost_critic.state_dict().values(), runner.alg.cost_critic.state_dict().values()):
        torch.testing.assert_close(a, b)


def test_ipo_rejects_a_wrong_cost_count():
    env = ToyConstrainedEnv()
    cfg = runner_cfg("rsl_rl_ext.algorithms:IPO")
    cfg["algorithm"].update(cost_names=["a", "b"], cost_targets=[0.0, 0.0])
    runner = OnPolicyRunner(env, cfg, log_dir=None, device="cpu")
    with pytest.raises(ValueError, match="1 columns, IPO is configured for 2"):
        runner.learn(1)


def test_teacher_network_matches_its_jit_and_onnx_exports(tmp_path):
    import onnxruntime
    from tensordict import TensorDict

    from rsl_rl_ext.models import TeacherMLPModel

    torch.manual_seed(0)
    obs = TensorDict(
        {"policy": torch.randn(64, 10), "imu": torch.randn(64, 48), "privileged": torch.randn(64, 5)}, batch_size=[64]
    )
    groups = {"actor": ["policy", "imu", "privileged"]}
    model = TeacherMLPModel(
        obs,
        groups,
        "actor",
        12,
        hidden_dims=[32, 32],
        obs_normalization=True,
        distribution_cfg={"class_name": "GaussianDistribution", "init_std": 1.0},
    )
    model.update_normalization(obs)
    model.eval()
    assert model.encoder[0].in_features == 48 and model.mlp[0].in_features == 10 + 32 + 5
    x = torch.cat([obs["policy"], obs["imu"], obs["privileged"]], -1)
    expected = model(obs)
    jit = torch.jit.script(model.as_jit())
    torch.testing.assert_close(jit(x), expected)
    onnx_model = model.as_onnx(verbose=False)
    path = tmp_path / "teacher.onnx"
    torch.onnx.export(
        onnx_model,
        onnx_model.get_dummy_inputs(),
        str(path),
        input_names=onnx_model.input_names,
        output_names=onnx_model.output_names,
        opset_version=18,
        dynamic_axes={"obs": {0: "batch"}},
    )
    session = onnxruntime.InferenceSession(str(path))
    out = session.run(None, {"obs": x.numpy()})[0]
    torch.testing.assert_close(torch.from_numpy(out), expected, atol=1e-5, rtol=1e-5)
    with pytest.raises(ValueError, match="encoder group 'imu' is not among"):
        TeacherMLPModel(obs, {"actor": ["policy"]}, "actor", 12)


def test_ipo_rejects_cost_columns_of_other_names():
    env = ToyConstrainedEnv()
    cfg = runner_cfg("rsl_rl_ext.algorithms:IPO")
    cfg["algorithm"].update(cost_names=["overshoot"], cost_targets=[0.02])
    runner = OnPolicyRunner(env, cfg, log_dir=None, device="cpu")
    step = env.step

    def named(actions):
        obs, rew, dones, extras = step(actions)
        return obs, rew, dones, {**extras, "cost_names": ("joint_torque",)}

    env.step = named
    with pytest.raises(
        ValueError, match=r"cost columns are \['joint_torque'\]; IPO was configured for \['overshoot'\]"
    ):
        runner.learn(1)


@pytest.mark.parametrize("option", ["use_mixed_precision", "normalize_advantage_per_mini_batch"])
def test_ipo_refuses_ppo_options_its_update_would_drop(option):
    cfg = runner_cfg("rsl_rl_ext.algorithms:IPO")
    cfg["algorithm"][option] = True
    with pytest.raises(ValueError, match=f"IPO does not support {option}"):
        OnPolicyRunner(ToyConstrainedEnv(), cfg, log_dir=None, device="cpu")
