"""Offscreen video of world 0 with MuJoCo's renderer (MUJOCO_GL=egl works without a display)."""

from __future__ import annotations

import os

import mujoco
import numpy as np


class VideoRecorder:
    """Copies world 0's state and per-world geom fields to a host MjData and renders one frame per step."""

    def __init__(self, env, path: str, width: int = 640, height: int = 480):
        try:
            import imageio
        except ImportError as e:
            raise RuntimeError("--video needs imageio and imageio-ffmpeg: pip install 'legged_ladder[video]'") from e
        self.env, self.path = env, path
        self.mjm = env.mjm
        self.mjd = mujoco.MjData(self.mjm)
        try:
            self.renderer = mujoco.Renderer(self.mjm, height, width)
        except Exception as e:  # no usable OpenGL
            raise RuntimeError(
                f"offscreen rendering failed with MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}: {e}. "
                "Install an OpenGL backend (EGL: libegl1, or OSMesa: libosmesa6) and set "
                "MUJOCO_GL=egl or MUJOCO_GL=osmesa before mujoco is imported"
            ) from e
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        self.camera.trackbodyid = env.base_id
        if self.on_ladder:  # a side view: the ladder climbs along +x, the camera looks along +y
            self.camera.distance, self.camera.elevation, self.camera.azimuth = 3.5, -10.0, 90.0
        else:
            self.camera.distance, self.camera.elevation, self.camera.azimuth = 3.0, -20.0, 135.0
        self.writer = imageio.get_writer(path, fps=int(round(1.0 / env.dt)), macro_block_size=1)

    def capture(self) -> None:
        sim = self.env.sim
        for name in sim.batched_fields:
            if name in ("geom_pos", "geom_quat", "geom_size"):
                getattr(self.mjm, name)[:] = sim.model_field(name)[0].cpu().numpy()
        self.mjd.qpos[:] = sim.qpos[0].cpu().numpy()
        mujoco.mj_forward(self.mjm, self.mjd)
        self.renderer.update_scene(self.mjd, camera=self.camera)
        self._add_goal_marker()
        self.writer.append_data(np.asarray(self.renderer.render()))

    @property
    def on_ladder(self) -> bool:
        terrain = self.env.terrain
        return bool(terrain.has_ladders and terrain.is_ladder[0])

    def _add_goal_marker(self) -> None:
        """A green sphere of the goal radius where world 0's base should get to."""
        scene = self.renderer.scene
        if scene.ngeom >= scene.maxgeom:
            return
        radius = self.env.cfg.commands.goal_radius_m
        mujoco.mjv_initGeom(
            scene.geoms[scene.ngeom],
            mujoco.mjtGeom.mjGEOM_SPHERE,
            np.array([radius, 0, 0]),
            self.env.goal_pos_w[0].cpu().numpy().astype(np.float64),
            np.eye(3).flatten(),
            np.array([0.1, 0.9, 0.2, 0.6], dtype=np.float32),
        )
        scene.ngeom += 1

    def close(self) -> None:
        self.writer.close()
        self.renderer.close()
