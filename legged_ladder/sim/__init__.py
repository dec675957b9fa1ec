"""Simulation core: batched MuJoCo-Warp worlds, torch views, graphs, resets, overflow detection."""

from legged_ladder.sim.simulator import Health, SimConfig, Simulator, resolve_device  # noqa: F401
