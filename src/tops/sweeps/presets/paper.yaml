# The paper's experiment (Sec. 5, App. C) at its full size, for a cluster
# (`tops sweep paper --backend ray --address auto`): six Gymnasium -v5 MuJoCo tasks, lam = 1,
# 1e6 steps, evaluation every 1e4 steps on 20 episodes (100 at the end), 10 seeds,
# N(0, 0.1^2) action noise, the released TOPS code's per-task step sizes (no tuning; the
# `reproduction` preset tunes on one machine). TOPS runs with the paper's Q~ critic (Eq. 13) and
# with the released code's V~/GAE critic; MVPI and the risk-neutral baselines use V~.
name: paper
algos: [tops-npg-q, tops-npg-v, tops-ppo-q, tops-ppo-v, mvpi-npg, mvpi-ppo, varac-npg, varac-ppo, mvp, npg, ppo]
variants:
  tops-npg-q: {algo: tops-npg, settings: {critic: q}}
  tops-npg-v: {algo: tops-npg, settings: {critic: v}}
  tops-ppo-q: {algo: tops-ppo, settings: {critic: q}}
  tops-ppo-v: {algo: tops-ppo, settings: {critic: v}}
envs: [HalfCheetah-v5, Hopper-v5, Swimmer-v5, Walker2d-v5, InvertedPendulum-v5, InvertedDoublePendulum-v5]
seeds: 10
steps: 1000000
eval_interval: 10000
eval_episodes: 20
final_eval_episodes: 100
checkpoint_every: 5
settings: {lam: 1.0, gamma: 0.99, action_noise: 0.1}
algo_settings:
  mvpi-npg: {critic: v}
  mvpi-ppo: {critic: v}
  npg: {critic: v}
  ppo: {critic: v}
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
