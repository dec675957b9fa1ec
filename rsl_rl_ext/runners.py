"""rsl-rl runners that also checkpoint the environment's own state (e.g. its terrain curriculum)."""

from __future__ import annotations

import os
import time
from pathlib import Path

import torch
from rsl_rl.runners import DistillationRunner, OnPolicyRunner

SLIM_NAME = "slim.pt"  # written next to every full checkpoint


class EnvStateOnPolicyRunner(OnPolicyRunner):
    """OnPolicyRunner whose checkpoints carry ``env.state_dict()`` under ``infos["env_state"]``, and which
    writes a slim copy of each checkpoint (``slim.pt`` beside it, replaced each save).

    The slim checkpoint is what training continues from on another machine: the model weights (with their
    observation normalizers), the algorithm's own state (IPO thresholds), the env state (curriculum), the
    iteration and the current learning rate, but no optimizer state. ``load`` takes either kind: a full
    one restores the optimizer too, a slim one starts a fresh optimizer at the saved learning rate.
    Envs without ``state_dict``/``load_state_dict`` behave as with the plain runner.
    """

    write_slim = True
    checkpoint_info: dict = {}  # saved with every checkpoint under infos (train.py: the task name)

    def __init__(self, env, train_cfg: dict, log_dir: str | None = None, device: str = "cpu") -> None:
        super().__init__(env, train_cfg, log_dir, device)
        # checkpoints by wall time too (cfg "save_every_min"), so that a killed run loses minutes, not
        # save_interval iterations: hooked after the logger's per-iteration call inside learn()
        self._save_every_s = 60.0 * float(train_cfg.get("save_every_min", 0.0) or 0.0)
        self._last_save = time.monotonic()
        self.stop_requested = False  # set by request_stop(): learn() ends after the current iteration
        log = self.logger.log

        def log_then_maybe_save(**kwargs):
            log(**kwargs)
            due = self._save_every_s > 0 and time.monotonic() - self._last_save >= self._save_every_s
            if due and self.logger.writer is not None:
                self.save(os.path.join(self.logger.log_dir, f"model_{kwargs['it']}.pt"))
            if self._stop_now():
                raise KeyboardInterrupt  # caught by train.py, which saves (rank 0)

        self.logger.log = log_then_maybe_save

    def request_stop(self) -> None:
        """Ends learn() at the end of the current iteration (signal handlers under torch.distributed: the
        ranks must leave together, or the others wait in their next all-reduce)."""
        self.stop_requested = True

    def _stop_now(self) -> bool:
        """Whether any rank asked to stop (one all-reduce per iteration when distributed)."""
        if not self.is_distributed:
            return self.stop_requested
        flag = torch.tensor(float(self.stop_requested), device=self.device)
        torch.distributed.all_reduce(flag, op=torch.distributed.ReduceOp.MAX)
        return bool(flag.item())

    def _configure_multi_gpu(self) -> None:
        """rsl-rl's torch.distributed set-up (torchrun's WORLD_SIZE, RANK, LOCAL_RANK), also on CPU: NCCL with
        one ``cuda:LOCAL_RANK`` per process on GPUs, gloo on CPU (the tests)."""
        self.gpu_world_size = int(os.getenv("WORLD_SIZE", "1"))
        self.is_distributed = self.gpu_world_size > 1
        self.gpu_local_rank = int(os.getenv("LOCAL_RANK", "0")) if self.is_distributed else 0
        self.gpu_global_rank = int(os.getenv("RANK", "0")) if self.is_distributed else 0
        if not self.is_distributed:
            self.cfg["multi_gpu"] = None
            return
        if not (self.gpu_local_rank < self.gpu_world_size and self.gpu_global_rank < self.gpu_world_size):
            raise ValueError(
                f"rank {self.gpu_global_rank} (local {self.gpu_local_rank}) does not fit world size "
                f"{self.gpu_world_size}"
            )
        cuda = str(self.device).startswith("cuda")
        if cuda and str(self.device) != f"cuda:{self.gpu_local_rank}":
            raise ValueError(
                f"device {self.device} of local rank {self.gpu_local_rank}: each process owns "
                f"cuda:{self.gpu_local_rank}"
            )
        self.cfg["multi_gpu"] = {
            "global_rank": self.gpu_global_rank,
            "local_rank": self.gpu_local_rank,
            "world_size": self.gpu_world_size,
        }
        if not torch.distributed.is_initialized():
            torch.distributed.init_process_group(
                backend="nccl" if cuda else "gloo", rank=self.gpu_global_rank, world_size=self.gpu_world_size
            )
        if cuda:
            torch.cuda.set_device(self.gpu_local_rank)

    def _infos(self, infos: dict | None) -> dict:
        infos = {**self.checkpoint_info, **(infos or {})}
        if hasattr(self.env, "state_dict"):
            infos["env_state"] = self.env.state_dict()
        return infos

    def save(self, path: str, infos: dict | None = None) -> None:
        infos = self._infos(infos)
        super().save(path, infos)
        self._last_save = time.monotonic()
        if self.write_slim:
            self.save_slim(str(Path(path).with_name(SLIM_NAME)), infos)

    def save_slim(self, path: str, infos: dict | None = None) -> None:
        """Writes the slim checkpoint (no optimizer state) to ``path``."""
        saved = {k: v for k, v in self.alg.save().items() if "optimizer" not in k}
        saved["iter"] = self.current_learning_iteration
        saved["learning_rate"] = float(self.alg.learning_rate)
        saved["infos"] = self._infos(None) if infos is None else infos
        tmp = f"{path}.tmp"
        torch.save(_to_cpu(saved), tmp)  # CPU tensors: loads on any machine, also without map_location
        os.replace(tmp, path)  # atomic: an interrupted save never leaves a truncated slim.pt

    def load(
        self,
        path: str,
        load_cfg: dict | None = None,
        strict: bool = True,
        map_location: str | None = None,
        weights_only: bool = False,
    ) -> dict:
        """Loads a full or slim checkpoint. ``weights_only``: the networks alone (actor, critic, cost critic,
        their normalizers); the iteration, the algorithm's state (IPO thresholds) and the env state stay
        as they are, so that a changed env config takes effect."""
        loaded = read_checkpoint(path, map_location)
        self.check_observation_size(loaded, path)
        if weights_only:
            load_cfg = {"actor": True, "critic": True, "optimizer": False, "iteration": False}
            loaded = {k: v for k, v in loaded.items() if k not in ("ipo_state", "infos", "learning_rate")}
        elif load_cfg is None:
            load_cfg = {
                "actor": True,
                "critic": True,
                "optimizer": "optimizer_state_dict" in loaded,
                "iteration": True,
                "rnd": True,
            }
        if self.alg.load(loaded, load_cfg, strict):
            self.current_learning_iteration = loaded["iter"]
        if "learning_rate" in loaded and not load_cfg.get("optimizer"):
            self.alg.learning_rate = loaded["learning_rate"]
            for group in self.alg.optimizer.param_groups:
                group["lr"] = loaded["learning_rate"]
        infos = loaded.get("infos") or {}
        if "env_state" in infos and hasattr(self.env, "load_state_dict"):
            self.env.load_state_dict(infos["env_state"])
        return infos

    def check_observation_size(self, loaded: dict, path: str) -> None:
        """A checkpoint whose actor takes another number of observations than this env's actor gets is an
        error naming the file, the task it was trained for and both layouts."""
        mean = loaded.get("actor_state_dict", {}).get("obs_normalizer._mean")
        obs, groups = self.env.get_observations(), self.cfg["obs_groups"]["actor"]
        expected = sum(obs[g].shape[-1] for g in groups)
        if mean is not None and mean.shape[-1] != expected:
            task = (loaded.get("infos") or {}).get("task", "another task")
            layout = ", ".join(f"{g} ({obs[g].shape[-1]})" for g in groups)
            raise ValueError(
                f"checkpoint {str(path)!r} (trained for {task}) takes {mean.shape[-1]} actor "
                f"observations; this task's actor gets {expected}: {layout}"
            )


