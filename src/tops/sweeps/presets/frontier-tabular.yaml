# The lam frontier on the two tabular risk tasks (docs/studies/risk.md), about 40 minutes on 2 cores:
#
#   tops sweep frontier-tabular --out results/risk/tabular --workers 2
#   tops frontier results/risk/tabular
#
# Every run's final policy is scored exactly (its table is in final.json). The return-variance
# method MVP needs whole episodes: it trains on fixed 60-step episodes (restart: false), the
# others on the restarting episodes whose steps are draws from sigma_pi.
name: frontier-tabular
algos: [tops-npg, tops-ppo, mvpi-npg, varac-npg, mvp]
envs: [tops/RiskChain-v0, tops/GuardedMaze-v0]
seeds: 3
steps: 100000
eval_interval: 20000
eval_episodes: 10
final_eval_episodes: 20
settings: {gamma: 0.9}
env_settings:
  tops/GuardedMaze-v0: {gamma: 0.95}
algo_settings:
  mvp: {env_kwargs: {restart: false, horizon: 60}}
grid: {lam: [0.0, 0.1, 0.3, 1.0, 3.0, 10.0]}
