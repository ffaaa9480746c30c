"""tops.models.distributions against torch.distributions, and its gradients against autograd."""

import numpy as np
import pytest
import torch
from torch.distributions import Categorical, Normal, kl_divergence

from tops.models import distributions as D

RNG = np.random.default_rng(0)


def _gaussians(b=6, d=3):
    mu0, mu1, a = (RNG.standard_normal((b, d)) for _ in range(3))
    ls0, ls1 = 0.3 * RNG.standard_normal(d), 0.3 * RNG.standard_normal(d)
    return a, mu0, ls0, mu1, ls1


def _t(*xs):
    return [torch.tensor(x, requires_grad=True) for x in xs]


def test_gaussian_functions_are_torch_distributions_on_arrays_and_tensors():
    a, mu0, ls0, mu1, ls1 = _gaussians()
    ref0, ref1 = Normal(torch.tensor(mu0), torch.tensor(ls0).exp()), Normal(torch.tensor(mu1), torch.tensor(ls1).exp())
    for xp in (np.asarray, torch.tensor):
        np.testing.assert_allclose(np.asarray(D.gaussian_log_prob(xp(a), xp(mu0), xp(ls0))),
                                   ref0.log_prob(torch.tensor(a)).sum(-1).numpy(), rtol=1e-12)
        np.testing.assert_allclose(np.asarray(D.gaussian_kl(xp(mu0), xp(ls0), xp(mu1), xp(ls1))),
                                   kl_divergence(ref0, ref1).sum(-1).numpy(), rtol=1e-12)
        np.testing.assert_allclose(float(D.gaussian_entropy(xp(ls0))), float(ref0.entropy()[0].sum()), rtol=1e-12)
    noise = RNG.standard_normal(mu0.shape)
    np.testing.assert_allclose(D.gaussian_sample(mu0, ls0, noise), mu0 + noise * np.exp(ls0))
    np.testing.assert_array_equal(D.gaussian_sample(mu0, ls0, noise),
                                  D.gaussian_sample(torch.tensor(mu0), torch.tensor(ls0), torch.tensor(noise)).numpy())


def test_gaussian_gradients_are_autograd():
    a, mu0, ls0, mu1, ls1 = _gaussians()
    g = RNG.standard_normal(a.shape[0])
    mu, ls = _t(mu1, ls1)
    (torch.tensor(g) * D.gaussian_log_prob(torch.tensor(a), mu, ls)).sum().backward()
    d_mu, d_ls = D.gaussian_log_prob_grad(D.gaussian_z(a, mu1, ls1), ls1)
    np.testing.assert_allclose(g[:, None] * d_mu, mu.grad.numpy(), rtol=1e-10)
    np.testing.assert_allclose((g[:, None] * d_ls).sum(0), ls.grad.numpy(), rtol=1e-10)
    mu, ls = _t(mu1, ls1)
    D.gaussian_kl(torch.tensor(mu0), torch.tensor(ls0), mu, ls).sum().backward()
    k_mu, k_ls = D.gaussian_kl_grad(mu0, ls0, mu1, ls1)
    np.testing.assert_allclose(k_mu, mu.grad.numpy(), rtol=1e-10)
    np.testing.assert_allclose(k_ls.sum(0), ls.grad.numpy(), rtol=1e-10)
    (ls,) = _t(ls1)
    D.gaussian_entropy(ls).backward()
    np.testing.assert_allclose(D.gaussian_entropy_grad(ls1), ls.grad.numpy())


