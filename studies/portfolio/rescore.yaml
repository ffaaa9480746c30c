# The portfolio study's runs on the two tasks with an exact score, trained again so that each
# final.json also scores the policy's mean action (final.json's "exact"/"deterministic"): the
# study's first runs kept the stochastic policy's score only, and no weights. The same settings,
# seeds and budget as the portfolio-frontier preset, so each run here is the same run as the one
# of that name under results/portfolio (the costly task has no exact score and is not repeated).
#
#   tops sweep studies/portfolio/rescore.yaml --out results/portfolio-rescored --workers 1 --seeds-per-process 3
name: portfolio-rescored
algos: [tops-npg, tops-ppo, mvpi-npg, varac-npg, mvp, ppo]
envs: [tops/Portfolio-v0, tops/RegimePortfolio-v0]
seeds: 3
steps: 60000
eval_interval: 20000
eval_episodes: 20
final_eval_episodes: 500
checkpoint_every: 3
settings: {gamma: 0.9}
grid: {lam: [0.0, 0.3, 1.0, 3.0, 10.0]}
