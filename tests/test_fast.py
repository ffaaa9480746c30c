"""The NumPy training kernels (tops.fast) against torch autograd and torch.optim.Adam."""

import numpy as np
import pytest
import torch

import tops
from tops import fast
from tops.actors.ppo import SurrogatePPO
from tops.batch import Batch
from tops.config import Config
from tops.critics import VCritic
from tops.nets import MLP, TwoLayerReLU
from tops.policies import GaussianPolicy
from tops.spaces import SpaceSpec


def _nets():
    g = torch.Generator().manual_seed(0)
    return [
        MLP(5, 3, hidden=(16, 8), generator=g),
        TwoLayerReLU(5, 2, width=32, radius=1.0, generator=g),
        TwoLayerReLU(5, 1, width=32, input_bias=False, generator=g),
    ]


@pytest.mark.parametrize("net", _nets(), ids=["mlp", "relu", "relu-nobias"])
def test_numpy_backward_is_autograd(net):
    with torch.no_grad():  # move away from the symmetric start so every unit matters
        for p in net.parameters():
            p.add_(0.3 * torch.randn(p.shape, generator=torch.Generator().manual_seed(1)))
    flat = fast.FlatParams(list(net.parameters()))
    kernel = fast.NumpyNet(net, flat.views, flat.grad_views)
    x = torch.randn(7, 5, generator=torch.Generator().manual_seed(2))
    out, cache = kernel.forward(x.numpy())
    np.testing.assert_allclose(out, net(x).detach().numpy(), rtol=1e-5, atol=1e-6)
    parts = kernel.forward_concat(x[:, :3].numpy(), [x[:, 3:].numpy(), 2 * x[:, 3:].numpy()])
    np.testing.assert_allclose(parts[0], out, rtol=1e-5, atol=1e-6)
    x2 = torch.cat([x[:, :3], 2 * x[:, 3:]], 1)
    np.testing.assert_allclose(parts[1], net(x2).detach().numpy(), rtol=1e-5, atol=1e-6)
    g_out = np.random.default_rng(3).standard_normal(out.shape).astype(np.float32)
    kernel.backward(cache, g_out)
    (net(x) * torch.from_numpy(g_out)).sum().backward()
    auto = torch.cat([p.grad.reshape(-1) for p in net.parameters()]).numpy()
    np.testing.assert_allclose(flat.grad, auto, rtol=1e-4, atol=1e-6)


def test_flat_params_share_memory_with_the_module():
    net = _nets()[0]
    flat = fast.FlatParams(list(net.parameters()))
    flat.flat[:] = 0.5
    assert all(bool((p == 0.5).all()) for p in net.parameters())
    net.load_state_dict({k: torch.full_like(v, -1.0) for k, v in net.state_dict().items()})
    assert (flat.flat == -1.0).all()  # load_state_dict copies into the shared buffer


def test_numpy_adam_is_torch_adam():
    w = torch.nn.Parameter(torch.randn(10, generator=torch.Generator().manual_seed(0)))
    w_ref = torch.nn.Parameter(w.detach().clone())
    flat = fast.FlatParams([w])
    opt, ref = fast.NumpyAdam(flat, lr=0.01, eps=1e-5), torch.optim.Adam([w_ref], lr=0.01, eps=1e-5)
    rng = np.random.default_rng(0)
    for _ in range(20):
        g = rng.standard_normal(10).astype(np.float32)
        flat.grad[:] = g
        opt.step()
        w_ref.grad = torch.from_numpy(g.copy())
        ref.step()
    np.testing.assert_allclose(w.detach().numpy(), w_ref.detach().numpy(), rtol=1e-5, atol=1e-6)
    state = opt.state_dict()
    other = fast.NumpyAdam(fast.FlatParams([torch.nn.Parameter(torch.zeros(10))]), lr=0.5)
    other.load_state_dict(state)
    assert other.t == 20 and other.lr == 0.01 and np.array_equal(other.m, opt.m)
    with pytest.raises(ValueError, match="NumpyAdam"):
        other.load_state_dict(ref.state_dict())


def _batch(n=256, obs_dim=4, act_dim=2, seed=0):
    g = torch.Generator().manual_seed(seed)
    return Batch(
        obs=torch.randn(n, obs_dim, generator=g), actions=torch.randn(n, act_dim, generator=g),
        rewards=torch.randn(n, generator=g), next_obs=torch.randn(n, obs_dim, generator=g),
        terminated=(torch.rand(n, generator=g) < 0.05).float(), ends=(torch.rand(n, generator=g) < 0.1).float(),
        n_envs=1,
    )


def _both_paths(build, monkeypatch):
    """The same object built with the NumPy kernels and with the torch loops."""
    a = build()
    monkeypatch.setattr(fast, "enabled", False)
    b = build()
    monkeypatch.setattr(fast, "enabled", True)
    return a, b


