"""Environments and their configs (the tasks built from them register in legged_ladder/tasks/)."""

from legged_ladder.envs.base_config import LeggedEnvCfg, TrainCfg
from legged_ladder.envs.ladder_config import LadderEnvCfg, teacher_train_cfg
from legged_ladder.envs.ladder_env import LadderEnv
from legged_ladder.envs.legged_env import LeggedEnv
from legged_ladder.envs.student_config import StudentLadderEnvCfg, student_train_cfg
from legged_ladder.envs.student_env import StudentLadderEnv

__all__ = [
    "LadderEnv",
    "LadderEnvCfg",
    "LeggedEnv",
    "LeggedEnvCfg",
    "StudentLadderEnv",
    "StudentLadderEnvCfg",
    "TrainCfg",
    "student_train_cfg",
    "teacher_train_cfg",
]
