"""LeggedGym-style task registry: a task name maps to an env class, an env config and a train config."""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Task:
    name: str
    env_class: Callable[..., Any]
    env_cfg: Any  # an env config dataclass instance (copied for each use)
    train_cfg: Any  # a TrainCfg dataclass instance


_TASKS: dict[str, Task] = {}


def register(name: str, env_class, env_cfg, train_cfg) -> None:
    if name in _TASKS:
        raise ValueError(f"task {name!r} is already registered")
    _TASKS[name] = Task(name, env_class, env_cfg, train_cfg)


def task_names() -> list[str]:
    _load_builtin_tasks()
    return sorted(_TASKS)


def get_task(name: str) -> Task:
    _load_builtin_tasks()
    if name not in _TASKS:
        raise KeyError(f"unknown task {name!r}; registered tasks: {', '.join(sorted(_TASKS))}")
    return _TASKS[name]


def get_cfgs(name: str):
    """Fresh copies of the task's (env_cfg, train_cfg), safe to modify."""
    task = get_task(name)
    return copy.deepcopy(task.env_cfg), copy.deepcopy(task.train_cfg)


def make_env(name: str, env_cfg=None, **overrides):
    """Builds the task's env from ``env_cfg`` (default: the registered one); ``num_envs``/``device`` override."""
    task = get_task(name)
    env_cfg = copy.deepcopy(task.env_cfg) if env_cfg is None else env_cfg
    for key in ("num_envs", "device", "seed"):
        value = overrides.pop(key, None)
        if value is not None:
            setattr(env_cfg.sim if key == "device" else env_cfg.env, key, value)
    if overrides:
        raise TypeError(f"make_env got unexpected arguments {sorted(overrides)}")
    return task.env_class(env_cfg)


def make_runner(env, train_cfg, log_dir: str | None):
    """The rsl-rl runner of ``train_cfg`` for ``env`` (both checkpoint the env's curriculum state): an
    OnPolicyRunner, or for a student config (one with a ``student`` model) a DistillationRunner."""
    from legged_ladder.utils.config import to_dict
    from rsl_rl_ext.runners import EnvStateDistillationRunner, EnvStateOnPolicyRunner

    cfg = train_cfg.to_rsl_rl() if hasattr(train_cfg, "to_rsl_rl") else to_dict(train_cfg)
    runner = EnvStateDistillationRunner if is_student(train_cfg) else EnvStateOnPolicyRunner
    return runner(env, cfg, log_dir=log_dir, device=str(env.device))


def is_student(train_cfg) -> bool:
    """A distillation config: a student model (and the teacher checkpoint it learns from)."""
    return hasattr(train_cfg, "student")


def _load_builtin_tasks() -> None:
    import legged_ladder.tasks  # noqa: F401  (registers the built-in tasks)
