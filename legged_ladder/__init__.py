"""legged_ladder: quadrupedal ladder climbing with reinforcement learning on MuJoCo-Warp.

A reproduction of "Robust Ladder Climbing with a Quadrupedal Robot" (Vogel, Baines et al., ETH RSL).
"""

__version__ = "0.1.0"


def make(task: str, num_envs: int | None = None, device: str | None = None, **kwargs):
    """A ``gymnasium.vector.VectorEnv`` of a registered task (see ``legged_ladder.gym_adapter``)."""
    from legged_ladder.gym_adapter import make as _make

    return _make(task, num_envs=num_envs, device=device, **kwargs)


def tasks() -> list[str]:
    """Names of the registered tasks."""
    from legged_ladder.utils.registry import task_names

    return task_names()
