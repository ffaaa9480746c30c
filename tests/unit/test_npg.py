"""The NPG actors' pieces: conjugate gradient, Fisher-vector products, and what one step does."""

import numpy as np
import pytest
import torch

from tops.actors.common import anchor_of, conjugate_gradient, fisher_vector_product, flat_grad
from tops.actors.npg import EnergyNPG, GaussianNPG
from tops.config import Config
from tops.models.policies import EnergyPolicy, GaussianPolicy
from tops.sampling.batch import Batch

MLP = dict(kind="mlp", width=64, hidden=(8, 8), radius=None, output_gain=1.0)


def test_conjugate_gradient_solves_a_positive_definite_system():
    g = torch.Generator().manual_seed(0)
    m = torch.randn(12, 12, generator=g, dtype=torch.float64)
    a = m @ m.T + 0.5 * torch.eye(12, dtype=torch.float64)
    b = torch.randn(12, generator=g, dtype=torch.float64)
    x = conjugate_gradient(lambda v: a @ v, b, iters=12)  # n iterations: exact in exact arithmetic
    torch.testing.assert_close(x, torch.linalg.solve(a, b), rtol=1e-6, atol=1e-8)
    few = conjugate_gradient(lambda v: a @ v, b, iters=3)
    assert (a @ few - b).norm() < b.norm()  # fewer iterations: a partial solve that still reduces the residual
    assert torch.equal(conjugate_gradient(lambda v: a @ v, torch.zeros(12, dtype=torch.float64), 5), torch.zeros(12, dtype=torch.float64))


def _policies():
    g = torch.Generator().manual_seed(0)
    return [GaussianPolicy(3, 2, MLP, g, log_std_init=-0.3), EnergyPolicy(3, 4, MLP, g)]


def _explicit_fisher(policy, obs):
    """The Fisher information of Eq. 1 written out: E_s E_a[grad log pi grad log pi^T] (Gaussian:
    by its closed form over the mean and log-std; softmax: the exact sum over actions)."""
    params = [p for p in policy.parameters() if p.requires_grad]
    n = sum(p.numel() for p in params)
    fisher = torch.zeros(n, n, dtype=torch.float64)
    for s in obs:
        if isinstance(policy, GaussianPolicy):
            mu = policy.mean(s[None])[0]
            mean_params = list(policy.mean.parameters())
            j_mu = torch.stack([flat_grad(mu[i], mean_params, retain_graph=True) for i in range(mu.numel())]).double()
            var = torch.exp(2 * policy.log_std.detach()).double()
            k = policy.log_std.numel()  # the module's own parameter comes first: its Fisher block is 2 I
            fisher[k:, k:] += (j_mu.T / var) @ j_mu
            fisher[:k, :k] += 2 * torch.eye(k, dtype=torch.float64)
        else:
            logp = policy.log_probs(s[None])[0]
            grads = torch.stack([flat_grad(logp[a], params, retain_graph=True) for a in range(logp.numel())]).double()
            pi = logp.exp().detach().double()
            fisher += grads.T @ (pi[:, None] * grads)
    return fisher / len(obs)


@pytest.mark.parametrize("policy", _policies(), ids=["gaussian", "energy"])
def test_fisher_vector_product_is_the_fisher_information(policy):
    with torch.no_grad():  # away from the symmetric start
        for p in policy.parameters():
            p.add_(0.2 * torch.randn(p.shape, generator=torch.Generator().manual_seed(1)))
    obs = torch.randn(5, 3, generator=torch.Generator().manual_seed(2))
    params = [p for p in policy.parameters() if p.requires_grad]
    fvp = fisher_vector_product(policy, policy.snapshot(obs), obs, params)
    fisher = _explicit_fisher(policy, obs)
    v = torch.randn(fisher.shape[0], generator=torch.Generator().manual_seed(3))
    torch.testing.assert_close(fvp(v).double(), fisher @ v.double(), rtol=1e-4, atol=1e-5)


def _batch(policy, obs, actions):
    z = torch.zeros(obs.shape[0])
    return Batch(obs=obs, actions=actions, rewards=z, next_obs=obs, terminated=z.bool(), ends=z.bool(), n_envs=1)


def test_energy_npg_moves_the_logits_by_eta_times_the_advantage():
    # Eq. 11 with compatible features: to first order the logits move by eta * A (centred per state)
    g = torch.Generator().manual_seed(0)
    policy = EnergyPolicy(4, 3, dict(kind="overparam", width=2048, hidden=(), radius=None, output_gain=1.0), g)
    obs = torch.eye(4)  # four one-hot states
    adv = torch.randn(4, 3, generator=torch.Generator().manual_seed(1))
    cfg = Config(algo="tops-npg", npg_step=0.05, cg_iters=50, cg_damping=1e-6)
    before = policy.logits(obs).detach()
    EnergyNPG(policy, cfg).update(policy, _batch(policy, obs, torch.zeros(4)), adv)
    moved = policy.logits(obs).detach() - before
    pi = before.softmax(-1)
    expected = cfg.npg_step * (adv - (pi * adv).sum(-1, keepdim=True))
    centred = moved - (pi * moved).sum(-1, keepdim=True)  # a constant per state does not change pi
    torch.testing.assert_close(centred, expected, rtol=0.05, atol=2e-3)
    assert float(policy.alpha) == pytest.approx(1.0 + cfg.npg_step)  # Eq. 11: tau_{k+1} = tau_k + eta


def test_gaussian_npg_takes_a_step_of_kl_size_max_kl_and_backtracks_inside_an_anchor():
    g = torch.Generator().manual_seed(0)
    policy = GaussianPolicy(3, 2, MLP, g)
    obs = torch.randn(256, 3, generator=torch.Generator().manual_seed(1))
    actions = policy.sample(obs, torch.Generator().manual_seed(2)).detach()
    adv = torch.randn(256, generator=torch.Generator().manual_seed(3))
    # 0.5 s'(F + damping) s = max_kl by construction; the KL itself is 0.5 s'F s to second order
    cfg = Config(algo="tops-npg", npg_max_kl=1e-5, cg_iters=30, cg_damping=1e-3)
    batch = _batch(policy, obs, actions)
    old = policy.snapshot(obs)
    anchor = anchor_of(policy, batch, 0.3e-5)  # a region smaller than one step
    stats = GaussianNPG(policy, cfg).update(policy, batch, adv)
    assert 0.7e-5 < float(policy.kl(old, obs).detach()) <= 1.02e-5 and stats["step_fraction"] == 1.0
    policy2 = GaussianPolicy(3, 2, MLP, torch.Generator().manual_seed(0))
    stats = GaussianNPG(policy2, cfg).update(policy2, batch, adv, anchor)
    assert anchor.kl(policy2, obs) <= 0.3e-5 and 0 < stats["step_fraction"] < 1.0  # halved until inside
