"""The NumPy training kernels (tops.models.fast) against torch autograd and torch.optim.Adam."""

import numpy as np
import pytest
import torch

import tops
from tops.models import fast, stacked
from tops.actors.ppo import SurrogatePPO
from tops.sampling.batch import Batch
from tops.config import Config
from tops.models.critics import VCritic
from tops.models.nets import MLP, TwoLayerReLU, build_net
from tops.models.policies import GaussianPolicy
from tops.envs.spaces import SpaceSpec


def _nets():
    g = torch.Generator().manual_seed(0)
    return [
        MLP(5, 3, hidden=(16, 8), generator=g),
        TwoLayerReLU(5, 2, width=32, radius=1.0, generator=g),
        TwoLayerReLU(5, 1, width=32, input_bias=False, generator=g),
    ]


@pytest.mark.parametrize("kind", ["mlp", "relu", "relu-nobias"])
def test_the_stacked_backward_pass_is_autograd_for_each_member(kind):
    def make(seed):
        g = torch.Generator().manual_seed(seed)
        net = {"mlp": lambda: MLP(5, 3, hidden=(16, 8), generator=g),
               "relu": lambda: TwoLayerReLU(5, 2, width=32, radius=1.0, generator=g),
               "relu-nobias": lambda: TwoLayerReLU(5, 1, width=32, input_bias=False, generator=g)}[kind]()
        with torch.no_grad():  # move away from the symmetric start so every unit matters
            for p in net.parameters():
                p.add_(0.3 * torch.randn(p.shape, generator=g))
        return net

    nets = [make(s) for s in range(3)]
    st = stacked.Stack([fast.trainer(n, 1e-3) for n in nets])
    x = torch.randn(3, 7, 5, generator=torch.Generator().manual_seed(2))
    cache: list = []
    out = st.forward(x.numpy(), cache)
    g_out = np.random.default_rng(3).standard_normal(out.shape).astype(np.float32)
    st.backward(cache, g_out)
    for k, net in enumerate(nets):
        np.testing.assert_allclose(out[k], net(x[k]).detach().numpy(), rtol=1e-5, atol=1e-6)
        (net(x[k]) * torch.from_numpy(g_out[k])).sum().backward()
        auto = torch.cat([p.grad.reshape(-1) for p in net.parameters()]).numpy()
        np.testing.assert_allclose(st.grad[k], auto, rtol=1e-4, atol=1e-6)
        alone = stacked.Stack([fast.trainer(net, 1e-3)])
        keep: list = []
        np.testing.assert_array_equal(alone.forward(x[k : k + 1].numpy(), keep)[0], out[k])  # as alone, bit for bit
        alone.backward(keep, g_out[k : k + 1])
        np.testing.assert_array_equal(alone.grad[0], st.grad[k])


@pytest.mark.parametrize("kind", ["mlp", "relu"])
def test_a_large_inference_pass_member_by_member_is_the_stacked_pass(kind):
    g = torch.Generator().manual_seed(0)
    nets = [MLP(5, 2, hidden=(64,), generator=g) if kind == "mlp" else TwoLayerReLU(5, 2, width=64, generator=g)
            for _ in range(3)]
    st = stacked.Stack([fast.trainer(n, 1e-3) for n in nets])
    rows = stacked.IN_CACHE // 64  # from here on the pass goes member by member
    x = torch.randn(3, rows, 5, generator=g).numpy()
    out = st.forward(x)
    assert np.array_equal(out, st.forward(x, []))  # keeping the activations: one stacked pass
    for k, net in enumerate(nets):
        np.testing.assert_allclose(out[k], net(torch.from_numpy(x[k])).detach().numpy(), rtol=1e-5, atol=1e-5)
        assert np.array_equal(stacked.Stack([fast.trainer(net, 1e-3)]).forward(x[k : k + 1])[0], out[k])



