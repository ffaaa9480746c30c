"""Policies: an energy-based softmax policy for Discrete actions and a Gaussian one for Box actions.

Both take encoded observations (float tensors ``(B, obs_dim)``) and share one small interface:
``sample``, ``mode``, ``log_prob``, ``snapshot`` (the distribution's parameters, detached),
``kl(snapshot, obs)`` (mean ``KL(old || new)``), ``entropy`` and ``stacked_actor`` (the same
sampling rule in NumPy for the sampling and evaluation loops, for one policy or for the policies
of several runs in lockstep, at noise drawn by ``draw_noise`` from each run's torch generator). Every
log-probability, KL, entropy and draw is ``tops.models.distributions``' one definition, on tensors
here and on arrays in the sampling loop and the PPO kernels.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import torch
from torch import nn

from . import distributions as D
from .fast import stacked_function
from .nets import build_net, joint_inputs, net_kwargs

Actor = Callable[[np.ndarray, "np.ndarray | None"], np.ndarray]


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
        """``alpha f((s, a); theta)`` for every action, ``(B, A)``."""
        return self.alpha * self.energies(obs)

    def log_probs(self, obs: torch.Tensor) -> torch.Tensor:
        """``log pi(.|s)``, ``(B, A)``."""
        return D.log_softmax(self.logits(obs))

    def probs(self, obs: torch.Tensor) -> torch.Tensor:
        """``pi(.|s)``, ``(B, A)``."""
        return self.log_probs(obs).exp()

    def sample(self, obs: torch.Tensor, generator: torch.Generator | None = None, draws: int | None = None) -> torch.Tensor:
        """One action per state, or ``draws`` of them ``(draws, B)`` from one forward pass (the
        generator advances as for ``draws`` calls)."""
        logits = self.logits(obs)
        one = lambda: D.categorical_sample(logits, torch.rand(obs.shape[0], generator=generator, dtype=torch.float64))  # noqa: E731
        return one() if draws is None else torch.stack([one() for _ in range(draws)])

    def mode(self, obs: torch.Tensor) -> torch.Tensor:
        """The most probable action of each state."""
        return self.logits(obs).argmax(-1)

    def draw_noise(self, steps: int, batch: int, generator: torch.Generator | None) -> np.ndarray:
        """Uniforms for ``steps`` calls of a ``stacked_actor`` on ``batch`` states, drawn at once."""
        return torch.rand((steps, batch), generator=generator, dtype=torch.float64).numpy()

    @staticmethod
    def stacked_actor(policies: list["EnergyPolicy"], deterministic: bool) -> Actor:
        """``act(obs (K, B, obs_dim) float32, noise (K, B)) -> actions (K, B)`` for ``K`` policies
        of one architecture at their weights now: the argmax, or the inverse-CDF draw of
        ``pi(.|s)`` at the uniforms of ``draw_noise``."""
        f, eye = stacked_function([p.f for p in policies]), policies[0].eye.numpy()
        alpha = np.stack([p.alpha.numpy() for p in policies])[:, None, None]

        def act(obs: np.ndarray, noise: np.ndarray | None = None) -> np.ndarray:
            k, b, n = obs.shape[0], obs.shape[1], eye.shape[0]
            logits = alpha * f(joint_inputs(obs, eye).reshape(k, b * n, -1)).reshape(k, b, n)
            if deterministic:
                return logits.argmax(-1)
            return D.categorical_sample(logits, noise)

        return act

    def log_prob(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """``log pi(a|s)`` of the given ``actions``, ``(B,)``."""
        return self.log_probs(obs).gather(-1, actions.long().unsqueeze(-1)).squeeze(-1)

    def snapshot(self, obs: torch.Tensor) -> torch.Tensor:
        """``log pi(.|s)`` at ``obs``, detached: the ``old`` of ``kl``."""
        with torch.no_grad():
            return self.log_probs(obs)

    def kl(self, old: torch.Tensor, obs: torch.Tensor) -> torch.Tensor:
        """Mean ``KL(pi_old || pi)`` over states, exact sum over actions."""
        return D.categorical_kl(old, self.log_probs(obs)).mean()

    def entropy(self, obs: torch.Tensor) -> torch.Tensor:
        """The entropy of ``pi(.|s)`` at each state, ``(B,)``."""
        return D.categorical_entropy(self.log_probs(obs))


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

    def sample(self, obs: torch.Tensor, generator: torch.Generator | None = None, draws: int | None = None) -> torch.Tensor:
        """One action per state, or ``draws`` of them ``(draws, B, A)`` from one forward pass (the
        generator advances as for ``draws`` calls)."""
        mu = self.mean(obs)
        one = lambda: D.gaussian_sample(mu, self.log_std, torch.randn(mu.shape, generator=generator, dtype=mu.dtype))  # noqa: E731
        return one() if draws is None else torch.stack([one() for _ in range(draws)])

    def mode(self, obs: torch.Tensor) -> torch.Tensor:
        """The mean action of each state."""
        return self.mean(obs)

    def draw_noise(self, steps: int, batch: int, generator: torch.Generator | None) -> np.ndarray:
        """Standard normals for ``steps`` calls of a ``stacked_actor`` on ``batch`` states, drawn at once."""
        return torch.randn((steps, batch, self.action_dim), generator=generator).numpy()

    @staticmethod
    def stacked_actor(policies: list["GaussianPolicy"], deterministic: bool) -> Actor:
        """``act(obs (K, B, obs_dim) float32, noise (K, B, action_dim)) -> actions`` for ``K``
        policies of one architecture at their weights now: the mean, or ``mean + noise * std``
        at the normals of ``draw_noise``."""
        f = stacked_function([p.mean for p in policies])
        log_std = np.stack([p.log_std.detach().numpy() for p in policies])[:, None, :]

        def act(obs: np.ndarray, noise: np.ndarray | None = None) -> np.ndarray:
            mu = f(obs)
            if deterministic:
                return mu
            return D.gaussian_sample(mu, log_std, noise)

        return act

    def log_prob(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """``log pi(a|s)`` of the given ``actions``, ``(B,)``."""
        return D.gaussian_log_prob(actions, self.mean(obs), self.log_std)

    def snapshot(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(mean, log_std)`` at ``obs``, detached: the ``old`` of ``kl``."""
        with torch.no_grad():
            return self.mean(obs), self.log_std.clone()

    def kl(self, old: tuple[torch.Tensor, torch.Tensor], obs: torch.Tensor) -> torch.Tensor:
        """Mean ``KL(pi_old || pi)`` over states, ``old`` a ``snapshot``."""
        mu0, ls0 = old
        return D.gaussian_kl(mu0, ls0, self.mean(obs), self.log_std).mean()

    def entropy(self, obs: torch.Tensor) -> torch.Tensor:
        """The entropy at each state, ``(B,)``: one value, as the log-std is state-independent."""
        return D.gaussian_entropy(self.log_std).expand(obs.shape[0])


def build_policy(obs_dim: int, act_spec, cfg, generator: torch.Generator) -> EnergyPolicy | GaussianPolicy:
    """The policy of an action space (``act_spec``, a ``SpaceSpec``): the energy-based softmax for
    Discrete actions, the diagonal Gaussian for Box actions; networks from ``cfg``, output gain 0.01."""
    net = net_kwargs(cfg, 0.01)
    if act_spec.discrete:
        return EnergyPolicy(obs_dim, act_spec.dim, net, generator)
    return GaussianPolicy(obs_dim, act_spec.dim, net, generator, cfg.log_std_init)
