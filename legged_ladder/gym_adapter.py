"""A gymnasium VectorEnv view of a legged_ladder task, for users of other RL libraries.

Observations are the task's "policy" group (or another group) as float32 numpy arrays; episodes reset
automatically inside ``step`` (gymnasium's same-step autoreset: the returned observation of a finished
env is the first of its next episode, its last one is ``info["final_obs"]`` where ``info["_final_obs"]``).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch

from legged_ladder.robots import anymal_d


class LeggedLadderVectorEnv(gym.vector.VectorEnv):
    metadata = {"autoreset_mode": gym.vector.AutoresetMode.SAME_STEP}

    def __init__(self, env, obs_group: str = "policy"):
        self.env = env
        obs = env.get_observations()
        if obs_group not in obs.keys():
            raise KeyError(f"unknown observation group {obs_group!r}; the env has {list(obs.keys())}")
        self.obs_group = obs_group
        self.num_envs = env.num_envs
        env.keep_final_observations = True
        dim = obs[obs_group].shape[-1]
        clip_o, clip_a = env.cfg.normalization.clip_observations, env.cfg.normalization.clip_actions
        self.single_observation_space = gym.spaces.Box(-clip_o, clip_o, (dim,), np.float32)
        # actions whose joint targets q* = q_default + action_scale * a stay inside the soft joint ranges
        # (larger ones are accepted and clipped at +-clip_actions, but sample() should give sane targets)
        c = getattr(env.cfg, "constraints", None)
        lower, upper = anymal_d.soft_joint_limits(*((c.joint_pos_lower_rad, c.joint_pos_upper_rad) if c else ()))
        default, scale = anymal_d.default_joint_pos(), env.cfg.control.action_scale
        low = np.clip((lower - default) / scale, -clip_a, clip_a).astype(np.float32)
        high = np.clip((upper - default) / scale, -clip_a, clip_a).astype(np.float32)
        self.single_action_space = gym.spaces.Box(low, high, (env.num_actions,), np.float32)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, self.num_envs)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, self.num_envs)

    def _obs(self, obs) -> np.ndarray:
        return obs[self.obs_group].detach().cpu().numpy().astype(np.float32)

    def reset(self, *, seed=None, options=None):
        if seed is not None:  # every generator of the env's episodes: spawns, goals, terrain, noise
            self.env.gen.manual_seed(int(seed))
            self.env.terrain.gen.manual_seed(int(seed) + 1)
            self.action_space.seed(int(seed))
        self.env.reset_worlds(torch.arange(self.num_envs, device=self.env.device))
        return self._obs(self.env.get_observations()), {}

    def step(self, actions):
        actions = torch.as_tensor(np.asarray(actions), dtype=torch.float32, device=self.env.device)
        if tuple(actions.shape) != self.action_space.shape:
            raise ValueError(f"actions must have shape {self.action_space.shape}, got {tuple(actions.shape)}")
        obs, rew, dones, extras = self.env.step(actions)
        time_outs = extras["time_outs"]
        terminated = (dones & ~time_outs).cpu().numpy()
        truncated = time_outs.cpu().numpy()
        info = {k: float(v) for k, v in extras.get("log", {}).items()}
        done = dones.cpu().numpy()
        if done.any():
            info["final_obs"] = self._obs(extras["final_obs"])
            info["_final_obs"] = done
        return self._obs(obs), rew.cpu().numpy(), terminated, truncated, info


def make(
    task: str, num_envs: int | None = None, device: str | None = None, obs_group: str = "policy", **cfg_overrides
) -> LeggedLadderVectorEnv:
    """``legged_ladder.make("anymal_d_rough", num_envs=64)``; keyword overrides like ``rewards__scales__joints=0``
    set config entries (double underscores between sections)."""
    from legged_ladder.utils.config import apply_override
    from legged_ladder.utils.registry import get_cfgs, make_env

    env_cfg, _ = get_cfgs(task)
    for key, value in cfg_overrides.items():
        apply_override(env_cfg, key.replace("__", "."), value)
    return LeggedLadderVectorEnv(make_env(task, env_cfg, num_envs=num_envs, device=device), obs_group)
