"""Host cost of one ladder_teacher step in which a quarter of the ladder worlds reset (CPU): the host waits
(HostSyncCounter, what stalls a GPU) and the ATen ops the torch profiler counts (nested ones included).

    OMP_NUM_THREADS=1 python scripts/reset_step_cost.py OPEN_PROB [--num_envs 64] [--level L] [--by_function N]
        [section.key=value ...]

OPEN_PROB is the share of those resets that start mid-climb (rung starts, pocket holds, the hardest ladders);
``--level`` puts every world on that curriculum level first (e.g. open ladders for trap starts);
``--by_function N`` runs one more such step under ``OpCensus`` and prints the N env, terrain, ladder and sim
methods that dispatched the most ops (inclusive, exclusive), so that a cut of the host's launches starts where
they are.
"""

import argparse

import torch
from torch.profiler import ProfilerActivity, profile

from legged_ladder.envs import bench
from legged_ladder.utils.host_syncs import HostSyncCounter
from legged_ladder.utils.op_census import OpCensus


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("open_prob", type=float)
    p.add_argument("--num_envs", type=int, default=64)
    p.add_argument("--level", type=int, help="every world's curriculum level (default: the task's initial ones)")
    p.add_argument("--by_function", type=int, metavar="N", help="also print the N methods dispatching the most ops")
    p.add_argument("overrides", nargs="*", metavar="section.key=value")
    a = p.parse_intermixed_args(argv)
    if a.by_function is not None and a.by_function < 1:
        p.error(f"--by_function takes how many methods to list (>= 1), got {a.by_function}")
    overrides = [
        f"ladder_starts.open_prob={a.open_prob}",
        "ladder_starts.rung_hold=pocket",
        "ladder_starts.rung_progress=1",
        "ladder_starts.rung_knees=mixed",
        "terrain.ladder_fraction=1.0",
        *a.overrides,
    ]
    env, _, _ = bench.build("ladder_teacher", a.num_envs, "cpu", overrides)
    act, resets = torch.zeros(env.num_envs, env.num_actions), a.num_envs // 4
    if a.level is not None:
        env.terrain.curriculum.level[:] = a.level

    def time_out_a_quarter():  # the next step resets the first quarter of the worlds, and only them
        env.episode_length_buf[:] = 1
        env.episode_length_buf[:resets] = env.max_episode_length

    for _ in range(2):  # the first resets warm the caches up
        time_out_a_quarter()
        env.step(act)
    time_out_a_quarter()
    with HostSyncCounter() as syncs, profile(activities=[ProfilerActivity.CPU]) as prof:
        env.step(act)
    ops = sum(e.count for e in prof.key_averages() if e.key.startswith("aten::"))
    rung_starts, trap_starts = int(env.started_on_rungs[:resets].sum()), int(env.started_in_trap[:resets].sum())
    out = {"overrides": overrides, "resets": resets, "rung_starts": rung_starts, "trap_starts": trap_starts}
    out |= {"host_waits": syncs.total, "host_waits_by_site": syncs.by_site, "aten_ops": ops}
    if a.by_function is not None:
        time_out_a_quarter()
        terrain = env.terrain
        with OpCensus(env=env, terrain=terrain, ladder=terrain.ladder, sim=env.sim) as census:
            env.step(act)
        out |= {"dispatched_ops": census.total, "ops_by_function": census.table(a.by_function)}
        print(f"ops dispatched in a step with {resets} resets: {census.total} (inclusive, exclusive, method)")
        for row in out["ops_by_function"]:
            print(f"{row['inclusive']:6d} {row['exclusive']:6d}  {row['method']}")
    print(out)
    return out


if __name__ == "__main__":
    main()
