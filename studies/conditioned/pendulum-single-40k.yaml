# The conditioned-agent study, part 2 (docs/studies/conditioned.md): the noisy-region
# InvertedPendulum, one agent per lam, each trained for 40000 steps, with the same settings as the
# conditioned agents but for lam_range. Run from a checkout's root:
#
#   tops sweep studies/conditioned/pendulum-single-40k.yaml --out results/conditioned/pendulum-single-40k --workers 2 --seeds-per-process 5
name: pendulum-single-40k
algos: [tops-npg, tops-ppo]
envs: [tops/NoisyInvertedPendulum-v0]
seeds: 5
steps: 40000
eval_interval: 50000
eval_episodes: 5
final_eval_episodes: 30
checkpoint_every: 2
settings: {gamma: 0.99, n_envs: 8, n_steps: 256}
grid: {lam: [0.0, 0.1, 0.3, 1.0]}
