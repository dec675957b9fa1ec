"""train.py / play.py end to end on CPU with 8 envs, the gymnasium adapter and the env benchmark."""

import json
import math
import re
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import torch

import legged_ladder
from legged_ladder import evaluate, play, train


@pytest.fixture
def train_rough(tiny_training):
    """Two iterations of anymal_d_rough with a checkpoint each (more flags: its arguments)."""
    return lambda *flags: tiny_training(
        "anymal_d_rough", "train.save_interval=1", flags=("--headless", *flags), iterations=2
    )


def test_train_writes_checkpoints_events_and_config_then_resumes(train_rough, log_root):
    run = train_rough("--run_name", "first")
    assert run.parent == log_root / "anymal_d_rough" and run.name.endswith("_first")
    assert sorted(p.name for p in run.glob("model_*.pt")) == ["model_0.pt", "model_1.pt"]
    assert list(run.glob("events.out.tfevents.*"))
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["task"] == "anymal_d_rough" and cfg["train"]["num_steps_per_env"] == 8
    ckpt = torch.load(run / "model_1.pt", weights_only=False)
    assert ckpt["iter"] == 1 and "env_state" in ckpt["infos"]

    resumed = train_rough("--resume", "--load_run", run.name, "--run_name", "second")
    assert sorted(p.name for p in resumed.glob("model_*.pt")) == ["model_2.pt", "model_3.pt"]
    assert json.loads((resumed / "config.json").read_text())["resumed_from"].endswith("model_1.pt")


def test_resume_maps_the_checkpoint_onto_the_env_device(monkeypatch, train_rough):
    # a checkpoint written on a GPU must resume on a CPU-only machine: torch.load needs map_location
    from rsl_rl_ext.runners import EnvStateOnPolicyRunner

    seen, load = [], EnvStateOnPolicyRunner.load

    def spy(self, path, load_cfg=None, strict=True, map_location=None):
        seen.append(map_location)
        return load(self, path, load_cfg, strict, map_location)

    monkeypatch.setattr(EnvStateOnPolicyRunner, "load", spy)
    train_rough()
    train_rough("--resume")
    assert seen == ["cpu"]


def test_play_loads_the_latest_checkpoint_and_exports(train_rough):
    run = train_rough()
    metrics = play.main(
        ["--task=anymal_d_rough", "--num_envs", "4", "--max_steps", "20", "--device", "cpu", "--export"]
    )
    assert metrics["steps"] == 80
    assert (run / "exported" / "policy.pt").is_file() and (run / "exported" / "policy.onnx").is_file()
    policy = torch.jit.load(str(run / "exported" / "policy.pt"))
    assert policy(torch.zeros(1, 52)).shape == (1, 12)


def test_runs_started_in_the_same_second_get_their_own_folders(monkeypatch, log_root):
    """Two runs of one experiment started within a second (a sweep, a resume right after a run) wrote into one
    folder; each now gets its own, the later sorting last."""
    from datetime import datetime

    from legged_ladder.utils import cli

    class FrozenClock:
        @staticmethod
        def now():
            return datetime(2026, 12, 18, 9, 7, 46)

    monkeypatch.setattr(cli, "datetime", FrozenClock)
    made = []
    for _ in range(3):
        made.append(cli.new_run_dir("exp", None))
        made[-1].mkdir(parents=True)
    assert [p.name for p in made] == ["2026-12-18_09-07-46", "2026-12-18_09-07-46_2", "2026-12-18_09-07-46_3"]
    assert sorted(made) == made
    assert cli.new_run_dir("exp", "hook").name == "2026-12-18_09-07-46_hook"


def test_missing_checkpoint_is_a_clear_error(log_root):
    with pytest.raises(FileNotFoundError, match="no run with checkpoints"):
        play.main(["--task=anymal_d_rough", "--device", "cpu"])


def test_gymnasium_adapter_steps_with_matching_spaces():
    env = legged_ladder.make("anymal_d_rough", num_envs=3, device="cpu")
    obs, info = env.reset(seed=3)
    assert env.single_observation_space.shape == (52,) and env.single_action_space.shape == (12,)
    assert obs.shape == env.observation_space.shape and obs.dtype == np.float32
    obs, rew, terminated, truncated, info = env.step(env.action_space.sample() * 0.1)
    assert env.observation_space.contains(obs) or np.isfinite(obs).all()
    assert rew.shape == (3,) and terminated.dtype == bool and truncated.shape == (3,)
    with pytest.raises(ValueError, match="actions must have shape"):
        env.step(np.zeros((3, 5)))
    inner = env.env
    inner.episode_length_buf[1] = inner.max_episode_length - 1
    obs, rew, terminated, truncated, info = env.step(np.zeros((3, 12), dtype=np.float32))
    assert truncated[1] and info["_final_obs"][1]
    # the final observation is the old episode's (goal distance differs from the new episode's first)
    assert not np.allclose(info["final_obs"][1], obs[1])


def test_env_benchmark_reports_steps_per_second():
    from legged_ladder.envs import bench

    out = bench.main(
        [
            "--task",
            "anymal_d_rough",
            "--num_envs",
            "2",
            "terrain.ladder_fraction=0.5",
            "--device",
            "cpu",
            "--steps",
            "3",
            "--warmup",
            "1",
            "sim.broadphase=nxn",  # overrides on both sides of options
        ]
    )
    assert out["overrides"] == ["terrain.ladder_fraction=0.5", "sim.broadphase=nxn"]
    assert out["env_steps_per_s"] > 0 and out["raw_policy_steps_per_s"] > 0 and 0 < out["env_over_raw"]


def test_training_benchmark_times_collection_and_learning(tmp_path):
    from legged_ladder.envs import bench

    args = ["--task", "anymal_d_rough", "--num_envs", "2", "--device", "cpu", "--train", "2"]
    out = bench.main([*args, "--trace", str(tmp_path / "trace"), "train.num_steps_per_env=4"])
    # the traced iteration: ops by time and a timeline; on CPU it counts the ops that would make a CUDA host wait
    assert "aten::_local_scalar_dense" in out["trace"]["host_waits_per_env_step"]
    assert "aten::addmm" in (tmp_path / "trace" / "ops.txt").read_text()
    assert (tmp_path / "trace" / "trace.json.gz").stat().st_size > 0
    assert out["steps_per_iteration"] == 8 and out["iterations"] == 2
    assert out["collection_steps_per_s"] > out["end_to_end_steps_per_s"] > 0 and out["learn_s_per_iteration"] > 0
    assert out["collection_over_env"] == pytest.approx(out["collection_steps_per_s"] / out["env_steps_per_s"], rel=0.01)
    with pytest.raises(SystemExit):
        bench.main(["--task", "anymal_d_rough", "--policy", "missing.pt"])  # no such checkpoint
    with pytest.raises(SystemExit):
        bench.main(["--task", "anymal_d_rough", "--trace", str(tmp_path)])  # a trace needs --train