@pytest.mark.parametrize("shape", [(3, 7), (3, 7, 2), (3, 7, 4, 5), (1, 7, 3)])
def test_take_gathers_each_members_own_rows(shape):
    rng = np.random.default_rng(0)
    x = rng.standard_normal(shape).astype(np.float32)
    idx = np.stack([rng.permutation(shape[1])[:5] for _ in range(shape[0])])
    got = stacked.take(x, idx)
    assert got.shape == (shape[0], 5, *shape[2:])
    for k in range(shape[0]):
        assert np.array_equal(got[k], x[k][idx[k]])
    view = np.swapaxes(np.swapaxes(x, 0, 1).copy(), 0, 1)  # the same values, not contiguous
    assert np.array_equal(stacked.take(view, idx), got)

def test_gradient_clipping_is_torchs_for_each_member():
    rng = np.random.default_rng(0)
    grads = rng.standard_normal((3, 40)).astype(np.float32) * np.array([[0.01], [1.0], [10.0]], np.float32)
    ours = grads.copy()
    stacked.clip_rows(ours, 0.5)
    for k in range(3):
        p = torch.nn.Parameter(torch.zeros(40))
        p.grad = torch.from_numpy(grads[k].copy())
        torch.nn.utils.clip_grad_norm_([p], 0.5)
        np.testing.assert_allclose(ours[k], p.grad.numpy(), rtol=1e-6)
    assert np.array_equal(ours[0], grads[0])  # below the limit: untouched


def test_param_views_share_memory_with_the_module():
    net = _nets()[0]
    views = fast.ParamViews(list(net.parameters()))
    for v in views.views:
        v[...] = 0.5
    assert all(bool((p == 0.5).all()) for p in net.parameters())
    net.load_state_dict({k: torch.full_like(v, -1.0) for k, v in net.state_dict().items()})
    assert all((v == -1.0).all() for v in views.views)  # load_state_dict copies into the same memory


def test_a_deep_copied_critic_trains_its_own_parameters():
    import copy

    cfg = Config(algo="tops-ppo", critic="v", net="mlp", critic_lr=1e-2, critic_epochs=2, critic_minibatch=32)
    nk = dict(kind="mlp", width=64, hidden=(16, 16), radius=None, output_gain=1.0)
    critic = VCritic(4, SpaceSpec("box", 2, (2,)), nk, cfg, torch.Generator().manual_seed(0))
    twin = copy.deepcopy(critic)
    before = {k: v.clone() for k, v in critic.state_dict().items()}
    batch = _batch()
    twin.update(batch, batch.rewards, None, torch.Generator().manual_seed(1))
    assert all(torch.equal(v, before[k]) for k, v in critic.state_dict().items())  # the original is untouched
    assert not all(torch.equal(v, before[k]) for k, v in twin.state_dict().items())  # the copy learnt
    np.testing.assert_allclose(twin.v(batch.obs.numpy()), twin.net(batch.obs).detach().numpy()[:, 0], rtol=1e-5, atol=1e-6)
    twin.to(torch.float64)
    with pytest.raises(TypeError, match="float32 CPU parameters"):
        twin.update(batch, batch.rewards, None, torch.Generator().manual_seed(1))


def test_stacked_adam_is_torch_adam_for_each_member():
    import copy

    nets = [MLP(3, 2, hidden=(4,), generator=torch.Generator().manual_seed(k)) for k in range(2)]
    refs = [copy.deepcopy(n) for n in nets]
    trainers = [fast.trainer(n, lr, eps=1e-5) for n, lr in zip(nets, (0.01, 0.03))]  # each its own rate
    ref_opts = [torch.optim.Adam(r.parameters(), lr=lr, eps=1e-5) for r, lr in zip(refs, (0.01, 0.03))]
    rng = np.random.default_rng(0)
    for _ in range(20):
        st = stacked.Stack(trainers)
        g = rng.standard_normal(st.grad.shape).astype(np.float32)
        st.grad[:] = g
        st.adam()
        st.scatter()
        for k, (r, o) in enumerate(zip(refs, ref_opts)):
            off = 0
            for p in r.parameters():
                p.grad = torch.from_numpy(g[k, off : off + p.numel()].copy()).view_as(p)
                off += p.numel()
            o.step()
    for n, r in zip(nets, refs):
        for a, b in zip(n.parameters(), r.parameters()):
            np.testing.assert_allclose(a.detach().numpy(), b.detach().numpy(), rtol=1e-5, atol=1e-6)
    opt, ref = trainers[0].opt, ref_opts[0]
    state = opt.state_dict()
    other = fast.NumpyAdam(fast.ParamViews(list(MLP(3, 2, hidden=(4,)).parameters())), lr=0.5)
    other.load_state_dict(state)
    assert other.t == 20 and other.lr == 0.01 and np.array_equal(other.m, opt.m)
    other.load_state_dict(ref.state_dict())  # torch's Adam over the same parameters: the same state
    assert other.t == 20 and np.allclose(other.m, opt.m, atol=1e-7) and np.allclose(other.v, opt.v, atol=1e-7)
    with pytest.raises(ValueError, match="NumpyAdam"):
        other.load_state_dict({"kind": "rmsprop"})


