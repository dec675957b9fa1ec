"""rsl-rl's DAgger-style Distillation plus the belief decoder's reconstruction loss (paper, student training).

The student acts, the frozen teacher labels each visited state (``Distillation.act``); the update runs the
student over the batch's steps in order with its hidden state, and every ``gradient_length`` steps takes a
gradient step on

    behavior (student vs teacher actions) + reconstruction_coef * reconstruction,

the reconstruction being the MSE between the decoder's output and the normalized privileged state
(``BeliefStudentModel.reconstruction_target``). Logged as Loss/behavior, Loss/reconstruction and one
Loss/reconstruction_<term> per privileged term (``reconstruction_terms``: (name, size) in group order).
"""

from __future__ import annotations

import torch
import torch.nn as nn
from rsl_rl.algorithms import Distillation


class BeliefDistillation(Distillation):
    def __init__(
        self,
        student,
        teacher,
        storage,
        reconstruction_coef: float = 0.5,
        reconstruction_terms: list | tuple | None = None,
        **kwargs,
    ) -> None:
        super().__init__(student, teacher, storage, **kwargs)
        if kwargs.get("use_mixed_precision"):
            raise ValueError("BeliefDistillation does not support use_mixed_precision (its update runs in float32)")
        if not hasattr(student, "reconstruction_target"):
            raise TypeError(
                f"BeliefDistillation needs a student with a decoder (BeliefStudentModel), got {type(student).__name__}"
            )
        self.reconstruction_coef = reconstruction_coef
        terms = [(str(n), int(k)) for n, k in (reconstruction_terms or [])]
        size = student.reconstruction_dim
        if terms and sum(k for _, k in terms) != size:
            raise ValueError(
                f"reconstruction_terms {terms} cover {sum(k for _, k in terms)} entries; the "
                f"reconstruction target has {size}"
            )
        self.reconstruction_terms = terms

    def update(self) -> dict[str, float]:
        self.num_updates += 1
        sums = {"behavior": 0.0, "reconstruction": 0.0}
        term_sums = torch.zeros(len(self.reconstruction_terms), device=self.device)
        bounds = [0]
        for _, k in self.reconstruction_terms:
            bounds.append(bounds[-1] + k)
        loss, cnt = 0.0, 0
        # targets normalized with this batch included (else the first update regresses raw forces)
        self.student.update_target_normalization(self.storage.observations.flatten(0, 1))
        for _ in range(self.num_learning_epochs):
            self.student.reset(hidden_state=self.last_hidden_states[0])
            self.student.detach_hidden_state()
            for batch in self.storage.generator():
                actions = self.student(batch.observations)
                behavior = self.loss_fn(actions, batch.privileged_actions)
                error = (self.student.reconstruction - self.student.reconstruction_target(batch.observations)) ** 2
                reconstruction = error.mean()
                loss = loss + behavior + self.reconstruction_coef * reconstruction
                sums["behavior"] += behavior.item()
                sums["reconstruction"] += reconstruction.item()
                if len(self.reconstruction_terms):
                    per_entry = error.detach().mean(0)
                    term_sums += torch.stack([per_entry[a:b].mean() for a, b in zip(bounds[:-1], bounds[1:])])
                cnt += 1
                if cnt % self.gradient_length == 0:
                    self.optimizer.zero_grad()
                    loss.backward()
                    if self.is_multi_gpu:
                        self.reduce_parameters()
                    if self.max_grad_norm:
                        nn.utils.clip_grad_norm_(self.student.parameters(), self.max_grad_norm)
                    self.optimizer.step()
                    self.student.detach_hidden_state()
                    loss = 0.0
                dones = batch.dones.view(-1)
                self.student.reset(dones)
                self.student.detach_hidden_state(dones)
        self.last_hidden_states = (self.student.get_hidden_state(), None)
        self.student.detach_hidden_state()
        self.student.update_normalization(self.storage.observations.flatten(0, 1))
        self.storage.clear()
        out = {k: v / cnt for k, v in sums.items()}
        for (name, _), v in zip(self.reconstruction_terms, (term_sums / cnt).tolist()):
            out[f"reconstruction_{name}"] = v
        return out
