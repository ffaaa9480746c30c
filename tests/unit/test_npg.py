"""The NPG actors' pieces: conjugate gradient, Fisher-vector products, and what one step does."""

import numpy as np
import pytest
import torch

from tops.actors.common import anchor_of, conjugate_gradient, fisher_vector_product
from tops.actors.npg import EnergyNPG, GaussianNPG, softmax_metric
from tops.config import Config
from tops.models.nets import joint_inputs
from tops.models.policies import EnergyPolicy, GaussianPolicy
from tops.models.stacked import Stack
from tops.sampling.batch import Batch

MLP = dict(kind="mlp", width=64, hidden=(8, 8), radius=None, output_gain=1.0)
RELU = dict(kind="overparam", width=16, hidden=(), radius=None, output_gain=1.0)


def test_conjugate_gradient_solves_each_row_as_alone():
    rng = np.random.default_rng(0)
    mats = []
    for _ in range(3):
        m = rng.standard_normal((12, 12))
        mats.append(m @ m.T + 0.5 * np.eye(12))
    a = np.stack(mats)
    b = rng.standard_normal((3, 12))
    b[1] = 0.0  # solved from the start: its row stays at zero while the others iterate
    matvec = lambda v: np.einsum("kij,kj->ki", a, v)  # noqa: E731
    x = conjugate_gradient(matvec, b, iters=12)  # n iterations: exact in exact arithmetic
    for k in range(3):
        np.testing.assert_allclose(x[k], np.linalg.solve(a[k], b[k]), rtol=1e-6, atol=1e-8)
        alone = conjugate_gradient(lambda v, k=k: np.einsum("ij,kj->ki", a[k], v), b[k : k + 1], iters=12)
        assert np.array_equal(alone[0], x[k])  # a row's numbers do not depend on its company
    assert not x[1].any()
    few = conjugate_gradient(matvec, b, iters=3)
    err = lambda e: float(e @ a[0] @ e)  # noqa: E731 - CG shrinks the error in A's norm at every iteration
    exact = np.linalg.solve(a[0], b[0])
    assert err(few[0] - exact) < err(exact)


def _policies():
    g = torch.Generator().manual_seed(0)
    return [GaussianPolicy(3, 2, MLP, g, log_std_init=-0.3), EnergyPolicy(3, 4, MLP, g)]


def flat_grad(y: torch.Tensor, params: list[torch.Tensor], **kw) -> torch.Tensor:
    return torch.cat([g.reshape(-1) for g in torch.autograd.grad(y, params, **kw)])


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


def _moved(policy):
    with torch.no_grad():  # away from the symmetric start
        for p in policy.parameters():
            p.add_(0.2 * torch.randn(p.shape, generator=torch.Generator().manual_seed(1)))
    return policy


