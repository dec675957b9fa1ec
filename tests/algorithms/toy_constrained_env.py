"""A vectorized toy problem for constrained RL: the reward grows with the action, the constraint caps it.

Each env chooses a scalar action a; reward r = clip(a, -2, 2) and cost c = max(0, a - 0.5) per step.
The unconstrained optimum (a = 2) costs 1.5 per step; a policy that honours a cost near 0 must keep
a <= 0.5. Episodes last ``horizon`` steps; the observation is the time within the episode.
"""

import torch
from tensordict import TensorDict


class ToyConstrainedEnv:
    def __init__(self, num_envs: int = 64, horizon: int = 16, device: str = "cpu"):
        self.num_envs, self.num_actions, self.device = num_envs, 1, device
        self.max_episode_length = horizon
        self.episode_length_buf = torch.zeros(num_envs, dtype=torch.long)
        self.cfg = {}

    def _obs(self):
        t = (self.episode_length_buf.float() / self.max_episode_length)[:, None]
        return TensorDict({"policy": torch.cat([t, torch.ones_like(t)], -1)}, batch_size=[self.num_envs])

    def get_observations(self):
        return self._obs()

    def step(self, actions):
        a = actions[:, 0]
        reward = a.clamp(-2.0, 2.0)
        cost = (a - 0.5).clamp(min=0.0)[:, None]
        self.episode_length_buf += 1
        done = self.episode_length_buf >= self.max_episode_length
        self.episode_length_buf[done] = 0
        extras = {"time_outs": done.clone(), "costs": cost, "log": {"/toy/cost": cost.mean()}}
        return self._obs(), reward, done, extras


def runner_cfg(algorithm: str, iterations_seed: int = 0) -> dict:
    alg = {
        "class_name": algorithm,
        "num_learning_epochs": 4,
        "num_mini_batches": 2,
        "learning_rate": 3e-3,
        "entropy_coef": 0.002,
        "schedule": "fixed",
        "desired_kl": None,
        "gamma": 0.9,
        "lam": 0.9,
    }
    if "IPO" in algorithm:
        alg.update(cost_names=["overshoot"], cost_targets=[0.02])
    model = {"class_name": "MLPModel", "hidden_dims": [32, 32], "activation": "elu", "obs_normalization": False}
    return {
        "algorithm": alg,
        "actor": {**model, "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": 0.5}},
        "critic": dict(model),
        "obs_groups": {"actor": ["policy"], "critic": ["policy"]},
        "num_steps_per_env": 16,
        "save_interval": 10_000,
    }
