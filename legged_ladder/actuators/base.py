"""The interface between the sim's 400 Hz substep loop and a joint torque model."""

from __future__ import annotations

from typing import TYPE_CHECKING

import warp as wp

if TYPE_CHECKING:
    from legged_ladder.sim.simulator import Simulator


@wp.func
def record_demand(tau: float, first_substep: int, peak: wp.array2d[float], w: int, j: int):
    """Keeps the largest |tau| a joint demanded over the policy step's substeps (before the drive's clip)."""
    if first_substep != 0:
        peak[w, j] = wp.abs(tau)
    else:
        peak[w, j] = wp.max(peak[w, j], wp.abs(tau))


class ActuatorModel:
    """Turns joint position targets into joint torques inside the substep loop.

    ``compute`` is called once per physics substep and may only launch warp kernels (it is recorded into
    the sim's CUDA/CPU graph): it reads ``sim.wp_q_target`` and the state, writes the joint torques
    to ``sim.data.ctrl`` (motor actuators, gear 1, in JOINT_NAMES order), clipped to the drive's limit,
    and records with ``record_demand`` the torque it asked for before that clip: ``peak_demand``
    ([num_envs, nu], Nm) is the largest of the last policy step's substeps (the torque-limit cost reads it).
    """

    def bind(self, sim: Simulator) -> None:
        """Allocates per-world buffers once the sim knows num_envs and its device (subclasses call it)."""
        self.wp_peak_demand = wp.zeros((sim.num_envs, sim.nu), dtype=float, device=sim.wp_device)
        self.peak_demand = wp.to_torch(self.wp_peak_demand)

    def compute(self, sim: Simulator, substep: int) -> None:
        raise NotImplementedError

    def reset(self, sim: Simulator, mask: wp.array) -> None:
        """Clears the state (histories) of the worlds where ``mask`` is true; recorded in the reset graph."""