def test_contact_census_counts_contacts_by_part_and_terrain():
    from legged_ladder.envs import bench

    args = ["--task", "ladder_teacher", "--num_envs", "2", "--device", "cpu", "--steps", "4", "--contacts"]
    from legged_ladder.utils.cli import REPO_ROOT

    teacher = str(REPO_ROOT / "resources/policies/ladder_teacher/latest.pt")
    out = bench.main([*args, "--policy", teacher, "--checkpoint_levels"])  # the committed teacher on its levels
    assert out["checkpoint_levels"] and out["policy"] == teacher
    with pytest.raises(SystemExit):
        bench.main([*args, "--checkpoint_levels"])  # whose levels? (no --policy)
    by_pair = out["contacts_per_world_by_pair"]
    assert out["nxn_pairs_per_world"] > 0 and any("foot" in pair for pair in by_pair)  # it stands on its feet
    assert sum(by_pair.values()) == pytest.approx(out["contacts_per_world"], abs=0.01)
    assert out["constraint_rows_per_world"]["max"] >= out["constraint_rows_per_world"]["mean"] > 0
    assert bench.geom_kind("LF_foot_hull3") == "foot" and bench.geom_kind("ladder_rung2_cyl_a") == "rung"


def test_an_unknown_broadphase_is_refused_by_name():
    from legged_ladder.sim.simulator import broadphase_type

    assert broadphase_type("sap_tile").name == "SAP_TILE"
    with pytest.raises(ValueError, match="'sap'.*nxn"):
        broadphase_type("sap")


def test_env_benchmark_profile_splits_the_step_into_phases(teacher_env):
    from legged_ladder.envs import bench

    env = teacher_env
    act = lambda: torch.zeros(env.num_envs, env.num_actions)
    env.step(torch.full((4, 12), 10.0))  # wild targets for a reset or two in the window
    ms = bench._profile(env, 3, act)
    phases = ("physics", "state_update", "rewards", "resets", "observations", "height_scan")
    assert set(phases) <= set(ms) and all(ms[k] >= 0 for k in phases)
    assert ms["physics"] > 0 and 0 < ms["height_scan"] <= ms["observations"]
    assert ms["other"] >= 0 and ms["step_total"] >= ms["physics"] + ms["observations"]
    # the wrappers are gone: the methods are the classes' again
    assert "step" not in env.sim.__dict__ and "_update_state" not in env.__dict__
    assert "scan" not in env.height_scanner.__dict__


def test_physics_trace_counts_the_replayed_graphs_calls_per_step(teacher_env):
    """The trace's first half of each function's calls is the eager run before the capture, the second the
    graph's: only the second counts, summed over the calls of a step and averaged over steps. CUDA only."""
    from legged_ladder.envs import bench

    trace = {
        "step": (
            (9.0, 9.0, 2.0, 4.0),
            {"collision": ((5.0, 0.5, 0.7, 0.3, 0.2, 0.4), {"nxn_broadphase": ((1.0, 0.2), {})})},
        )
    }
    flat = bench.flatten_physics_trace(trace, calls=2)
    assert flat == pytest.approx({"step": 3.0, "step.collision": 0.45, "step.collision.nxn_broadphase": 0.1})
    act = lambda: torch.zeros(teacher_env.num_envs, teacher_env.num_actions)
    with pytest.raises(ValueError, match="needs a CUDA device, got cpu"):
        bench.physics_trace(teacher_env, act, 1)


@pytest.fixture
def train_teacher(tiny_training):
    """One iteration of ladder_teacher (more flags: its arguments)."""
    return lambda *flags: tiny_training("ladder_teacher", flags=flags)


def test_slim_checkpoint_resumes_and_initializes_training(train_teacher):
    """slim.pt (no optimizer state) carries weights, normalizers, IPO thresholds, curriculum, iteration and
    learning rate; --resume_from continues from it, --init_from takes the weights alone."""
    from legged_ladder.utils.registry import get_cfgs, make_env, make_runner

    run = train_teacher()
    slim = run / "slim.pt"
    saved = torch.load(slim, weights_only=False)
    assert not any("optimizer" in k for k in saved) and saved["iter"] == 0
    assert {"actor_state_dict", "critic_state_dict", "cost_critic_state_dict", "ipo_state"} <= set(saved)
    assert any("obs_normalizer" in k for k in saved["actor_state_dict"])
    assert slim.stat().st_size < 5e6

    env_cfg, train_cfg = get_cfgs("ladder_teacher")
    env = make_env("ladder_teacher", env_cfg, num_envs=8, device="cpu", seed=5)  # other initial levels
    assert saved["infos"]["env_state"]["terrain"]["ladder_ranges"]["theta_deg"] == list(
        env_cfg.terrain.ladder.theta_deg
    )
    level = saved["infos"]["env_state"]["terrain"]["curriculum"]["level"]
    assert not torch.equal(env.terrain.curriculum.level, level)
    runner = make_runner(env, train_cfg, None)
    runner.load(str(slim), map_location="cpu")
    assert torch.equal(env.terrain.curriculum.level, level)
    torch.testing.assert_close(runner.alg.thresholds, saved["ipo_state"]["thresholds"])
    assert runner.current_learning_iteration == 0
    assert runner.alg.optimizer.param_groups[0]["lr"] == pytest.approx(saved["learning_rate"])
    for k, v in saved["actor_state_dict"].items():
        torch.testing.assert_close(runner.alg.get_policy().state_dict()[k], v)

    fresh_env = make_env("ladder_teacher", env_cfg, num_envs=8, device="cpu", seed=5)
    fresh_levels = fresh_env.terrain.curriculum.level.clone()
    fresh = make_runner(fresh_env, train_cfg, None)
    fresh.load(str(slim), map_location="cpu", weights_only=True)
    assert torch.equal(fresh_env.terrain.curriculum.level, fresh_levels)  # env state as configured
    assert torch.isnan(fresh.alg.thresholds).all()  # thresholds start again from the first rollout
    for k, v in saved["critic_state_dict"].items():
        torch.testing.assert_close(fresh.alg.critic.state_dict()[k], v)

    resumed = train_teacher("--resume_from", str(slim))
    assert sorted(p.name for p in resumed.glob("model_*.pt")) == ["model_1.pt"]
    assert json.loads((resumed / "config.json").read_text())["resumed_from"] == str(slim)
    inited = train_teacher("--init_from", str(slim))
    assert sorted(p.name for p in inited.glob("model_*.pt")) == ["model_0.pt"]


