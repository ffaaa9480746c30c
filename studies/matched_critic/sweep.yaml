# The matched-critic study: every risk-averse contender with every critic, on the paper-scale
# protocol. Plan, analysis and compute: docs/studies/matched-critic.md. Run from a checkout's root:
#
#   tops sweep studies/matched_critic/sweep.yaml --out results/matched-critic --workers 2 --seeds-per-process 10
#
# Only the arms that the paper-scale study did not run are here (10 contenders, 2 tasks); the
# others are its committed final runs (results/paper-scale/selected), whose code path is unchanged.
#   -q        one-step Q~ (Eq. 13), its target re-evaluated before every minibatch step (td_hold
#             "minibatch"): the paper-scale study's Q~; new here for MVPI (Algorithm 3)
#   -q-epoch  the same Q~ with its target held fixed during each epoch (td_hold "epoch")
#   -v        V~ fit to GAE returns; new here for VARAC (both moment critics V critics)
# 1. Tuning: Appendix C.2's grid (NPG: npg_max_kl x critic_lr, 4 x 3; PPO: actor_lr x critic_lr,
#    3 x 3), seeds 0-1, 2e5 steps, evaluation every 2e4 steps on 10 episodes, 20 at the end: 420 runs.
# 2. Selection: per contender and task, the grid point of highest j_lambda_sigma (lam = 1), each
#    run's mean over its evaluations at 1.6e5 and 1.8e5 steps and the final one (window 3,
#    window_rule steps), averaged over the two seeds; a tie keeps the first point in sorted order.
# 3. Final runs: the selected settings on seeds 2-11, 1e6 steps, evaluation every 1e4 steps on
#    20 episodes, 100 at the end -> results/matched-critic/selected (200 runs).
name: matched-critic
algos: [tops-npg-q-epoch, tops-ppo-q-epoch, mvpi-npg-q-epoch, mvpi-ppo-q-epoch, varac-npg-q-epoch,
        varac-ppo-q-epoch, mvpi-npg-q, mvpi-ppo-q, varac-npg-v, varac-ppo-v]
variants:
  tops-npg-q-epoch: {algo: tops-npg, settings: {critic: q, td_hold: epoch}}
  tops-ppo-q-epoch: {algo: tops-ppo, settings: {critic: q, td_hold: epoch}}
  mvpi-npg-q-epoch: {algo: mvpi-npg, settings: {critic: q, td_hold: epoch}}
  mvpi-ppo-q-epoch: {algo: mvpi-ppo, settings: {critic: q, td_hold: epoch}}
  varac-npg-q-epoch: {algo: varac-npg, settings: {critic: q, td_hold: epoch}}
  varac-ppo-q-epoch: {algo: varac-ppo, settings: {critic: q, td_hold: epoch}}
  mvpi-npg-q: {algo: mvpi-npg, settings: {critic: q, td_hold: minibatch}}
  mvpi-ppo-q: {algo: mvpi-ppo, settings: {critic: q, td_hold: minibatch}}
  varac-npg-v: {algo: varac-npg, settings: {critic: v}}
  varac-ppo-v: {algo: varac-ppo, settings: {critic: v}}
envs: [Walker2d-v5, Hopper-v5]
seeds: 2
steps: 200000
eval_interval: 20000
eval_episodes: 10
final_eval_episodes: 20
checkpoint_every: 5
settings: {lam: 1.0, gamma: 0.99, action_noise: 0.1}
actor_grid:
  npg: {npg_max_kl: [1.0e-1, 1.0e-2, 1.0e-3, 7.0e-4], critic_lr: [1.0e-2, 1.0e-3, 7.0e-4]}
  ppo: {actor_lr: [3.0e-3, 3.0e-4, 3.0e-5], critic_lr: [1.0e-2, 1.0e-3, 1.0e-4]}
select:
  metric: j_lambda_sigma
  window: 3
  window_rule: steps
  seeds: 10
  steps: 1000000
  eval_interval: 10000
  eval_episodes: 20
  final_eval_episodes: 100
