# tops' own TOPS-PPO with the V critic, beside Stable-Baselines3 PPO learning through
# tops.integrations.sb3 (docs/guide/integrations.md): the paper's lam and action noise, the
# reproduction study's evaluation, equal budget. About 1 hour on 2 cores with its SB3 half:
#
#   tops sweep sb3-tops --out results/sb3-tops/tops --workers 2
#   python -m studies.sb3_reference.run --tops --out results/sb3-tops/sb3 --envs InvertedPendulum-v5 Hopper-v5 \
#       --seeds 2 3 4 --steps 300000 --workers 2
name: sb3-tops
algos: [tops-ppo-v]
variants:
  tops-ppo-v: {algo: tops-ppo, settings: {critic: v}}
envs: [InvertedPendulum-v5, Hopper-v5]
seeds: [2, 3, 4]
steps: 300000
eval_interval: 10000
eval_episodes: 10
final_eval_episodes: 100
checkpoint_every: 5
settings: {lam: 1.0, gamma: 0.99, action_noise: 0.1}
