# tops' Box defaults for risk-neutral PPO against Stable-Baselines3 PPO (its defaults) at the
# reproduction study's budget, noise, seeds and evaluation (docs/studies/ppo-defaults.md; about 1 hour on 2 cores):
#
#   tops sweep ppo-defaults --out results/ppo-defaults --workers 2
#
# One change per row: the PPO early stop at an approximate KL of target_kl per epoch.
name: ppo-defaults
algos: [ppo-kl0.01, ppo-kl0.03, ppo-no-kl]
variants:
  ppo-kl0.01: {algo: ppo, settings: {target_kl: 0.01}}
  ppo-kl0.03: {algo: ppo, settings: {target_kl: 0.03}}
  ppo-no-kl: {algo: ppo, settings: {target_kl: null}}
envs: [HalfCheetah-v5, Hopper-v5, Swimmer-v5, Walker2d-v5, InvertedPendulum-v5, InvertedDoublePendulum-v5]
seeds: [2, 3, 4]
steps: 300000
eval_interval: 10000
eval_episodes: 10
final_eval_episodes: 100
checkpoint_every: 5
settings: {lam: 1.0, gamma: 0.99, action_noise: 0.1}
