"""The MDP's terms as functions of the env's state: rewards (Table I), observation terms, constraint costs."""

from legged_ladder.envs.mdp import costs, observations, rewards
from legged_ladder.envs.mdp.costs import COST_NAMES
from legged_ladder.envs.mdp.observations import OBSERVATIONS
from legged_ladder.envs.mdp.rewards import REWARDS

__all__ = ["COST_NAMES", "OBSERVATIONS", "REWARDS", "costs", "observations", "rewards"]
