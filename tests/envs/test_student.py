"""The student (issue #20): its observation groups, the belief model, distillation on a toy env, the
recurrent exports and the teacher errors; end to end on the ladder_student task (CPU, few worlds)."""

import math

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from legged_ladder import play, train
from legged_ladder.envs.student_config import DistillationTrainCfg
from legged_ladder.envs.student_env import StudentLadderEnv
from legged_ladder.utils import cli
from rsl_rl_ext.models import BeliefStudentModel
from rsl_rl_ext.runners import EnvStateDistillationRunner

TEACHER = "resources/policies/ladder_teacher/latest.pt"


@pytest.fixture(scope="module")
def student_env():
    """ladder_student with 4 CPU worlds: 0-1 ladders, 2-3 rough (module scope: tests reset what they use)."""
    from legged_ladder.utils.registry import get_cfgs, make_env

    cfg, _ = get_cfgs("ladder_student")
    cfg.terrain.ladder_fraction = 0.5
    return make_env("ladder_student", cfg, num_envs=4, device="cpu")


def test_student_groups_hold_no_privileged_or_height_scan_entries(student_env):
    layout = student_env.observation_layout()
    onboard = {n for n, _ in StudentLadderEnv.POLICY_OBS + StudentLadderEnv.IMU_OBS} | {"ladder_state", "ladder_pose"}
    secret = {n for n, _ in StudentLadderEnv.PRIVILEGED_OBS + StudentLadderEnv.HEIGHT_OBS} - {
        "ladder_state",
        "ladder_pose",
    }
    for group in DistillationTrainCfg().obs_groups["student"]:
        terms = {n for n, _, _ in layout[group]}
        assert terms <= onboard and not terms & secret, (group, terms)


def test_student_observations_are_noisy_copies_with_a_held_ladder_offset(student_env):
    env = student_env
    env.reset_worlds(torch.arange(4))
    zero = torch.zeros(4, 12)
    seen = []
    for _ in range(3):
        obs, *_ = env.step(zero)
        seen.append(obs.clone())
    amp = env._student_noise
    for obs in seen:
        for student, teacher in (("student_policy", "policy"), ("student_imu", "imu")):
            diff = obs[student] - obs[teacher]
            assert (diff.abs() <= amp[student] + 1e-6).all() and diff.abs().max() > 0
        ladder = obs["student_ladder"]
        truth = obs["privileged"][:, -10:]  # ladder_state, ladder_pose close the privileged group
        assert torch.equal(ladder[2:], torch.zeros(2, 10))  # rough worlds: no ladder, no channel
        err = (ladder[:2] - truth[:2]).abs()
        assert (err <= amp["ladder_episode"] + amp["student_ladder"] + 1e-6).all()
        assert torch.equal(ladder[:2, [0, 5]], truth[:2, [0, 5]])  # presence and rung count are known
    # the geometry error (s_l) is held over the episode; the pose also gets per-step noise
    s0, s2 = (
        seen[0]["student_ladder"][:2] - seen[0]["privileged"][:2, -10:],
        seen[2]["student_ladder"][:2] - seen[2]["privileged"][:2, -10:],
    )
    assert torch.allclose(s0[:, 1:5], s2[:, 1:5], atol=1e-6) and s0[:, 1:5].abs().max() > 0
    assert not torch.allclose(s0[:, 6:], s2[:, 6:])


