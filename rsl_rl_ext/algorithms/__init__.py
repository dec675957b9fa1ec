"""Algorithms for rsl-rl's ``algorithm.class_name`` mechanism."""

from rsl_rl_ext.algorithms.belief_distillation import BeliefDistillation  # noqa: F401
from rsl_rl_ext.algorithms.ipo import IPO  # noqa: F401
