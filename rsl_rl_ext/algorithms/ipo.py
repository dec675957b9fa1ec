"""Interior-point Policy Optimization (Liu et al. 2020) with adaptive constraint thresholds (after Kim et
al. 2023, "Not Only Rewards But Also Constraints"), as a subclass of rsl-rl's PPO.

Constraints k = 1..K are per-step costs c_k >= 0 returned by the env in ``extras["costs"]`` ([N, K]).
J_Ck is their mean per-step value under the current policy (the batch average of what the env measured).
The objective adds to PPO's clipped surrogate a log barrier for each constraint,

    L = L_clip + sum_k -log(d_k - J^_Ck) / t,   J^_Ck = J_Ck + d_k E[max(ratio A^_Ck, clip(ratio) A^_Ck)],

where A^_Ck are GAE advantages of the costs (from a K-head cost critic), centred and scaled to unit
standard deviation per constraint. The ratio-weighted cost surrogate carries the constraint's policy
gradient (a barrier on the batch's measured J_Ck alone would be a constant); it is clipped pessimistically,
as PPO clips the reward side, so that the cost term respects the same trust region. Scaling: one
standard deviation of cost advantage counts as one threshold's worth of cost, so the barrier pulls with
weight 1 / (t m_k) against the reward surrogate's normalized advantages, m_k = (d_k - J^_Ck) / d_k the
relative margin, whatever the cost's units or the policy's noise. Past a margin of eps the barrier continues
linearly (slope 1 / (t eps)), so a policy that is, or steps, outside the feasible set is pushed back with
a bounded gradient instead of a log of a negative number.

Why these two choices (measured on ladder_teacher, H100, 4096 envs): with raw cost advantages (return
units) and the cost surrogate unclipped on its decreasing side, the barrier moved the policy past the
trust region in every mini-batch, PPO's adaptive-KL schedule cut the learning rate to its 1e-5 floor
in the first iteration and it stayed there (33 iterations: the policy's entropy did not move).

Adaptive thresholds: a constraint starts at d_k = max(target_k, J_Ck + slack_k) (feasible by
construction, so an infeasible start needs no special case) and after every rollout tightens,
d_k <- max(target_k, min(d_k, J_Ck + slack_k)) with slack_k = max(slack_abs, slack_rel * J_Ck): it never
loosens, follows the policy's progress down and stops at the target.
"""

from __future__ import annotations

import copy

import torch
import torch.nn as nn
from rsl_rl.algorithms import PPO
from tensordict import TensorDict