@pytest.mark.parametrize("net", [MLP, RELU], ids=["mlp", "overparam"])
def test_energy_fisher_written_out_is_the_fisher_information(net):
    # J^T (diag(pi) - pi pi^T) J v / N over f's weights at every (s, a) pair (Stack.jvp and
    # Stack.backward), times alpha^2, against the Fisher of Eq. 1 written out by per-state gradients
    policy = _moved(EnergyPolicy(3, 4, net, torch.Generator().manual_seed(0)))
    with torch.no_grad():
        policy.alpha.fill_(1.7)  # the chain rule through the temperature
    obs = torch.randn(5, 3, generator=torch.Generator().manual_seed(2))
    actor = EnergyNPG(policy, Config(algo="tops-npg"))
    st = Stack([actor.trainer])
    cache: list = []
    x = joint_inputs(obs.numpy(), policy.eye.numpy())
    st.forward(x.reshape(1, -1, x.shape[-1]), cache)
    pi = policy.probs(obs).detach().numpy().astype(np.float64)
    v = np.random.default_rng(3).standard_normal((1, st.flat.shape[1])).astype(np.float32)
    fv = fisher_vector_product(st, cache, v, softmax_metric(pi))[0] * 1.7**2
    fisher = _explicit_fisher(policy, obs).numpy()
    np.testing.assert_allclose(fv, fisher @ v[0].astype(np.float64), rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("net", [MLP, RELU], ids=["mlp", "overparam"])
def test_gaussian_fisher_written_out_is_the_fisher_information(net):
    # J^T diag(1/std^2) J v / N over the mean's weights and 2 v over the log-std (Stack.jvp and
    # Stack.backward) against the Fisher of Eq. 1 written out by per-state Jacobians
    policy = _moved(GaussianPolicy(3, 2, net, torch.Generator().manual_seed(0), log_std_init=-0.3))
    obs = torch.randn(5, 3, generator=torch.Generator().manual_seed(2))
    actor = GaussianNPG(policy, Config(algo="tops-npg"))
    st = Stack([actor.trainer])
    cache: list = []
    st.forward(obs.numpy()[None], cache)
    v = np.random.default_rng(3).standard_normal((1, st.flat.shape[1])).astype(np.float32)
    inv_var = np.exp(-2.0 * st.views[-1][:, None, :]) / len(obs)
    fv = fisher_vector_product(st, cache, v, lambda u: u * inv_var, 2.0 * st.split(v)[-1])[0]
    fisher = _explicit_fisher(policy, obs).numpy()
    k = policy.log_std.numel()  # the explicit Fisher puts the log-std first, the stack last
    order = np.r_[k : fisher.shape[0], 0:k]
    np.testing.assert_allclose(fv, fisher[np.ix_(order, order)] @ v[0].astype(np.float64), rtol=1e-4, atol=1e-5)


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
    assert 0.7e-5 < float(policy.kl(old, obs).detach()) <= 1.02e-5 and stats.step_fraction == 1.0
    policy2 = GaussianPolicy(3, 2, MLP, torch.Generator().manual_seed(0))
    stats = GaussianNPG(policy2, cfg).update(policy2, batch, adv, anchor)
    assert anchor.kl(policy2, obs) <= 0.3e-5 and 0 < stats.step_fraction < 1.0  # halved until inside


def test_a_conditioned_gaussian_fisher_is_the_kl_hessian_over_mean_and_lam_dependent_log_std():
    # the log-std reads the last two inputs (an encoded lam): log_std = L[0] + phi @ L[1:]; the
    # written-out Fisher against torch's Hessian of the mean KL(pi_old || pi) at pi = pi_old
    from tops.actors.npg import gaussian_fisher
    from tops.models.policies import log_std_rows

    policy = _moved(GaussianPolicy(5, 2, MLP, torch.Generator().manual_seed(0), log_std_init=-0.3, lam_inputs=2))
    obs = torch.randn(6, 5, generator=torch.Generator().manual_seed(2))
    actor = GaussianNPG(policy, Config(algo="tops-npg"))
    st = Stack([actor.trainer])
    cache: list = []
    st.forward(obs.numpy()[None], cache)
    fisher = gaussian_fisher(st, cache, obs.numpy()[None], log_std_rows(st.views[-1], obs.numpy()[None], 2), 2)
    v = np.random.default_rng(3).standard_normal((1, st.flat.shape[1])).astype(np.float32)
    params = [*policy.mean.parameters(), policy.log_std]  # the stack's order: the net, then the log-std
    old = policy.snapshot(obs)
    kl = policy.kl(old, obs)
    grads = torch.autograd.grad(kl, params, create_graph=True)
    flat = torch.cat([g.reshape(-1) for g in grads])
    hv = torch.autograd.grad(flat @ torch.from_numpy(v[0]), params)
    want = torch.cat([h.reshape(-1) for h in hv]).numpy()
    np.testing.assert_allclose(fisher(v)[0], want, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(policy.log_std_at(obs).detach().numpy(), log_std_rows(st.views[-1], obs.numpy()[None], 2)[0],
                               rtol=1e-6)
