"""The interface between the sim's 400 Hz substep loop and a joint torque model."""

from __future__ import annotations

from typing import TYPE_CHECKING

import warp as wp

if TYPE_CHECKING:
    from legged_ladder.sim.simulator import Simulator


class ActuatorModel:
    """Turns joint position targets into joint torques inside the substep loop.

    ``compute`` is called once per physics substep and may only launch warp kernels (it is recorded into
    the sim's CUDA/CPU graph): it reads ``sim.wp_q_target`` and the state, and writes the joint torques
    to ``sim.data.ctrl`` (motor actuators, gear 1, in JOINT_NAMES order).
    """

    def bind(self, sim: Simulator) -> None:
        """Allocates per-world buffers once the sim knows num_envs and its device."""

    def compute(self, sim: Simulator) -> None:
        raise NotImplementedError

    def reset(self, sim: Simulator, mask: wp.array) -> None:
        """Clears the state (histories) of the worlds where ``mask`` is true; recorded in the reset graph."""