def _batch(n=256, obs_dim=4, act_dim=2, seed=0):
    g = torch.Generator().manual_seed(seed)
    return Batch(
        obs=torch.randn(n, obs_dim, generator=g), actions=torch.randn(n, act_dim, generator=g),
        rewards=torch.randn(n, generator=g), next_obs=torch.randn(n, obs_dim, generator=g),
        terminated=(torch.rand(n, generator=g) < 0.05).float(), ends=(torch.rand(n, generator=g) < 0.1).float(),
        n_envs=1,
    )


def _reference_surrogate(policy, opt, cfg, generator, batch, adv, old, old_logp):
    """The clipped / KL-penalised (Eq. 3) surrogate through torch autograd and torch.optim.Adam,
    with SB3's ``target_kl`` stop before a minibatch's step: what ``surrogate_many`` computes."""
    from tops.models.nets import project_all
    from tops.sampling.batch import minibatches

    obs, actions = batch.obs, batch.actions
    for epoch in range(1, cfg.actor_epochs + 1):
        for idx in minibatches(len(batch), cfg.actor_minibatch, 1, generator):
            a = adv[idx]
            if cfg.normalize_advantage and a.numel() > 1:
                a = (a - a.mean()) / (a.std() + 1e-8)
            log_ratio = policy.log_prob(obs[idx], actions[idx]) - old_logp[idx]
            if cfg.target_kl is not None:
                with torch.no_grad():
                    if float(((log_ratio.exp() - 1) - log_ratio).mean()) > 1.5 * cfg.target_kl:
                        return epoch, True
            ratio = torch.exp(log_ratio)
            if cfg.ppo_loss == "clip":
                clipped = torch.clamp(ratio, 1 - cfg.clip_range, 1 + cfg.clip_range)
                loss = -torch.min(ratio * a, clipped * a).mean()
            else:
                sub = old[idx] if isinstance(old, torch.Tensor) else (old[0][idx], old[1] if old[1].dim() == 1 else old[1][idx])
                loss = -(ratio * a).mean() + cfg.ppo_beta * policy.kl(sub, obs[idx])
            if cfg.ent_coef:
                loss = loss - cfg.ent_coef * policy.entropy(obs[idx]).mean()
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(policy.parameters(), cfg.max_grad_norm)
            opt.step()
            project_all(policy)
    return cfg.actor_epochs, False


@pytest.mark.parametrize("discrete", [False, True, "lam"], ids=["gaussian", "energy", "gaussian-lam-log-std"])
@pytest.mark.parametrize("net", ["mlp", "overparam"])
@pytest.mark.parametrize("loss,ent,target_kl", [("clip", 0.0, None), ("clip", 0.01, 0.02), ("kl", 0.0, None),
                                                ("kl", 0.05, None)])
