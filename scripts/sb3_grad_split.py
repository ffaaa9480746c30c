"""Exploratory (docs/integrations.md).

    python scripts/sb3_grad_split.py Hopper-v5 0 20480 2 > results/sb3-tops/grad-split-lam0.txt
    python scripts/sb3_grad_split.py Hopper-v5 1 20480 2 > results/sb3-tops/grad-split-lam1.txt

How SB3 PPO's one clipped gradient splits between its policy and value losses, with and
without the TOPS wrapper: after each rollout, the norms of the policy-loss and 0.5 x value-loss
gradients on one minibatch, before SB3's clip of their sum to max_grad_norm."""
import sys
import torch as th
from tops.threads import one_thread
one_thread()
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import DummyVecEnv
from stable_baselines3.common.monitor import Monitor
from tops.envs.factory import env_factory
from tops.integrations import sb3

env_id, lam, steps, seed = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
make = env_factory(env_id, {}, 0.1)
env = sb3.wrap(make(), lam=lam, value_scale=1.0) if lam else DummyVecEnv([lambda: Monitor(make())])
rows = []

class Split(BaseCallback):
    def _on_step(self):
        return True
    def _on_rollout_end(self):
        m = self.model
        buf = m.rollout_buffer
        data = next(buf.get(64))
        pol = m.policy
        values, logp, _ = pol.evaluate_actions(data.observations, data.actions)
        adv = data.advantages
        adv = (adv - adv.mean()) / (adv.std() + 1e-8)
        ratio = th.exp(logp - data.old_log_prob)
        pg = -th.min(adv * ratio, adv * th.clamp(ratio, 0.8, 1.2)).mean()
        vf = 0.5 * ((data.returns - values.flatten()) ** 2).mean()
        norms = []
        for loss in (pg, vf, pg + vf):
            pol.optimizer.zero_grad()
            loss.backward(retain_graph=True)
            norms.append(float(th.sqrt(sum((p.grad ** 2).sum() for p in pol.parameters() if p.grad is not None))))
        pol.optimizer.zero_grad()
        rows.append((m.num_timesteps, *norms, float(buf.returns.std())))

cb = Split()
model = PPO("MlpPolicy", env, seed=seed, device="cpu", verbose=0)
model.learn(steps, callback=[sb3.TOPSCallback(), cb] if lam else cb)
clip = model.max_grad_norm
for t, p, v, total, rs in rows:
    factor = min(1.0, clip / total)  # SB3 scales the joint gradient by this
    print(f"{env_id} lam={lam:g} step={t} policy_grad={p:.3g} value_grad={v:.3g} joint={total:.3g} "
          f"clip_factor={factor:.3g} policy_grad_after_clip={factor * p:.3g} returns_std={rs:.3g}")
