# The conditioned-agent study (docs/studies/conditioned.md), RegimePortfolio-v0 (part 3): one agent per lam, each
# trained for 80000 steps, with the same settings as the conditioned agents but for lam_range. Run from a checkout's root:
#
#   tops sweep studies/conditioned/regime-single-80k.yaml --out results/conditioned/regime-single-80k --workers 2 --seeds-per-process 5
name: regime-single-80k
algos: [tops-npg, tops-ppo]
envs: [tops/RegimePortfolio-v0]
seeds: 5
steps: 80000
eval_interval: 100000
eval_episodes: 20
final_eval_episodes: 100
checkpoint_every: 4
settings: {gamma: 0.9, n_envs: 8, n_steps: 256}
algo_settings: {tops-npg: {npg_max_kl: 0.05}}
grid: {lam: [0.0, 0.3, 1.0, 3.0, 10.0]}
