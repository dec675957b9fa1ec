"""A documented reference model of an ANYmal-like series-elastic drive, the stand-in for real actuator data.

No ANYmal D actuator logs are public. This model produces the torque a position-controlled SEA delivers,
and the actuator network (Hwangbo et al. 2019) is fitted to it; refit the net from real logs with
``python -m legged_ladder.actuators.train --log``.

Per joint, at the 400 Hz control rate with ``substeps`` internal Euler steps:
  1. joint-level PD (the robot's 400 Hz loop): tau_des = kp (q* - q) - kd qd, kp = 80 Nm/rad, kd = 2 Nm s/rad;
  2. torque tracking of the motor: first-order lag, bandwidth ``motor_bandwidth_hz`` (assumed 60 Hz:
     the current loop is much faster, the gearbox/friction make the delivered torque lag);
  3. torque-speed limit: |tau_m| <= 80 Nm up to ``knee_speed_rad_s`` and falling linearly to 0 at the
     8.5 rad/s drive limit (back-EMF: assumed knee at 6 rad/s);
  4. the series spring: the output torque follows the motor torque as a damped second-order system,
     natural frequency ``spring_hz`` (assumed 35 Hz: spring 300 Nm/rad against the reflected rotor
     inertia) and damping ratio ``spring_damping`` (assumed 0.6);
  5. Coulomb friction of the gearbox ``friction_nm`` (assumed 0.8 Nm) against the joint speed.
Sources: 80 Nm peak torque and 8.5 rad/s from ANYbotics' published drive figures; the PD gains from the
public legged_gym ANYmal config; every other figure is an assumption, chosen for a plausible drive.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from legged_ladder.robots import anymal_d


@dataclass
class ReferenceDriveParams:
    kp_nm_per_rad: float = anymal_d.PD_STIFFNESS_NM_PER_RAD
    kd_nms_per_rad: float = anymal_d.PD_DAMPING_NMS_PER_RAD
    torque_limit_nm: float = anymal_d.TORQUE_LIMIT_NM
    velocity_limit_rad_s: float = anymal_d.VELOCITY_LIMIT_RAD_S
    knee_speed_rad_s: float = 6.0
    motor_bandwidth_hz: float = 60.0
    spring_hz: float = 35.0
    spring_damping: float = 0.6
    friction_nm: float = 0.8
    dt_s: float = 0.0025  # the 400 Hz control period
    substeps: int = 8


class ReferenceDrive:
    """Batched drive state (any leading shape); ``step(q_target, q, qd)`` returns the output torque."""

    def __init__(self, shape, params: ReferenceDriveParams | None = None, device="cpu"):
        self.p = params or ReferenceDriveParams()
        self.tau_m = torch.zeros(shape, device=device)
        self.tau = torch.zeros(shape, device=device)
        self.tau_dot = torch.zeros(shape, device=device)

    def torque_capacity(self, qd: torch.Tensor) -> torch.Tensor:
        p = self.p
        frac = ((p.velocity_limit_rad_s - qd.abs()) / (p.velocity_limit_rad_s - p.knee_speed_rad_s)).clamp(0.0, 1.0)
        return p.torque_limit_nm * frac

    def step(self, q_target: torch.Tensor, q: torch.Tensor, qd: torch.Tensor) -> torch.Tensor:
        p = self.p
        h = p.dt_s / p.substeps
        wb = 2 * math.pi * p.motor_bandwidth_hz
        ws = 2 * math.pi * p.spring_hz
        tau_des = p.kp_nm_per_rad * (q_target - q) - p.kd_nms_per_rad * qd
        cap = self.torque_capacity(qd)
        for _ in range(p.substeps):
            self.tau_m = self.tau_m + h * wb * (tau_des - self.tau_m)
            self.tau_m = torch.maximum(torch.minimum(self.tau_m, cap), -cap)
            acc = ws * ws * (self.tau_m - self.tau) - 2 * p.spring_damping * ws * self.tau_dot
            self.tau_dot = self.tau_dot + h * acc
            self.tau = self.tau + h * self.tau_dot
        return self.tau - p.friction_nm * torch.tanh(qd / 0.05)
