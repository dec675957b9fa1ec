"""The built-in tasks: each module declares its configs and registers its tasks (one name per variant)."""

from legged_ladder.tasks import anymal_d_rough, ladder_student, ladder_teacher  # noqa: F401  (they register)