@pytest.mark.parametrize("net", ["mlp", "overparam"])
@pytest.mark.parametrize("loss,ent,target_kl", [("clip", 0.0, None), ("clip", 0.01, 0.02), ("kl", 0.0, None)])
def test_surrogate_kernel_matches_the_torch_loop(net, loss, ent, target_kl, monkeypatch):
    cfg = Config(algo="tops-ppo", net=net, width=64, radius=100.0, ppo_loss=loss, ent_coef=ent,
                 target_kl=target_kl, actor_lr=3e-3, actor_epochs=4, actor_minibatch=32, max_grad_norm=0.5)
    batch, adv = _batch(), torch.randn(256, generator=torch.Generator().manual_seed(5))
    nk = dict(kind=net, width=64, hidden=(16, 16), radius=100.0, output_gain=0.01)

    def build():
        pol = GaussianPolicy(4, 2, nk, torch.Generator().manual_seed(0))
        return pol, SurrogatePPO(pol, cfg, torch.Generator().manual_seed(1))

    (pa, fa), (pb, fb) = _both_paths(build, monkeypatch)
    assert fa.fast is not None and fb.fast is None
    sa, sb = fa.update(pa, batch, adv), fb.update(pb, batch, adv)
    assert sa["actor_epochs_run"] == sb["actor_epochs_run"]
    for (name, x), y in zip(pa.named_parameters(), pb.parameters()):
        assert not torch.equal(x, GaussianPolicy(4, 2, nk, torch.Generator().manual_seed(0)).state_dict()[name])
        torch.testing.assert_close(x, y, rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("net", ["mlp", "overparam"])
def test_v_critic_kernel_matches_the_torch_loop(net, monkeypatch):
    cfg = Config(algo="tops-ppo", critic="v", net=net, width=64, radius=100.0, critic_lr=3e-3,
                 critic_epochs=3, critic_minibatch=32, max_grad_norm=0.5, gae_lambda=0.95)
    nk = dict(kind=net, width=64, hidden=(16, 16), radius=100.0, output_gain=1.0)
    spec = SpaceSpec("box", 2, (2,))
    batch = _batch()
    (ca, cb) = _both_paths(lambda: VCritic(4, spec, nk, cfg, torch.Generator().manual_seed(0)), monkeypatch)
    la = ca.update(batch, batch.rewards, None, torch.Generator().manual_seed(1))
    lb = cb.update(batch, batch.rewards, None, torch.Generator().manual_seed(1))
    assert la == pytest.approx(lb, rel=1e-4)
    for x, y in zip(ca.parameters(), cb.parameters()):
        torch.testing.assert_close(x, y, rtol=1e-4, atol=1e-5)


def test_kernel_optimiser_state_survives_save_and_load(tmp_path):
    kw = dict(critic="v", n_steps=64, actor_minibatch=16, critic_minibatch=16, actor_epochs=2, critic_epochs=2)
    a = tops.make("tops-ppo", "Pendulum-v1", seed=3, **kw)
    a.learn(128)
    a.save(tmp_path / "m.pt")
    b = tops.load(tmp_path / "m.pt")
    assert b.actor.opt.t == a.actor.opt.t > 0
    obs = np.random.default_rng(0).standard_normal((5, 3)).astype(np.float32)
    np.testing.assert_array_equal(a.act(obs, deterministic=True), b.act(obs, deterministic=True))
    assert np.array_equal(b.critic.opt.m, a.critic.opt.m) and np.array_equal(b.critic.opt.v, a.critic.opt.v)
    assert b.critic.opt.m.any()


@pytest.mark.parametrize("discrete", [False, True], ids=["box", "discrete"])
@pytest.mark.parametrize("td_target", ["expected", "sample"])
@pytest.mark.parametrize("moments", [False, True], ids=["q", "varac-moments"])
def test_td_kernel_matches_the_torch_loop(discrete, td_target, moments, monkeypatch):
    from tops.critics import MomentCritic, QCritic
    from tops.policies import EnergyPolicy

    cfg = Config(algo="tops-npg", critic_lr=3e-3, critic_epochs=2, critic_minibatch=64, td_target=td_target,
                 critic_action_samples=3, gamma=0.9)
    nk = dict(kind="overparam", width=64, hidden=(16, 16), radius=100.0, output_gain=1.0)
    spec = SpaceSpec("discrete", 3) if discrete else SpaceSpec("box", 2, (2,))
    batch = _batch()
    if discrete:
        batch.actions = torch.randint(0, 3, (256,), generator=torch.Generator().manual_seed(7))
        policy = EnergyPolicy(4, 3, nk, torch.Generator().manual_seed(3))
    else:
        policy = GaussianPolicy(4, 2, nk, torch.Generator().manual_seed(3))
    cls = MomentCritic if moments else QCritic
    ca, cb = _both_paths(lambda: cls(4, spec, nk, cfg, torch.Generator().manual_seed(0)), monkeypatch)
    assert (ca.first if moments else ca).fast is not None and (cb.first if moments else cb).fast is None
    la = ca.update(batch, batch.rewards, policy, torch.Generator().manual_seed(1))
    lb = cb.update(batch, batch.rewards, policy, torch.Generator().manual_seed(1))
    assert la == pytest.approx(lb, rel=1e-4)
    for x, y in zip(ca.parameters(), cb.parameters()):
        torch.testing.assert_close(x, y, rtol=1e-4, atol=1e-5)
