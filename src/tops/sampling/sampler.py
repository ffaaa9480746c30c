"""Sampling transitions from a vector of envs.

The envs run in ``SAME_STEP`` autoreset mode (``tops.envs.vector``): the step that ends an episode
returns the first observation of the next one along with the true last observation. Every step is
therefore a real transition, and its successor state is the final observation when the episode
ended there (so a truncated episode is bootstrapped from where it really stopped, and no "reset
step" with a meaningless reward ever enters a batch).

The loop is written for throughput: actions come from the policy's NumPy twin (no per-step
torch call or tensor bookkeeping), observations go straight into preallocated buffers, and the
batch becomes tensors once, at the end. ``collect`` steps several runs of one configuration in
lockstep (``tops.runs.lockstep``): the per-step Python work is paid once for all of them, and each
run's batch is bit for bit the batch it collects alone.
"""

from __future__ import annotations


import numpy as np
import torch

from ..envs.envpool import EnvpoolVectorEnv
from ..envs.spaces import SpaceSpec, decode_actions, encode_obs
from ..envs.vector import VectorEnv, join
from .batch import Batch
from .checks import OBS_RULE, REWARD_RULE, RunFailure, bad_obs, bad_reward, obs_ok, rewards_ok
from .normalize import RunningNormalizer, Stacked

