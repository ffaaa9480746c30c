# A reduced version of paper.yaml meant to finish in about ten minutes on 2 cores
# (`tops sweep paper-small --workers 2`): two envs, all algorithms, 2 seeds, 1e5 steps,
# evaluation every 1e4 steps on 5 episodes (20 at the end). Same tuned settings.
name: paper-small
algos: [tops-npg, tops-ppo, mvpi-npg, mvpi-ppo, varac-npg, varac-ppo, mvp, npg, ppo]
envs: [InvertedPendulum-v5, Hopper-v5]
seeds: 2
steps: 100000
eval_interval: 10000
eval_episodes: 5
final_eval_episodes: 20
checkpoint_every: 1
settings: {lam: 1.0, gamma: 0.99, action_noise: 0.1}
algo_settings:
  tops-npg: {critic: v}
  tops-ppo: {critic: v}
  mvpi-npg: {critic: v}
  mvpi-ppo: {critic: v}
  npg: {critic: v}
  ppo: {critic: v}
actor_env_settings:
  npg:
    Hopper-v5: {npg_max_kl: 0.01, critic_lr: 0.01}
    InvertedPendulum-v5: {npg_max_kl: 0.3, critic_lr: 0.05}
  ppo:
    Hopper-v5: {critic_lr: 0.0025, actor_lr: 0.00025}
    InvertedPendulum-v5: {critic_lr: 0.025, actor_lr: 0.00025}