class IPO(PPO):
    def __init__(
        self,
        actor,
        critic,
        storage,
        cost_names: list[str] | tuple[str, ...] = ("cost",),
        cost_targets: list[float] | tuple[float, ...] = (0.0,),
        barrier_t: float = 2.0,
        barrier_eps: float = 0.02,
        slack_abs: float = 0.005,
        slack_rel: float = 0.2,
        cost_gamma: float | None = None,
        cost_lam: float | None = None,
        cost_value_coef: float = 1.0,
        **kwargs,
    ) -> None:
        super().__init__(actor, critic, storage, **kwargs)
        self._refuse_unsupported_options()
        if len(cost_names) != len(cost_targets):
            raise ValueError(f"cost_names {list(cost_names)} and cost_targets {list(cost_targets)} differ in length")
        self.cost_names = tuple(cost_names)
        self.num_costs = len(cost_names)
        self.barrier_t, self.barrier_eps = float(barrier_t), float(barrier_eps)
        self.slack_abs, self.slack_rel = float(slack_abs), float(slack_rel)
        self.cost_gamma = self.gamma if cost_gamma is None else cost_gamma
        self.cost_lam = self.lam if cost_lam is None else cost_lam
        self.cost_value_coef = cost_value_coef
        # K-head cost critic: the reward critic's architecture with K outputs
        self.cost_critic = copy.deepcopy(self._raw_critic)
        last = self.cost_critic.mlp[-1]
        self.cost_critic.mlp[-1] = nn.Linear(last.in_features, self.num_costs)
        self.cost_critic.to(self.device)
        self.optimizer.add_param_group({"params": self.cost_critic.parameters(), "lr": self.learning_rate})
        dev, k = self.device, self.num_costs
        self.cost_targets = torch.tensor(cost_targets, dtype=torch.float32, device=dev)
        self.thresholds = torch.full((k,), float("nan"), device=dev)  # set from the first rollout
        self.cost_rate = torch.zeros(k, device=dev)  # J_Ck of the last rollout
        t, n = storage.num_transitions_per_env, storage.num_envs
        self.cost_buf = torch.zeros(t, n, k, device=dev)
        self.raw_cost_buf = torch.zeros(t, n, k, device=dev)
        self.cost_value_buf = torch.zeros(t, n, k, device=dev)
        self.cost_return_buf = torch.zeros(t, n, k, device=dev)
        self._step = 0

    def _refuse_unsupported_options(self) -> None:
        """IPO's update is its own pass over feed-forward mini-batches (the barrier needs each mini-batch's
        ratios and cost advantages, for which PPO's update has no hook): PPO options that live only in PPO's
        update would be dropped silently, so they are refused here."""
        unsupported = {
            "symmetry_cfg (symmetry augmentation)": self.symmetry is not None,
            "rnd_cfg (random network distillation)": self.rnd is not None,
            "use_mixed_precision": self.use_mixed_precision,
            "normalize_advantage_per_mini_batch": self.normalize_advantage_per_mini_batch,
            "a recurrent actor or critic": self.actor.is_recurrent or self.critic.is_recurrent,
        }
        used = [name for name, on in unsupported.items() if on]
        if used:
            raise ValueError(
                f"IPO does not support {', '.join(used)}: its update handles feed-forward actor and critic "
                "without these PPO options; use PPO (class_name 'PPO') for them"
            )

    # ------------------------------------------------------------------------------------ rollout
    def act(self, obs: TensorDict) -> torch.Tensor:
        actions = super().act(obs)
        self._cost_values = self.cost_critic(obs).detach()
        return actions

    def process_env_step(self, obs, rewards, dones, extras) -> None:
        if "costs" not in extras:
            raise KeyError("IPO needs per-step constraint costs in extras['costs'] ([num_envs, K])")
        names = extras.get("cost_names")
        if names is not None and tuple(names) != self.cost_names:
            raise ValueError(
                f"the env's cost columns are {list(names)}; IPO was configured for {list(self.cost_names)}"
            )
        costs = extras["costs"].to(self.device).float()
        if costs.shape[-1] != self.num_costs:
            raise ValueError(
                f"extras['costs'] has {costs.shape[-1]} columns, IPO is configured for "
                f"{self.num_costs}: {list(self.cost_names)}"
            )
        step = self.storage.step
        self.raw_cost_buf[step] = costs  # J_Ck: what the env measured, without the bootstrap below
        if "time_outs" in extras:  # bootstrap costs on time-outs, as PPO does for rewards
            costs = costs + self.cost_gamma * self._cost_values * extras["time_outs"].to(self.device)[:, None].float()
        self.cost_buf[step] = costs
        self.cost_value_buf[step] = self._cost_values
        super().process_env_step(obs, rewards, dones, extras)

    def compute_returns(self, obs: TensorDict) -> None:
        super().compute_returns(obs)
        st = self.storage
        last = self.cost_critic(obs).detach()
        adv = torch.zeros_like(last)
        for step in reversed(range(st.num_transitions_per_env)):
            next_values = last if step == st.num_transitions_per_env - 1 else self.cost_value_buf[step + 1]
            not_done = 1.0 - st.dones[step].float()  # [N, 1]
            delta = self.cost_buf[step] + not_done * self.cost_gamma * next_values - self.cost_value_buf[step]
            adv = delta + not_done * self.cost_gamma * self.cost_lam * adv
            self.cost_return_buf[step] = adv + self.cost_value_buf[step]
        # J_Ck: mean per-step cost of this rollout (of all ranks' worlds); thresholds start above it and only
        # tighten, the same on every rank
        self.cost_rate = self.raw_cost_buf.mean(dim=(0, 1))
        if self.is_multi_gpu:
            torch.distributed.all_reduce(self.cost_rate, op=torch.distributed.ReduceOp.SUM)
            self.cost_rate /= self.gpu_world_size
        slack = torch.maximum(torch.full_like(self.cost_rate, self.slack_abs), self.slack_rel * self.cost_rate)
        proposal = torch.maximum(self.cost_targets, self.cost_rate + slack)
        self.thresholds = torch.where(
            torch.isnan(self.thresholds),
            proposal,
            torch.maximum(self.cost_targets, torch.minimum(self.thresholds, proposal)),
        )

    # ------------------------------------------------------------------------------------ update
    def barrier(self, j_hat: torch.Tensor) -> torch.Tensor:
        """-log(d - J^)/t per constraint, continued linearly past d - eps (finite gradient everywhere)."""
        gap = self.thresholds - j_hat
        eps = self.barrier_eps * torch.clamp(self.thresholds, min=1e-3)
        inside = -torch.log(torch.clamp(gap, min=1e-12))
        outside = -torch.log(eps) + (eps - gap) / eps
        return torch.where(gap > eps, inside, outside) / self.barrier_t

    def update(self) -> dict[str, float]:
        """PPO's update (epochs x mini-batches, adaptive KL learning rate, clipped value loss) with the
        constraint barriers and the cost critic's loss added to every mini-batch's loss."""
        st = self.storage
        costs_adv = (self.cost_return_buf - self.cost_value_buf).flatten(0, 1)
        costs_adv = (costs_adv - costs_adv.mean(0, keepdim=True)) / (costs_adv.std(0, keepdim=True) + 1e-8)
        return self._update(
            st.observations.flatten(0, 1),
            st.actions_log_prob.flatten(0, 1).squeeze(-1),
            st.actions.flatten(0, 1),
            costs_adv,
            self.cost_return_buf.flatten(0, 1),
            (st.num_envs * st.num_transitions_per_env) // self.num_mini_batches,
        )

    def _update(self, obs_flat, old_logp, actions, costs_adv, costs_ret, mini) -> dict[str, float]:
        """One pass of PPO's update (epochs x mini-batches) with the constraint barrier and cost critic."""
        st = self.storage
        values_flat, returns_flat = st.values.flatten(0, 1), st.returns.flatten(0, 1)
        adv_flat = st.advantages.flatten(0, 1)
        old_params = tuple(p.flatten(0, 1) for p in st.distribution_params)
        totals = {"value": 0.0, "surrogate": 0.0, "entropy": 0.0, "cost_value": 0.0}
        barrier_sum = torch.zeros(self.num_costs, device=self.device)
        thresholds = self.thresholds.clone()  # a normal tensor (set during the rollout, in inference mode)
        n_updates = 0
        for _ in range(self.num_learning_epochs):
            perm = torch.randperm(mini * self.num_mini_batches, device=self.device)
            for i in range(self.num_mini_batches):
                idx = perm[i * mini : (i + 1) * mini]
                ob = obs_flat[idx]
                self.actor(ob, stochastic_output=True)
                logp = self.actor.get_output_log_prob(actions[idx])
                entropy = self.actor.output_entropy
                params = self.actor.output_distribution_params
                if self.desired_kl is not None and self.schedule == "adaptive":
                    with torch.inference_mode():  # as PPO: the mean KL of all ranks, rank 0's rate everywhere
                        kl = self.actor.get_kl_divergence(tuple(p[idx] for p in old_params), params).mean()
                        if self.is_multi_gpu:
                            torch.distributed.all_reduce(kl, op=torch.distributed.ReduceOp.SUM)
                            kl /= self.gpu_world_size
                        if kl > self.desired_kl * 2.0:
                            self.learning_rate = max(1e-5, self.learning_rate / 1.5)
                        elif 0.0 < kl < self.desired_kl / 2.0:
                            self.learning_rate = min(1e-2, self.learning_rate * 1.5)
                        if self.is_multi_gpu:
                            rate = torch.tensor(self.learning_rate, device=self.device)
                            torch.distributed.broadcast(rate, src=0)
                            self.learning_rate = rate.item()
                        for group in self.optimizer.param_groups:
                            group["lr"] = self.learning_rate
                ratio = torch.exp(logp - old_logp[idx])
                adv = adv_flat[idx].squeeze(-1)
                surrogate = torch.max(-adv * ratio, -adv * ratio.clamp(1 - self.clip_param, 1 + self.clip_param)).mean()
                values = self.critic(ob)
                if self.use_clipped_value_loss:
                    v_clip = values_flat[idx] + (values - values_flat[idx]).clamp(-self.clip_param, self.clip_param)
                    value_loss = torch.max(
                        (values - returns_flat[idx]).pow(2), (v_clip - returns_flat[idx]).pow(2)
                    ).mean()
                else:
                    value_loss = (returns_flat[idx] - values).pow(2).mean()
                # constraint surrogate: J^_k = J_k + d_k E[max(ratio A^_Ck, clip(ratio) A^_Ck)] (pessimistic
                # clip as on the reward side; A^ normalized, so one std counts as one threshold d_k)
                # (performance difference lemma: the change of the per-step cost rate is E[A_C] under the
                # new policy, estimated by importance weights)
                a_c = costs_adv[idx]
                r = ratio[:, None]
                r_clip = r.clamp(1 - self.clip_param, 1 + self.clip_param)
                j_hat = self.cost_rate + thresholds * torch.max(r * a_c, r_clip * a_c).mean(0)
                barrier = self.barrier(j_hat)
                cost_value_loss = (self.cost_critic(ob) - costs_ret[idx]).pow(2).mean()
                loss = (
                    surrogate
                    + self.value_loss_coef * value_loss
                    - self.entropy_coef * entropy.mean()
                    + barrier.sum()
                    + self.cost_value_coef * cost_value_loss
                )
                self.optimizer.zero_grad()
                loss.backward()
                if self.is_multi_gpu:
                    self.reduce_parameters()
                for module in (self.actor, self.critic, self.cost_critic):
                    nn.utils.clip_grad_norm_(module.parameters(), self.max_grad_norm)
                self.optimizer.step()
                totals["value"] += value_loss.item()
                totals["surrogate"] += surrogate.item()
                totals["entropy"] += entropy.mean().item()
                totals["cost_value"] += cost_value_loss.item()
                barrier_sum += barrier.detach()
                n_updates += 1
        obs = self.storage.observations.flatten(0, 1)
        self.actor.update_normalization(obs)
        self.critic.update_normalization(obs)
        self.cost_critic.update_normalization(obs)
        self.storage.clear()
        out = {k: v / n_updates for k, v in totals.items()}
        for k, name in enumerate(self.cost_names):
            out[f"cost_{name}"] = float(self.cost_rate[k])
            out[f"threshold_{name}"] = float(self.thresholds[k])
            out[f"barrier_{name}"] = float(barrier_sum[k] / n_updates)
        return out

    # ---------------------------------------------------------------------------------- multi-GPU
    def broadcast_parameters(self) -> None:
        super().broadcast_parameters()
        for tensor in self.cost_critic.state_dict().values():
            torch.distributed.broadcast(tensor, src=0)

    def reduce_parameters(self) -> None:
        from itertools import chain

        from rsl_rl.utils import reduce_gradients_in_buckets

        params = chain(self.actor.parameters(), self.critic.parameters(), self.cost_critic.parameters())
        if self.rnd:
            params = chain(params, self.rnd.parameters())
        reduce_gradients_in_buckets(params, self.gpu_world_size, self.grad_reduce_bucket_mb)

    # -------------------------------------------------------------------------- save / load / modes
    def train_mode(self) -> None:
        super().train_mode()
        self.cost_critic.train()

    def eval_mode(self) -> None:
        super().eval_mode()
        self.cost_critic.eval()

    def save(self) -> dict:
        saved = super().save()
        saved["cost_critic_state_dict"] = self.cost_critic.state_dict()
        saved["ipo_state"] = {
            "thresholds": self.thresholds.cpu(),
            "cost_rate": self.cost_rate.cpu(),
            "cost_names": list(self.cost_names),
        }
        return saved

    def load(self, loaded_dict: dict, load_cfg: dict | None, strict: bool) -> bool:
        if "cost_critic_state_dict" in loaded_dict and (load_cfg is None or load_cfg.get("critic")):
            self.cost_critic.load_state_dict(loaded_dict["cost_critic_state_dict"], strict=strict)
        if "ipo_state" in loaded_dict:
            state = loaded_dict["ipo_state"]
            if list(state["cost_names"]) != list(self.cost_names):
                raise ValueError(f"checkpoint constraints {state['cost_names']} differ from {list(self.cost_names)}")
            self.thresholds = state["thresholds"].to(self.device)
            self.cost_rate = state["cost_rate"].to(self.device)
        # the optimizer's param groups include the cost critic: PPO.load restores them all
        return super().load(loaded_dict, load_cfg, strict)
