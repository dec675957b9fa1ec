"""torch.distributed training on CPU (gloo): IPO's reductions across ranks, and train.py under torchrun."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
import torch.multiprocessing as mp

sys.path.insert(0, str(Path(__file__).parent))
from toy_constrained_env import ToyConstrainedEnv, runner_cfg  # noqa: E402

import legged_ladder
from legged_ladder import train

REPO = Path(legged_ladder.__file__).resolve().parents[1]


def _torchrun_train(max_iterations: int, *overrides: str) -> list[str]:
    """train.py on anymal_d_rough under torchrun: two CPU ranks of 4 worlds, 4 steps per iteration."""
    return [
        sys.executable, "-m", "torch.distributed.run", "--nproc_per_node=2", "--master_port", str(_free_port()),
        str(REPO / "legged_ladder" / "train.py"), "--task=anymal_d_rough", "--distributed", "--device", "cpu",
        "--num_envs", "4", "--max_iterations", str(max_iterations), "train.num_steps_per_env=4", *overrides,
    ]  # fmt: skip


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _ipo_rank(rank: int, world: int, port: int, out: str) -> None:
    os.environ.update(
        MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port), WORLD_SIZE=str(world), RANK=str(rank), LOCAL_RANK=str(rank)
    )
    torch.set_num_threads(1)
    sys.path.insert(0, str(Path(__file__).parent))
    from rsl_rl_ext.runners import EnvStateOnPolicyRunner

    torch.manual_seed(rank)  # the ranks act differently: their own rollouts, costs and gradients
    cfg = runner_cfg("rsl_rl_ext.algorithms:IPO")
    cfg["algorithm"].update(schedule="adaptive", desired_kl=0.002)
    runner = EnvStateOnPolicyRunner(ToyConstrainedEnv(num_envs=16), cfg, log_dir=None, device="cpu")
    runner.learn(4)
    alg = runner.alg
    torch.save(
        {
            "thresholds": alg.thresholds.clone(),
            "cost_rate": alg.cost_rate.clone(),
            "local_cost_rate": alg.raw_cost_buf.mean(dim=(0, 1)).clone(),
            "lr": alg.learning_rate,
            "actor": {k: v.clone() for k, v in alg.actor.state_dict().items()},
            "cost_critic": {k: v.clone() for k, v in alg.cost_critic.state_dict().items()},
        },
        Path(out) / f"rank{rank}.pt",
    )
    torch.distributed.destroy_process_group()


def test_ipo_ranks_agree_on_thresholds_learning_rate_and_weights(tmp_path):
    mp.spawn(_ipo_rank, args=(2, _free_port(), str(tmp_path)), nprocs=2, join=True)
    r0, r1 = (torch.load(tmp_path / f"rank{r}.pt", weights_only=False) for r in (0, 1))
    assert not torch.allclose(r0["local_cost_rate"], r1["local_cost_rate"])  # the ranks' rollouts differ
    torch.testing.assert_close(r0["cost_rate"], r1["cost_rate"])  # J_Ck of all worlds
    torch.testing.assert_close(r0["cost_rate"], (r0["local_cost_rate"] + r1["local_cost_rate"]) / 2)
    torch.testing.assert_close(r0["thresholds"], r1["thresholds"])
    assert r0["lr"] == r1["lr"] and r0["lr"] != 3e-3  # the adaptive rate moved, the same on both
    for part in ("actor", "cost_critic"):  # gradients and normalizer statistics all-reduced: equal weights
        for k in r0[part]:
            torch.testing.assert_close(r0[part][k], r1[part][k], msg=f"{part}.{k}")


def test_train_under_torchrun_writes_one_run_from_rank_0(log_root):
    env = dict(os.environ, LEGGED_LADDER_LOG_ROOT=str(log_root), OMP_NUM_THREADS="1")
    cmd = _torchrun_train(2)
    done = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert "global batch 2 x 4 x 4 = 32 steps per iteration" in done.stdout
    runs = list((log_root / "anymal_d_rough").iterdir())
    assert len(runs) == 1 and sorted(p.name for p in runs[0].glob("model_*.pt")) == ["model_0.pt", "model_1.pt"]
    cmd[cmd.index("--master_port") + 1] = str(_free_port())
    done = subprocess.run(cmd + ["--resume"], cwd=REPO, env=env, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    runs = sorted((log_root / "anymal_d_rough").iterdir())
    assert len(runs) == 2 and [p.name for p in runs[1].glob("model_*.pt")] == ["model_3.pt"]  # iterations 2-3


def test_distributed_needs_torchrun_and_torchrun_needs_distributed(monkeypatch):
    monkeypatch.delenv("WORLD_SIZE", raising=False)
    with pytest.raises(SystemExit):
        train.parse_args(["--task=anymal_d_rough", "--distributed"])
    monkeypatch.setenv("WORLD_SIZE", "2")
    with pytest.raises(SystemExit):
        train.parse_args(["--task=anymal_d_rough"])


def test_a_signal_stops_every_rank_after_the_same_iteration(log_root):
    """SIGTERM to the launcher: torchrun forwards it, the ranks agree to stop, rank 0 saves, all exit."""
    import signal

    env = dict(os.environ, LEGGED_LADDER_LOG_ROOT=str(log_root), OMP_NUM_THREADS="1")
    cmd = _torchrun_train(100000, "train.save_interval=100000")
    proc = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = []
    for line in proc.stdout:  # wait for training to run
        lines.append(line)
        if "Learning iteration 3/" in line:
            break
    proc.send_signal(signal.SIGTERM)
    rest, _ = proc.communicate(timeout=300)
    out = "".join(lines) + rest
    run = next((log_root / "anymal_d_rough").iterdir())
    saved = [p.name for p in run.glob("model_*.pt") if p.name != "model_0.pt"]
    assert len(saved) == 1 and (run / "slim.pt").is_file(), out[-3000:]
    assert "saved" in out
