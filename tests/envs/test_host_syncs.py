"""Host waits of an env step (what keeps a CUDA GPU idle while Python queues kernels), counted on CPU."""

import torch

from legged_ladder.utils.host_syncs import HostSyncCounter
from legged_ladder.utils.op_census import OUTSIDE, OpCensus

# host waits of a step in which worlds of both types reset (staircase starts off): 11, against 64 before the
# per-type splits read their group sizes once (measured on CPU with HostSyncCounter)
MAX_SYNCS_STEP_WITH_RESETS = 11
# the same for a step whose resets are rung starts with their angle curriculum (scripts/reset_step_cost.py: 13)
MAX_SYNCS_STEP_WITH_RUNG_STARTS = 13


def test_the_counter_names_each_kind_of_host_wait_and_passes_masked_where():
    x, mask = torch.arange(6.0), torch.tensor([True, False] * 3)
    with HostSyncCounter() as syncs:
        x.sum().item()
        if (x > 4).any():
            pass
        x[mask]
        x[mask] = 0.0
        mask.nonzero()
        mask.sum().tolist()
        torch.bincount(mask.long())  # reads min and max on the host on CUDA
    assert syncs.total == 7
    assert {"aten::index (bool mask)", "aten::nonzero", "Tensor.tolist", "aten::bincount"} <= set(syncs.by_op)
    assert all(site.endswith(".py:" + site.rsplit(":", 1)[1]) for site in syncs.by_site)
    idx = torch.tensor([0, 2])
    with HostSyncCounter() as none:
        torch.where(mask, x, -x)
        x[idx] = 1.0  # index tensors, not masks
        x[1] = 5.0  # a Python number stored: passed to the kernel on CUDA
    assert none.total == 0
    with HostSyncCounter() as lifted:  # Python data copied to the device (a stream wait on CUDA)
        x.new_tensor([0.0, 1.0])
        x[[0, 2]]
        torch.as_tensor([1, 2])
    assert lifted.by_op["Python data to the device"] == 3 and lifted.total == 3
    assert torch.Tensor.tolist(mask.sum()) == 3  # tolist is itself again outside the counter


def test_a_step_without_resets_waits_for_the_device_once(teacher_env):
    """Only the query of which worlds reset reads the GPU, after the rewards: everything before it is
    queued while the physics runs."""
    env = teacher_env
    env.episode_length_buf[:] = 1  # far from the time-out; standing still, no world tips
    env.step(torch.zeros(env.num_envs, env.num_actions))
    with HostSyncCounter() as syncs:
        _, _, dones, _ = env.step(torch.zeros(env.num_envs, env.num_actions))
    assert not dones.any()
    assert syncs.total == 1, syncs.by_site


def test_fresh_and_resumed_worlds_of_one_step_share_one_sim_reset(teacher_env, monkeypatch):
    """One forward pass of all worlds per step with resets, not one per group of worlds."""
    env = teacher_env
    launches = []
    run = env.sim._run
    monkeypatch.setattr(env.sim, "_run", lambda fn, graph: (launches.append(graph), run(fn, graph)))
    monkeypatch.setattr(env.cfg.domain_rand, "resume_previous_state_prob", 1.0)
    env.episode_length_buf[:] = 1
    env.snapshot.valid[:] = torch.tensor([True, False, False, False])
    env.episode_length_buf[[0, 1]] = env.max_episode_length  # world 0 resumes, world 1 starts afresh
    q_snapshot = env.snapshot.qpos[0].clone()
    _, _, dones, _ = env.step(torch.zeros(env.num_envs, env.num_actions))
    assert dones[[0, 1]].all() and not dones[[2, 3]].any()
    assert launches.count("_reset_graph") == 1
    assert torch.allclose(env.sim.qpos[0], q_snapshot, atol=1e-5)  # restarted from its snapshot
    assert env.episode_length_buf[[0, 1]].tolist() == [0, 0]


