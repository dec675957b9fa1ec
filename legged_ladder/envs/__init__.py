"""Environments and the built-in task registrations."""

from legged_ladder.envs.base_config import LeggedEnvCfg, TrainCfg
from legged_ladder.envs.legged_env import LeggedEnv
from legged_ladder.utils.registry import register

register("anymal_d_rough", LeggedEnv, LeggedEnvCfg(), TrainCfg(experiment_name="anymal_d_rough"))
