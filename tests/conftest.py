"""Shared, session-scoped models and sims: the first mjwarp step compiles kernels (~40 s on CPU)."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported: headless rendering in the video tests

import pytest
import torch

torch.set_num_threads(1)  # small MLPs on 2 cores ran ~10x slower with the default threads

from legged_ladder.robots import build_model  # noqa: E402  (after the thread setting)
from legged_ladder.sim import SimConfig, Simulator  # noqa: E402  (after the thread setting)
from legged_ladder.sim.bench import standing_qpos  # noqa: E402  (after the thread setting)


@pytest.fixture(scope="session")
def ball_model():
    return build_model("ball")


@pytest.fixture(scope="session")
def sim4(ball_model):
    """Four CPU worlds with per-world friction and mass. Tests reset the worlds they use."""
    return Simulator(ball_model, SimConfig(num_envs=4, device="cpu", batched_fields=("geom_friction", "body_mass")))


@pytest.fixture
def stand(sim4):
    """Resets all four worlds to the standing spawn pose and returns that qpos."""
    qpos = standing_qpos(sim4.mjm)
    sim4.reset(torch.arange(4), qpos)
    sim4.q_target[:] = qpos[7:]
    return qpos


@pytest.fixture(scope="session")
def rough_env():
    """An 8-world anymal_d_rough env on CPU, shared by the env tests (they reset what they change)."""
    from legged_ladder.utils.registry import make_env

    return make_env("anymal_d_rough", num_envs=8, device="cpu")


@pytest.fixture
def log_root(tmp_path, monkeypatch):
    monkeypatch.setenv("LEGGED_LADDER_LOG_ROOT", str(tmp_path / "logs"))
    return tmp_path / "logs"


@pytest.fixture
def tiny_training(log_root):
    """tiny_training(task, *overrides, flags=(), iterations=1): train.py on 8 CPU worlds of 8 steps per
    iteration, logging under the test's log root; returns the run folder."""
    from legged_ladder import train

    def run(task: str, *overrides: str, flags=(), iterations: int = 1):
        args = [f"--task={task}", "--num_envs", "8", "--max_iterations", str(iterations), "--device", "cpu"]
        return train.main([*args, *flags, "train.num_steps_per_env=8", *overrides])

    return run


@pytest.fixture(scope="session")
def ladder_env():
    """4 CPU worlds: worlds 0-1 carry ladders, 2-3 rough terrain."""
    from legged_ladder.envs import LeggedEnv
    from legged_ladder.utils.registry import get_cfgs

    cfg, _ = get_cfgs("anymal_d_rough")
    cfg.env.num_envs, cfg.sim.device, cfg.terrain.ladder_fraction = 4, "cpu", 0.5
    return LeggedEnv(cfg)


@pytest.fixture(scope="session")
def teacher_env():
    """The ladder_teacher task (hook feet) with 4 CPU worlds: 0-1 ladders, 2-3 rough."""
    from legged_ladder.utils.registry import get_cfgs, make_env

    cfg, _ = get_cfgs("ladder_teacher")
    cfg.terrain.ladder_fraction = 0.5
    cfg.ladder_starts.prob = 0.0  # episodes start before the ladder unless a test asks for ladder starts
    return make_env("ladder_teacher", cfg, num_envs=4, device="cpu")


@pytest.fixture
def resume_world():
    """resume_world(env, world): ends that world's episode and restarts it from its snapshot (the paper's
    "start from the previous episode"), whatever resume_previous_state_prob says."""

    def resume(env, world: int) -> None:
        prob = env.cfg.domain_rand.resume_previous_state_prob
        env.snapshot.valid[world] = True
        env.cfg.domain_rand.resume_previous_state_prob = 1.0
        try:
            env.reset_idx(torch.tensor([world]))
        finally:
            env.cfg.domain_rand.resume_previous_state_prob = prob

    return resume


@pytest.fixture(scope="session")
def load_script():
    """load_script(name): the module of scripts/<name>.py (the scripts folder is not a package)."""
    import importlib.util
    from pathlib import Path

    def load(name: str):
        path = Path(__file__).resolve().parents[1] / "scripts" / f"{name}.py"
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module

    return load
