"""The actuator network (Hwangbo et al. 2019) and its use in the sim's 400 Hz substep loop.

Inputs: joint position error (q* - q) and joint velocity at t, t - 0.01 s and t - 0.02 s (4 and 8 steps
of the 400 Hz loop back); 3 hidden layers of 32 units with softsign; output: joint torque (Nm). In the
sim a warp kernel runs the net for every world and joint inside the captured substep graph, keeping a
9-sample history per joint that is cleared when a world resets.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
import torch.nn as nn
import warp as wp

from legged_ladder.actuators.base import ActuatorModel, record_demand
from legged_ladder.robots import anymal_d

HISTORY_OFFSETS = (0, 4, 8)  # samples back at 400 Hz: t, t - 0.01 s, t - 0.02 s
HISTORY_LEN = HISTORY_OFFSETS[-1] + 1
HIDDEN = 32
NET_DIR = Path(__file__).resolve().parents[2] / "resources" / "actuator_nets"
DEFAULT_NET = NET_DIR / "anymal_d_sea.pt"


class ActuatorNet(nn.Module):
    """MLP on [err(t), err(t-0.01), err(t-0.02), vel(t), vel(t-0.01), vel(t-0.02)] (scaled) -> torque."""

    def __init__(self, err_scale: float = 1.0, vel_scale: float = 0.1, torque_scale: float = 40.0):
        super().__init__()
        self.layers = nn.Sequential(
            nn.Linear(6, HIDDEN),
            nn.Softsign(),
            nn.Linear(HIDDEN, HIDDEN),
            nn.Softsign(),
            nn.Linear(HIDDEN, HIDDEN),
            nn.Softsign(),
            nn.Linear(HIDDEN, 1),
        )
        self.register_buffer("scales", torch.tensor([err_scale, vel_scale, torque_scale]))

    def forward(self, err_hist: torch.Tensor, vel_hist: torch.Tensor) -> torch.Tensor:
        """err_hist, vel_hist: [..., 3] at t, t-0.01, t-0.02 s -> torque [...] (Nm)."""
        x = torch.cat([err_hist * self.scales[0], vel_hist * self.scales[1]], -1)
        return self.layers(x).squeeze(-1) * self.scales[2]


def load_net(path: str | Path = DEFAULT_NET) -> ActuatorNet:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"actuator net {path} not found; fit one with python -m legged_ladder.actuators.train")
    state = torch.load(path, map_location="cpu", weights_only=True)
    net = ActuatorNet()
    net.load_state_dict(state)
    return net.eval()


@wp.func
def _softsign(x: float) -> float:
    return x / (1.0 + wp.abs(x))


_vec32 = wp.types.vector(length=HIDDEN, dtype=float)


@wp.func
def _hidden_layer(w: wp.array2d[float], b: wp.array[float], x: _vec32) -> _vec32:
    """softsign(W x + b) for a 32 -> 32 layer."""
    h = _vec32()
    for o in range(HIDDEN):
        s = b[o]
        for i in range(HIDDEN):
            s += w[o, i] * x[i]
        h[o] = _softsign(s)
    return h


@wp.kernel
def _net_torque_kernel(
    qpos: wp.array2d[float],
    qvel: wp.array2d[float],
    q_target: wp.array2d[float],
    qadr: int,
    vadr: int,
    w0: wp.array2d[float],
    b0: wp.array[float],
    w1: wp.array2d[float],
    b1: wp.array[float],
    w2: wp.array2d[float],
    b2: wp.array[float],
    w3: wp.array2d[float],
    b3: wp.array[float],
    scales: wp.array[float],
    torque_limit: float,
    first_substep: int,
    err_hist: wp.array3d[float],
    vel_hist: wp.array3d[float],
    ctrl: wp.array2d[float],
    peak_demand: wp.array2d[float],
):
    w, j = wp.tid()
    # shift the 400 Hz history (index 0 = now) and insert the current sample
    for k in range(8, 0, -1):
        err_hist[w, j, k] = err_hist[w, j, k - 1]
        vel_hist[w, j, k] = vel_hist[w, j, k - 1]
    err_hist[w, j, 0] = q_target[w, j] - qpos[w, qadr + j]
    vel_hist[w, j, 0] = qvel[w, vadr + j]
    x = wp.vector(dtype=float, length=6)
    x[0] = err_hist[w, j, 0] * scales[0]
    x[1] = err_hist[w, j, 4] * scales[0]
    x[2] = err_hist[w, j, 8] * scales[0]
    x[3] = vel_hist[w, j, 0] * scales[1]
    x[4] = vel_hist[w, j, 4] * scales[1]
    x[5] = vel_hist[w, j, 8] * scales[1]
    h0 = _vec32()
    for o in range(HIDDEN):
        s = b0[o]
        for i in range(6):
            s += w0[o, i] * x[i]
        h0[o] = _softsign(s)
    h2 = _hidden_layer(w2, b2, _hidden_layer(w1, b1, h0))
    out = b3[0]
    for i in range(HIDDEN):
        out += w3[0, i] * h2[i]
    tau = out * scales[2]
    ctrl[w, j] = wp.clamp(tau, -torque_limit, torque_limit)
    record_demand(tau, first_substep, peak_demand, w, j)


@wp.kernel
def _reset_history_kernel(mask: wp.array[bool], err_hist: wp.array3d[float], vel_hist: wp.array3d[float]):
    w, j, k = wp.tid()
    if mask[w]:
        err_hist[w, j, k] = 0.0
        vel_hist[w, j, k] = 0.0


class NetActuator(ActuatorModel):
    """Joint torques from the actuator network, computed in a warp kernel inside the substep graph."""

    def __init__(self, path: str | Path = DEFAULT_NET, torque_limit_nm: float = anymal_d.TORQUE_LIMIT_NM):
        self.net = load_net(path)
        self.torque_limit = float(torque_limit_nm)

    def bind(self, sim) -> None:
        super().bind(sim)
        dev = sim.wp_device
        layers = [m for m in self.net.layers if isinstance(m, nn.Linear)]
        self._params = []
        for layer in layers:
            self._params.append(wp.array(layer.weight.detach().numpy().astype(np.float32), dtype=float, device=dev))
            self._params.append(wp.array(layer.bias.detach().numpy().astype(np.float32), dtype=float, device=dev))
        self._scales = wp.array(self.net.scales.numpy().astype(np.float32), dtype=float, device=dev)
        shape = (sim.num_envs, sim.nu, HISTORY_LEN)
        self.wp_err_hist = wp.zeros(shape, dtype=float, device=dev)
        self.wp_vel_hist = wp.zeros(shape, dtype=float, device=dev)
        self.err_hist, self.vel_hist = wp.to_torch(self.wp_err_hist), wp.to_torch(self.wp_vel_hist)

    def compute(self, sim, substep: int) -> None:
        wp.launch(
            _net_torque_kernel,
            dim=(sim.num_envs, sim.nu),
            inputs=[
                sim.data.qpos,
                sim.data.qvel,
                sim.wp_q_target,
                sim.joint_qadr,
                sim.joint_vadr,
                *self._params,
                self._scales,
                self.torque_limit,
                int(substep == 0),
                self.wp_err_hist,
                self.wp_vel_hist,
            ],
            outputs=[sim.data.ctrl, self.wp_peak_demand],
            device=sim.wp_device,
        )

    def reset(self, sim, mask) -> None:
        wp.launch(
            _reset_history_kernel,
            dim=(sim.num_envs, sim.nu, HISTORY_LEN),
            inputs=[mask, self.wp_err_hist, self.wp_vel_hist],
            device=sim.wp_device,
        )
