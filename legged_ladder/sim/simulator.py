"""Batched MuJoCo-Warp simulation of ``num_envs`` worlds with a 400 Hz actuator loop in one graph.

Owns the mujoco_warp Model/Data, exposes zero-copy torch views of the state, resets chosen worlds to
given states, carries per-world model parameters and reports worlds whose state cannot be trusted
(overflowing constraint/contact buffers, non-finite state) so that the caller resets them.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import mujoco
import mujoco_warp as mjw
import numpy as np
import torch
import warp as wp

from legged_ladder.actuators import ActuatorModel, PDActuator
from legged_ladder.utils.math import quat_to_mat
from legged_ladder.utils.warp_init import init_warp

# Overflows that lose constraints or contacts: the world's state is wrong and must be reset.
# ITERATIONS / LS_ITERATIONS only say that the solver stopped early; they are counted, not acted on.
LOST_STATE_OVERFLOWS = int(
    mjw.OverflowType.NEFC
    | mjw.OverflowType.NJMAX_NNZ
    | mjw.OverflowType.BROADPHASE
    | mjw.OverflowType.NARROWPHASE
    | mjw.OverflowType.CCD
    | mjw.OverflowType.HFIELD
    | mjw.OverflowType.NVMAX
    | mjw.OverflowType.EPA_HORIZON
)
SOLVER_OVERFLOWS = int(mjw.OverflowType.ITERATIONS | mjw.OverflowType.LS_ITERATIONS)

# Fields that set_const recomputes from a batched input must be batched too, or every world writes
# its result into the one shared row.
_DERIVED_FIELDS = {
    "geom_size": ("geom_aabb", "geom_rbound"),
    "body_mass": ("body_subtreemass", "body_invweight0", "dof_invweight0"),
    "body_inertia": ("body_invweight0", "dof_invweight0"),
    "body_ipos": ("body_invweight0", "dof_invweight0"),
    "dof_armature": ("dof_invweight0", "body_invweight0"),
}


def resolve_device(device: str | None) -> str:
    """'cpu', 'cuda' or 'cuda:N' (None or 'auto': CUDA when present) -> a warp device name."""
    init_warp()  # the first warp call: initialize without the no-driver line on CPU machines
    n_cuda = wp.get_cuda_device_count()
    if device is None or device == "auto":
        return "cuda:0" if n_cuda > 0 else "cpu"
    if device == "cpu":
        return "cpu"
    match = re.fullmatch(r"cuda(?::(\d+))?", str(device))
    if match is None:
        raise ValueError(f"unknown device {device!r}; use 'cpu', 'cuda', 'cuda:N' or 'auto'")
    index = int(match.group(1) or 0)
    if index >= n_cuda:
        raise ValueError(f"device {device!r} requested but {n_cuda} CUDA device(s) are available; use 'cpu' or 'auto'")
    return f"cuda:{index}"


BROADPHASES = {
    "nxn": mjw.BroadphaseType.NXN,
    "sap_tile": mjw.BroadphaseType.SAP_TILE,
    "sap_segmented": mjw.BroadphaseType.SAP_SEGMENTED,
}


def broadphase_type(name: str):
    if name not in BROADPHASES:
        raise ValueError(f"unknown sim broadphase {name!r}; available: {sorted(BROADPHASES)}")
    return BROADPHASES[name]


@dataclass
class SimConfig:
    num_envs: int = 4096
    device: str | None = None  # None/'auto' picks CUDA when present
    decimation: int = 8  # physics (= actuator) substeps per policy step: 400 Hz / 50 Hz
    nconmax: int = 24  # contacts per world (shared pool of nconmax * num_envs)
    njmax: int = 96  # constraint rows per world (elliptic condim 3: 3 rows per contact + joint limits)
    batched_fields: Sequence[str] = ("geom_friction", "body_mass")  # model fields with one row per world
    use_graph: bool = True  # record the substep loop and the reset in warp graphs (CUDA and CPU)
    # collision broadphase: None keeps mujoco_warp's choice (all-pairs "nxn" below 250 k filtered pairs),
    # or "nxn", "sap_tile", "sap_segmented" (sweep and prune); contacts are the same, only the speed differs
    broadphase: str | None = None


@dataclass
class Health:
    """What went wrong in the last step, per world ([num_envs] bool tensors) and counted since start."""

    lost_state: torch.Tensor  # an overflow lost constraints or contacts
    nonfinite: torch.Tensor  # NaN/inf in qpos or qvel
    bad: torch.Tensor  # either: reset these worlds
    total_bad: torch.Tensor  # running count of bad world-steps since start (on device)


@wp.kernel
def _write_state_kernel(
    mask: wp.array[bool],
    qpos_in: wp.array2d[float],
    qvel_in: wp.array2d[float],
    nq: int,
    nv: int,
    qpos: wp.array2d[float],
    qvel: wp.array2d[float],
):
    w = wp.tid()
    if mask[w]:
        for i in range(nq):
            qpos[w, i] = qpos_in[w, i]
        for i in range(nv):
            qvel[w, i] = qvel_in[w, i]


class Simulator:
    """``num_envs`` MuJoCo-Warp worlds of one MjModel, stepped ``decimation`` times per ``step()``.

    Set ``q_target`` ([num_envs, nu] joint position targets), call ``step()``; the actuator model turns
    targets into torques at every substep. ``substep_hooks`` (callables ``hook(sim, substep)`` that launch
    warp kernels) run after each physics substep inside the graph, e.g. to record IMU samples at 400 Hz.
    """

    def __init__(
        self,
        mjm: mujoco.MjModel,
        cfg: SimConfig | None = None,
        actuator: ActuatorModel | None = None,
        substep_hooks: Sequence[Callable[[Simulator, int], None]] = (),
    ):
        cfg = cfg or SimConfig()
        if int(cfg.num_envs) < 1:
            raise ValueError(f"num_envs must be >= 1, got {cfg.num_envs}")
        if int(cfg.decimation) < 1:
            raise ValueError(f"decimation must be >= 1, got {cfg.decimation}")
        self.cfg, self.mjm = cfg, mjm
        self.num_envs, self.decimation = int(cfg.num_envs), int(cfg.decimation)
        self.wp_device = resolve_device(cfg.device)
        self.device = torch.device(self.wp_device)
        self.nq, self.nv, self.nu = mjm.nq, mjm.nv, mjm.nu
        self.dt = mjm.opt.timestep * self.decimation  # policy step (s)
        self._setup_streams()

        batched = set(cfg.batched_fields)
        for name in list(batched):
            batched.update(_DERIVED_FIELDS.get(name, ()))
        self.batched_fields = tuple(sorted(batched))
        with wp.ScopedDevice(self.wp_device):
            self.model = mjw.put_model(mjm, batch_sizes={f: self.num_envs for f in self.batched_fields})
            # overflows are reported per world through step()'s Health and counted, not printed per world
            self.model.opt.warn_overflow = 0
            if cfg.broadphase is not None:
                self.model.opt.broadphase = broadphase_type(cfg.broadphase)
            self.data = mjw.make_data(mjm, nworld=self.num_envs, nconmax=cfg.nconmax, njmax=cfg.njmax)

        # actuated joints: hinge joints whose qpos/qvel addresses are contiguous (after the free joint)
        trn = mjm.actuator_trnid[:, 0]
        self.joint_qadr = int(mjm.jnt_qposadr[trn[0]])
        self.joint_vadr = int(mjm.jnt_dofadr[trn[0]])
        if not (np.all(np.diff(mjm.jnt_qposadr[trn]) == 1) and np.all(np.diff(mjm.jnt_dofadr[trn]) == 1)):
            raise ValueError("actuated joints must have contiguous qpos/qvel addresses in actuator order")

        self.wp_q_target = wp.array(
            np.tile(mjm.qpos0[self.joint_qadr : self.joint_qadr + self.nu], (self.num_envs, 1)),
            dtype=float,
            device=self.wp_device,
        )
        self._wp_reset_mask = wp.zeros(self.num_envs, dtype=bool, device=self.wp_device)
        self._wp_reset_qpos = wp.zeros((self.num_envs, self.nq), dtype=float, device=self.wp_device)
        self._wp_reset_qvel = wp.zeros((self.num_envs, self.nv), dtype=float, device=self.wp_device)
        self._make_views()

        self.actuator = actuator or PDActuator()
        self.actuator.bind(self)
        self.substep_hooks = list(substep_hooks)
        self._step_graph = self._reset_graph = None
        self.total_bad = torch.zeros((), dtype=torch.long, device=self.device)
        self.total_solver_warnings = torch.zeros((), dtype=torch.long, device=self.device)

    # ----------------------------------------------------------------------------------------- setup
    def _setup_streams(self) -> None:
        """On CUDA, torch and warp share one (non-default) stream: ordered work, and graphs can capture."""
        if self.device.type == "cuda":
            torch_stream = torch.cuda.Stream(self.device)
            torch.cuda.set_stream(torch_stream)
            wp.set_stream(wp.stream_from_torch(torch_stream), device=self.wp_device)

    def _make_views(self) -> None:
        d, t = self.data, wp.to_torch
        self.qpos, self.qvel = t(d.qpos), t(d.qvel)  # [N, nq], [N, nv]; free joint first (world frame)
        self.ctrl = t(d.ctrl)  # [N, nu] torque command written by the actuator model (Nm)
        self.joint_torque = t(d.actuator_force)  # [N, nu] torque applied by the motors (Nm)
        self.xpos, self.xquat = t(d.xpos), t(d.xquat)  # [N, nbody, 3], [N, nbody, 4] (w, x, y, z)
        self.xmat = t(d.xmat)  # [N, nbody, 3, 3]
        self.cvel = t(d.cvel)  # [N, nbody, 6] (angular, linear) at subtree_com of the body's root, world frame
        self.subtree_com = t(d.subtree_com)  # [N, nbody, 3]
        self.site_xpos = t(d.site_xpos)
        self.geom_xpos, self.geom_xmat = t(d.geom_xpos), t(d.geom_xmat)  # [N, ngeom, 3], [N, ngeom, 3, 3]
        self.xfrc_applied = t(d.xfrc_applied)  # [N, nbody, 6] (force, torque) in the world frame
        self.sensordata = t(d.sensordata)  # [N, nsensordata]
        self.overflow = t(d.overflow)  # [N] OverflowType bits
        self.nacon = t(d.nacon)  # [1] contacts in all worlds
        self.contact_worldid, self.contact_geom = t(d.contact.worldid), t(d.contact.geom)
        self.contact_dist = t(d.contact.dist)
        self.q_target = t(self.wp_q_target)  # [N, nu] joint position targets (rad)
        self._reset_mask, self._reset_qpos = t(self._wp_reset_mask), t(self._wp_reset_qpos)
        self._reset_qvel = t(self._wp_reset_qvel)
        self.joint_pos = self.qpos[:, self.joint_qadr : self.joint_qadr + self.nu]
        self.joint_vel = self.qvel[:, self.joint_vadr : self.joint_vadr + self.nu]

    def sensor(self, name: str) -> torch.Tensor:
        """Zero-copy [N, dim] view of one named sensor's slice of sensordata."""
        sid = mujoco.mj_name2id(self.mjm, mujoco.mjtObj.mjOBJ_SENSOR, name)
        if sid < 0:
            names = [self.mjm.sensor(i).name for i in range(self.mjm.nsensor)]
            raise KeyError(f"unknown sensor {name!r}; the model has {names}")
        adr, dim = int(self.mjm.sensor_adr[sid]), int(self.mjm.sensor_dim[sid])
        return self.sensordata[:, adr : adr + dim]

    def body_id(self, name: str) -> int:
        bid = mujoco.mj_name2id(self.mjm, mujoco.mjtObj.mjOBJ_BODY, name)
        if bid < 0:
            raise KeyError(f"unknown body {name!r}")
        return bid

    def geom_id(self, name: str) -> int:
        gid = mujoco.mj_name2id(self.mjm, mujoco.mjtObj.mjOBJ_GEOM, name)
        if gid < 0:
            raise KeyError(f"unknown geom {name!r}")
        return gid

    # ---------------------------------------------------------------------------- model parameters
    def model_field(self, name: str) -> torch.Tensor:
        """Zero-copy view [num_envs, ...] of a per-world model field (e.g. geom_friction, body_mass).

        After editing body_mass/inertia, geom_size or other set_const inputs, call ``set_const()``.
        """
        if name not in self.batched_fields:
            raise ValueError(
                f"model field {name!r} is not per-world; add it to SimConfig.batched_fields "
                f"(now {list(self.batched_fields)})"
            )
        return wp.to_torch(getattr(self.model, name))

    def sync_static_geoms(self, env_ids: torch.Tensor, geom_ids: torch.Tensor) -> None:
        """Copies edited ``geom_pos``/``geom_quat`` of world-attached geoms into the world poses.

        MuJoCo-Warp computes the pose of static (world-body) geoms once, in make_data, and never from
        geom_pos again: a per-world terrain that moves them must call this for the geoms it moved.
        """
        rows, cols = env_ids[:, None], geom_ids[None, :]
        self.geom_xpos[rows, cols] = self.model_field("geom_pos")[rows, cols]
        self.geom_xmat[rows, cols] = quat_to_mat(self.model_field("geom_quat")[rows, cols])

    def set_const(self, groups: int = int(mjw.SetConstGroup.ALL)) -> None:
        """Propagates edited model fields to their derived constants (mass -> invweight, size -> aabb)."""
        with wp.ScopedDevice(self.wp_device):
            mjw.set_const(self.model, self.data, groups=groups)

    # ------------------------------------------------------------------------------------ stepping
    def _substeps(self) -> None:
        for i in range(self.decimation):
            self.actuator.compute(self, i)
            mjw.step(self.model, self.data)
            for hook in self.substep_hooks:
                hook(self, i)

    def _reset_worlds(self) -> None:
        m, d = self.model, self.data
        mjw.reset_data(m, d, reset=self._wp_reset_mask)
        wp.launch(
            _write_state_kernel,
            dim=self.num_envs,
            inputs=[self._wp_reset_mask, self._wp_reset_qpos, self._wp_reset_qvel, self.nq, self.nv],
            outputs=[d.qpos, d.qvel],
            device=self.wp_device,
        )
        self.actuator.reset(self, self._wp_reset_mask)
        mjw.forward(m, d)  # derived quantities (poses, sensors, contacts) of the new states

    def _run(self, fn: Callable[[], None], graph_attr: str) -> None:
        with wp.ScopedDevice(self.wp_device):
            if not self.cfg.use_graph:
                fn()
                return
            graph = getattr(self, graph_attr)
            if graph is None:
                fn()  # the first call runs outside a graph: it loads/compiles the kernel modules it needs
                # recording runs nothing (CUDA and CPU alike), so this call's work is done exactly once
                with wp.ScopedCapture(device=self.wp_device, force_module_load=False) as capture:
                    fn()
                setattr(self, graph_attr, capture.graph)
                return
            wp.capture_launch(graph)

    def step(self) -> Health:
        """Advances every world by one policy step (``decimation`` physics substeps)."""
        self._run(self._substeps, "_step_graph")
        return self._check_health()

    def _check_health(self) -> Health:
        lost = (self.overflow & LOST_STATE_OVERFLOWS) != 0
        self.total_solver_warnings += ((self.overflow & SOLVER_OVERFLOWS) != 0).sum()
        nonfinite = ~(torch.isfinite(self.qpos).all(1) & torch.isfinite(self.qvel).all(1))
        bad = lost | nonfinite
        self.overflow.zero_()
        self.total_bad += bad.sum()
        return Health(lost_state=lost, nonfinite=nonfinite, bad=bad, total_bad=self.total_bad)

    def reset(self, env_ids: torch.Tensor, qpos: torch.Tensor, qvel: torch.Tensor | None = None) -> None:
        """Resets the worlds ``env_ids`` (indices or a [num_envs] bool mask) to the given states.

        ``qpos`` is [k, nq] (or [nq], broadcast), ``qvel`` [k, nv] (default zero). Everything else of those
        worlds (contacts, warm start, ctrl, qfrc_applied, overflow flags, time) is cleared; other worlds keep
        their state. Derived quantities (body poses, sensors) are recomputed for all worlds.
        (mujoco_warp's reset_data keeps ``xfrc_applied`` and static geom poses: the caller owns those.)
        """
        env_ids = torch.as_tensor(env_ids, device=self.device)
        if env_ids.dtype == torch.bool:
            if env_ids.shape != (self.num_envs,):
                raise ValueError(f"reset mask must have shape ({self.num_envs},), got {tuple(env_ids.shape)}")
            env_ids = env_ids.nonzero().flatten()
        env_ids = env_ids.long().flatten()
        if env_ids.numel() and (env_ids.min() < 0 or env_ids.max() >= self.num_envs):
            raise ValueError(f"env ids must lie in [0, {self.num_envs}), got {env_ids.tolist()}")
        self.stage_reset(env_ids, qpos, qvel)
        self.apply_staged_resets()

    def stage_reset(self, env_ids: torch.Tensor, qpos: torch.Tensor, qvel: torch.Tensor | None = None) -> None:
        """``reset`` in two parts, for callers that reset several groups of worlds in one env step: this
        records the start states of ``env_ids`` (valid indices, unchecked: checking them would make a CUDA
        host wait for the device); ``apply_staged_resets`` then resets every staged world in one launch (one
        forward pass of all worlds instead of one per group)."""
        qpos = torch.as_tensor(qpos, dtype=torch.float32, device=self.device)
        if qpos.shape[-1] != self.nq:
            raise ValueError(f"qpos must have {self.nq} columns, got shape {tuple(qpos.shape)}")
        qvel = (
            torch.zeros(self.nv, device=self.device)
            if qvel is None
            else torch.as_tensor(qvel, dtype=torch.float32, device=self.device)
        )
        if qvel.shape[-1] != self.nv:
            raise ValueError(f"qvel must have {self.nv} columns, got shape {tuple(qvel.shape)}")
        self._reset_mask[env_ids] = True
        self._reset_qpos[env_ids] = qpos
        self._reset_qvel[env_ids] = qvel

    def apply_staged_resets(self) -> None:
        """Resets the worlds staged since the last call (see ``stage_reset``)."""
        self._run(self._reset_worlds, "_reset_graph")
        self._reset_mask.zero_()
