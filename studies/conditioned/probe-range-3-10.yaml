# Exploratory, added after the study's final runs (docs/studies/conditioned.md, "Exploratory: a
# narrower range"): is the conditioned agent's shortfall at lam = 10 on Portfolio-v0 a cost of the
# breadth of its range? The study's tops-npg arm with its range cut to [3, 10], the same seeds,
# steps and settings; compared with the committed portfolio-conditioned runs of [0, 10].
#
#   tops sweep studies/conditioned/probe-range-3-10.yaml --out results/conditioned-probes/range-3-10 --workers 1
name: probe-range-3-10
algos: [tops-npg]
envs: [tops/Portfolio-v0]
seeds: 5
steps: 400000
eval_interval: 100000
eval_episodes: 20
final_eval_episodes: 100
checkpoint_every: 4
settings: {gamma: 0.9, n_envs: 8, n_steps: 256, lam_range: [3.0, 10.0], npg_max_kl: 0.05}