def test_softmax_functions_are_torch_distributions_on_arrays_and_tensors():
    logits0, logits1 = 3 * RNG.standard_normal((5, 4)), 3 * RNG.standard_normal((5, 4))
    logits0[0] += 800.0  # the shift keeps huge logits finite
    ref0, ref1 = Categorical(logits=torch.tensor(logits0)), Categorical(logits=torch.tensor(logits1))
    for xp in (np.asarray, torch.tensor):
        lp0, lp1 = D.log_softmax(xp(logits0)), D.log_softmax(xp(logits1))
        np.testing.assert_allclose(np.asarray(lp0), ref0.logits.numpy(), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(np.asarray(D.categorical_kl(lp0, lp1)), kl_divergence(ref0, ref1).numpy(), rtol=1e-10)
        np.testing.assert_allclose(np.asarray(D.categorical_entropy(lp0)), ref0.entropy().numpy(), rtol=1e-10, atol=1e-12)


def test_softmax_gradients_are_autograd():
    logits0, logits1 = RNG.standard_normal((5, 4)), RNG.standard_normal((5, 4))
    rows, taken, g = np.arange(5), RNG.integers(0, 4, 5), RNG.standard_normal(5)
    (x,) = _t(logits1)
    (torch.tensor(g) * D.log_softmax(x)[rows, taken]).sum().backward()
    np.testing.assert_allclose(D.log_softmax_grad(D.log_softmax(logits1), taken, g), x.grad.numpy(), rtol=1e-10)
    (x,) = _t(logits1)
    D.categorical_kl(D.log_softmax(torch.tensor(logits0)), D.log_softmax(x)).sum().backward()
    np.testing.assert_allclose(D.categorical_kl_grad(D.log_softmax(logits0), D.log_softmax(logits1)), x.grad.numpy(),
                               rtol=1e-9, atol=1e-12)
    (x,) = _t(logits1)
    D.categorical_entropy(D.log_softmax(x)).sum().backward()
    np.testing.assert_allclose(D.categorical_entropy_grad(D.log_softmax(logits1)), x.grad.numpy(), rtol=1e-9, atol=1e-12)


def test_categorical_sample_draws_the_softmax_and_is_one_rule_on_both_backends():
    logits = np.log(np.array([[0.1, 0.2, 0.7], [0.5, 0.5, 1e-12]]))
    u = np.random.default_rng(1).random(200_000)
    draws = [D.categorical_sample(np.repeat(logits[i : i + 1], len(u), 0), u) for i in range(2)]
    freq = np.stack([np.bincount(d, minlength=3) / len(u) for d in draws])
    np.testing.assert_allclose(freq, np.exp(logits), atol=4e-3)  # about 3 standard errors
    assert D.categorical_sample(logits, np.array([1 - 1e-16, 1 - 1e-16])).max() <= 2  # never past the last action
    x, v = np.repeat(logits, 500, 0), np.random.default_rng(2).random(1000)
    np.testing.assert_array_equal(D.categorical_sample(x, v), D.categorical_sample(torch.tensor(x), torch.tensor(v)).numpy())


@pytest.mark.parametrize("fn", ["gaussian_log_prob", "gaussian_kl", "log_softmax", "categorical_sample"])
def test_the_policies_use_the_one_definition(fn, monkeypatch):
    # each policy method goes through distributions: replacing the definition changes the policy
    import tops
    from tops.models import policies

    calls = []
    real = getattr(D, fn)
    monkeypatch.setattr(D, fn, lambda *a: calls.append(fn) or real(*a))
    env = "Pendulum-v1" if fn.startswith("gaussian") else "CartPole-v1"
    agent = tops.make("tops-ppo", env, seed=0)
    obs = torch.zeros(2, agent.policy.obs_dim)
    p = agent.policy
    if fn == "gaussian_log_prob":
        p.log_prob(obs, torch.zeros(2, 1))
    elif fn == "gaussian_kl":
        p.kl(p.snapshot(obs), obs)
    elif fn == "log_softmax":
        p.log_probs(obs)
    else:
        p.sample(obs)
        type(p).stacked_actor([p], False)(obs.numpy()[None], np.full((1, 2), 0.5))
    assert calls and isinstance(p, (policies.GaussianPolicy, policies.EnergyPolicy))


def test_several_draws_from_one_forward_pass_are_the_draws_one_at_a_time():
    from tops.models.policies import EnergyPolicy, GaussianPolicy

    net = dict(kind="mlp", width=64, hidden=(8,), radius=None, output_gain=1.0)
    g = torch.Generator().manual_seed(0)
    obs = torch.randn(5, 3, generator=g)
    for policy in (GaussianPolicy(3, 2, net, g, log_std_init=-0.3), EnergyPolicy(3, 4, net, g)):
        one, many = torch.Generator().manual_seed(7), torch.Generator().manual_seed(7)
        singles = torch.stack([policy.sample(obs, one) for _ in range(3)])
        together = policy.sample(obs, many, draws=3)
        assert together.shape == (3, *singles.shape[1:])
        assert torch.equal(singles, together) and torch.equal(one.get_state(), many.get_state())
        assert not torch.equal(together[0], together[1])  # three draws, not one repeated
