"""Small stateful parts of the ladder env, each with its own buffers and reset: the 400 Hz IMU history and
the per-episode state snapshot for the paper's "start from the previous episode" resets."""

from __future__ import annotations

import torch
import warp as wp


@wp.kernel
def _record_imu_kernel(
    sensordata: wp.array2d[float], acc_adr: int, gyro_adr: int, slot: int, history: wp.array3d[float]
):
    w = wp.tid()
    for i in range(3):
        history[w, slot, i] = sensordata[w, acc_adr + i]
        history[w, slot, 3 + i] = sensordata[w, gyro_adr + i]


class ImuHistory:
    """The IMU's samples of the last policy step, one per 400 Hz substep (``decimation`` of them), recorded
    by a substep hook inside the sim's graph. ``samples``: [num_envs, decimation, 6] (accelerometer m/s^2,
    gyro rad/s), oldest first; a live view of warp memory."""

    def __init__(self, sim, acc_sensor: str = "imu_acc", gyro_sensor: str = "imu_gyro"):
        self._wp_samples = wp.zeros((sim.num_envs, sim.decimation, 6), dtype=float, device=sim.wp_device)
        self.samples = wp.to_torch(self._wp_samples)
        mjm = sim.mjm
        acc, gyro = (int(mjm.sensor_adr[mjm.sensor(name).id]) for name in (acc_sensor, gyro_sensor))

        def record(sim, substep: int) -> None:
            wp.launch(
                _record_imu_kernel,
                dim=sim.num_envs,
                inputs=[sim.data.sensordata, acc, gyro, substep],
                outputs=[self._wp_samples],
                device=sim.wp_device,
            )

        sim.substep_hooks.append(record)

    def clear(self, env_ids: torch.Tensor) -> None:
        self.samples[env_ids] = 0.0


class EpisodeSnapshot:
    """One state (qpos, qvel) per episode, taken at a random step of it while the base touches nothing; a
    later reset may restart the world from it (``valid``) instead of from a fresh spawn."""

    def __init__(self, num_envs: int, nq: int, nv: int, max_episode_length: int, device, gen: torch.Generator):
        self.qpos = torch.zeros(num_envs, nq, device=device)
        self.qvel = torch.zeros(num_envs, nv, device=device)
        self.valid = torch.zeros(num_envs, dtype=torch.bool, device=device)
        self._max_len, self._gen = max_episode_length, gen
        self.step = torch.randint(1, max_episode_length, (num_envs,), device=device, generator=gen)

    def maybe_take(self, episode_length: torch.Tensor, base_contact: torch.Tensor, qpos, qvel) -> None:
        """Records the worlds whose episode reached its snapshot step with the base clear of contact."""
        take = (episode_length == self.step) & ~base_contact
        # masked by where, not by indexing: runs every step, and x[mask] would make the host wait for the GPU
        self.qpos.copy_(torch.where(take[:, None], qpos, self.qpos))
        self.qvel.copy_(torch.where(take[:, None], qvel, self.qvel))
        self.valid |= take

    def rearm(self, env_ids: torch.Tensor) -> None:
        """New episodes: no snapshot yet, a new random step to take it at."""
        self.valid[env_ids] = False
        self.step[env_ids] = torch.randint(
            1, self._max_len, (len(env_ids),), device=self.valid.device, generator=self._gen
        )
