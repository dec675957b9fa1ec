"""legged_ladder: quadrupedal ladder climbing with reinforcement learning on MuJoCo-Warp.

A reproduction of "Robust Ladder Climbing with a Quadrupedal Robot" (Vogel, Baines et al., ETH RSL).
"""

__version__ = "0.1.0"