# ----------------------------------------------------------------------- a toy env and a random teacher
class ToyEnv:
    """Linear dynamics driven by the actions; a per-episode parameter c shifts them. The student sees the
    state with noise and c with noise; the teacher the exact state and c (its privileged group)."""

    num_actions, cfg = 3, {}

    def __init__(self, num_envs=32, episode=40, seed=0):
        self.num_envs, self.episode, self.device = num_envs, episode, "cpu"
        self.g = torch.Generator().manual_seed(seed)
        self.A = torch.eye(6) * 0.9 + 0.05 * torch.randn(6, 6, generator=self.g)
        self.B = 0.3 * torch.randn(3, 6, generator=self.g)
        self.x = torch.zeros(num_envs, 6)
        self.c = torch.zeros(num_envs, 4)
        self.t = torch.zeros(num_envs, dtype=torch.long)
        self._reset(torch.arange(num_envs))

    def _reset(self, ids):
        self.x[ids] = torch.randn(len(ids), 6, generator=self.g)
        self.c[ids] = torch.rand(len(ids), 4, generator=self.g) * 2 - 1
        self.t[ids] = 0

    def get_observations(self):
        n = lambda *s: 0.05 * torch.randn(*s, generator=self.g)
        return TensorDict(
            {
                "policy": self.x.clone(),
                "privileged": self.c.clone(),
                "student_policy": self.x + n(self.num_envs, 6),
                "student_imu": self.x[:, :3] * 2 + n(self.num_envs, 3),
                "student_ladder": self.c + n(self.num_envs, 4),
            },
            batch_size=[self.num_envs],
        )

    def step(self, actions):
        self.x = (self.x @ self.A + actions.clamp(-2, 2) @ self.B + 0.2 * self.c.repeat(1, 2)[:, :6]).clamp(-5, 5)
        self.t += 1
        dones = self.t >= self.episode
        self._reset(dones.nonzero().flatten())
        return self.get_observations(), torch.zeros(self.num_envs), dones.float(), {}


def _toy_cfg(**alg):
    cfg = DistillationTrainCfg(num_steps_per_env=24)
    cfg.teacher.encoder_group = "policy"  # the toy teacher: an MLP with its own encoder on the state
    cfg.obs_groups = {
        "student": ["student_policy", "student_imu", "student_ladder"],
        "teacher": ["policy", "privileged"],
    }
    cfg.student.rnn_hidden_dim, cfg.student.hidden_dims, cfg.student.decoder_hidden_dims = 64, (64, 64), (64,)
    cfg.algorithm.gradient_length = 8
    cfg.algorithm.learning_rate = 2e-3
    for k, v in alg.items():
        setattr(cfg.algorithm, k, v)
    cfg.logger = "tensorboard"
    d = cfg.to_rsl_rl()
    d["algorithm"]["reconstruction_terms"] = [("c_low", 2), ("c_high", 2)]
    return d


def _teacher_file(tmp_path, env, cfg):
    """A random teacher checkpoint (a teacher task's layout: actor_state_dict) for the toy env."""
    from rsl_rl.utils import resolve_class

    teacher_class, teacher_cfg = resolve_class(dict(cfg["teacher"]))
    torch.manual_seed(3)
    teacher = teacher_class(env.get_observations(), cfg["obs_groups"], "teacher", 3, **teacher_cfg)
    for p in teacher.mlp.parameters():
        p.data *= 2.0  # a teacher whose actions depend strongly on its inputs
    path = tmp_path / "teacher.pt"
    torch.save({"actor_state_dict": teacher.state_dict(), "iter": 7, "infos": {"task": "toy"}}, path)
    return path


def test_distillation_lowers_the_action_and_reconstruction_losses(tmp_path):
    torch.manual_seed(0)
    env = ToyEnv()
    cfg = _toy_cfg()
    runner = EnvStateDistillationRunner(env, cfg, log_dir=None, device="cpu")
    runner.load_teacher(str(_teacher_file(tmp_path, env, cfg)))
    alg, obs = runner.alg, env.get_observations()
    losses = []
    for _ in range(40):
        with torch.inference_mode():
            for _ in range(cfg["num_steps_per_env"]):
                obs, rew, dones, extras = env.step(alg.act(obs))
                alg.process_env_step(obs, rew, dones, extras)
        losses.append(alg.update())
    first = {k: np.mean([loss[k] for loss in losses[:3]]) for k in losses[0]}
    last = {k: np.mean([loss[k] for loss in losses[-3:]]) for k in losses[0]}
    assert set(first) == {"behavior", "reconstruction", "reconstruction_c_low", "reconstruction_c_high"}
    assert last["behavior"] < 0.5 * first["behavior"], (first, last)
    assert last["reconstruction"] < 0.5 * first["reconstruction"], (first, last)


