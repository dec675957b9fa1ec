"""Domain randomization of the legged envs, all in one place (config: ``DomainRandSection``).

Once at start-up: per-world foot friction and added base mass. Per episode: constant external wrenches on
the base and forces on the feet, velocity noise when a world resumes from its snapshot. During episodes:
legged_gym's periodic pushes. Every draw uses the env's generator (reproducible per seed).
"""

from __future__ import annotations

import torch


def _uniform(env, *shape) -> torch.Tensor:
    return torch.rand(*shape, device=env.device, generator=env.gen)


def _symmetric(env, *shape) -> torch.Tensor:
    """U(-1, 1) draws."""
    return _uniform(env, *shape) * 2 - 1


def randomize_model_params(env) -> None:
    """Per-world foot friction (one coefficient for the four feet) and added base mass, as legged_gym."""
    dr, n = env.cfg.domain_rand, env.num_envs
    friction = env.sim.model_field("geom_friction")
    if dr.randomize_friction:
        lo, hi = dr.friction_range
        mu = lo + (hi - lo) * _uniform(env, n, 1).expand(n, 4)
        env.foot_friction[:] = mu
        for j, gid in enumerate(env.foot_geom_ids):
            friction[:, gid, 0] = mu[:, env.foot_geom_body[j]]
        # MuJoCo takes the larger friction of a geom pair: terrain geoms carry the lowest value so that the
        # foot's coefficient decides
        terrain_geoms = [i for i in range(env.mjm.ngeom) if env.mjm.geom_bodyid[i] == 0]
        friction[:, terrain_geoms, 0] = lo
    if dr.randomize_base_mass:
        lo, hi = dr.added_mass_range_kg
        env.added_base_mass[:] = lo + (hi - lo) * _uniform(env, n)
        env.sim.model_field("body_mass")[:, env.base_id] += env.added_base_mass
        env.sim.set_const()


def sample_external_wrenches(env, env_ids: torch.Tensor) -> None:
    """New episodes: a constant wrench on the base and a force on each foot, uniform within the config's bounds."""
    dr, m = env.cfg.domain_rand, len(env_ids)
    env.external_wrench_base[env_ids, :3] = dr.external_force_base_n * _symmetric(env, m, 3)
    env.external_wrench_base[env_ids, 3:] = dr.external_torque_base_nm * _symmetric(env, m, 3)
    env.external_force_feet[env_ids] = dr.external_force_feet_n * _symmetric(env, m, 4, 3)


def apply_external_wrenches(env) -> None:
    """Writes the episode's wrenches into the sim's applied forces (world frame) before each step."""
    xfrc = env.sim.xfrc_applied
    xfrc[:, env.base_id] = env.external_wrench_base
    xfrc[:, env.foot_ids, :3] = env.external_force_feet


def push_robots(env) -> None:
    """Every push_interval_s: a random horizontal base velocity kick of up to max_push_vel_m_s."""
    dr = env.cfg.domain_rand
    if not dr.push_robots:
        return
    interval = max(1, int(round(dr.push_interval_s / env.dt)))
    push = (env.episode_length_buf % interval) == 0
    kick = _symmetric(env, env.num_envs, 2) * dr.max_push_vel_m_s
    env.sim.qvel[:, :2] += kick * push[:, None]


def perturb_resumed_velocities(env, qvel: torch.Tensor) -> None:
    """Snapshot resumes: noise on the base linear and joint velocities (in place) so that a resumed
    episode does not replay the snapshot."""
    dr, m = env.cfg.domain_rand, len(qvel)
    qvel[:, :3] += dr.resume_lin_vel_noise_m_s * _symmetric(env, m, 3)
    qvel[:, 6:] += dr.resume_joint_vel_noise_rad_s * _symmetric(env, m, 12)
