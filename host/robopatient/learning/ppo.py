"""PPO (clipped surrogate) for one-step episodes: one trial = one action = one reward.

With one-step episodes the return is the reward, so the advantage is reward - V(obs). The agent
stores each action's log-probability when it acts (the answer arrives seconds later) and, on
`feedback`, appends (obs, action, log-prob, reward) to its buffer; every `update_every` new
transitions it runs `epochs` passes of minibatch Adam over the buffer (all of it since the last
update when `window` = 0, as in the study; otherwise the last `window` transitions).

Loss per minibatch: clipped surrogate + value_coef * (V - r)^2 - entropy_coef * entropy.
`ratio_reference` says what the ratio's denominator is: "behaviour" = the policy that chose the
action (textbook PPO; right when each transition is used in one update only), "previous" = the
policy just before this update (a trust region per update; for a sliding window whose old
transitions were chosen by much older policies - see learning/README.md).

Torch on the CPU with its own `torch.Generator`: seeded runs are deterministic and
`state_dict()` holds networks, optimiser, buffer and generator, so a resumed agent continues
exactly. Everything in the state is safe for `torch.load(..., weights_only=True)`.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import torch
from scipy.stats import norm
from torch import nn
from torch.distributions import Normal

from robopatient.config import ConfigError, LearningConfig, PPOConfig
from robopatient.learning.agent import Agent, Decision
from robopatient.learning.prior import Prior, mean_reward, prior_logits


def clipped_surrogate_loss(log_prob: torch.Tensor, old_log_prob: torch.Tensor,
                           advantage: torch.Tensor, clip: float) -> torch.Tensor:
    """PPO's policy loss: -mean(min(r A, clip(r, 1 - eps, 1 + eps) A)), r = exp(logp - logp_old)."""
    # Bounding log r keeps exp() finite when a large step moves a rare action's probability by
    # many orders of magnitude (inf * A would turn the loss, then every weight, into NaN); at
    # |log r| = 20 the clipped objective is far outside the trust region either way.
    ratio = torch.exp(torch.clamp(log_prob - old_log_prob, -20.0, 20.0))
    clipped = torch.clamp(ratio, 1.0 - clip, 1.0 + clip)
    return -torch.min(ratio * advantage, clipped * advantage).mean()


def entropy_coefficient(preset: PPOConfig, learned: int) -> float:
    """Linear schedule from entropy_start to entropy_end over entropy_decay_trials."""
    if preset.entropy_decay_trials <= 0:
        return preset.entropy_start
    w = min(learned / preset.entropy_decay_trials, 1.0)
    return preset.entropy_start + w * (preset.entropy_end - preset.entropy_start)


def output_layer(net: nn.Sequential) -> nn.Linear:
    """The last layer of a network built by `mlp` (indexing a Sequential is typed as any Module)."""
    layer = net[-1]
    if not isinstance(layer, nn.Linear):
        raise TypeError(f"the network ends in {type(layer).__name__}, not a linear layer")
    return layer


def mlp(sizes: list[int], activation: str, init: str, out_gain: float) -> nn.Sequential:
    act = {"tanh": nn.Tanh, "relu": nn.ReLU}[activation]
    layers: list[nn.Module] = []
    for i, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:])):
        linear = nn.Linear(n_in, n_out)
        last = i == len(sizes) - 2
        if init == "orthogonal":  # the usual PPO initialisation; a small last layer starts ~uniform
            nn.init.orthogonal_(linear.weight, out_gain if last else float(np.sqrt(2.0)))
            nn.init.zeros_(linear.bias)
        layers.append(linear)
        if not last:
            layers.append(act())
    return nn.Sequential(*layers)