def _bad_reward(samplers: list["Sampler"], r: np.ndarray, t: int) -> None:
    found = bad_reward(r)
    if found is None:  # only the sum of the envs' rewards was large: each one is fine
        return
    j, what = found
    s, i = samplers[j // samplers[0].n_envs], j % samplers[0].n_envs
    raise RunFailure(f"{s._env_name(i)} returned {what} at environment step {s._step_of(t, i)}; {REWARD_RULE}",
                     j // samplers[0].n_envs)


def _bad_obs(samplers: list["Sampler"], obs: np.ndarray, t: int) -> None:
    j = bad_obs(obs)
    s, i = samplers[j // samplers[0].n_envs], j % samplers[0].n_envs
    raise RunFailure(f"{s._env_name(i)} returned a non-finite observation {np.asarray(obs[j]).tolist()!r} at "
                     f"environment step {s._step_of(t, i)}; {OBS_RULE}", j // samplers[0].n_envs)


def collect(samplers: list["Sampler"], policies: list, n_steps: int, generators: list[torch.Generator]) -> list[Batch]:
    """``n_steps`` transitions from each env of each run, the runs stepped in lockstep: one
    policy call and one env call per step for all of them (``tops.runs.lockstep``). Run ``k`` acts
    with ``policies[k]`` at noise from ``generators[k]`` on its own envs and normaliser, so its
    batch is the same as when it is collected alone."""
    first_s = samplers[0]
    kk, e, od = len(samplers), first_s.n_envs, first_s.obs_spec.dim
    obs_spec, act_spec, seg_len = first_s.obs_spec, first_s.act_spec, first_s.segment_length
    if any((s.n_envs, s.obs_spec, s.act_spec, s.segment_length, s.cut_rng is None, s.condition) !=
           (e, obs_spec, act_spec, seg_len, first_s.cut_rng is None, first_s.condition) for s in samplers):
        raise ValueError("runs collected in lockstep need the same envs, spaces and segment settings")
    disc = act_spec.discrete
    lams = [s.draw_lams() for s in samplers]  # the lam each env holds for this batch, or None
    width = od if lams[0] is None else od + samplers[0].condition.width
    envs = join([s.envs for s in samplers])
    norm = Stacked([s.norm for s in samplers])
    act = type(policies[0]).stacked_actor(policies, False)
    noise = np.stack([p.draw_noise(n_steps, e, g) for p, g in zip(policies, generators)], 1)  # (T, K, e, ...)
    shape = (n_steps, kk, e)
    obs_buf = np.empty((*shape, width), np.float32)
    next_buf = np.empty((*shape, width), np.float32)
    if width > od:  # the encoded lam: the same at every step of the batch
        feat = np.stack([s.condition.encode(lam) for s, lam in zip(samplers, lams)])[None]
        obs_buf[..., od:] = next_buf[..., od:] = feat
    act_buf = np.empty(shape if disc else (*shape, act_spec.dim), np.int64 if disc else np.float32)
    rew_buf = np.empty(shape, np.float64)
    term_buf = np.empty(shape, bool)
    end_buf = np.empty(shape, bool)
    first = np.stack([s.fresh for s in samplers])  # which envs start this batch with a fresh episode
    current = np.stack([s.current for s in samplers])
    seg_steps = np.stack([s.seg_steps for s in samplers])
    for t in range(n_steps):
        obs_buf[t, ..., :od] = current
        a = act(obs_buf[t], noise[t])
        raw_next, r, term, trunc, final = envs.step(decode_actions(a.reshape(kk * e, *a.shape[2:]), act_spec))
        if not rewards_ok(r):  # NaN, inf or beyond float32; before the statistics see it
            _bad_reward(samplers, r, t)
        rew_buf[t], term_buf[t] = r.reshape(kk, e), term.reshape(kk, e)
        next_enc = encode_obs(raw_next, obs_spec)
        if not obs_ok(next_enc):
            _bad_obs(samplers, next_enc, t)
        next_enc = next_enc.reshape(kk, e, od)
        norm.update(next_enc)
        cur = norm(next_enc)
        next_buf[t, ..., :od] = cur
        ends = (term | trunc).reshape(kk, e)
        if envs.any_done:
            done = np.flatnonzero(ends)
            last = encode_obs(final[done], obs_spec)
            if not np.isfinite(last).all():
                shown = np.zeros((kk * e, od))
                shown[done] = last
                _bad_obs(samplers, shown, t)
            for j, row in zip(done, last):
                next_buf[t, j // e, j % e, :od] = norm(row[None], j // e)[0]
        if seg_len:
            seg_steps += 1
            if first_s.cut_rng is None:
                cut = ~ends & (seg_steps >= seg_len)
            else:
                cut = ~ends & (np.stack([s.cut_rng.random(e) for s in samplers]) < 1.0 / seg_len)
            for k, i in zip(*np.nonzero(cut)):
                cur[k, i] = norm(encode_obs(envs.reset_one(k * e + i)[None], obs_spec), k)[0]
            ends = ends | cut
            seg_steps[ends] = 0
        act_buf[t], end_buf[t] = a, ends
        current = cur
    norm.write_back()
    out = []
    for k, s in enumerate(samplers):
        s.current, s.seg_steps = current[k].copy(), seg_steps[k].copy()
        out.append(s._finish(n_steps, obs_buf[:, k], act_buf[:, k], rew_buf[:, k], next_buf[:, k],
                             term_buf[:, k], end_buf[:, k], first[k], lams[k]))
    return out


class Sampler:
    """Collects ``n_steps`` transitions from each of ``n_envs`` envs per call.

    ``segment_length`` cuts each env's stream: after that many steps without an episode end
    (``segment_cut="fixed"``), or after each step with probability ``1 / segment_length``
    (``"geometric"``, drawn from a generator seeded by ``seed``), the env is restarted and the cut
    transition is marked in ``ends`` (bootstrapped like a truncation). With a ``condition``
    (``tops.conditioning.LamCondition``) each env holds a ``lam`` drawn from ``lam_rng`` for each
    batch, whose encoding follows the observation in every input the policy reads and the batch stores.
    Observations are normalised with the running statistics as they arrive, updated every step
    (what the policy saw is what is stored). Rewards are stored raw and checked to be finite.
    """

    def __init__(
        self,
        envs: VectorEnv | EnvpoolVectorEnv,
        obs_spec: SpaceSpec,
        act_spec: SpaceSpec,
        normalizer: RunningNormalizer,
        segment_length: int | None,
        seed: int,
        gamma: float = 0.99,
        segment_cut: str = "fixed",
        state: dict | None = None,
        condition=None,
        lam_rng: np.random.Generator | None = None,
    ):
        self.envs, n_envs = envs, envs.num_envs
        self.n_envs, self.obs_spec, self.act_spec = n_envs, obs_spec, act_spec
        self.norm, self.segment_length, self.gamma = normalizer, segment_length, gamma
        if segment_cut not in ("fixed", "geometric"):
            raise ValueError(f"segment_cut must be 'fixed' or 'geometric', got {segment_cut!r}")
        self.cut_rng = np.random.default_rng([seed, 0x5E6]) if segment_cut == "geometric" else None
        self.label: str | None = None  # names this run in errors when several share a loop
        # a conditioned agent's range (tops.conditioning.LamCondition) and the generator of its draws
        self.condition, self.lam_rng = condition, lam_rng
        if state is not None and state.get("envs") is not None:
            try:
                self.load_state_dict(state)  # continue the saved episodes: no reset, no statistics update
                return
            except ValueError as exc:  # other envs than the saved ones (a model trained on further)
                import warnings

                warnings.warn(f"the saved episodes do not fit these envs ({exc}); they start new episodes",
                              stacklevel=3)
        raw = self.envs.reset(seed=seed)
        self.norm.update(encode_obs(raw, obs_spec))
        self.current = self.norm(encode_obs(raw, obs_spec))
        self.seg_steps = np.zeros(n_envs, np.int64)
        self.fresh = np.ones(n_envs, bool)  # current obs is the first of an episode
        self.ep_return = np.zeros(n_envs)
        self.ep_length = np.zeros(n_envs, np.int64)
        self.ep_discounted = np.zeros(n_envs)  # sum_k gamma^k r_k of the open episode so far
        self.finished: list[tuple[float, int, bool]] = []  # (return, length, terminated)
        self.total_steps = 0

    def collect(self, policy, n_steps: int, generator: torch.Generator) -> Batch:
        """``n_steps`` transitions from each env, as one ``Batch`` (``collect`` of one run)."""
        return collect([self], [policy], n_steps, [generator])[0]

    def draw_lams(self) -> np.ndarray | None:
        """The ``lam`` of each env for the next batch (``condition.draw``), or None unconditioned."""
        return None if self.condition is None else self.condition.draw(self.lam_rng, self.n_envs)

    def _finish(self, n_steps: int, obs, act, rew, nxt, term, ends, first, lam=None) -> Batch:
        """This run's share of a collected block (arrays ``(n_steps, n_envs, ...)``) as a ``Batch``;
        the running episodes' sums and clocks move on."""
        self.total_steps += n_steps * self.n_envs
        clock, past = self._track(rew, ends, term)
        self.fresh = ends[-1].copy()
        start = np.concatenate([first[None], ends[:-1]])  # a start follows every cut
        flat = lambda x: torch.from_numpy(np.ascontiguousarray(x).reshape(n_steps * self.n_envs, *x.shape[2:]))  # noqa: E731
        return Batch(
            obs=flat(obs), actions=flat(act), rewards=flat(rew).float(), next_obs=flat(nxt),
            terminated=flat(term).float(), ends=flat(ends).float(), n_envs=self.n_envs,
            starts=flat(start), clock=flat(clock), past_return=flat(past),
            lam=None if lam is None else flat(np.broadcast_to(lam, (n_steps, self.n_envs))),
        )

    def _env_name(self, i: int) -> str:
        return f"env {i}" if self.label is None else f"env {i} of {self.label}"

    def _step_of(self, t: int, i: int) -> int:
        return self.total_steps + t * self.n_envs + i + 1

    def _track(self, rew: np.ndarray, ends: np.ndarray, term: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Returns and lengths of the episodes that ended in this batch (cuts included), per env
        in order; episodes running across batches carry over. Also returns, per transition, its
        time ``t`` since the episode's start and the discounted reward ``sum_{k<t} gamma^k r_k``
        collected before it (what a return-variance gradient needs)."""
        csum = np.cumsum(rew, 0)
        clock = np.empty(rew.shape, np.int64)
        past = np.empty(rew.shape, np.float64)
        g = self.gamma
        for i in range(self.n_envs):
            start = 0
            for stop in [*(np.flatnonzero(ends[:, i]) + 1), len(rew)]:
                if stop == start:
                    continue
                t = self.ep_length[i] + np.arange(stop - start)
                disc = np.cumsum(g**t * rew[start:stop, i])
                clock[start:stop, i] = t
                past[start:stop, i] = self.ep_discounted[i] + np.concatenate([[0.0], disc[:-1]])
                ret = self.ep_return[i] + csum[stop - 1, i] - (csum[start - 1, i] if start else 0.0)
                if ends[stop - 1, i]:
                    self.finished.append((float(ret), int(t[-1] + 1), bool(term[stop - 1, i])))
                    self.ep_return[i], self.ep_length[i], self.ep_discounted[i] = 0.0, 0, 0.0
                else:
                    self.ep_return[i], self.ep_length[i] = ret, t[-1] + 1
                    self.ep_discounted[i] += disc[-1]
                start = stop
        return clock, past

    STATE = ("current", "seg_steps", "fresh", "ep_return", "ep_length", "ep_discounted")

    def state_dict(self) -> tuple[dict, list[str]]:
        """``(state, missing)``: everything the next ``collect`` depends on (the envs' running
        episodes, the open episodes' sums, the segment clock and its generator); ``missing``
        names what of the envs could not be saved (their episodes then restart on resume)."""
        envs, missing = self.envs.state_dict()
        state = {k: torch.from_numpy(np.array(getattr(self, k))) for k in self.STATE}
        state |= {"finished": [list(f) for f in self.finished], "total_steps": self.total_steps, "envs": envs,
                  "cut_rng": None if self.cut_rng is None else self.cut_rng.bit_generator.state}
        return state, missing

    def load_state_dict(self, state: dict) -> None:
        """Restore a ``state_dict``: the envs' running episodes, the open episodes' sums, the segment
        clock and its generator."""
        self.envs.load_state_dict(state["envs"])
        for k in self.STATE:
            setattr(self, k, state[k].numpy().copy())
        self.finished = [(float(r), int(n), bool(t)) for r, n, t in state["finished"]]
        self.total_steps = int(state["total_steps"])
        if (state["cut_rng"] is None) != (self.cut_rng is None):
            raise ValueError("the saved sampler state is of another segment_cut")
        if self.cut_rng is not None:
            self.cut_rng.bit_generator.state = state["cut_rng"]

    def pop_finished(self) -> list[tuple[float, int, bool]]:
        """The episodes that ended since the last call, ``(return, length, terminated)`` each; they are
        then forgotten."""
        out, self.finished = self.finished, []
        return out

    def close(self) -> None:
        """Close the envs."""
        self.envs.close()