def test_hidden_state_resets_only_for_ended_episodes():
    env = ToyEnv(num_envs=4)
    cfg = _toy_cfg()
    model = BeliefStudentModel(
        env.get_observations(),
        cfg["obs_groups"],
        "student",
        3,
        **{k: v for k, v in cfg["student"].items() if k != "class_name"},
    )
    with torch.no_grad():
        actions = model(env.get_observations())
        assert actions.shape == (4, 3) and model.reconstruction.shape == (4, 4)
        model(env.get_observations())
        h = model.get_hidden_state().clone()
        assert h.shape == (1, 4, 64) and h.abs().min() > 0
        model.reset(torch.tensor([0.0, 1.0, 0.0, 1.0]))
        after = model.get_hidden_state()
        assert torch.equal(after[:, [1, 3]], torch.zeros(1, 2, 64)) and torch.equal(after[:, [0, 2]], h[:, [0, 2]])


@pytest.mark.parametrize("rnn_type", ["gru", "lstm"])
def test_exports_reproduce_the_student_over_a_sequence(tmp_path, rnn_type):
    ort = pytest.importorskip("onnxruntime")
    env = ToyEnv(num_envs=1)
    cfg = _toy_cfg()
    cfg["student"]["rnn_type"] = rnn_type
    model = BeliefStudentModel(
        env.get_observations(),
        cfg["obs_groups"],
        "student",
        3,
        **{k: v for k, v in cfg["student"].items() if k != "class_name"},
    )
    seq = [env.get_observations()]
    for _ in range(49):
        seq.append(env.step(torch.randn(1, 3))[0])
    model.obs_normalizer.train()
    for o in seq:  # non-trivial normalizer statistics travel with the export
        model.update_normalization(o)
    model.eval()
    jit_path, onnx_path = tmp_path / "student.pt", tmp_path / "student.onnx"
    torch.jit.script(model.as_jit()).save(str(jit_path))
    onnx_model = model.as_onnx()
    torch.onnx.export(
        onnx_model,
        onnx_model.get_dummy_inputs(),
        str(onnx_path),
        input_names=onnx_model.input_names,
        output_names=onnx_model.output_names,
        opset_version=18,
        dynamo=False,
    )
    jit = torch.jit.load(str(jit_path))
    session = ort.InferenceSession(str(onnx_path))
    state = {n: np.zeros((1, 1, 64), np.float32) for n in onnx_model.input_names[1:]}
    model.reset()
    with torch.no_grad():
        for o in seq:
            x = torch.cat([o[g] for g in cfg["obs_groups"]["student"]], -1)
            want = model(o)
            got_jit = jit(x)
            out = session.run(None, {"obs": x.numpy(), **state})
            state = {n_in: v for n_in, v in zip(onnx_model.input_names[1:], out[1:])}
            assert torch.allclose(got_jit, want, atol=1e-5)
            assert np.allclose(out[0], want.numpy(), atol=1e-4)
    jit.reset()
    assert torch.allclose(
        jit(torch.cat([seq[0][g] for g in cfg["obs_groups"]["student"]], -1)),
        (model.reset(), model(seq[0]))[1].detach(),
        atol=1e-5,
    )


def test_missing_or_mismatched_teacher_is_a_clear_error(tmp_path):
    with pytest.raises(
        FileNotFoundError, match="teacher checkpoint .*nowhere.pt.*ladder_student.*--task=ladder_teacher"
    ):
        cli.teacher_path(str(tmp_path / "nowhere.pt"), "ladder_student")
    assert cli.teacher_path(TEACHER, "ladder_student").is_file()  # the default, found from any directory
    run = tmp_path / "run"
    run.mkdir()
    for it in (2, 10, 9):
        (run / f"model_{it}.pt").write_bytes(b"")
    assert cli.teacher_path(str(run), "ladder_student") == run / "model_10.pt"  # a run folder: its newest model
    (run / "slim.pt").write_bytes(b"")
    assert cli.teacher_path(str(run), "ladder_student") == run / "slim.pt"  # or its slim checkpoint
    env = ToyEnv(num_envs=4)
    cfg = _toy_cfg()
    runner = EnvStateDistillationRunner(env, cfg, log_dir=None, device="cpu")
    wrong = tmp_path / "wrong.pt"
    torch.save({"actor_state_dict": {"obs_normalizer._mean": torch.zeros(1, 99)}, "infos": {"task": "other"}}, wrong)
    with pytest.raises(ValueError, match="trained for other.*takes 99 observations; this task's teacher gets 10"):
        runner.load_teacher(str(wrong))
    student_file = tmp_path / "student.pt"
    torch.save({"student_state_dict": {}}, student_file)
    with pytest.raises(ValueError, match="holds no teacher"):
        runner.load_teacher(str(student_file))
    with pytest.raises(ValueError, match="holds no student"):
        runner.load(str(wrong))
    with pytest.raises(SystemExit, match="--teacher is for student tasks"):
        train.main(["--task=anymal_d_rough", "--device", "cpu", "--teacher", TEACHER])


