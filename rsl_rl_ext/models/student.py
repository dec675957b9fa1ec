"""The paper's student network: a recurrent belief encoder after Miki et al. 2022 (Fig. 3).

Per policy step, on the normalized student observations:
  IMU history     -> MLP encoder (as in the teacher)                         i
  ladder channel  -> MLP encoder (the noisy s_l, p_l: "exteroceptive")       e
  GRU/LSTM over [proprioception, i, e]                                       h (the memory)
  gate  a = sigmoid(W_a h);  belief  b = W_b h + a * e                       (the learned gate decides how
                                                                             much of the noisy ladder channel
                                                                             passes, per feature)
  actions      = MLP([proprioception, i, b])
  reconstruction = decoder(h): the teacher's privileged state, normalized by its own running statistics
                   (the distillation's reconstruction loss; ``BeliefDistillation``)
Select it with ``student.class_name = "rsl_rl_ext.models:BeliefStudentModel"``. Exports: TorchScript with the
hidden state kept inside (``reset()`` zeroes it) and ONNX with it as input and output.
"""

from __future__ import annotations

import copy

import torch
import torch.nn as nn
from rsl_rl.models import MLPModel
from rsl_rl.modules import MLP, RNN, EmpiricalNormalization, HiddenState
from tensordict import TensorDict