def test_a_step_with_resets_of_both_world_types_waits_a_bounded_number_of_times(teacher_env):
    """Resets split the worlds by terrain type and log per type: the group sizes are read once per split
    (terrain reset, curriculum update, per-type metrics), not at every mask test and masked index."""
    env = teacher_env
    env.episode_length_buf[:] = 1
    env.step(torch.zeros(env.num_envs, env.num_actions))
    env.episode_length_buf[[0, 2]] = env.max_episode_length  # a ladder world and a rough one time out
    with HostSyncCounter() as syncs:
        _, _, dones, _ = env.step(torch.zeros(env.num_envs, env.num_actions))
    assert dones[[0, 2]].all() and not dones[[1, 3]].any()
    assert syncs.total <= MAX_SYNCS_STEP_WITH_RESETS, syncs.by_site
    generator = [n for site, n in syncs.by_site.items() if "terrain/generator.py" in site]
    assert sum(generator) <= 3, syncs.by_site  # one per split by type: reset, curriculum, metrics


def test_a_step_whose_resets_start_on_the_rungs_waits_a_bounded_number_of_times(load_script):
    """Rung starts (leg IK onto the hardest ladders) and their angle curriculum, measured by the script that
    reports a reset step's host cost."""
    script = load_script("reset_step_cost")
    curriculum, fresh = "ladder_starts.rung_angle_curriculum=True", "domain_rand.resume_previous_state_prob=0"
    out = script.main(["1.0", "--num_envs", "4", curriculum, fresh])
    assert out["resets"] == 1 and out["rung_starts"] == 1
    assert out["host_waits"] <= MAX_SYNCS_STEP_WITH_RUNG_STARTS, out["host_waits_by_site"]


def test_a_step_whose_resets_start_in_the_trap_waits_no_more_than_one_without_them(load_script):
    """Trap starts (their placement check and draw) add no host wait to a reset step: the same step with
    trap_prob 0 and 1 on level-6 ladders (open, with room for a trap start)."""
    script = load_script("reset_step_cost")
    fresh = "domain_rand.resume_previous_state_prob=0"
    waits = {}
    for prob in (0.0, 1.0):
        out = script.main(["0", "--num_envs", "4", "--level", "6", f"ladder_starts.trap_prob={prob}", fresh])
        assert out["resets"] == 1 and out["trap_starts"] == int(prob), out
        waits[prob] = out["host_waits"]
    assert waits[1.0] <= waits[0.0], waits


class _Toy:
    def outer(self, x):
        return self.inner(x) * 2  # one op here, two in inner

    def inner(self, x):
        return (x + 1).sin()


def test_the_op_census_counts_ops_by_method_inclusive_and_exclusive_and_unwraps_after():
    toy, x = _Toy(), torch.ones(3)
    with OpCensus(toy=toy) as ops:
        toy.outer(x)
        x.cos()  # outside any watched method
    assert (ops.inclusive["toy.outer"], ops.exclusive["toy.outer"]) == (3, 1)
    assert (ops.inclusive["toy.inner"], ops.exclusive["toy.inner"]) == (2, 2)
    assert ops.exclusive[OUTSIDE] == 1 and ops.total == 4
    assert [r["method"] for r in ops.table(2)] == ["toy.outer", "toy.inner"]
    assert "outer" not in vars(toy) and "inner" not in vars(toy)  # the class's methods again
    with OpCensus(toy=toy) as again:  # and a second census counts afresh
        toy.inner(x)
    assert again.total == 2


def test_the_reset_step_script_splits_its_ops_by_method(load_script):
    """--by_function: the env step holds every op of the step, its resets most of them."""
    script = load_script("reset_step_cost")
    out = script.main(["0", "--num_envs", "4", "--by_function", "8", "domain_rand.resume_previous_state_prob=0"])
    rows = {r["method"]: r for r in out["ops_by_function"]}
    assert len(out["ops_by_function"]) == 8
    assert rows["env.step"]["inclusive"] == out["dispatched_ops"]
    assert 0 < rows["env.reset_idx"]["inclusive"] < rows["env.step"]["inclusive"]