def test_surrogate_kernel_matches_autograd(discrete, net, loss, ent, target_kl):
    # "lam": a policy conditioned on lam, whose log-std reads the last two inputs
    from tops.models.policies import EnergyPolicy

    cfg = Config(algo="tops-ppo", net=net, width=64, radius=100.0, ppo_loss=loss, ent_coef=ent,
                 target_kl=target_kl, actor_lr=3e-3, actor_epochs=4, actor_minibatch=32, max_grad_norm=0.5)
    batch, adv = _batch(), torch.randn(256, generator=torch.Generator().manual_seed(5))
    nk = dict(kind=net, width=64, hidden=(16, 16), radius=100.0, output_gain=0.01)
    if discrete == "lam":
        pa, pb = (GaussianPolicy(4, 2, nk, torch.Generator().manual_seed(0), lam_inputs=2) for _ in range(2))
        with torch.no_grad():
            for p in (pa, pb):  # log-std rows away from zero, so that the chain rule through them counts
                p.log_std[1:] = torch.tensor([[0.3, -0.2], [0.1, 0.4]])
        discrete = False
    elif discrete:
        batch.actions = torch.randint(0, 3, (256,), generator=torch.Generator().manual_seed(6)).float()
        pa, pb = (EnergyPolicy(4, 3, dict(nk, output_gain=1.0), torch.Generator().manual_seed(0)) for _ in range(2))
        for p in (pa, pb):
            p.alpha.fill_(2.5)  # logits = alpha * f: the chain rule through the temperature
    else:
        pa, pb = (GaussianPolicy(4, 2, nk, torch.Generator().manual_seed(0)) for _ in range(2))
    start = {k: v.clone() for k, v in pa.state_dict().items()}
    sa = SurrogatePPO(pa, cfg, torch.Generator().manual_seed(1)).update(pa, batch, adv)
    old = pb.snapshot(batch.obs)
    with torch.no_grad():
        old_logp = pb.log_prob(batch.obs, batch.actions)
    opt = torch.optim.Adam(pb.parameters(), lr=cfg.actor_lr, eps=1e-5)
    epochs, stopped = _reference_surrogate(pb, opt, cfg, torch.Generator().manual_seed(1), batch, adv, old, old_logp)
    assert sa.actor_epochs_run == epochs and sa.kl_stop == float(stopped)
    if target_kl is None:
        assert epochs == cfg.actor_epochs and not stopped
    for (name, x), y in zip(pa.named_parameters(), pb.parameters()):
        assert not torch.equal(x, start[name])
        if not (discrete and x.numel() == 1):  # f's output bias cancels in the softmax: Adam moves it by noise
            torch.testing.assert_close(x, y, rtol=1e-4, atol=1e-5)
    if discrete:
        with torch.no_grad():
            torch.testing.assert_close(pa.log_probs(batch.obs), pb.log_probs(batch.obs), rtol=1e-4, atol=1e-5)


def _reference_regression(net, x, targets, lr, minibatch, epochs, max_norm, generator):
    """Minibatch Adam on 0.5 * mean((net(x) - target)^2), clip, project: what the critics' kernels do."""
    from tops.sampling.batch import minibatches

    opt = torch.optim.Adam(net.parameters(), lr=lr)
    for idx in minibatches(len(x), minibatch, epochs, generator):
        loss = 0.5 * (net(x[idx]).squeeze(-1) - targets(idx)).pow(2).mean()
        opt.zero_grad()
        loss.backward()
        if max_norm is not None:
            torch.nn.utils.clip_grad_norm_(net.parameters(), max_norm)
        opt.step()
        net.project()


