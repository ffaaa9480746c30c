# Exploratory, added after the study's final runs (docs/studies/conditioned.md, "Exploratory: lam on a
# linear scale"): does the bound on the weights (the projection onto the ball of radius 100 around
# the initial weights) make one network compromise across the range? The study's tops-npg arm of
# [0, 10] without the projection (radius null), the same seeds, steps and settings; compared with
# the committed portfolio-conditioned runs.
#
#   tops sweep studies/conditioned/probe-no-radius.yaml --out results/conditioned-probes/no-radius --workers 1
name: probe-no-radius
algos: [tops-npg]
envs: [tops/Portfolio-v0]
seeds: 5
steps: 400000
eval_interval: 100000
eval_episodes: 20
final_eval_episodes: 100
checkpoint_every: 4
settings: {gamma: 0.9, n_envs: 8, n_steps: 256, lam_range: [0.0, 10.0], radius: null, npg_max_kl: 0.05}
