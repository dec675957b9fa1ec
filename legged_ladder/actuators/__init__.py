"""Joint torque models for the sim's 400 Hz substep loop: PD and the actuator network."""

from legged_ladder.actuators.base import ActuatorModel  # noqa: F401
from legged_ladder.actuators.pd import PDActuator, PDConfig  # noqa: F401
