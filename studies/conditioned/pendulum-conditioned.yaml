# The conditioned-agent study, part 2 (docs/studies/conditioned.md): the noisy-region
# InvertedPendulum, one agent for every lam in [0, 1], 2e5 steps (two single-lam runs of the risk
# study's 1e5). Run from a checkout's root:
#
#   tops sweep studies/conditioned/pendulum-conditioned.yaml --out results/conditioned/pendulum-conditioned --workers 2 --seeds-per-process 5
name: pendulum-conditioned
algos: [tops-npg, tops-ppo]
envs: [tops/NoisyInvertedPendulum-v0]
seeds: 5
steps: 200000
eval_interval: 50000
eval_episodes: 5
final_eval_episodes: 30
checkpoint_every: 2
settings: {gamma: 0.99, n_envs: 8, n_steps: 256, lam_range: [0.0, 1.0]}
