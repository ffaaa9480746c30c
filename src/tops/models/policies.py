"""Policies: an energy-based softmax policy for Discrete actions and a Gaussian one for Box actions.

Both take encoded observations (float tensors ``(B, obs_dim)``) and share one small interface:
``sample``, ``mode``, ``log_prob``, ``snapshot`` (the distribution's parameters, detached),
``kl(snapshot, obs)`` (mean ``KL(old || new)``), ``entropy`` and ``numpy_actor`` (the same
sampling rule in NumPy for the sampling loop, drawing from the same torch generator). Distributions are written out by
hand rather than through ``torch.distributions`` to avoid argument validation in the hot loop.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
import torch
from torch import nn

from .fast import NumpyNet
from .nets import build_net, joint_inputs, net_kwargs

LOG_2PI = math.log(2 * math.pi)


class EnergyPolicy(nn.Module):
    """``pi(a|s) ∝ exp(alpha * f((s, a); theta))`` with one-hot actions in the input (Sec. 2).

    ``alpha`` is the inverse temperature. The paper writes ``exp(tau f)`` for NPG and
    ``exp(f / tau)`` for PPO; both are ``alpha * f`` here, and both actors grow ``alpha`` by their
    step size each iteration (Eq. 11 and Eq. 12) so that ``f`` stays a bounded average of critic
    signals while the policy sharpens.
    """

    def __init__(self, obs_dim: int, n_actions: int, net_kwargs: dict, generator: torch.Generator):
        super().__init__()
        self.obs_dim, self.n_actions = obs_dim, n_actions
        self.f = build_net(in_dim=obs_dim + n_actions, out_dim=1, generator=generator, **net_kwargs)
        self.register_buffer("alpha", torch.tensor(1.0))  # Algorithm 1: tau_1 = 1
        self.register_buffer("eye", torch.eye(n_actions))

    def energies(self, obs: torch.Tensor) -> torch.Tensor:
        """``f((s, a); theta)`` for every action, ``(B, A)``."""
        return self.f(joint_inputs(obs, self.eye)).squeeze(-1)

    def logits(self, obs: torch.Tensor) -> torch.Tensor:
        return self.alpha * self.energies(obs)

    def log_probs(self, obs: torch.Tensor) -> torch.Tensor:
        """``log pi(.|s)``, ``(B, A)``."""
        return torch.log_softmax(self.logits(obs), dim=-1)

    def probs(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.softmax(self.logits(obs), dim=-1)

    def sample(self, obs: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        return torch.multinomial(self.probs(obs), 1, generator=generator).squeeze(-1)

    def mode(self, obs: torch.Tensor) -> torch.Tensor:
        return self.logits(obs).argmax(-1)

    def draw_noise(self, steps: int, batch: int, generator: torch.Generator | None) -> np.ndarray:
        """Uniforms for ``steps`` calls of ``numpy_actor`` on ``batch`` states, drawn at once."""
        return torch.rand((steps, batch), generator=generator, dtype=torch.float64).numpy()

    def numpy_actor(self, deterministic: bool) -> Callable[[np.ndarray, np.ndarray | None], np.ndarray]:
        """``act(obs (B, obs_dim) float32, noise (B,)) -> actions (B,)``: the argmax, or the
        inverse-CDF draw of ``pi(.|s)`` at the uniforms of ``draw_noise``."""
        f, alpha, eye = NumpyNet(self.f).function(), self.alpha.numpy(), self.eye.numpy()

        def act(obs: np.ndarray, noise: np.ndarray | None = None) -> np.ndarray:
            logits = alpha * f(joint_inputs(obs, eye))[..., 0]
            if deterministic:
                return logits.argmax(-1)
            cdf = np.cumsum(np.exp(logits - logits.max(-1, keepdims=True)), -1)
            return np.minimum((cdf < (noise * cdf[:, -1])[:, None]).sum(-1), self.n_actions - 1)

        return act

    def log_prob(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        return self.log_probs(obs).gather(-1, actions.long().unsqueeze(-1)).squeeze(-1)

    def snapshot(self, obs: torch.Tensor) -> torch.Tensor:
        with torch.no_grad():
            return self.log_probs(obs)

    def kl(self, old: torch.Tensor, obs: torch.Tensor) -> torch.Tensor:
        """Mean ``KL(pi_old || pi)`` over states, exact sum over actions."""
        return (old.exp() * (old - self.log_probs(obs))).sum(-1).mean()

    def entropy(self, obs: torch.Tensor) -> torch.Tensor:
        lp = self.log_probs(obs)
        return -(lp.exp() * lp).sum(-1)


class GaussianPolicy(nn.Module):
    """Diagonal Gaussian: mean from the network over the state, state-independent log-std."""

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        net_kwargs: dict,
        generator: torch.Generator,
        log_std_init: float = 0.0,
    ):
        super().__init__()
        self.obs_dim, self.action_dim = obs_dim, action_dim
        self.mean = build_net(in_dim=obs_dim, out_dim=action_dim, generator=generator, **net_kwargs)
        self.log_std = nn.Parameter(torch.full((action_dim,), float(log_std_init)))

    def sample(self, obs: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        mu = self.mean(obs)
        noise = torch.randn(mu.shape, generator=generator, dtype=mu.dtype)
        return mu + noise * self.log_std.exp()

    def mode(self, obs: torch.Tensor) -> torch.Tensor:
        return self.mean(obs)

    def draw_noise(self, steps: int, batch: int, generator: torch.Generator | None) -> np.ndarray:
        """Standard normals for ``steps`` calls of ``numpy_actor``, drawn at once."""
        return torch.randn((steps, batch, self.action_dim), generator=generator).numpy()

    def numpy_actor(self, deterministic: bool) -> Callable[[np.ndarray, np.ndarray | None], np.ndarray]:
        """``act(obs (B, obs_dim) float32, noise (B, action_dim)) -> actions``: the mean, or
        ``mean + noise * std`` at the normals of ``draw_noise``."""
        f, log_std = NumpyNet(self.mean).function(), self.log_std.detach().numpy()

        def act(obs: np.ndarray, noise: np.ndarray | None = None) -> np.ndarray:
            mu = f(obs)
            if deterministic:
                return mu
            return mu + noise * np.exp(log_std)

        return act

    def log_prob(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        mu = self.mean(obs)
        z = (actions - mu) * torch.exp(-self.log_std)
        return (-0.5 * z.pow(2) - self.log_std - 0.5 * LOG_2PI).sum(-1)

    def snapshot(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        with torch.no_grad():
            return self.mean(obs), self.log_std.clone()

    def kl(self, old: tuple[torch.Tensor, torch.Tensor], obs: torch.Tensor) -> torch.Tensor:
        mu0, ls0 = old
        mu1, ls1 = self.mean(obs), self.log_std
        var0, var1 = torch.exp(2 * ls0), torch.exp(2 * ls1)
        kl = ls1 - ls0 + (var0 + (mu0 - mu1).pow(2)) / (2 * var1) - 0.5
        return kl.sum(-1).mean()

    def entropy(self, obs: torch.Tensor) -> torch.Tensor:
        ent = (self.log_std + 0.5 * (1.0 + LOG_2PI)).sum()
        return ent.expand(obs.shape[0])


def build_policy(obs_dim: int, act_spec, cfg, generator: torch.Generator) -> EnergyPolicy | GaussianPolicy:
    """The policy of an action space (``act_spec``, a ``SpaceSpec``): the energy-based softmax for
    Discrete actions, the diagonal Gaussian for Box actions; networks from ``cfg``, output gain 0.01."""
    net = net_kwargs(cfg, 0.01)
    if act_spec.discrete:
        return EnergyPolicy(obs_dim, act_spec.dim, net, generator)
    return GaussianPolicy(obs_dim, act_spec.dim, net, generator, cfg.log_std_init)
