"""The IPO constraint costs of the ladder tasks: their names, in the column order of ``extras["costs"]``.

The one list of them: the env (``LadderEnv.constraint_costs``) computes the columns in this order and the
IPO config (``IPOAlgorithmCfg.cost_names``) takes its default from here.
"""

COST_NAMES = ("joint_position", "joint_velocity", "joint_torque")
