"""The paper's teacher: privileged observations, Table I rewards, joint limits by IPO.

ladder_teacher       hooked feet (the paper's robot)
ladder_teacher_ball  ANYmal's ball feet (the paper's baseline foot)
ladder_teacher_ppo   hooked feet, plain PPO with the constraint costs as a reward penalty (``joint_limits``)
"""

from legged_ladder.envs import LadderEnv, LadderEnvCfg
from legged_ladder.envs.base_config import AlgorithmCfg, AssetSection
from legged_ladder.envs.ladder_config import teacher_train_cfg
from legged_ladder.utils.registry import register

PPO_PENALTY_SCALE = -1.0  # joint_limits reward scale of the PPO + reward-penalty baseline


def ppo_baseline_cfgs(experiment: str) -> tuple[LadderEnvCfg, object]:
    """The teacher's configs with PPO in place of IPO (same hyperparameters) and the costs as a penalty."""
    env_cfg, train_cfg = LadderEnvCfg(), teacher_train_cfg(experiment)
    same = {f: getattr(train_cfg.algorithm, f) for f in AlgorithmCfg.__dataclass_fields__ if f != "class_name"}
    train_cfg.algorithm = AlgorithmCfg(**same)
    env_cfg.rewards.scales.joint_limits = PPO_PENALTY_SCALE
    return env_cfg, train_cfg


register("ladder_teacher", LadderEnv, LadderEnvCfg(), teacher_train_cfg("ladder_teacher"))
register(
    "ladder_teacher_ball",
    LadderEnv,
    LadderEnvCfg(asset=AssetSection(foot="ball")),
    teacher_train_cfg("ladder_teacher_ball"),
)
register("ladder_teacher_ppo", LadderEnv, *ppo_baseline_cfgs("ladder_teacher_ppo"))
