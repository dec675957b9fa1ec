"""Robot models: the ANYmal D builder and its foot options."""

from legged_ladder.robots.anymal_d import (  # noqa: F401
    FOOTS,
    JOINT_NAMES,
    LEGS,
    build_model,
    build_spec,
    default_joint_pos,
    register_foot,
)
