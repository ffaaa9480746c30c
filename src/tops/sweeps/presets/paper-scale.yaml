# The paper's experiment at the paper's scale (Sec. 5, Fig. 2-3; Appendix C.2's grid): the three
# tasks of claim (b), lam = 1, N(0, 0.1^2) action noise, eleven contenders, 1e6 steps, 10 seeds.
# The plan, the analysis and the budget are in docs/studies/paper-scale.md.
#
#   tops sweep paper-scale --out results/paper-scale --workers 2 --seeds-per-process 10
#
# 1. Tuning: Appendix C.2's grid for every contender, the same for the risk-neutral ones
#    (NPG family: npg_max_kl x critic_lr, 4 x 3 points; PPO family: actor_lr x critic_lr,
#    3 x 3; MVP: actor_lr 7e-4, the MVPI paper's, not tuned). Seeds 0-1, 2e5 steps,
#    evaluation every 2e4 steps on 10 episodes, 20 at the end: 636 runs.
# 2. Selection: per contender and task, the grid point of highest j_lambda_sigma (lam = 1),
#    each run's mean over its evaluations at 1.6e5 and 1.8e5 steps and the final one (its last
#    three evaluation steps: window_rule steps), averaged over the two seeds. Until 2026-12-24 the
#    code read the last three rows instead (1.8e5, the periodic one at 2e5 and the final one):
#    window_rule rows gives that selection back (docs/studies/paper-scale.md, "Correction (2026-12-24)").
# 3. Final runs: the selected settings on fresh seeds 2-11, 1e6 steps, evaluation every 1e4
#    steps on 20 episodes, 100 at the end  ->  results/paper-scale/selected (330 runs).
name: paper-scale
algos: [tops-npg-q, tops-npg-v, tops-ppo-q, tops-ppo-v, mvpi-npg, mvpi-ppo, varac-npg, varac-ppo, mvp, npg, ppo]
variants:
  tops-npg-q: {algo: tops-npg, settings: {critic: q}}
  tops-npg-v: {algo: tops-npg, settings: {critic: v}}
  tops-ppo-q: {algo: tops-ppo, settings: {critic: q}}
  tops-ppo-v: {algo: tops-ppo, settings: {critic: v}}
envs: [Walker2d-v5, Hopper-v5, InvertedPendulum-v5]
seeds: 2
steps: 200000
eval_interval: 20000
eval_episodes: 10
final_eval_episodes: 20
checkpoint_every: 5
settings: {lam: 1.0, gamma: 0.99, action_noise: 0.1}
algo_settings:
  mvpi-npg: {critic: v}
  mvpi-ppo: {critic: v}
  npg: {critic: v}
  ppo: {critic: v}
  mvp: {actor_lr: 7.0e-4}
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