def read_checkpoint(path: str, map_location=None) -> dict:
    """torch.load with errors that name the file; an unreadable one points to the previous checkpoint."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint {str(path)!r} does not exist")
    try:
        return torch.load(path, weights_only=False, map_location=map_location)
    except Exception as err:
        earlier = sorted(
            (p for p in path.parent.glob("model_*.pt") if p != path and _iteration(p) < _iteration(path)),
            key=_iteration,
        )
        hint = f"; the previous checkpoint is {earlier[-1]}" if earlier else ""
        raise ValueError(f"checkpoint {str(path)!r} could not be read, it may be truncated ({err}){hint}") from err


def _iteration(path: Path) -> int:
    digits = path.stem.rpartition("_")[2]
    return int(digits) if digits.isdigit() else 1 << 62


def _to_cpu(obj):
    """``obj`` with every tensor in its dicts, lists and tuples moved to the CPU."""
    if isinstance(obj, torch.Tensor):
        return obj.detach().cpu()
    if isinstance(obj, dict):
        return {k: _to_cpu(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return type(obj)(_to_cpu(v) for v in obj)
    return obj


class EnvStateDistillationRunner(EnvStateOnPolicyRunner, DistillationRunner):
    """rsl-rl's DistillationRunner with the env-state and slim checkpoints of ``EnvStateOnPolicyRunner``.

    ``load_teacher`` takes a teacher checkpoint (full or slim, from ``EnvStateOnPolicyRunner``): its actor and
    its terrain curriculum (the student starts where its teacher is competent). ``load`` resumes a student
    checkpoint (student, teacher, iteration, curriculum; the optimizer too from a full one); with
    ``weights_only`` the student's weights alone (a new teacher follows by ``load_teacher``).
    """

    def __init__(self, env, train_cfg: dict, log_dir: str | None = None, device: str = "cpu") -> None:
        alg = train_cfg["algorithm"]
        student = train_cfg["student"]
        if "reconstruction_terms" not in alg and hasattr(env, "observation_layout"):
            group = student.get("reconstruction_group", "privileged")
            alg["reconstruction_terms"] = [(n, k) for n, _, k in env.observation_layout().get(group, [])]
        super().__init__(env, train_cfg, log_dir, device)

    def load_teacher(self, path: str, map_location: str | None = None) -> dict:
        loaded = read_checkpoint(path, map_location)
        if "actor_state_dict" not in loaded:
            raise ValueError(
                f"checkpoint {str(path)!r} holds no teacher (no actor_state_dict; keys: "
                f"{sorted(loaded)}): pass a teacher task's checkpoint"
            )
        self.check_observation_size(loaded, path)
        self.alg.load({"actor_state_dict": loaded["actor_state_dict"]}, {"teacher": True}, strict=True)
        infos = loaded.get("infos") or {}
        if "env_state" in infos and hasattr(self.env, "load_state_dict"):
            self.env.load_state_dict(infos["env_state"])
        return infos

    def load(
        self,
        path: str,
        load_cfg: dict | None = None,
        strict: bool = True,
        map_location: str | None = None,
        weights_only: bool = False,
    ) -> dict:
        loaded = read_checkpoint(path, map_location)
        if "student_state_dict" not in loaded:
            raise ValueError(
                f"checkpoint {str(path)!r} holds no student (keys: {sorted(loaded)}); a teacher "
                f"checkpoint is the distillation's --teacher"
            )
        self.check_observation_size(loaded, path)
        has_opt = "optimizer_state_dict" in loaded
        # weights_only (--init_from, evaluation): the student alone; the teacher comes from load_teacher
        load_cfg = load_cfg or {
            "student": True,
            "teacher": not weights_only,
            "optimizer": has_opt and not weights_only,
            "iteration": not weights_only,
        }
        if self.alg.load(loaded, load_cfg, strict):
            self.current_learning_iteration = loaded["iter"]
        # distillation has no learning-rate schedule: the config's rate applies (also after a full checkpoint)
        for group in self.alg.optimizer.param_groups:
            group["lr"] = self.alg.learning_rate
        infos = loaded.get("infos") or {}
        if not weights_only and "env_state" in infos and hasattr(self.env, "load_state_dict"):
            self.env.load_state_dict(infos["env_state"])
        return infos

    def check_observation_size(self, loaded: dict, path: str) -> None:
        """Each network in the checkpoint must take as many observations as its set gets here."""
        obs = self.env.get_observations()
        for key, obs_set in (
            ("actor_state_dict", "teacher"),
            ("teacher_state_dict", "teacher"),
            ("student_state_dict", "student"),
        ):
            mean = loaded.get(key, {}).get("obs_normalizer._mean")
            groups = self.cfg["obs_groups"][obs_set]
            expected = sum(obs[g].shape[-1] for g in groups)
            if mean is not None and mean.shape[-1] != expected:
                task = (loaded.get("infos") or {}).get("task", "another task")
                layout = ", ".join(f"{g} ({obs[g].shape[-1]})" for g in groups)
                raise ValueError(
                    f"checkpoint {str(path)!r} (trained for {task}): its {key[: -len('_state_dict')]} "
                    f"takes {mean.shape[-1]} observations; this task's {obs_set} gets {expected}: "
                    f"{layout}"
                )
