"""Network models for rsl-rl's ``class_name`` mechanism."""

from rsl_rl_ext.models.student import BeliefStudentModel  # noqa: F401
from rsl_rl_ext.models.teacher import TeacherMLPModel  # noqa: F401