def test_ladder_student_trains_resumes_and_exports_end_to_end(log_root):
    """train.py distils the committed teacher (2 short iterations), resumes from the slim checkpoint,
    play.py rolls the student out and exports it; the ONNX layout names the hidden state."""
    import json

    args = [
        "--task=ladder_student",
        "--num_envs",
        "4",
        "--max_iterations",
        "2",
        "--device",
        "cpu",
        "train.num_steps_per_env=8",
        "train.algorithm.gradient_length=4",
    ]
    run = train.main(args)
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["teacher"].endswith("ladder_teacher/latest.pt")
    slim = torch.load(run / "slim.pt", weights_only=False)
    assert {"student_state_dict", "teacher_state_dict", "infos"} <= set(slim) and slim["iter"] == 1
    assert not any("optimizer" in k for k in slim)
    teacher = torch.load(TEACHER, weights_only=False)
    for k, v in teacher["actor_state_dict"].items():  # the teacher is frozen
        assert torch.equal(slim["teacher_state_dict"][k], v), k
    run2 = train.main(args + ["--resume_from", str(run / "slim.pt")])
    assert torch.load(run2 / "slim.pt", weights_only=False)["iter"] == 3
    run3 = train.main(args + ["--init_from", str(run2 / "slim.pt"), "--max_iterations", "1"])
    third = torch.load(run3 / "slim.pt", weights_only=False)
    assert third["iter"] == 0 and json.loads((run3 / "config.json").read_text())["teacher"].endswith("latest.pt")
    metrics = play.main(
        [
            "--task=ladder_student",
            "--num_envs",
            "2",
            "--max_steps",
            "10",
            "--device",
            "cpu",
            "--policy",
            str(run2 / "slim.pt"),
            "--export",
        ]
    )
    assert metrics["steps"] == 20
    layout = json.loads((run2 / "exported" / "policy.json").read_text())
    assert [g["group"] for g in layout["input"]["groups"]] == ["student_policy", "student_imu", "student_ladder"]
    assert layout["recurrent"]["hidden_size"] == 256
    scales = layout["input"]["normalization"]  # every fixed input scale, e.g. the student_imu accelerations'
    assert scales["imu_acc"] == 0.1 and scales["ladder_rungs"] == 0.1 and scales["ang_vel"] == 0.25
    assert math.isclose(layout["control"]["policy_dt_s"], 0.02)


def test_noise_free_evaluation_turns_the_student_noise_off():
    from legged_ladder import evaluation
    from legged_ladder.utils.registry import get_cfgs, make_env

    cfg, _ = get_cfgs("ladder_student")
    evaluation.prepare_env_cfg(
        cfg, evaluation.Protocol(noise_free=True, num_envs=2, ladders_per_cell=1, thetas_deg=(60.0,), radii_cm=(2.5,))
    )
    assert cfg.student_noise.noise_level == 0.0
    env = make_env("ladder_student", cfg, num_envs=2, device="cpu")
    obs, *_ = env.step(torch.zeros(2, 12))
    assert torch.equal(obs["student_policy"], obs["policy"]) and torch.equal(obs["student_imu"], obs["imu"])
    assert torch.equal(obs["student_ladder"], obs["privileged"][:, -10:])


def test_teacher_flag_conflicts_with_a_student_checkpoint(tmp_path):
    ckpt = tmp_path / "student.pt"
    ckpt.write_bytes(b"x")
    with pytest.raises(SystemExit):
        train.parse_args(["--task=ladder_student", "--teacher", TEACHER, "--resume_from", str(ckpt)])
    args = train.parse_args(["--task=ladder_student", "--teacher", TEACHER, "--init_from", str(ckpt)])
    assert args.teacher == TEACHER  # a student's weights, a (newer) teacher to distil