def test_checkpoint_flags_reject_bad_input(tmp_path, train_teacher):
    with pytest.raises(SystemExit):
        train_teacher("--resume_from", str(tmp_path / "missing.pt"))
    with pytest.raises(SystemExit):
        train_teacher("--resume", "--init_from", str(tmp_path / "missing.pt"))


def test_curves_csv_appends_new_iterations_only(tmp_path, train_teacher):
    from legged_ladder.utils import curves

    run = train_teacher()
    out = tmp_path / "curves.csv"
    assert curves.append_csv(curves.read_run(run), out) == 1
    assert curves.append_csv(curves.read_run(run), out) == 0  # already there
    lines = out.read_text().splitlines()
    assert lines[0].split(",") == curves.HEADER and lines[1].startswith("0,")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(FileNotFoundError, match="no tensorboard event files"):
        curves.read_run(empty)


@pytest.mark.parametrize("task", ["anymal_d_rough", "ladder_teacher"])
def test_worlds_that_blow_up_do_not_stop_training(task, tiny_training):
    """A NaN world (pushed at 1e30 m/s every step) is reset and earns no reward or cost that step, so
    rsl-rl's NaN check passes and training goes on to its checkpoints."""
    run = tiny_training(task, "domain_rand.max_push_vel_m_s=1e30", "domain_rand.push_interval_s=0.02", iterations=2)
    assert (run / "model_1.pt").is_file()
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(next(run.glob("events.out.tfevents.*"))))
    acc.Reload()
    assert acc.Scalars("Sim/bad_world_resets")[-1].value > 0
    assert all(math.isfinite(e.value) for e in acc.Scalars("Train/mean_reward"))


def test_wall_time_checkpoints(tiny_training):
    run = tiny_training(
        "anymal_d_rough",
        "train.save_interval=100",
        "train.save_every_min=1e-6",
        "train.check_for_nan=True",
        iterations=3,
    )
    # iteration 0 by save_interval, 2 as the final save: model_1.pt only by wall time
    assert sorted(p.name for p in run.glob("model_*.pt")) == ["model_0.pt", "model_1.pt", "model_2.pt"]