class PPOAgent(Agent):
    kind = "ppo"

    def __init__(self, config: LearningConfig, seed: int, name: str, preset: PPOConfig,
                 prior: Prior | None = None):
        super().__init__(config, seed, name)
        self.preset = preset
        self.discrete = self.space.kind == "discrete"
        self.factored = self.discrete and preset.policy == "factored"
        n_amp, n_pitch = self.space.shape
        n_out = (n_amp + n_pitch if self.factored else self.space.n) if self.discrete else 2
        with torch.random.fork_rng(devices=[]):  # seeded init without touching the global stream
            torch.manual_seed(self.seed)
            self.actor = mlp([self.obs_size, *preset.hidden, n_out], preset.activation, preset.init,
                             preset.policy_init_gain)
            self.critic = mlp([self.obs_size, *preset.hidden, 1], preset.activation, preset.init, 1.0)
        # Factored policy: logits = actor output x head_basis^T (identity unless a prior sets it).
        self.head_basis = torch.eye(n_out)
        if prior is not None:
            self._start_from(prior)
        # The actor's output bias is the part every force shares; the rest is force-dependent.
        shared = [output_layer(self.actor).bias]
        per_force = [q for q in self.actor.parameters() if q is not shared[0]]
        if not self.discrete:
            self.log_std = nn.Parameter(torch.full((2,), float(preset.log_std_init)))
            shared.append(self.log_std)
        lr = preset.prior_lr if prior is not None and preset.prior_lr else preset.lr
        self.optimizer = torch.optim.Adam([
            {"params": shared, "lr": lr},
            {"params": per_force, "lr": lr * preset.force_lr_scale},
            {"params": list(self.critic.parameters()), "lr": preset.critic_lr or lr}],
            betas=(preset.adam_betas[0], preset.adam_betas[1]))
        self.generator = torch.Generator().manual_seed(self.seed)
        self.buffer: list[tuple[list[float], Any, float, float]] = []  # (obs, action, log-prob, reward)
        self.pending = 0  # transitions since the last update
        self.learned = 0  # transitions learned from in total (drives the entropy schedule)
        self.updates = 0

    def _start_from(self, prior: Prior) -> None:
        """From the population: the critic starts at its mean reward; a factored policy learns
        along the directions in which earlier participants' preferences differ (prior_shape_gain,
        Prior.effect_bases); the policy leans by prior_logit_scale (default 0) towards the sounds
        no earlier participant disliked (learning/README.md)."""
        if not self.discrete:
            raise ConfigError(f"agent {self.name!r}: a population prior needs the discrete action space")
        amps, pitches = list(self.space.amplitudes), list(self.space.pitches)
        table = prior.grid_table(None, amps, pitches)
        safe = prior.safe_scores(amps, pitches)
        scale = self.preset.prior_logit_scale
        if self.factored:
            bias = np.concatenate([prior_logits(safe.mean(1), scale), prior_logits(safe.mean(0), scale)])
        else:
            bias = prior_logits(safe.reshape(-1), scale)
        if self.factored and self.preset.prior_shape_gain > 0:
            blocks = [torch.as_tensor(b, dtype=torch.float32)
                      for b in prior.effect_bases(amps, pitches, self.preset.prior_shape_gain)]
            self.head_basis = torch.block_diag(*blocks)
        c = self.config
        with torch.no_grad():
            output_layer(self.actor).bias.copy_(torch.as_tensor(bias, dtype=torch.float32))
            output_layer(self.critic).bias.fill_(mean_reward(float(table.mean()), c.reward_agree, c.reward_disagree))
        self.prior_source = prior.source()

    # ----------------------------------------------------------------- policy

    def _log_probs_all(self, obs: torch.Tensor) -> torch.Tensor:
        """Discrete: log pi(a | obs) for every action, [batch, n]."""
        out = self.actor(obs)
        if not self.factored:
            return torch.log_softmax(out, dim=-1)
        n_amp, n_pitch = self.space.shape
        out = out @ self.head_basis.T
        la = torch.log_softmax(out[:, :n_amp], dim=-1)
        lp = torch.log_softmax(out[:, n_amp:], dim=-1)
        return (la[:, :, None] + lp[:, None, :]).reshape(obs.shape[0], -1)

    def _gaussian(self, obs: torch.Tensor) -> Normal:
        return Normal(self.actor(obs), torch.exp(self.log_std))

    def _log_prob_entropy(self, obs: torch.Tensor, actions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        if self.discrete:
            logp = self._log_probs_all(obs)
            entropy = -(logp.exp() * logp).sum(-1)
            return logp.gather(1, actions[:, None]).squeeze(1), entropy
        dist = self._gaussian(obs)
        return dist.log_prob(actions).sum(-1), dist.entropy().sum(-1)

    def _choose(self, obs: np.ndarray) -> Decision:
        with torch.inference_mode():
            o = torch.from_numpy(obs)[None]
            value = float(self.critic(o)[0, 0])
            if self.discrete:
                logp = self._log_probs_all(o)[0]
                probs = logp.exp()
                a = int(torch.multinomial(probs, 1, generator=self.generator))
                amp, pitch = self.space.values(a)
                return Decision(obs, amp, pitch, a, None, probs.double().numpy(), float(logp[a]), value)
            dist = self._gaussian(o)
            u = dist.loc[0] + dist.scale[0] * torch.randn(2, generator=self.generator)
            amp, pitch = self.space.continuous_values(u.numpy())
            return Decision(obs, amp, pitch, self.space.cell_of(u.numpy()), u.numpy().copy(), None,
                            float(dist.log_prob(u[None]).sum()), value)

    def policy_table(self, forces: list[float]) -> np.ndarray:
        obs = torch.from_numpy(self.observations(forces))
        with torch.inference_mode():
            if self.discrete:
                return self._log_probs_all(obs).exp().double().numpy().reshape(len(forces), *self.space.shape)
            dist = self._gaussian(obs)
            mean, std = dist.loc.double().numpy(), dist.scale.double().numpy()
        # Gaussian mass per grid cell; clipping puts the tails into the outer cells.
        amp_iv, pitch_iv = self.space.level_intervals()
        tables = []
        for m, s in zip(mean, std):
            p_pitch = norm.cdf(pitch_iv[:, 1], m[0], s[0]) - norm.cdf(pitch_iv[:, 0], m[0], s[0])
            p_amp = norm.cdf(amp_iv[:, 1], m[1], s[1]) - norm.cdf(amp_iv[:, 0], m[1], s[1])
            tables.append(np.outer(p_amp, p_pitch))
        return np.stack(tables)

    def _best_actions(self, forces, table):
        if self.discrete:
            return super()._best_actions(forces, table)
        with torch.inference_mode():  # continuous: the policy's mean sound
            means = self.actor(torch.from_numpy(self.observations(forces))).numpy()
        return [(self.space.cell_of(m), *self.space.continuous_values(m)) for m in means]

    def _p_agree_estimates(self, forces, best):
        # PPO has no per-action value: the critic's V(obs) is the expected reward of the current
        # policy there, which approaches the chosen sound's as the policy concentrates on it.
        with torch.inference_mode():
            values = self.critic(torch.from_numpy(self.observations(forces)))[:, 0].numpy()
        return [self._reward_to_p(float(v)) for v in values]

    # ----------------------------------------------------------------- learning

    def _learn(self, decision: Decision, reward: float) -> bool:
        # feedback() checked that the decision carries the action of this agent's kind
        action: int | list[float]
        if decision.action is not None and self.discrete:
            action = int(decision.action)
        else:
            assert decision.u is not None
            action = [float(v) for v in decision.u]
        self.buffer.append(([float(v) for v in decision.obs], action, float(decision.log_prob), reward))
        if self.preset.window:
            del self.buffer[:-self.preset.window]
        self.pending += 1
        self.learned += 1
        if self.pending < self.preset.update_every:
            return False
        self._update()
        return True

    def _update(self) -> None:
        p = self.preset
        obs = torch.tensor([t[0] for t in self.buffer], dtype=torch.float32)
        actions = torch.tensor([t[1] for t in self.buffer],
                               dtype=torch.long if self.discrete else torch.float32)
        rewards = torch.tensor([t[3] for t in self.buffer], dtype=torch.float32)
        with torch.no_grad():
            advantage = rewards - self.critic(obs)[:, 0]
            if p.ratio_reference == "previous":
                old_log_prob = self._log_prob_entropy(obs, actions)[0]
            else:
                old_log_prob = torch.tensor([t[2] for t in self.buffer], dtype=torch.float32)
            if p.normalize_advantage and len(self.buffer) > 1:
                advantage = (advantage - advantage.mean()) / (advantage.std() + 1e-8)
        entropy_coef = entropy_coefficient(p, self.learned)
        params = [q for g in self.optimizer.param_groups for q in g["params"]]
        n = len(self.buffer)
        sums = torch.zeros(4)  # policy loss, value loss, entropy, clip fraction (summed over minibatches)
        batches = 0
        for _ in range(p.epochs):
            order = torch.randperm(n, generator=self.generator)
            for start in range(0, n, p.minibatch):
                idx = order[start:start + p.minibatch]
                log_prob, entropy = self._log_prob_entropy(obs[idx], actions[idx])
                value_loss = (self.critic(obs[idx])[:, 0] - rewards[idx]).pow(2).mean()
                policy_loss = clipped_surrogate_loss(log_prob, old_log_prob[idx], advantage[idx], p.clip)
                loss = policy_loss + p.value_coef * value_loss - entropy_coef * entropy.mean()
                self.optimizer.zero_grad()
                loss.backward()
                if p.max_grad_norm > 0:
                    nn.utils.clip_grad_norm_(params, p.max_grad_norm)
                self.optimizer.step()
                with torch.no_grad():
                    clipped = ((log_prob - old_log_prob[idx]).exp() - 1.0).abs() > p.clip
                    sums += torch.stack([policy_loss, value_loss, entropy.mean(), clipped.float().mean()])
                batches += 1
        with torch.no_grad():  # CleanRL's approximate KL (k3 estimator) of the whole update
            log_ratio = self._log_prob_entropy(obs, actions)[0] - old_log_prob
            approx_kl = float(((log_ratio.exp() - 1.0) - log_ratio).mean())
        policy_loss_m, value_loss_m, entropy_m, clip_m = (sums / batches).tolist()
        self.last_update = {"update": self.updates + 1, "approx_kl": approx_kl, "clip_fraction": clip_m,
                            "entropy": entropy_m, "policy_loss": policy_loss_m, "value_loss": value_loss_m}
        if not p.window:
            self.buffer.clear()
        self.pending = 0
        self.updates += 1

    # ----------------------------------------------------------------- state

    def state_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "name": self.name, "seed": self.seed,
                "preset": dataclasses.asdict(self.preset), "action_space": self.space.kind,
                "actor": self.actor.state_dict(), "critic": self.critic.state_dict(),
                "log_std": None if self.discrete else self.log_std.detach().clone(),
                "optimizer": self.optimizer.state_dict(), "generator": self.generator.get_state(),
                "buffer": [list(t) for t in self.buffer], "pending": self.pending,
                "learned": self.learned, "updates": self.updates, "prior_source": self.prior_source,
                "head_basis": self.head_basis.clone()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self._check_state(state, self.kind)
        # Both sides judged by the saved state's prior: an agent resumed from its checkpoint is
        # built without the prior file (its state carries what the prior gave it).
        started_from = state.get("prior_source")
        if (_behaviour(state["preset"], started_from) != _behaviour(dataclasses.asdict(self.preset), started_from)
                or state["action_space"] != self.space.kind):
            raise ValueError(f"state of agent {self.name!r} was saved with other hyper-parameters or "
                             f"action space; make the agent from the same configuration")
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        if not self.discrete:
            with torch.no_grad():
                self.log_std.copy_(state["log_std"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.generator.set_state(state["generator"])
        self.buffer = [tuple(t) for t in state["buffer"]]
        self.pending, self.learned, self.updates = int(state["pending"]), int(state["learned"]), int(state["updates"])
        self.prior_source = state.get("prior_source")  # (states saved before priors existed: None)
        if state.get("head_basis") is not None:  # the basis the agent learned in, not today's prior's
            self.head_basis = state["head_basis"].clone()


def _behaviour(preset: dict[str, Any], prior_source: dict[str, Any] | None) -> dict[str, Any]:
    """The hyper-parameters that shape an agent's behaviour: the prior_* ones only matter for an
    agent that started from a prior (so states saved before they existed still resume)."""
    return {k: v for k, v in preset.items() if prior_source is not None or not k.startswith("prior_")}
