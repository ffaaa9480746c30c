# The paper's experiment (Sec. 5, Fig. 2-3) sized for one 2-core machine (about 8 hours):
# six Gymnasium -v5 MuJoCo tasks, lam = 1, N(0, 0.1^2) action noise, eleven contenders.
#
#   tops sweep reproduction --out results/reproduction --workers 2
#
# 1. Tuning: every contender gets the same three grid points, its actor step size times
#    0.3, 1 and 3 around the released code's per-task value (npg_max_kl for the NPG family,
#    actor_lr for the PPO family and MVP); critic step sizes stay at the released values.
#    1e5 steps, seeds 0-1, evaluation every 2e4 steps on 10 episodes, 20 at the end.
# 2. Selection: per contender and task, the grid point of highest mean final J_lambda under
#    sigma_pi (j_lambda_sigma at lam = 1; risk-neutral npg/ppo are scored at lam = 1 too).
# 3. Final runs: the selected settings on fresh seeds 2-6, 3e5 steps, evaluation every 1e4
#    steps on 10 episodes (the paper: 20), 100 at the end  ->  results/reproduction/selected.
#
# TOPS runs twice, with the paper's transition-based Q~ critic (Eq. 13) and with the released
# code's V~/GAE critic; MVPI and the risk-neutral baselines use the V~ critic (the Box default),
# VARAC its own critics of r and r^2 (Alg. 4), MVP none.
name: reproduction
algos: [tops-npg-q, tops-npg-v, tops-ppo-q, tops-ppo-v, mvpi-npg, mvpi-ppo, varac-npg, varac-ppo, mvp, npg, ppo]
variants:
  tops-npg-q: {algo: tops-npg, settings: {critic: q}}
  tops-npg-v: {algo: tops-npg, settings: {critic: v}}
  tops-ppo-q: {algo: tops-ppo, settings: {critic: q}}
  tops-ppo-v: {algo: tops-ppo, settings: {critic: v}}
envs: [HalfCheetah-v5, Hopper-v5, Swimmer-v5, Walker2d-v5, InvertedPendulum-v5, InvertedDoublePendulum-v5]
seeds: 2
steps: 100000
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
# the released TOPS code's per-task values (factor 1 of the tuning grid)
actor_env_settings:
  npg:
    HalfCheetah-v5: {npg_max_kl: 1.0e-2, critic_lr: 5.0e-4}
    Walker2d-v5: {npg_max_kl: 1.0e-1, critic_lr: 5.0e-3}
    Swimmer-v5: {npg_max_kl: 1.0e-2, critic_lr: 5.0e-3}
    Hopper-v5: {npg_max_kl: 1.0e-2, critic_lr: 1.0e-2}
    InvertedPendulum-v5: {npg_max_kl: 3.0e-1, critic_lr: 5.0e-2}
    InvertedDoublePendulum-v5: {npg_max_kl: 5.0e-3, critic_lr: 5.0e-2}
  ppo:
    HalfCheetah-v5: {critic_lr: 2.5e-4, actor_lr: 2.5e-4}
    Walker2d-v5: {critic_lr: 2.5e-3, actor_lr: 2.5e-4}
    Swimmer-v5: {critic_lr: 2.5e-3, actor_lr: 2.5e-3}
    Hopper-v5: {critic_lr: 2.5e-3, actor_lr: 2.5e-4}
    InvertedPendulum-v5: {critic_lr: 2.5e-2, actor_lr: 2.5e-4}
    InvertedDoublePendulum-v5: {critic_lr: 2.5e-2, actor_lr: 2.5e-4}
scale_grid:
  npg: {npg_max_kl: [0.3, 1.0, 3.0]}
  ppo: {actor_lr: [0.3, 1.0, 3.0]}
  pg: {actor_lr: [0.3, 1.0, 3.0]}
select:
  metric: j_lambda_sigma
  seeds: 5
  steps: 300000
  eval_interval: 10000
  eval_episodes: 10
  final_eval_episodes: 100