def test_sigterm_saves_a_checkpoint(log_root):
    import os
    import signal
    import subprocess
    import sys
    import time

    env = dict(os.environ, LEGGED_LADDER_LOG_ROOT=str(log_root), PYTHONUNBUFFERED="1", OMP_NUM_THREADS="1")
    proc = subprocess.Popen(
        [
            sys.executable,
            "legged_ladder/train.py",
            "--task=anymal_d_rough",
            "--num_envs",
            "8",
            "--device",
            "cpu",
            "--max_iterations",
            "100000",
            "train.num_steps_per_env=8",
            "train.save_interval=100000",
        ],
        cwd=str(cli_root()),
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    out = []
    deadline = time.time() + 300
    for line in proc.stdout:
        out.append(line)
        if "Learning iteration 2/" in line or time.time() > deadline:
            break
    proc.send_signal(signal.SIGTERM)
    rest, _ = proc.communicate(timeout=120)
    text = "".join(out) + rest
    assert proc.returncode == 0, text[-2000:]
    assert "terminated (SIGTERM): saved" in text
    runs = list((log_root / "anymal_d_rough").iterdir())
    assert any(p.name != "model_0.pt" for r in runs for p in r.glob("model_*.pt"))


def cli_root():
    from legged_ladder.utils.cli import REPO_ROOT

    return REPO_ROOT


def test_unreadable_checkpoint_names_the_file_and_the_previous_one(train_rough):
    run = train_rough("--run_name", "broken")  # model_0.pt and model_1.pt
    last = run / "model_1.pt"
    last.write_bytes(last.read_bytes()[:1000])  # truncated
    with pytest.raises(
        ValueError, match=r"model_1.pt' could not be read, it may be truncated.*previous checkpoint is .*model_0.pt"
    ):
        train_rough("--resume_from", str(last))


def test_teacher_export_is_one_onnx_file_for_any_batch_with_its_layout(train_teacher):
    import onnxruntime as ort

    run = train_teacher()
    play.main(["--task=ladder_teacher", "--num_envs", "2", "--max_steps", "2", "--device", "cpu", "--export"])
    out = run / "exported"
    assert sorted(p.name for p in out.iterdir()) == ["policy.json", "policy.onnx", "policy.pt"]  # no .data sidecar
    layout = json.loads((out / "policy.json").read_text())
    groups = layout["input"]["groups"]
    assert [g["group"] for g in groups] == ["policy", "imu", "height_scan", "privileged"]
    assert sum(g["size"] for g in groups) == layout["input"]["size"] == 447
    assert groups[0]["terms"][0] == {"name": "goal_direction", "start": 0, "size": 3}
    assert len(layout["output"]["joint_names"]) == 12 and layout["output"]["action_scale"] == 0.5
    obs = torch.randn(3, 447)
    sess = ort.InferenceSession(str(out / "policy.onnx"))
    onnx_actions = sess.run(None, {"obs": obs.numpy()})[0]
    jit_actions = torch.jit.load(str(out / "policy.pt"))(obs)
    assert onnx_actions.shape == (3, 12)
    np.testing.assert_allclose(onnx_actions, jit_actions.detach().numpy(), atol=1e-4)


def test_gymnasium_actions_keep_joint_targets_in_range_and_seeded_resets_repeat():
    from legged_ladder.robots import anymal_d

    env = legged_ladder.make("anymal_d_rough", num_envs=3, device="cpu", noise__add_noise=True)
    lower, upper = anymal_d.soft_joint_limits()
    targets = anymal_d.default_joint_pos() + 0.5 * env.action_space.sample()
    assert (targets >= lower[None] - 1e-6).all() and (targets <= upper[None] + 1e-6).all()
    assert env.single_action_space.high.max() < 10  # not the +-100 clip (+-50 rad targets)
    first, _ = env.reset(seed=123)
    env.step(env.action_space.sample())
    again, _ = env.reset(seed=123)
    np.testing.assert_array_equal(first, again)  # noise included
    other, _ = env.reset(seed=124)
    assert not np.array_equal(first, other)


def test_logger_flag_picks_rsl_rl_writers():
    assert train.logger_cfg("tensorboard", "x") == "tensorboard"
    assert train.logger_cfg("wandb", "ladder") == {"class_name": "WandbLogWriter", "project_name": "ladder"}
    assert train.parse_args(["--task=ladder_teacher", "--logger", "neptune"]).logger == "neptune"
    with pytest.raises(SystemExit):
        train.parse_args(["--task=ladder_teacher", "--logger", "mlflow"])


def test_overrides_may_stand_between_options(tmp_path):
    """`a=1 --resume_from F b=2` used to stop argparse at the second override ("unrecognized arguments"), and
    `--thetas 75 90 a.b=1` read the override as an angle."""
    ckpt = tmp_path / "c.pt"
    ckpt.write_bytes(b"")
    args = train.parse_args(["--task=ladder_teacher", "train.num_steps_per_env=8", "--resume_from", str(ckpt), "a.b=1"])
    assert args.overrides == ["train.num_steps_per_env=8", "a.b=1"] and args.resume_from == str(ckpt)
    a = evaluate.parse_args(["--task=ladder_teacher", "--hold_start", "a.b=1", "--thetas", "30", "--noise_free", "c=2"])
    assert a.overrides == ["a.b=1", "c=2"] and a.thetas == [30.0]
    assert play.parse_args(["--task=ladder_teacher", "a.b=1", "--num_envs", "2", "c=2"]).overrides == ["a.b=1", "c=2"]
    # after a many-valued option an override is not one of its values
    a = evaluate.parse_args(["--task=ladder_teacher", "--thetas", "75", "90", "ladder_assist.into_ladder_fraction=0.3"])
    assert a.thetas == [75.0, 90.0] and a.overrides == ["ladder_assist.into_ladder_fraction=0.3"]


def test_ladder_video_shows_the_goal_from_the_side(tmp_path, teacher_env, train_teacher):
    pytest.importorskip("imageio")
    from legged_ladder.utils.video import VideoRecorder

    env = teacher_env  # world 0 is a ladder world
    try:
        rec = VideoRecorder(env, str(tmp_path / "one.mp4"), width=64, height=48)
    except RuntimeError as err:
        pytest.skip(f"no offscreen OpenGL here: {err}")
    assert rec.on_ladder and rec.camera.azimuth == 90.0  # side view of the ladder
    rec.capture()
    marker = rec.renderer.scene.geoms[rec.renderer.scene.ngeom - 1]
    np.testing.assert_allclose(marker.pos, env.goal_pos_w[0].numpy(), atol=1e-5)
    rec.close()

    train_teacher()
    video = tmp_path / "climb.mp4"
    metrics = play.main(
        [
            "--task=ladder_teacher",
            "--terrain",
            "ladder",
            "--num_envs",
            "2",
            "--max_steps",
            "5",
            "--device",
            "cpu",
            "--video",
            str(video),
        ]
    )
    assert video.is_file() and video.stat().st_size > 0 and metrics["steps"] == 10


def test_play_takes_a_checkpoint_file_and_the_viewer_needs_a_display(monkeypatch, tmp_path, train_teacher):
    run = train_teacher()
    metrics = play.main(
        [
            "--task=ladder_teacher",
            "--policy",
            str(run / "slim.pt"),
            "--terrain",
            "rough",
            "--num_envs",
            "2",
            "--max_steps",
            "3",
            "--device",
            "cpu",
        ]
    )
    assert metrics["steps"] == 6
    with pytest.raises(FileNotFoundError, match="nope.pt"):
        play.main(["--task=ladder_teacher", "--policy", str(tmp_path / "nope.pt"), "--device", "cpu"])
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(RuntimeError, match="--viewer needs a display"):
        play.main(
            [
                "--task=ladder_teacher",
                "--policy",
                str(run / "slim.pt"),
                "--num_envs",
                "1",
                "--max_steps",
                "1",
                "--device",
                "cpu",
                "--viewer",
            ]
        )


def test_curves_read_the_stalling_and_step_up_terms_when_a_run_has_them(tmp_path):
    """The episode sums of the stalling and step-up terms (Episode_Reward/stalling, /step_up, only in runs that turn
    them on) are columns."""
    from torch.utils.tensorboard import SummaryWriter

    from legged_ladder.utils import curves

    with SummaryWriter(str(tmp_path)) as w:
        for it in (5, 6):
            w.add_scalar("Episode_Reward/stalling", -0.25 * it, it)
            w.add_scalar("Episode_Reward/step_up", 0.5 * it, it)
            w.add_scalar("Metrics/goal_reached_ladder", 0.1 * it, it)
    rows = curves.read_run(tmp_path)
    assert rows[6]["stalling_reward"] == pytest.approx(-1.5) and rows[5]["goal_reached_ladder"] == pytest.approx(0.5)
    assert rows[6]["step_up_reward"] == pytest.approx(3.0)


def test_curves_csv_gains_new_columns_without_losing_rows(tmp_path):
    from legged_ladder.utils import curves

    out = tmp_path / "old.csv"
    old_header = curves.HEADER[:3]
    out.write_text(",".join(old_header) + "\n0,0.1,0.2\n1,0.3,0.4\n")
    assert curves.append_csv({1: {"goal_reached_rough": 9.0}, 2: {"goal_reached_rough": 0.5}}, out) == 1
    lines = out.read_text().splitlines()
    assert lines[0].split(",") == curves.HEADER and len(lines) == 4
    assert lines[1].split(",")[:3] == ["0", "0.1", "0.2"] and lines[3].startswith("2,0.5")
    restarted = {0: {"goal_reached_rough": 0.7}, 1: {"goal_reached_rough": 0.8}}  # an --init_from run
    assert curves.append_csv(restarted, out) == 0
    assert curves.append_csv(restarted, out, continue_numbering=True) == 2
    assert [line.split(",")[0] for line in out.read_text().splitlines()[1:]] == ["0", "1", "2", "3", "4"]
    (tmp_path / "alien.csv").write_text("step,loss\n0,1\n")
    with pytest.raises(ValueError, match="has columns"):
        curves.append_csv({}, tmp_path / "alien.csv")


def test_curves_csv_thins_early_rows_only(tmp_path, capsys):
    """--thin_before keeps every second early row and all later ones, header intact, and appending still
    continues after the last iteration."""
    from legged_ladder.utils import curves

    out = tmp_path / "curves.csv"
    curves.append_csv({it: {"goal_reached_rough": it / 10} for it in range(10)}, out)
    curves.main(["--csv", str(out), "--thin_before", "6"])
    assert "dropped 3 rows before iteration 6" in capsys.readouterr().out
    lines = out.read_text().splitlines()
    assert lines[0].split(",") == curves.HEADER
    assert [line.split(",")[0] for line in lines[1:]] == ["0", "2", "4", "6", "7", "8", "9"]
    assert lines[2].split(",")[1] == "0.2"  # rows kept whole
    assert curves.append_csv({9: {}, 10: {"goal_reached_rough": 1.0}}, out) == 1
    with pytest.raises(ValueError, match="keep_every=0"):
        curves.thin_csv(out, 6, keep_every=0)
    with pytest.raises(SystemExit):
        curves.main(["--csv", str(out)])  # nothing to do


def test_curves_table_averages_stretches_of_iterations(tmp_path, capsys):
    """curves_table: means per stretch of iterations, rates as percentages, empty cells left out of the
    means ("-" where a stretch has none), and errors that name the bad column or range."""
    from legged_ladder.utils import curves, curves_table

    out = tmp_path / "curves.csv"
    rows = {it: {"goal_reached_ladder": it / 10, "mean_level_ladder": float(it)} for it in range(10, 16)}
    for it in (14, 15):  # a metric logged late
        rows[it]["goal_reached_ladder_steep"] = 0.5
    curves.append_csv(rows, out)
    table = curves_table.read_rows(out)
    spans, means = curves_table.bin_means(
        table, ["goal_reached_ladder", "mean_level_ladder", "goal_reached_ladder_steep"], since=11, bins=2
    )
    assert spans == [(11, 12), (13, 15)]
    assert means["goal_reached_ladder"] == pytest.approx([1.15, 1.4])
    assert means["mean_level_ladder"] == pytest.approx([11.5, 14.0])
    assert means["goal_reached_ladder_steep"][0] is None and means["goal_reached_ladder_steep"][1] == pytest.approx(0.5)
    md = curves_table.markdown(spans, means).splitlines()
    assert md[0] == "| iterations | 11-12 | 13-15 |"
    assert md[2] == "| goal_reached_ladder | 115% | 140% |" and md[4] == "| goal_reached_ladder_steep | - | 50% |"
    with pytest.raises(ValueError, match=r"unknown curves column\(s\) \['goal'\]"):
        curves_table.bin_means(table, ["goal"])
    with pytest.raises(ValueError, match="no rows between iterations 20 and None"):
        curves_table.bin_means(table, ["goal_reached_ladder"], since=20)
    curves_table.main([str(out), "--until", "12", "--bins", "9", "--columns", "mean_level_ladder"])
    printed = capsys.readouterr().out.splitlines()
    assert (
        printed[0] == "| iterations | 10-10 | 11-11 | 12-12 |" and printed[2] == "| mean_level_ladder | 10 | 11 | 12 |"
    )
    with pytest.raises(SystemExit):
        curves_table.main([str(tmp_path / "missing.csv")])
    assert "no curves CSV at" in capsys.readouterr().err


def test_train_chunk_script_resumes_its_newest_checkpoint_and_hands_over(log_root, tmp_path):
    """scripts/train_chunk.sh: a chunk starts from the slim FROM, the next from the chunk's checkpoint;
    each leaves slim.pt, config.json and the events in OUT for the next machine."""
    import os
    import subprocess
    from pathlib import Path

    repo = Path(legged_ladder.__file__).resolve().parents[1]
    out = tmp_path / "out"
    env = dict(
        os.environ,
        LEGGED_LADDER_LOG_ROOT=str(log_root),
        OUT=str(out),
        TASK="anymal_d_rough",
        FROM=str(tmp_path / "none.pt"),
        OMP_NUM_THREADS="1",
        KERNELS=str(tmp_path / "no_cache.tgz"),
        SAVE_KERNELS="0",
    )
    cmd = [
        "bash",
        str(repo / "scripts" / "train_chunk.sh"),
        "600",
        "--num_envs",
        "4",
        "--device",
        "cpu",
        "--max_iterations",
        "2",
        "train.num_steps_per_env=4",
    ]
    for expected_iter in (1, 3):
        done = subprocess.run(cmd, cwd=repo, env=env, capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
        assert torch.load(out / "slim.pt", weights_only=False)["iter"] == expected_iter
        assert re.search(r"^gpu: \S", done.stdout, re.M), done.stdout[:500]  # the card, or "none"
        assert (out / "config.json").is_file() and list(out.glob("events.out.tfevents.*"))
    first_run = json.loads((out / "config.json").read_text())["resumed_from"]
    assert first_run.startswith(str(log_root)) and first_run.endswith("slim.pt")  # the run's last good save
    # a fresh machine (no runs here): the chunk continues from the handed-over OUT/slim.pt
    env["LEGGED_LADDER_LOG_ROOT"] = str(tmp_path / "fresh_machine")
    del env["FROM"]
    done = subprocess.run(cmd, cwd=repo, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    assert torch.load(out / "slim.pt", weights_only=False)["iter"] == 5
    assert json.loads((out / "config.json").read_text())["resumed_from"] == str(out / "slim.pt")
    # scripts/condense_train_log.py on that output: one line per iteration (--every 1), the rest passed on
    condensed = subprocess.run(
        [sys.executable, str(repo / "scripts" / "condense_train_log.py"), "--every", "1"],
        input=done.stdout,
        capture_output=True,
        text=True,
        timeout=60,
    ).stdout.splitlines()
    summaries = [line for line in condensed if line.startswith("it ")]
    assert [line.split()[1] for line in summaries] == ["4", "5"], condensed  # resumed at 3: logs 4, 5
    # (no episode ends in these 4-step iterations: no rewards or goal rates to print)
    assert all(re.fullmatch(r"it \d+ std [0-9.]+ t [0-9.]+ sps \d+", line) for line in summaries), summaries
    assert any(line.startswith("first iteration ") for line in condensed)
    assert any(line.startswith("chunk start") for line in condensed)  # the script's own lines pass
    assert not any("Mean reward" in line or "Learning iteration" in line for line in condensed)


def test_env_benchmark_profile_fails_loudly_on_a_renamed_phase(teacher_env, monkeypatch):
    from legged_ladder.envs import bench

    monkeypatch.setattr(bench, "PROFILED_PHASES", (*bench.PROFILED_PHASES, ("rewards", "", "_compute_rewardz")))
    act = lambda: torch.zeros(teacher_env.num_envs, teacher_env.num_actions)
    with pytest.raises(RuntimeError, match="profiled phase 'rewards': LadderEnv has no method '_compute_rewardz'"):
        bench._profile(teacher_env, 1, act)
    assert "_compute_rewards" not in teacher_env.__dict__  # the phases wrapped before the bad one are undone


def test_ab_bench_script_runs_each_tree_its_own_code(tmp_path):
    """scripts/ab_bench.sh: new, base, new, base, each bench from its own tree (a marker in the base copy's
    bench shows which ran); a BASE without the package, or this tree itself, is refused by name."""
    import os
    import shutil
    import subprocess
    from pathlib import Path

    repo = Path(legged_ladder.__file__).resolve().parents[1]
    base = tmp_path / "base"
    shutil.copytree(repo / "legged_ladder", base / "legged_ladder", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(repo / "resources" / "robots", base / "resources" / "robots")
    with open(base / "legged_ladder" / "envs" / "bench.py", "a") as f:
        f.write('\nprint("bench of the base tree")\n')
    cmd = ["bash", str(repo / "scripts" / "ab_bench.sh"), "--task", "anymal_d_rough", "--num_envs", "2"]
    cmd += ["--device", "cpu", "--steps", "2", "--warmup", "1", "--no_raw"]
    env = dict(os.environ, BASE=str(base), OMP_NUM_THREADS="1")
    done = subprocess.run(cmd, cwd=repo, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    blocks = done.stdout.split("=== ")[1:]
    assert [b.split(",")[0] for b in blocks] == ["new", "base", "new", "base"]
    for block in blocks:
        assert ("bench of the base tree" in block) == block.startswith("base")
        (figures,) = [line for line in block.splitlines() if line.startswith("{")]
        assert json.loads(figures)["env_steps_per_s"] > 0
    for bad in (tmp_path, repo):  # no legged_ladder there; this tree itself
        env["BASE"] = str(bad)
        done = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
        assert done.returncode == 2 and f"BASE={bad}" in done.stderr


def test_condensed_train_log_keeps_the_ladder_figures_and_the_errors(load_script):
    """scripts/condense_train_log.py on blocks as rsl-rl 5.5 prints them: a block's numbers on one line (ANSI
    codes and the block's text lines dropped, nan kept), only every --every-th iteration and the last one read,
    and every line between blocks kept, indented or "key: value" ones too (a traceback, an exit code)."""
    module = load_script("condense_train_log")
    pad = lambda key: f"{key:>40}"
    block = lambda it, reward: [
        "#" * 80,
        f"\x1b[1m{f' Learning iteration {it}/100000 '.center(80)}\x1b[0m ",
        "",
        f"{pad('Run name:')} 2026-12-19_20-00-00",
        f"{pad('Total steps:')} 196608 ",
        f"{pad('Steps per second:')} 106269 ",
        f"{pad('Collection time:')} 1.234s ",
        f"{pad('Mean reward:')} {reward:.2f}",
        f"{pad('Metrics/goal_reached_ladder:')} 0.4000",
        "Metrics/climb_height_m_ladder_rung_start_flipped_knees: nan",  # keys past the pad are not indented
        "-" * 80,
        f"{pad('Iteration time:')} 2.10s",
        f"{pad('Time elapsed:')} 0:01:02",
        f"{pad('ETA:')} 2 days, 3:04:05",
    ]
    between = ["Traceback (most recent call last):", '    raise ValueError(f"rung: {n}")', "Exit code: 137"]
    lines = ["chunk start", *block(3590, 12.5), *between, *block(3591, 13.0), *block(3600, -1.0), *block(3601, 2.0)]
    out = list(module.condense(lines, every=10, clock=lambda: time.gmtime(0)))
    figures = "grL 0.4000 chRSf nan t 2.10 sps 106269"
    assert out == [
        "chunk start",
        "first iteration 00:00:00",
        f"it 3590 rew 12.50 {figures}",
        *between,
        f"it 3600 rew -1.00 {figures}",
        f"it 3601 rew 2.00 {figures}",  # the last one read
    ], out


def test_results_of_committed_policies_go_under_the_log_root(tmp_path, monkeypatch):
    from legged_ladder.utils import cli

    monkeypatch.setenv("LEGGED_LADDER_LOG_ROOT", str(tmp_path / "logs"))
    committed = cli.REPO_ROOT / "resources" / "policies" / "ladder_teacher" / "latest.pt"
    out = cli.results_dir(committed, "ladder_teacher", "eval_noise_free")
    assert out == tmp_path / "logs" / "ladder_teacher" / "ladder_teacher_latest" / "eval_noise_free"
    run = tmp_path / "logs" / "ladder_teacher" / "run1" / "slim.pt"  # a run's checkpoint: beside it
    assert cli.results_dir(run, "ladder_teacher", "exported") == run.parent / "exported"


def test_command_line_errors_end_with_their_message_alone(monkeypatch):
    from legged_ladder.utils import cli

    def bad_task():
        raise KeyError("unknown task 'ladder_nope'; registered tasks: anymal_d_rough")

    with pytest.raises(SystemExit, match="^error: unknown task 'ladder_nope'; registered tasks: anymal_d_rough\n"):
        cli.run_main(bad_task)
    monkeypatch.setenv("LEGGED_LADDER_TRACEBACK", "1")
    with pytest.raises(KeyError, match="ladder_nope"):  # the traceback kept on request
        cli.run_main(bad_task)

    def bug():
        raise RuntimeError("not an input error")

    with pytest.raises(RuntimeError):  # anything else keeps its traceback
        cli.run_main(bug)


def test_student_gap_acts_with_the_checkpoints_own_teacher_and_hands_over(load_script, tmp_path, monkeypatch):
    """scripts/student_gap.py on the committed student: the teacher that labels (and takes over) is the one
    the checkpoint carries, not the random one a weights-only load leaves; every step of every agent is
    counted in one phase; after --handover_s the teacher's action is the one returned."""
    from pathlib import Path

    from rsl_rl_ext.runners import read_checkpoint

    module = load_script("student_gap")
    policy = Path(legged_ladder.__file__).resolve().parents[1] / "resources/policies/ladder_student/latest.pt"
    real, made = module.GapPolicy, []
    monkeypatch.setattr(module, "GapPolicy", lambda *a: made.append(real(*a)) or made[-1])
    args = ["--policy", str(policy), "--device", "cpu", "--thetas", "30", "--radii", "2.5", "--ladders", "1"]
    args += ["--num_envs", "2", "--time_limit", "0.2", "--noise_free", "--handover_s", "0.1"]
    report = module.main([*args, "--json", str(tmp_path / "gap.json"), "--bank", str(tmp_path / "bank.pt")])
    saved = read_checkpoint(policy, "cpu")["teacher_state_dict"]
    weights = made[0].teacher.state_dict()
    assert sorted(weights) == sorted(saved) and all(torch.equal(v, saved[k]) for k, v in weights.items())
    steps = round(0.2 / made[0].env.dt)
    for run, gap in zip(report["runs"], made):
        assert run["agents"] == 2 and gap.count.sum().item() == 2 * steps
        assert sum(p["step_share"] for p in run["gap_by_phase"].values()) == pytest.approx(1.0, abs=2e-3)
    assert [r["handover_s"] for r in report["runs"]] == [None, 0.1]
    state = report["runs"][1]["handover_state"]  # where the agents stood at the handover: 0.1 s in, before rung 1
    assert state["ended_before_handover"] == 0 and state["success"]["agents"] + state["failure"]["agents"] == 2
    stood = [row for row in (state["success"], state["failure"]) if row["agents"]]
    assert all(-2.0 < row["base_past_rung1_m"] < -0.5 and row["front_foot_under_rung1"] == 0.0 for row in stood)
    assert "handover_state" not in report["runs"][0]
    assert json.loads((tmp_path / "gap.json").read_text()) == report
    # --bank: both agents' states at the handover (below rung 1), on their 30 deg evaluation ladders
    from legged_ladder.envs.start_bank import StartBank

    env = made[0].env
    bank = StartBank.load(tmp_path / "bank.pt", "cpu", env.sim.nq, env.sim.nv)
    assert report["bank"]["states"] == len(bank) == 2 and bank.meta["handover_s"] == [0.1]
    assert torch.allclose(bank.ladders.theta_deg, torch.full((2,), 30.0))
    assert (bank.qpos[:, 0] < bank.ladders.foot_x_m).all()  # before the ladder's foot, 0.1 s in
    with pytest.raises(SystemExit, match="--handover_s"):
        module.main([*args[:-2], "--bank", str(tmp_path / "none.pt")])
    obs = made[1].env.get_observations()
    made[1].t = made[1].handover_step  # past the handover the teacher acts
    assert torch.equal(made[1](obs), made[1].teacher(obs))


def test_student_gap_takes_another_teacher(load_script, monkeypatch, tmp_path):
    """student_gap.py --teacher FILE: that teacher checkpoint's actor labels and takes over (weights only),
    not the one the student's checkpoint carries; a missing file is an error naming it."""
    from pathlib import Path

    from rsl_rl_ext.runners import read_checkpoint

    module = load_script("student_gap")
    root = Path(legged_ladder.__file__).resolve().parents[1] / "resources/policies"
    policy, teacher = root / "ladder_student/latest.pt", tmp_path / "teacher.pt"
    other = read_checkpoint(root / "ladder_teacher/latest.pt", "cpu")  # a teacher unlike the carried one, surely
    name = next(k for k in other["actor_state_dict"] if k.endswith("bias"))
    other["actor_state_dict"][name] = other["actor_state_dict"][name] + 1.0
    torch.save(other, teacher)
    real, made = module.GapPolicy, []
    monkeypatch.setattr(module, "GapPolicy", lambda *a: made.append(real(*a)) or made[-1])
    args = ["--policy", str(policy), "--device", "cpu", "--thetas", "30", "--radii", "2.5", "--ladders", "1"]
    args += ["--num_envs", "2", "--time_limit", "0.1", "--noise_free"]
    report = module.main([*args, "--teacher", str(teacher), "--handover_s", "0.2"])  # (after the time limit)
    assert report["teacher"] == str(teacher) and report["runs"][0]["agents"] == 2
    first, again = report["runs"]  # the same rollout twice: each run starts from the same random state
    assert first["gap_by_phase"] == again["gap_by_phase"] and first["outcomes"] == again["outcomes"]
    given = read_checkpoint(teacher, "cpu")["actor_state_dict"]
    carried = read_checkpoint(policy, "cpu")["teacher_state_dict"]
    weights = made[0].teacher.state_dict()
    assert sorted(weights) == sorted(given) and all(torch.equal(v, given[k]) for k, v in weights.items())
    assert not torch.equal(weights[name], carried[name])
    with pytest.raises(SystemExit, match="--teacher nowhere.pt: no such file"):
        module.main([*args, "--teacher", "nowhere.pt"])
    with pytest.raises(SystemExit, match="ladder_student/latest.pt: holds no teacher actor"):
        module.main([*args, "--teacher", str(policy)])  # a student checkpoint


def test_hang_bank_keeps_the_rung_starts_that_hang_on_90_deg_ladders(load_script, tmp_path, monkeypatch):
    """scripts/hang_bank.py: flipped-knee rung starts held with HANG_OFFSET stay on 90 deg ladders and are saved
    with their ladders as a start bank training can load, every foot on the rungs; a start that tipped over (and
    was reset) is left out; held at the bare start targets they slide down the rungs and no bank is written; flags
    that would change the hold are refused."""
    import mujoco

    from legged_ladder.envs.start_bank import StartBank
    from legged_ladder.robots.anymal_d import ANYMAL_D_XML, FOOT_BODIES

    module = load_script("hang_bank")
    args = ["--device", "cpu", "--radii", "2.5", "--ladders", "2", "--num_envs", "4", "--settle_s", "2.0"]
    args += ["--thetas", "90"]  # last: the script's own override must not become a --thetas value
    made, real = [], module.evaluate.protocol_env

    def protocol_env(*a, **k):
        env, policy = real(*a, **k)
        made.append(env)
        hook = env.step

        def step(actions):  # world 3 tips over (its termination forced at step 10): it must not be saved
            out = hook(actions)
            if int(env.episode_steps[3]) == 10 and not made_reset:
                made_reset.append(True)
                env.reset_idx(torch.tensor([3]))
            return out

        env.step = step
        return env, policy

    made_reset = []
    monkeypatch.setattr(module.evaluate, "protocol_env", protocol_env)
    module.main([*args, "--bank", str(tmp_path / "hang.pt")])
    monkeypatch.undo()
    env = made[0]
    bank = StartBank.load(tmp_path / "hang.pt", "cpu", env.sim.nq, env.sim.nv)
    assert made_reset and len(bank) == 3  # the three untouched starts hang, the reset one is left out
    assert torch.allclose(bank.ladders.theta_deg, torch.full((3,), 90.0))
    assert (bank.start_base_z - bank.qpos[:, 2] < 0.15).all()  # the base sank less than --max_sink_m
    assert bank.meta["offset"] == list(module.HANG_OFFSET) and bank.meta["rung_where"] is None
    m = mujoco.MjModel.from_xml_path(str(ANYMAL_D_XML))
    d = mujoco.MjData(m)
    for q in bank.qpos.double().numpy():  # every foot on the ladder: well above the floor (0 m)
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        assert min(d.xpos[m.body(b).id][2] for b in FOOT_BODIES) > 0.2
    with pytest.raises(SystemExit, match="no agent hung on"):  # held at the bare start targets they slide off
        module.main([*args, "--offset", *["0"] * 12, "--bank", str(tmp_path / "none.pt")])
    assert not (tmp_path / "none.pt").exists()
    with pytest.raises(SystemExit):
        module.parse_args(["--bank", "b.pt", "--policy", "x.pt"])
    with pytest.raises(SystemExit):  # the hang is what the script records: no policy takes it over
        module.parse_args(["--bank", "b.pt", "--hang", "2"])
    with pytest.raises(SystemExit):
        module.parse_args(["--bank", "b.pt", "ladder_assist.into_ladder_fraction=0.3"])


def test_climb_bank_keeps_the_mid_climb_states_of_the_agents_that_reach_the_goal(load_script, tmp_path, capsys):
    """scripts/climb_bank.py: the committed teacher's climbs of short 30 deg ladders are snapshot with every foot off
    the floor, before the goal, in the agents' first episode; the success-only bank holds the successes' snapshots of
    the any-outcome bank and loads as a start bank with its ladders and floor starts; too few feet or no success
    writes nothing; flags that would change the rollouts, a missing --policy and bad values are refused."""
    import mujoco

    from legged_ladder.envs.start_bank import StartBank
    from legged_ladder.evaluation import FLOOR_CLEARANCE_M
    from legged_ladder.robots.anymal_d import ANYMAL_D_XML, FOOT_BODIES
    from legged_ladder.utils.cli import REPO_ROOT

    module = load_script("climb_bank")
    teacher = str(REPO_ROOT / "resources/policies/ladder_teacher/latest.pt")
    args = ["--device", "cpu", "--policy", teacher, "--radii", "2.5", "--ladders", "2", "--num_envs", "4"]
    args += ["--lengths", "0.5", "0.9", "--time_limit", "6", "--noise_free", "--thetas", "30"]
    every = module.main([*args, "--outcome", "any", "--bank", str(tmp_path / "any.pt")])
    assert "agents reach the goal" in capsys.readouterr().out
    kept = module.main([*args, "--bank", str(tmp_path / "climbs.pt")])
    bank = StartBank.load(tmp_path / "climbs.pt", "cpu", every.qpos.shape[1], every.qvel.shape[1])
    assert 0 < len(bank) == len(kept) <= len(every)
    assert torch.equal(bank.qpos, kept.qpos.cpu())
    # the rollouts repeat (one seed): each kept state is one of the any-outcome bank's
    assert all((every.qpos == q).all(-1).any() for q in bank.qpos)
    assert torch.allclose(bank.ladders.theta_deg, torch.full((len(bank),), 30.0))
    assert ((bank.ladders.length_m >= 0.5 - 1e-6) & (bank.ladders.length_m <= 0.9 + 1e-6)).all()
    assert (bank.qpos[:, 2] > bank.start_base_z).all()  # up the ladder, counted from the floor start
    assert bank.meta["outcome"] == "success" and bank.meta["min_feet_up"] == 4 and bank.meta["policy"] == teacher
    m = mujoco.MjModel.from_xml_path(str(ANYMAL_D_XML))
    d = mujoco.MjData(m)
    for q in bank.qpos.double().numpy():  # every foot off the floor (the foot bodies; their soles lie lower)
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        assert min(d.xpos[m.body(b).id][2] for b in FOOT_BODIES) > FLOOR_CLEARANCE_M
    with pytest.raises(SystemExit, match="had the outcome 'success'; no bank written"):  # none reaches it in 1 s
        module.main([*args, "--time_limit", "1", "--min_feet_up", "1", "--bank", str(tmp_path / "none.pt")])
    assert not (tmp_path / "none.pt").exists()
    refused = (["--video", "v.mp4"], ["--hang", "2"], ["--perturb"], ["--min_feet_up", "5"], ["--record_every_s", "0"])
    for bad in refused:
        with pytest.raises(SystemExit):
            module.parse_args(["--bank", "b.pt", "--policy", teacher, *bad])
    with pytest.raises(SystemExit):
        module.parse_args(["--bank", "b.pt", "--thetas", "60"])  # whose climbs: no --policy


def test_resuming_under_other_ladder_ranges_warns_with_the_overrides_that_continue(capsys):
    """A checkpoint keeps the ladder ranges its levels were trained on; resumed (or distilled from) under other
    ranges, train.py names the checkpoint's values as overrides, which restore them."""
    from legged_ladder.envs.base_config import TerrainSection
    from legged_ladder.terrain.generator import ladder_range_changes
    from legged_ladder.terrain.ladder import LadderRanges
    from legged_ladder.train import warn_ladder_ranges
    from legged_ladder.utils.config import apply_overrides, to_dict

    trained = LadderRanges(theta_deg=(60.0, 90.0), riser_fade="drop")
    state = {"curriculum": {}, "ladder_ranges": to_dict(trained)}
    assert ladder_range_changes(state, trained) == []
    assert ladder_range_changes({"curriculum": {}}, LadderRanges()) == []  # saved before the ranges were kept
    changes = ladder_range_changes(state, LadderRanges())
    assert changes == ["terrain.ladder.theta_deg=(60.0, 90.0)", "terrain.ladder.riser_fade=drop"]
    terrain = TerrainSection()
    apply_overrides(terrain, [c.removeprefix("terrain.") for c in changes])
    assert terrain.ladder == trained  # the overrides given restore the ranges

    env = SimpleNamespace(cfg=SimpleNamespace(terrain=TerrainSection()))
    infos = {"env_state": {"terrain": state}}
    assert warn_ladder_ranges(infos, env, "latest.pt") == changes
    err = capsys.readouterr().err
    assert "latest.pt's curriculum levels were trained with 'terrain.ladder.theta_deg=(60.0, 90.0)'" in err
    assert warn_ladder_ranges({"env_state": {"terrain": state}}, SimpleNamespace(cfg=SimpleNamespace()), "x") == []
    assert warn_ladder_ranges({}, env, "x") == [] and capsys.readouterr().err == ""


def test_start_mix_counts_the_kinds_of_start_a_config_draws(load_script, capsys):
    """scripts/start_mix.py: with every special start off all ladder resets begin from the floor; with the bank at
    probability 1 all begin from the bank; with rung or trap starts always drawn (on ladders of a fixed progress)
    every reset is that start or unplaced; a task without ladders and bad counts are refused by name."""
    module = load_script("start_mix")
    base = ["--num_envs", "8", "--resets", "2", "terrain.ladder_fraction=1.0", "ladder_starts.prob=0.0"]
    base += ["ladder_starts.open_prob=0.0", "ladder_starts.trap_prob=0.0"]
    mix = module.main(base)
    assert mix["ladder_worlds"] == 8 and mix["full"] == 1.0
    assert sum(mix[k] for k in module.START_KINDS) == pytest.approx(1.0)
    hang_bank = Path(__file__).resolve().parents[2] / "resources" / "start_banks" / "hang_60_90.pt"
    mix = module.main([*base, f"ladder_starts.bank_file={hang_bank}", "ladder_starts.bank_prob=1.0"])
    assert mix["bank_start"] == 1.0 and mix["full"] == 0.0
    rungs = ["ladder_starts.open_prob=1.0", "ladder_starts.rung_progress=1.0", "ladder_starts.rung_hold=pocket"]
    mix = module.main([*base, *rungs])
    assert mix["rung_start"] > 0.5 and mix["rung_start"] + mix["unplaced"] == 1.0
    mix = module.main([*base, "ladder_starts.trap_prob=1.0", "ladder_starts.trap_progress=0.5"])
    assert mix["trap_start"] > 0.5 and mix["trap_start"] + mix["unplaced"] == 1.0
    capsys.readouterr()
    with pytest.raises(SystemExit):
        module.main(["--task", "anymal_d_rough", "--num_envs", "4"])
    assert "--task anymal_d_rough: its worlds hold no ladders" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        module.main(["--resets", "0"])
    assert "--resets 0: must be >= 1" in capsys.readouterr().err
