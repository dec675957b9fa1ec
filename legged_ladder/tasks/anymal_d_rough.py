"""anymal_d_rough: goal reaching on the rough-terrain curriculum (ball feet, PPO), the base of the ladder tasks."""

from legged_ladder.envs import LeggedEnv, LeggedEnvCfg, TrainCfg
from legged_ladder.utils.registry import register

register("anymal_d_rough", LeggedEnv, LeggedEnvCfg(), TrainCfg(experiment_name="anymal_d_rough"))