@pytest.mark.parametrize("net", ["mlp", "overparam"])
def test_v_critic_kernel_matches_a_torch_reference(net):
    cfg = Config(algo="tops-ppo", critic="v", net=net, width=64, radius=100.0, critic_lr=3e-3,
                 critic_epochs=3, critic_minibatch=32, max_grad_norm=0.5, gae_lambda=0.95)
    nk = dict(kind=net, width=64, hidden=(16, 16), radius=100.0, output_gain=1.0)
    spec = SpaceSpec("box", 2, (2,))
    batch = _batch()
    critic = VCritic(4, spec, nk, cfg, torch.Generator().manual_seed(0))
    ref = build_net(in_dim=4, out_dim=1, generator=torch.Generator().manual_seed(0), **nk)
    returns = torch.from_numpy(critic.gae(batch, batch.rewards) + critic.v(batch.obs.numpy()))
    critic.update(batch, batch.rewards, None, torch.Generator().manual_seed(1))
    _reference_regression(ref, batch.obs, lambda idx: returns[idx], 3e-3, 32, 3, 0.5, torch.Generator().manual_seed(1))
    for x, y in zip(critic.net.parameters(), ref.parameters()):
        torch.testing.assert_close(x, y, rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("hold", ["minibatch", "epoch"])
@pytest.mark.parametrize("discrete", [False, True], ids=["box", "discrete"])
@pytest.mark.parametrize("td_target", ["expected", "sample"])
def test_td_kernel_matches_a_torch_reference(discrete, td_target, hold):
    # semi-gradient TD: the target is evaluated with the weights being fit before every minibatch,
    # or at the start of every epoch and held during it (td_hold)
    import copy

    from tops.models.critics import QCritic
    from tops.models.policies import EnergyPolicy

    cfg = Config(algo="tops-npg", critic_lr=3e-3, critic_epochs=2, critic_minibatch=64, td_target=td_target,
                 critic_action_samples=3, gamma=0.9, td_hold=hold)
    nk = dict(kind="overparam", width=64, hidden=(16, 16), radius=100.0, output_gain=1.0)
    spec = SpaceSpec("discrete", 3) if discrete else SpaceSpec("box", 2, (2,), low=(-1.0, -2.0), high=(1.0, 2.0))
    batch = _batch()
    if discrete:
        batch.actions = torch.randint(0, 3, (256,), generator=torch.Generator().manual_seed(7))
        policy = EnergyPolicy(4, 3, nk, torch.Generator().manual_seed(3))
    else:
        policy = GaussianPolicy(4, 2, nk, torch.Generator().manual_seed(3), log_std_init=0.5)
    critic = QCritic(4, spec, nk, cfg, torch.Generator().manual_seed(0))
    ref = build_net(in_dim=4 + spec.dim, out_dim=1, generator=torch.Generator().manual_seed(0), **nk)
    nxt = critic.next_actions(batch, policy, torch.Generator().manual_seed(1))
    kind, data = nxt
    enc = lambda a: torch.from_numpy(critic.encode_actions(np.asarray(a)))  # noqa: E731
    if kind == "sample":
        nexts = [torch.cat([batch.next_obs, enc(data)], -1)]
    elif kind == "probs":
        nexts = [torch.cat([batch.next_obs, enc(np.full(256, a))], -1) for a in range(3)]
    else:
        nexts = [torch.cat([batch.next_obs, enc(a)], -1) for a in data]

    calls, frozen = [0], [copy.deepcopy(ref)]  # 256 rows in minibatches of 64: 4 calls an epoch

    def target(idx):
        if hold == "minibatch" or (hold == "epoch" and calls[0] % 4 == 0):
            frozen[0] = copy.deepcopy(ref)
        calls[0] += 1
        with torch.no_grad():
            qs = torch.stack([frozen[0](x[idx]).squeeze(-1) for x in nexts])
            v = (torch.from_numpy(data).T[:, idx] * qs).sum(0) if kind == "probs" else qs.mean(0)
        return 0.1 * batch.rewards[idx] + 0.9 * (1 - batch.terminated[idx]) * v

    x = torch.cat([batch.obs, enc(batch.actions.numpy())], -1)
    loss = critic.update(batch, batch.rewards, policy, torch.Generator().manual_seed(1))
    assert np.isfinite(loss)
    order = torch.Generator().manual_seed(1)
    critic.next_actions(batch, policy, order)  # the kernel draws a' first, then shuffles
    _reference_regression(ref, x, target, 3e-3, 64, 2, None, order)
    assert calls[0] == 8
    assert not torch.equal(critic.net.theta, QCritic(4, spec, nk, cfg, torch.Generator().manual_seed(0)).net.theta)
    for a, b in zip(critic.net.parameters(), ref.parameters()):
        torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-5)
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


