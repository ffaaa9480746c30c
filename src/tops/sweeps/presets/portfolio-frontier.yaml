# The lam frontier on the three portfolio tasks (docs/studies/portfolio.md), about an hour on 2 cores:
#
#   tops sweep portfolio-frontier --out results/portfolio --workers 2 --seeds-per-process 3
#   tops frontier results/portfolio --step-std --out docs/studies/portfolio
#
# Library defaults at a discount of 0.9 (ten years of annual steps); ppo is trained once per seed
# (its lam is 0) and drawn at lam 0. Runs on Portfolio-v0 and RegimePortfolio-v0 are scored
# exactly at the end of training (final.json's "exact"); CostlyPortfolio-v0 by its final
# evaluation, against the frictionless bound.
name: portfolio-frontier
algos: [tops-npg, tops-ppo, mvpi-npg, varac-npg, mvp, ppo]
envs: [tops/Portfolio-v0, tops/RegimePortfolio-v0, tops/CostlyPortfolio-v0]
seeds: 3
steps: 60000
eval_interval: 20000
eval_episodes: 20
final_eval_episodes: 500
checkpoint_every: 3
settings: {gamma: 0.9}
grid: {lam: [0.0, 0.3, 1.0, 3.0, 10.0]}
