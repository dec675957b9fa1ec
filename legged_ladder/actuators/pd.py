"""PD joint controller: tau = kp (q* - q) - kd qd, clipped to the drive's torque limit."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

from legged_ladder.actuators.base import ActuatorModel, record_demand
from legged_ladder.robots import anymal_d


@wp.kernel
def _pd_torque_kernel(
    qpos: wp.array2d[float],
    qvel: wp.array2d[float],
    q_target: wp.array2d[float],
    kp: wp.array2d[float],
    kd: wp.array2d[float],
    torque_limit: float,
    qadr: int,
    vadr: int,
    first_substep: int,
    ctrl: wp.array2d[float],
    peak_demand: wp.array2d[float],
):
    w, j = wp.tid()
    tau = kp[w, j] * (q_target[w, j] - qpos[w, qadr + j]) - kd[w, j] * qvel[w, vadr + j]
    ctrl[w, j] = wp.clamp(tau, -torque_limit, torque_limit)
    record_demand(tau, first_substep, peak_demand, w, j)


@dataclass
class PDConfig:
    stiffness_nm_per_rad: float = anymal_d.PD_STIFFNESS_NM_PER_RAD
    damping_nms_per_rad: float = anymal_d.PD_DAMPING_NMS_PER_RAD
    torque_limit_nm: float = anymal_d.TORQUE_LIMIT_NM


class PDActuator(ActuatorModel):
    """Per-world, per-joint gains (``kp``, ``kd`` as [num_envs, 12] torch views) so they can be randomized."""

    def __init__(self, cfg: PDConfig | None = None):
        self.cfg = cfg or PDConfig()

    def bind(self, sim) -> None:
        super().bind(sim)
        n, nu = sim.num_envs, sim.nu
        self.wp_kp = wp.array(np.full((n, nu), self.cfg.stiffness_nm_per_rad), dtype=float, device=sim.wp_device)
        self.wp_kd = wp.array(np.full((n, nu), self.cfg.damping_nms_per_rad), dtype=float, device=sim.wp_device)
        self.kp, self.kd = wp.to_torch(self.wp_kp), wp.to_torch(self.wp_kd)

    def compute(self, sim, substep: int) -> None:
        wp.launch(
            _pd_torque_kernel,
            dim=(sim.num_envs, sim.nu),
            inputs=[
                sim.data.qpos,
                sim.data.qvel,
                sim.wp_q_target,
                self.wp_kp,
                self.wp_kd,
                float(self.cfg.torque_limit_nm),
                sim.joint_qadr,
                sim.joint_vadr,
                int(substep == 0),
            ],
            outputs=[sim.data.ctrl, self.wp_peak_demand],
            device=sim.wp_device,
        )