def test_a_torch_adam_state_from_older_files_is_read_and_another_loads_with_a_warning(tmp_path):
    # older tops trained the energy PPO's regression with torch.optim.Adam: its state is read exactly;
    # any other optimiser state must not break loading
    a = tops.make("tops-ppo", "Pendulum-v1", critic="v", n_steps=64, actor_minibatch=16, critic_minibatch=16)
    a.learn(64)
    state = a.state()
    net = a.critic.net
    torch_adam = torch.optim.Adam(net.parameters(), lr=3e-3)
    for _ in range(3):
        torch_adam.zero_grad()
        net(torch.ones(2, 3)).sum().backward()
        torch_adam.step()
    flat = fast.ParamViews(list(net.parameters()))
    mine = fast.NumpyAdam(flat, lr=1.0)
    mine.load_state_dict(torch_adam.state_dict())
    moments = [torch_adam.state[p]["exp_avg"].reshape(-1) for p in net.parameters()]
    assert mine.t == 3 and mine.lr == 3e-3 and np.array_equal(mine.m, torch.cat(moments).numpy())
    with pytest.raises(ValueError, match="nor by a plain torch.optim.Adam"):
        other = torch.nn.Parameter(torch.zeros(3))
        other_adam = torch.optim.Adam([other])
        other.grad = torch.ones(3)
        other_adam.step()
        mine.load_state_dict(other_adam.state_dict())  # other parameters
    state["optimizers"]["critic"] = torch.optim.SGD(a.critic.net.parameters(), lr=0.1).state_dict()
    b = tops.make("tops-ppo", "Pendulum-v1", critic="v", n_steps=64, actor_minibatch=16, critic_minibatch=16)
    with pytest.warns(UserWarning, match="critic optimiser state in this file has another format"):
        b.load_state(state)
    assert b.actor.opt.t == a.actor.opt.t > 0 and b.critic.opt.t == 0
    obs = np.random.default_rng(0).standard_normal((4, 3)).astype(np.float32)
    np.testing.assert_array_equal(a.act(obs, deterministic=True), b.act(obs, deterministic=True))


@pytest.mark.parametrize("every_action", [True, False])
def test_energy_ppo_regression_kernel_matches_a_torch_reference(every_action):
    """Eq. 12 for the energy policy: Adam (step actor_lr / alpha_{k+1}) on 0.5 mean((f - target)^2)
    with target = (alpha f_k + A / beta) / alpha_{k+1}, through autograd and torch.optim.Adam."""
    import copy

    from tops.actors.ppo import EnergyPPO
    from tops.models.policies import EnergyPolicy
    from tops.sampling.batch import minibatches

    nk = dict(kind="mlp", width=64, hidden=(16, 16), radius=None, output_gain=1.0)
    policy = EnergyPolicy(4, 3, nk, torch.Generator().manual_seed(0))
    ref = copy.deepcopy(policy)
    cfg = Config(algo="tops-ppo", actor_lr=1e-2, actor_minibatch=32, actor_epochs=3, ppo_beta=0.5)
    g = torch.Generator().manual_seed(1)
    obs, actions = torch.randn(96, 4, generator=g), torch.randint(0, 3, (96,), generator=g)
    adv = torch.randn(96, 3, generator=g) if every_action else torch.randn(96, generator=g)
    batch = _batch(96, 4, 1)
    batch.obs, batch.actions = obs, actions.float()
    EnergyPPO(policy, cfg, torch.Generator().manual_seed(2)).update(policy, batch, adv)

    alpha_new = 1.0 + 1.0 / cfg.ppo_beta
    opt = torch.optim.Adam(ref.f.parameters(), lr=cfg.actor_lr / alpha_new)
    pick = (lambda f, i: f) if every_action else (lambda f, i: f.gather(-1, actions[i, None]).squeeze(-1))  # noqa: E731
    with torch.no_grad():
        target = (pick(ref.energies(obs), slice(None)) + adv / cfg.ppo_beta) / alpha_new
    for idx in minibatches(96, cfg.actor_minibatch, cfg.actor_epochs, torch.Generator().manual_seed(2)):
        loss = 0.5 * (pick(ref.energies(obs[idx]), idx) - target[idx]).pow(2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert float(policy.alpha) == alpha_new
    for a, b in zip(policy.f.parameters(), ref.f.parameters()):
        torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-5)
