"""The paper's student: a recurrent belief encoder on noisy onboard observations, distilled from the teacher
of the same foot (its checkpoint under resources/policies/)."""

from legged_ladder.envs import StudentLadderEnv, StudentLadderEnvCfg, student_train_cfg
from legged_ladder.envs.base_config import AssetSection
from legged_ladder.utils.registry import register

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
