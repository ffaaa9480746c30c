# The conditioned-agent study (docs/studies/conditioned.md), RegimePortfolio-v0 (part 3): one agent for every lam
# in [0, 10], trained for 4e5 steps (two single-lam runs of 2e5), scored exactly at every lam of its
# frontier at the end (final.json "frontier"). Run from a checkout's root:
#
#   tops sweep studies/conditioned/regime-conditioned.yaml --out results/conditioned/regime-conditioned --workers 2 --seeds-per-process 5
name: regime-conditioned
algos: [tops-npg, tops-ppo]
envs: [tops/RegimePortfolio-v0]
seeds: 5
steps: 400000
eval_interval: 100000
eval_episodes: 20
final_eval_episodes: 100
checkpoint_every: 4
settings: {gamma: 0.9, n_envs: 8, n_steps: 256, lam_range: [0.0, 10.0]}
algo_settings: {tops-npg: {npg_max_kl: 0.05}}
