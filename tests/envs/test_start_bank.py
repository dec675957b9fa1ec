"""Start banks (envs/start_bank.py): ladder worlds start from recorded states on the ladders they were recorded on."""

import pytest
import torch

from legged_ladder.envs.ladder_config import LadderStartSection
from legged_ladder.envs.start_bank import StartBank
from legged_ladder.robots import anymal_d
from legged_ladder.terrain.ladder import LadderBatch, LadderRanges, sample_ladders


def _bank(k: int, nq: int = 19, nv: int = 18) -> StartBank:
    """k standing states before ladders of mid-curriculum progress."""
    g = torch.Generator().manual_seed(0)
    ladders = sample_ladders(LadderRanges(), torch.full((k,), 0.5), g)
    qpos = torch.zeros(k, nq)
    qpos[:, 2], qpos[:, 3] = 0.6, 1.0
    if nq == 19:
        qpos[:, 7:] = torch.as_tensor(anymal_d.default_joint_pos(), dtype=torch.float32)
    return StartBank(qpos, torch.zeros(k, nv), torch.full((k,), 0.6), ladders, {"source": "test"})


def test_a_bank_saves_and_loads_whole_and_names_what_does_not_fit(tmp_path):
    bank, path = _bank(3), tmp_path / "bank.pt"
    bank.save(path)
    back = StartBank.load(path, "cpu", 19, 18)
    assert len(back) == 3 and torch.equal(back.qpos, bank.qpos) and torch.equal(back.qvel, bank.qvel)
    assert torch.equal(back.start_base_z, bank.start_base_z) and back.meta == {"source": "test"}
    assert all(torch.equal(v, bank.ladders.fields()[k]) for k, v in back.ladders.fields().items())
    assert not list(tmp_path.glob("*.tmp"))
    with pytest.raises(ValueError, match=r"nq=20, nv=18"):
        StartBank.load(path, "cpu", 20, 18)
    with pytest.raises(FileNotFoundError, match="missing.pt"):
        StartBank.load(tmp_path / "missing.pt", "cpu", 19, 18)
    torch.save({"qpos": bank.qpos}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="not a start bank"):
        StartBank.load(tmp_path / "other.pt", "cpu", 19, 18)
    short = _bank(3)
    short.start_base_z = short.start_base_z[:2]
    short.save(tmp_path / "short.pt")
    with pytest.raises(ValueError, match=r"3 states in qpos, but shapes \{'start_base_z': \(2,\)\}"):
        StartBank.load(tmp_path / "short.pt", "cpu", 19, 18)
    _bank(0).save(tmp_path / "empty.pt")
    with pytest.raises(ValueError, match="holds no state"):
        StartBank.load(tmp_path / "empty.pt", "cpu", 19, 18)


def test_bank_starts_need_a_file_and_a_share():
    with pytest.raises(ValueError, match="bank_prob=0.5 needs ladder_starts.bank_file"):
        LadderStartSection(bank_prob=0.5)
    with pytest.raises(ValueError, match=r"bank_prob=1.5: must be a share"):
        LadderStartSection(bank_prob=1.5, bank_file="bank.pt")


def test_a_bank_start_takes_the_recorded_state_and_its_ladder(teacher_env):
    """World 0's state after a few steps goes into a bank; with bank_prob = 1 a reset of world 1 puts the robot
    in that state on world 0's ladder (rails, rungs and goal), unscored, its climb counted from the recorded
    episode's start, and the ended bank episode is logged apart; rough worlds take no bank start."""
    env = teacher_env
    s, lad = env.cfg.ladder_starts, env.terrain.ladder
    assert env.terrain.is_ladder[:2].all() and not env.terrain.is_ladder[2:].any()
    env.reset_idx(torch.arange(4))
    for _ in range(5):
        env.step(torch.zeros(4, env.num_actions))
    bank = StartBank.record(env, torch.tensor([0]))
    with pytest.raises(ValueError, match=r"worlds \[2\] hold no ladder"):
        StartBank.record(env, torch.tensor([2]))
    saved = (s.bank_prob, s.bank_file)
    try:
        s.bank_prob, s.bank_file = 1.0, "in memory"
        env.start_bank, lad.bank_ladders = bank, bank.ladders
        env.reset_idx(torch.tensor([1, 2]))
        assert torch.allclose(env.sim.qpos[1], bank.qpos[0]) and torch.allclose(env.sim.qvel[1], bank.qvel[0])
        for name in LadderBatch.__dataclass_fields__:
            assert torch.equal(getattr(lad.params, name)[1], getattr(bank.ladders, name)[0]), name
        assert torch.allclose(lad.geom_pos[1, lad.geom_ids], lad.geom_pos[0, lad.geom_ids])  # the same ladder placed
        assert torch.allclose(env.goal_pos_w[1], env.goal_pos_w[0])
        assert env.started_from_bank[1] and env.started_on_ladder[1] and not env.started_from_bank[2]
        assert not env._from_the_start(torch.tensor([1]))  # unscored: no curriculum level moves on it
        assert env.start_base_z[1] == bank.start_base_z[0] and (lad.bank_pick == -1).all()
        env.reset_idx(torch.tensor([1]))
        assert "Metrics/goal_reached_ladder_bank_start" in env.extras["log"]
        assert "Metrics/climb_height_m_ladder_bank_start" in env.extras["log"]
    finally:
        s.bank_prob, s.bank_file = saved
        env.start_bank, lad.bank_ladders = None, None
        env.started_from_bank[:] = False
        env.reset_idx(torch.arange(4))
    assert not env.started_from_bank.any()


@pytest.mark.parametrize("task", ["ladder_teacher", "ladder_student"])
def test_training_starts_from_a_bank_file(task, tiny_training, tmp_path):
    """train.py with ladder_starts.bank_file / bank_prob loads the bank (one iteration), for the teacher and for
    the student's distillation; a missing file is an error that names it."""
    path = tmp_path / "bank.pt"
    _bank(4).save(path)
    tiny_training(task, f"ladder_starts.bank_file={path}", "ladder_starts.bank_prob=0.5")
    with pytest.raises(FileNotFoundError, match="nowhere.pt"):
        tiny_training(task, f"ladder_starts.bank_file={tmp_path / 'nowhere.pt'}", "ladder_starts.bank_prob=0.5")
