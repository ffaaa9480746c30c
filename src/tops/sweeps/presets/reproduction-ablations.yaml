# Why TOPS with the paper's Q~ critic (Eq. 13) falls behind TOPS with the V~/GAE critic in the
# reproduction study (docs/studies/reproduction.md), about 25 minutes on 2 cores:
#
#   tops sweep reproduction-ablations --out results/reproduction/ablations --workers 2
#
# Hopper-v5 at the reproduction's settings and selected step sizes (tops-ppo-q: actor_lr 2.5e-4;
# tops-ppo-v: 7.5e-4; critic_lr 2.5e-3), on the final runs' seeds 2-4, 3e5 steps, the same
# evaluation. One change per row:
#   q            the study's tops-ppo-q again (a run from this commit must equal the study's)
#   q-samples32  E_pi Q~(s, .) in the advantage and the TD target from 32 action draws, not 4
#   q-epochs30   three times the critic's passes over each batch (TD propagates further)
#   q-sample     the TD target from one draw a' ~ pi(s') (Algorithm 1, line 7)
#   q-lambda     the Q~ critic fit to lambda-returns (td_target=lambda, lambda 0.95) instead of
#                Eq. 13's one-step target
#   v-discounted the V~ critic with y from the discounted occupancy rather than the batch mean
name: reproduction-ablations
algos: [q, q-samples32, q-epochs30, q-sample, q-lambda, v-discounted]
variants:
  q: {algo: tops-ppo, settings: {critic: q, actor_lr: 2.5e-4}}
  q-samples32: {algo: tops-ppo, settings: {critic: q, actor_lr: 2.5e-4, critic_action_samples: 32}}
  q-epochs30: {algo: tops-ppo, settings: {critic: q, actor_lr: 2.5e-4, critic_epochs: 30}}
  q-sample: {algo: tops-ppo, settings: {critic: q, actor_lr: 2.5e-4, td_target: sample}}
  q-lambda: {algo: tops-ppo, settings: {critic: q, actor_lr: 2.5e-4, td_target: lambda}}
  v-discounted: {algo: tops-ppo, settings: {critic: v, actor_lr: 7.5e-4, y_estimate: discounted}}
envs: [Hopper-v5]
seeds: [2, 3, 4]
steps: 300000
eval_interval: 10000
eval_episodes: 10
final_eval_episodes: 100
checkpoint_every: 5
settings: {lam: 1.0, gamma: 0.99, action_noise: 0.1, critic_lr: 2.5e-3}
