"""Environments and the built-in task registrations."""

from legged_ladder.envs.base_config import AssetSection, LeggedEnvCfg, TrainCfg
from legged_ladder.envs.ladder_config import LadderEnvCfg, teacher_train_cfg
from legged_ladder.envs.ladder_env import LadderEnv
from legged_ladder.envs.legged_env import LeggedEnv
from legged_ladder.envs.student_config import StudentLadderEnvCfg, student_train_cfg
from legged_ladder.envs.student_env import StudentLadderEnv
from legged_ladder.utils.registry import register

register("anymal_d_rough", LeggedEnv, LeggedEnvCfg(), TrainCfg(experiment_name="anymal_d_rough"))
register("ladder_teacher", LadderEnv, LadderEnvCfg(), teacher_train_cfg("ladder_teacher"))
register(
    "ladder_teacher_ball",
    LadderEnv,
    LadderEnvCfg(asset=AssetSection(foot="ball")),
    teacher_train_cfg("ladder_teacher_ball"),
)
register(
    "ladder_student",
    StudentLadderEnv,
    StudentLadderEnvCfg(),
    student_train_cfg("ladder_student", "resources/policies/ladder_teacher/latest.pt"),
)
register(
    "ladder_student_ball",
    StudentLadderEnv,
    StudentLadderEnvCfg(asset=AssetSection(foot="ball")),
    student_train_cfg("ladder_student_ball", "resources/policies/ladder_teacher_ball/latest.pt"),
)
