"""Host waits of an env step (what keeps a CUDA GPU idle while Python queues kernels), counted on CPU."""

import torch

from legged_ladder.utils.host_syncs import HostSyncCounter


def test_the_counter_names_each_kind_of_host_wait_and_passes_masked_where():
    x, mask = torch.arange(6.0), torch.tensor([True, False] * 3)
    with HostSyncCounter() as syncs:
        x.sum().item()
        if (x > 4).any():
            pass
        x[mask]
        x[mask] = 0.0
        mask.nonzero()
    assert syncs.total == 5
    assert {"aten::index (bool mask)", "aten::nonzero"} <= set(syncs.by_op)
    assert all(site.endswith(".py:" + site.rsplit(":", 1)[1]) for site in syncs.by_site)
    with HostSyncCounter() as none:
        torch.where(mask, x, -x)
        x[torch.tensor([0, 2])] = 1.0  # index tensors, not masks
    assert none.total == 0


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
