"""The teacher network of the paper: an MLP whose IMU-history input first passes its own MLP encoder.

"The teacher policy is similar to that of Miki et al., with the addition of a multi-layer perceptron that
encodes the IMU observation history before concatenating it with proprioceptive observations."
Select it with ``actor.class_name = "rsl_rl_ext.models:TeacherMLPModel"``; exports to TorchScript and ONNX
with rsl-rl's runner (input: the observation groups concatenated in ``obs_groups`` order).
"""

from __future__ import annotations

import copy

import torch
import torch.nn as nn
from rsl_rl.models import MLPModel
from rsl_rl.modules import MLP
from tensordict import TensorDict


class TeacherMLPModel(MLPModel):
    def __init__(
        self,
        obs: TensorDict,
        obs_groups: dict[str, list[str]],
        obs_set: str,
        output_dim: int,
        encoder_group: str = "imu",
        encoder_hidden_dims: tuple[int, ...] = (64,),
        encoder_output_dim: int = 32,
        encoder_activation: str = "elu",
        **kwargs,
    ) -> None:
        if encoder_group not in obs_groups[obs_set]:
            raise ValueError(
                f"encoder group {encoder_group!r} is not among the {obs_set!r} groups {obs_groups[obs_set]}"
            )
        # where the encoded group sits in the concatenated observation (needed by _get_latent_dim)
        start = 0
        for group in obs_groups[obs_set]:
            if group == encoder_group:
                break
            start += obs[group].shape[-1]
        self._enc_start, self._enc_stop = start, start + obs[encoder_group].shape[-1]
        self._enc_out = encoder_output_dim
        super().__init__(obs, obs_groups, obs_set, output_dim, **kwargs)
        self.encoder = MLP(
            self._enc_stop - self._enc_start,
            encoder_output_dim,
            list(encoder_hidden_dims),
            encoder_activation,
            last_activation=encoder_activation,
        )

    def _get_latent_dim(self) -> int:
        return self.obs_dim - (self._enc_stop - self._enc_start) + self._enc_out

    def encode(self, x: torch.Tensor) -> torch.Tensor:
        """Normalized concatenated observations -> MLP input, with the IMU slice replaced by its encoding."""
        a, b = self._enc_start, self._enc_stop
        return torch.cat([x[..., :a], self.encoder(x[..., a:b]), x[..., b:]], dim=-1)

    def get_latent(self, obs: TensorDict, masks=None, hidden_state=None) -> torch.Tensor:
        x = torch.cat([obs[group] for group in self.obs_groups], dim=-1)
        return self.encode(self.obs_normalizer(x))

    def as_jit(self) -> nn.Module:
        return _TeacherExport(self)

    def as_onnx(self, verbose: bool) -> nn.Module:
        return _TeacherExport(self)


class _TeacherExport(nn.Module):
    """Deterministic, export-friendly copy: concatenated observations in, actions out."""

    is_recurrent: bool = False
    __jit_unused_properties__ = ["input_names", "output_names"]

    def __init__(self, model: TeacherMLPModel) -> None:
        super().__init__()
        self.obs_normalizer = copy.deepcopy(model.obs_normalizer)
        self.encoder = copy.deepcopy(model.encoder)
        self.mlp = copy.deepcopy(model.mlp)
        self.deterministic_output = (
            model.distribution.as_deterministic_output_module() if model.distribution is not None else nn.Identity()
        )
        self.enc_start, self.enc_stop = model._enc_start, model._enc_stop
        self.input_size = model.obs_dim

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.obs_normalizer(x)
        x = torch.cat(
            [x[..., : self.enc_start], self.encoder(x[..., self.enc_start : self.enc_stop]), x[..., self.enc_stop :]],
            dim=-1,
        )
        return self.deterministic_output(self.mlp(x))

    @torch.jit.export
    def reset(self) -> None:
        pass

    def get_dummy_inputs(self) -> tuple[torch.Tensor]:
        return (torch.zeros(1, self.input_size),)

    @property
    def input_names(self) -> list[str]:
        return ["obs"]

    @property
    def output_names(self) -> list[str]:
        return ["actions"]
