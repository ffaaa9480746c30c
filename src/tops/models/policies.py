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


def log_std_rows(param: np.ndarray, obs: np.ndarray, lam_inputs: int) -> np.ndarray:
    """The log-std of stacked Gaussian policies at the states ``obs`` ``(K, B, d)``: the parameter
    ``(K, A)`` itself, ``(K, 1, A)``, or, for a policy conditioned on ``lam`` whose log-std reads the
    ``lam_inputs`` last inputs ``phi``, ``param[:, 0] + phi @ param[:, 1:]``, ``(K, B, A)``."""
    if not lam_inputs:
        return param[:, None, :]
    return param[:, None, 0, :] + np.matmul(obs[..., -lam_inputs:], param[:, 1:, :])


def log_std_grad(g: np.ndarray, obs: np.ndarray, lam_inputs: int) -> np.ndarray:
    """The log-std parameter's gradient from ``g = d/d log_std`` at each state ``(K, B, A)``
    (``log_std_rows``' chain rule): summed over states, and for a conditioned policy also
    weighed by each state's ``lam`` inputs, ``(K, 1 + lam_inputs, A)``."""
    if not lam_inputs:
        return g.sum(1)
    phi = obs[..., -lam_inputs:]
    return np.concatenate([g.sum(1)[:, None, :], np.matmul(phi.transpose(0, 2, 1), g)], 1)


class GaussianPolicy(nn.Module):
    """Diagonal Gaussian: mean from the network over the state, state-independent log-std.

    For an agent conditioned on ``lam`` (``lam_inputs`` > 0, the number of inputs that encode it,
    last in every state) the log-std is affine in those inputs, ``log_std[0] + phi @ log_std[1:]``
    (the rows after the first start at 0): how much a policy should explore depends on how much
    variance it may take, so one log-std shared by every ``lam`` would be the wrong one for most."""

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        net_kwargs: dict,
        generator: torch.Generator,
        log_std_init: float = 0.0,
        lam_inputs: int = 0,
    ):
        super().__init__()
        self.obs_dim, self.action_dim, self.lam_inputs = obs_dim, action_dim, lam_inputs
        self.mean = build_net(in_dim=obs_dim, out_dim=action_dim, generator=generator, **net_kwargs)
        shape = (action_dim,) if not lam_inputs else (1 + lam_inputs, action_dim)
        self.log_std = nn.Parameter(torch.zeros(shape))
        with torch.no_grad():
            (self.log_std if not lam_inputs else self.log_std[0]).fill_(float(log_std_init))

    def log_std_at(self, obs: torch.Tensor) -> torch.Tensor:
        """The log-std at the states ``obs``: ``(A,)``, the same everywhere, or ``(B, A)`` for a
        policy conditioned on ``lam``."""
        if not self.lam_inputs:
            return self.log_std
        return self.log_std[0] + obs[:, -self.lam_inputs:] @ self.log_std[1:]

    def sample(self, obs: torch.Tensor, generator: torch.Generator | None = None, draws: int | None = None) -> torch.Tensor:
        """One action per state, or ``draws`` of them ``(draws, B, A)`` from one forward pass (the
        generator advances as for ``draws`` calls)."""
        mu, log_std = self.mean(obs), self.log_std_at(obs)
        one = lambda: D.gaussian_sample(mu, log_std, torch.randn(mu.shape, generator=generator, dtype=mu.dtype))  # noqa: E731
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
        param, k = np.stack([p.log_std.detach().numpy() for p in policies]), policies[0].lam_inputs

        def act(obs: np.ndarray, noise: np.ndarray | None = None) -> np.ndarray:
            mu = f(obs)
            if deterministic:
                return mu
            return D.gaussian_sample(mu, log_std_rows(param, obs, k), noise)

        return act

    def log_prob(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """``log pi(a|s)`` of the given ``actions``, ``(B,)``."""
        return D.gaussian_log_prob(actions, self.mean(obs), self.log_std_at(obs))

    def snapshot(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(mean, log_std)`` at ``obs``, detached: the ``old`` of ``kl``."""
        with torch.no_grad():
            return self.mean(obs), self.log_std_at(obs).clone()

    def kl(self, old: tuple[torch.Tensor, torch.Tensor], obs: torch.Tensor) -> torch.Tensor:
        """Mean ``KL(pi_old || pi)`` over states, ``old`` a ``snapshot``."""
        mu0, ls0 = old
        return D.gaussian_kl(mu0, ls0, self.mean(obs), self.log_std_at(obs)).mean()

    def entropy(self, obs: torch.Tensor) -> torch.Tensor:
        """The entropy at each state, ``(B,)``: one value, as the log-std is state-independent."""
        return D.gaussian_entropy(self.log_std_at(obs)).expand(obs.shape[0])


def build_policy(obs_dim: int, act_spec, cfg, generator: torch.Generator, lam_inputs: int = 0
                 ) -> EnergyPolicy | GaussianPolicy:
    """The policy of an action space (``act_spec``, a ``SpaceSpec``): the energy-based softmax for
    Discrete actions, the diagonal Gaussian for Box actions; networks from ``cfg``, output gain 0.01.
    ``lam_inputs``: the last inputs of ``obs_dim`` that encode ``lam`` (a conditioned agent), which
    the Gaussian's log-std reads too."""
    net = net_kwargs(cfg, 0.01)
    if act_spec.discrete:
        return EnergyPolicy(obs_dim, act_spec.dim, net, generator)
    return GaussianPolicy(obs_dim, act_spec.dim, net, generator, cfg.log_std_init, lam_inputs)
