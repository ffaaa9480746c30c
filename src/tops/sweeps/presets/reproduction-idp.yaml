# Why risk-neutral PPO in the reproduction study trails Stable-Baselines3 PPO on
# InvertedDoublePendulum-v5 (docs/studies/reproduction.md), about 25 minutes on one core:
#
#   tops sweep reproduction-idp --out results/reproduction/idp --workers 2
#
# The study's settings for this task (critic_lr 2.5e-2 from the released code; actor_lr 7.5e-5,
# the grid point selected by J_lambda) against the other grid points, tops' Box defaults and
# those defaults with one change each, and tops PPO at SB3's own settings; seeds 2-4, 3e5 steps,
# the study's noise and evaluation. Its rows ppo-defaults and d-* are the Box defaults of the
# commit it ran from, 8b1a36f (target_kl 0.01 then, 0.03 since): run it from that commit.
name: reproduction-idp
algos: [ppo-lr2.5e-4, ppo-lr7.5e-4, ppo-sb3-settings, ppo-defaults, ppo-lr2.5e-4-clr1e-3, d-mlp, d-no-target-kl, d-no-obsnorm, d-critic-lr3e-4, d-critic-mb64]
variants:
  ppo-lr2.5e-4: {algo: ppo, settings: {critic: v, critic_lr: 2.5e-2, actor_lr: 2.5e-4}}
  ppo-lr7.5e-4: {algo: ppo, settings: {critic: v, critic_lr: 2.5e-2, actor_lr: 7.5e-4}}
  ppo-sb3-settings: {algo: ppo, settings: {net: mlp, hidden: [64, 64], critic: v, ppo_loss: clip, n_envs: 1, n_steps: 2048, actor_epochs: 10, actor_minibatch: 64, critic_epochs: 10, critic_minibatch: 64, critic_lr: 3.0e-4, actor_lr: 3.0e-4, clip_range: 0.2, target_kl: null, gae_lambda: 0.95, normalize_obs: false, ent_coef: 0.0, max_grad_norm: 0.5}}
  ppo-defaults: {algo: ppo, settings: {}}
  ppo-lr2.5e-4-clr1e-3: {algo: ppo, settings: {critic: v, critic_lr: 1.0e-3, actor_lr: 2.5e-4}}
  d-mlp: {algo: ppo, settings: {net: mlp, hidden: [64, 64]}}
  d-no-target-kl: {algo: ppo, settings: {target_kl: null}}
  d-no-obsnorm: {algo: ppo, settings: {normalize_obs: false}}
  d-critic-lr3e-4: {algo: ppo, settings: {critic_lr: 3.0e-4}}
  d-critic-mb64: {algo: ppo, settings: {critic_minibatch: 64}}
envs: [InvertedDoublePendulum-v5]
seeds: [2, 3, 4]
steps: 300000
eval_interval: 10000
eval_episodes: 10
final_eval_episodes: 100
checkpoint_every: 5
settings: {lam: 1.0, gamma: 0.99, action_noise: 0.1}