class _BeliefParts(nn.Module):
    """Everything around the RNN, shared by the training model and its exports."""

    def __init__(
        self,
        slices: dict[str, tuple[int, int]],
        obs_dim: int,
        encoder_hidden_dims,
        imu_encoder_dim: int,
        extero_encoder_dim: int,
        rnn_hidden_dim: int,
        activation: str,
    ) -> None:
        super().__init__()
        (self.i0, self.i1), (self.e0, self.e1) = slices["imu"], slices["extero"]
        self.imu_encoder = MLP(
            self.i1 - self.i0, imu_encoder_dim, list(encoder_hidden_dims), activation, last_activation=activation
        )
        self.extero_encoder = MLP(
            self.e1 - self.e0, extero_encoder_dim, list(encoder_hidden_dims), activation, last_activation=activation
        )
        self.gate = nn.Linear(rnn_hidden_dim, extero_encoder_dim)
        self.belief = nn.Linear(rnn_hidden_dim, extero_encoder_dim)
        keep = [j for j in range(obs_dim) if not (self.i0 <= j < self.i1 or self.e0 <= j < self.e1)]
        self.register_buffer("proprio_index", torch.tensor(keep, dtype=torch.long))

    def rnn_input(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Normalized observations -> (RNN input, [proprioception, IMU code], ladder code)."""
        pi = torch.cat([x.index_select(-1, self.proprio_index), self.imu_encoder(x[..., self.i0 : self.i1])], dim=-1)
        e = self.extero_encoder(x[..., self.e0 : self.e1])
        return torch.cat([pi, e], dim=-1), pi, e

    def head_input(self, pi: torch.Tensor, e: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
        """Action-MLP input: [proprioception, IMU code, belief], the belief b = W_b h + sigmoid(W_a h) * e."""
        return torch.cat([pi, self.belief(h) + torch.sigmoid(self.gate(h)) * e], dim=-1)


class BeliefStudentModel(MLPModel):
    is_recurrent: bool = True

    def __init__(
        self,
        obs: TensorDict,
        obs_groups: dict[str, list[str]],
        obs_set: str,
        output_dim: int,
        hidden_dims: tuple[int, ...] = (512, 256, 128),
        activation: str = "elu",
        obs_normalization: bool = True,
        distribution_cfg: dict | None = None,
        imu_group: str = "student_imu",
        extero_group: str = "student_ladder",
        reconstruction_group: str = "privileged",
        encoder_hidden_dims: tuple[int, ...] = (64,),
        imu_encoder_dim: int = 32,
        extero_encoder_dim: int = 32,
        rnn_type: str = "gru",
        rnn_hidden_dim: int = 256,
        rnn_num_layers: int = 1,
        decoder_hidden_dims: tuple[int, ...] = (256, 128),
    ) -> None:
        groups = obs_groups[obs_set]
        for role, g in (("imu_group", imu_group), ("extero_group", extero_group)):
            if g not in groups:
                raise ValueError(f"{role} {g!r} is not among the {obs_set!r} groups {groups}")
        if reconstruction_group not in obs.keys():
            raise ValueError(
                f"reconstruction_group {reconstruction_group!r} is not an observation group of this "
                f"env: {sorted(obs.keys())}"
            )
        if rnn_type not in ("gru", "lstm"):
            raise ValueError(f"rnn_type {rnn_type!r}: choose 'gru' or 'lstm'")
        slices, start = {}, 0
        for g in groups:
            size = obs[g].shape[-1]
            if g == imu_group:
                slices["imu"] = (start, start + size)
            if g == extero_group:
                slices["extero"] = (start, start + size)
            start += size
        obs_dim = start
        # [proprioception, IMU code, ladder code]: the RNN's input and, with the belief for the ladder code,
        # the action MLP's (read by _get_latent_dim inside MLPModel.__init__)
        self._head_dim = (
            obs_dim
            - (slices["imu"][1] - slices["imu"][0])
            - (slices["extero"][1] - slices["extero"][0])
            + imu_encoder_dim
            + extero_encoder_dim
        )
        super().__init__(
            obs, obs_groups, obs_set, output_dim, hidden_dims, activation, obs_normalization, distribution_cfg
        )
        self.parts = _BeliefParts(
            slices, obs_dim, encoder_hidden_dims, imu_encoder_dim, extero_encoder_dim, rnn_hidden_dim, activation
        )
        self.rnn = RNN(self._head_dim, rnn_hidden_dim, rnn_num_layers, rnn_type)
        self.reconstruction_group = reconstruction_group
        self.reconstruction_dim = obs[reconstruction_group].shape[-1]
        self.decoder = MLP(rnn_hidden_dim, self.reconstruction_dim, list(decoder_hidden_dims), activation)
        self.target_normalizer = EmpiricalNormalization(self.reconstruction_dim)
        self.reconstruction: torch.Tensor | None = None  # the decoder's output of the last forward pass

    def _get_latent_dim(self) -> int:
        return self._head_dim

    def get_latent(
        self, obs: TensorDict, masks: torch.Tensor | None = None, hidden_state: HiddenState = None
    ) -> torch.Tensor:
        if masks is not None:
            raise NotImplementedError(
                "BeliefStudentModel runs step by step (distillation); padded trajectory "
                "batches (recurrent PPO) are not supported"
            )
        x = self.obs_normalizer(torch.cat([obs[g] for g in self.obs_groups], dim=-1))
        z, pi, e = self.parts.rnn_input(x)
        h = self.rnn(z, masks, hidden_state).squeeze(0)
        self.reconstruction = self.decoder(h)
        return self.parts.head_input(pi, e, h)

    def reconstruction_target(self, obs: TensorDict) -> torch.Tensor:
        """The privileged state the decoder should give: normalized by the running statistics."""
        return self.target_normalizer(obs[self.reconstruction_group])

    def reset(self, dones: torch.Tensor | None = None, hidden_state: HiddenState = None) -> None:
        self.rnn.reset(dones, hidden_state)

    def get_hidden_state(self) -> HiddenState:
        return self.rnn.hidden_state

    def detach_hidden_state(self, dones: torch.Tensor | None = None) -> None:
        self.rnn.detach_hidden_state(dones)

    def update_target_normalization(self, obs: TensorDict) -> None:
        """Running statistics of the reconstruction target (BeliefDistillation: before each update)."""
        if self.obs_normalization:
            self.target_normalizer.update(obs[self.reconstruction_group])

    def as_jit(self) -> nn.Module:
        return _StudentLSTMJit(self) if isinstance(self.rnn.rnn, nn.LSTM) else _StudentGRUJit(self)

    def as_onnx(self, verbose: bool = False) -> nn.Module:
        return _StudentOnnx(self)


class _StudentExport(nn.Module):
    """Deterministic CPU copy of the student for deployment."""

    is_recurrent: bool = True

    def __init__(self, model: BeliefStudentModel) -> None:
        super().__init__()
        self.obs_normalizer = copy.deepcopy(model.obs_normalizer).cpu()
        self.parts = copy.deepcopy(model.parts).cpu()
        self.rnn = copy.deepcopy(model.rnn.rnn).cpu()
        self.mlp = copy.deepcopy(model.mlp).cpu()
        self.deterministic_output = (
            model.distribution.as_deterministic_output_module() if model.distribution is not None else nn.Identity()
        )
        self.input_size = model.obs_dim
        self.is_lstm = isinstance(self.rnn, nn.LSTM)
        self.hidden_size, self.num_layers = self.rnn.hidden_size, self.rnn.num_layers


class _StudentGRUJit(_StudentExport):
    """TorchScript: one step per call on a single robot (batch 1), the hidden state kept in a buffer."""

    def __init__(self, model: BeliefStudentModel) -> None:
        super().__init__(model)
        self.register_buffer("hidden_state", torch.zeros(self.num_layers, 1, self.hidden_size))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.obs_normalizer(x)
        z, pi, e = self.parts.rnn_input(x)
        out, h = self.rnn(z.unsqueeze(0), self.hidden_state)
        self.hidden_state[:] = h
        return self.deterministic_output(self.mlp(self.parts.head_input(pi, e, out.squeeze(0))))

    @torch.jit.export
    def reset(self) -> None:
        self.hidden_state.zero_()


class _StudentLSTMJit(_StudentExport):
    """As _StudentGRUJit, with the LSTM's cell state in a second buffer."""

    def __init__(self, model: BeliefStudentModel) -> None:
        super().__init__(model)
        self.register_buffer("hidden_state", torch.zeros(self.num_layers, 1, self.hidden_size))
        self.register_buffer("cell_state", torch.zeros(self.num_layers, 1, self.hidden_size))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.obs_normalizer(x)
        z, pi, e = self.parts.rnn_input(x)
        out, (h, c) = self.rnn(z.unsqueeze(0), (self.hidden_state, self.cell_state))
        self.hidden_state[:] = h
        self.cell_state[:] = c
        return self.deterministic_output(self.mlp(self.parts.head_input(pi, e, out.squeeze(0))))

    @torch.jit.export
    def reset(self) -> None:
        self.hidden_state.zero_()
        self.cell_state.zero_()


class _StudentOnnx(_StudentExport):
    """ONNX: (obs [B, n], h_in [layers, B, hidden]) -> (actions, h_out); an LSTM also takes c_in, gives c_out."""

    def forward(self, obs: torch.Tensor, h_in: torch.Tensor, c_in: torch.Tensor | None = None):
        x = self.obs_normalizer(obs)
        z, pi, e = self.parts.rnn_input(x)
        if self.is_lstm:
            out, (h, c) = self.rnn(z.unsqueeze(0), (h_in, c_in))
        else:
            out, h = self.rnn(z.unsqueeze(0), h_in)
        actions = self.deterministic_output(self.mlp(self.parts.head_input(pi, e, out.squeeze(0))))
        return (actions, h, c) if self.is_lstm else (actions, h)

    def get_dummy_inputs(self) -> tuple[torch.Tensor, ...]:
        h = torch.zeros(self.num_layers, 1, self.hidden_size)
        return (torch.zeros(1, self.input_size), h, h.clone()) if self.is_lstm else (torch.zeros(1, self.input_size), h)

    @property
    def input_names(self) -> list[str]:
        return ["obs", "h_in", "c_in"] if self.is_lstm else ["obs", "h_in"]

    @property
    def output_names(self) -> list[str]:
        return ["actions", "h_out", "c_out"] if self.is_lstm else ["actions", "h_out"]
