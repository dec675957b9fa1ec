"""Fit the actuator network to the reference drive model (default) or to a log of real joint data.

    python -m legged_ladder.actuators.train                         # reference model -> resources/actuator_nets/
    python -m legged_ladder.actuators.train --log joints.csv --out my_net.pt

Log format: CSV with the header ``sequence,joint_pos_error,joint_vel,torque`` (rad, rad/s, Nm), one row per
400 Hz sample, rows of a sequence in time order (a sequence: one joint's continuous recording). Prints
the validation error and writes a PNG of predicted vs. true torque next to the net.
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np
import torch

from legged_ladder.actuators.net import DEFAULT_NET, HISTORY_OFFSETS, ActuatorNet
from legged_ladder.actuators.reference import ReferenceDrive, ReferenceDriveParams

LOG_COLUMNS = ("sequence", "joint_pos_error", "joint_vel", "torque")


def excitation_data(
    num_sequences: int = 256, seconds: float = 8.0, seed: int = 0, params: ReferenceDriveParams | None = None
) -> dict[str, torch.Tensor]:
    """Drives the reference model on a 1-DoF bench (random load inertia, gravity-like load, damping)
    with random multisine + step targets; returns [S, T] arrays of position error, velocity, torque."""
    p = params or ReferenceDriveParams()
    g = torch.Generator().manual_seed(seed)
    u = lambda *s: torch.rand(*s, generator=g)
    s, t_len = num_sequences, int(seconds / p.dt_s)
    inertia = 0.05 + 0.45 * u(s)  # kg m^2 seen by the joint
    gravity = 20.0 * u(s)  # Nm: m g l of the load
    damping = 0.5 * u(s)
    freqs = 0.2 + 4.8 * u(s, 4)
    amps = (0.05 + 0.55 * u(s, 4)) / 2
    phases = 2 * math.pi * u(s, 4)
    step_times = (u(s, 6) * t_len).long()
    step_sizes = (u(s, 6) * 2 - 1) * 0.4
    drive = ReferenceDrive((s,), p)
    q, qd = (u(s) * 2 - 1) * 0.5, torch.zeros(s)
    err, vel, tau = torch.zeros(s, t_len), torch.zeros(s, t_len), torch.zeros(s, t_len)
    offset = torch.zeros(s)
    for t in range(t_len):
        time = t * p.dt_s
        offset = offset + (step_sizes * (step_times == t).float()).sum(-1)
        q_target = (amps * torch.sin(2 * math.pi * freqs * time + phases)).sum(-1) + offset
        torque = drive.step(q_target, q, qd)
        err[:, t], vel[:, t], tau[:, t] = q_target - q, qd, torque
        qdd = (torque - gravity * torch.sin(q) - damping * qd) / inertia
        qd = qd + p.dt_s * qdd
        q = q + p.dt_s * qd
    return {"err": err, "vel": vel, "tau": tau}


def read_log(path: str | Path) -> dict[str, torch.Tensor]:
    """Reads a joint log (see the module doc); sequences are cut to the shortest one."""
    path = Path(path)
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        missing = [c for c in LOG_COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise ValueError(
                f"log file {path} lacks columns {missing}; expected the header "
                f"{','.join(LOG_COLUMNS)} (rad, rad/s, Nm; 400 Hz rows, time-ordered per sequence), "
                f"got {reader.fieldnames}"
            )
        seqs: dict[str, list[tuple[float, float, float]]] = {}
        for i, row in enumerate(reader, start=2):
            try:
                seqs.setdefault(row["sequence"], []).append(
                    (float(row["joint_pos_error"]), float(row["joint_vel"]), float(row["torque"]))
                )
            except (TypeError, ValueError) as e:
                raise ValueError(f"log file {path}, line {i}: not a number in {row}") from e
    if not seqs:
        raise ValueError(f"log file {path} has no samples")
    n = min(len(v) for v in seqs.values())
    if n <= HISTORY_OFFSETS[-1] + 1:
        raise ValueError(
            f"log file {path}: sequences need more than {HISTORY_OFFSETS[-1] + 1} samples, shortest has {n}"
        )
    data = torch.tensor([v[:n] for v in seqs.values()], dtype=torch.float32)  # [S, T, 3]
    return {"err": data[..., 0], "vel": data[..., 1], "tau": data[..., 2]}


def samples(data: dict[str, torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """History windows: err/vel at t, t-0.01, t-0.02 s ([M, 3] each) and the torque at t ([M])."""
    lag = HISTORY_OFFSETS[-1]
    idx = torch.arange(lag, data["err"].shape[1])
    err = torch.stack([data["err"][:, idx - o] for o in HISTORY_OFFSETS], -1).flatten(0, 1)
    vel = torch.stack([data["vel"][:, idx - o] for o in HISTORY_OFFSETS], -1).flatten(0, 1)
    return err, vel, data["tau"][:, idx].flatten()


def fit(
    data: dict[str, torch.Tensor],
    epochs: int = 12,
    batch: int = 2048,
    lr: float = 2e-3,
    seed: int = 0,
    val_fraction: float = 0.15,
):
    """Trains the net on whole sequences, validates on held-out ones; returns (net, val RMSE Nm, val data)."""
    torch.manual_seed(seed)
    s = data["err"].shape[0]
    n_val = max(1, int(round(val_fraction * s)))
    train = {k: v[n_val:] for k, v in data.items()}
    val = {k: v[:n_val] for k, v in data.items()}
    err, vel, tau = samples(train)
    net = ActuatorNet()
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, epochs)
    for _ in range(epochs):
        perm = torch.randperm(len(tau))
        for i in range(0, len(tau), batch):
            b = perm[i : i + batch]
            loss = (net(err[b], vel[b]) - tau[b]).pow(2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        sched.step()
    return net.eval(), rmse(net, val), val


def rmse(net: ActuatorNet, data: dict[str, torch.Tensor]) -> float:
    err, vel, tau = samples(data)
    with torch.no_grad():
        return float((net(err, vel) - tau).pow(2).mean().sqrt())


def plot(net: ActuatorNet, val: dict[str, torch.Tensor], out: str | Path, seconds: float = 2.0) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    one = {k: v[:1] for k, v in val.items()}
    err, vel, tau = samples(one)
    with torch.no_grad():
        pred = net(err, vel)
    n = min(len(tau), int(seconds / 0.0025))
    t = np.arange(n) * 0.0025
    fig, ax = plt.subplots(figsize=(8, 3))
    ax.plot(t, tau[:n].numpy(), label="reference / measured", lw=2)
    ax.plot(t, pred[:n].numpy(), "--", label="actuator net")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("joint torque (Nm)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv=None) -> float:
    p = argparse.ArgumentParser(description="Fit the actuator network (Hwangbo et al. 2019)")
    p.add_argument("--log", help="CSV joint log (sequence,joint_pos_error,joint_vel,torque); default: reference model")
    p.add_argument("--out", default=str(DEFAULT_NET))
    p.add_argument("--sequences", type=int, default=256)
    p.add_argument("--epochs", type=int, default=12)
    a = p.parse_args(argv)
    data = read_log(a.log) if a.log else excitation_data(a.sequences)
    net, val_rmse, val = fit(data, epochs=a.epochs)
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    torch.save(net.state_dict(), out)
    plot(net, val, out.with_suffix(".png"))
    tau_rms = float(val["tau"].pow(2).mean().sqrt())
    print(f"validation RMSE {val_rmse:.3f} Nm (torque RMS {tau_rms:.2f} Nm); wrote {out} and {out.with_suffix('.png')}")
    return val_rmse


if __name__ == "__main__":
    main()
