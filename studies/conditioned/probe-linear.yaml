# Exploratory, added after the study's final runs (docs/studies/conditioned.md, "Exploratory: lam on a
# linear scale"): is the conditioned agent's shortfall at lam = 10 on Portfolio-v0 a matter of how
# lam enters the networks and is drawn? The study's tops-npg arm of [0, 10] with lam_encoding
# "linear" (lam's position on the scale of lam itself, and draws stratified on it: half the draws
# in [5, 10], against a quarter on the default log(1 + lam) scale), the same seeds, steps and
# settings; compared with the committed portfolio-conditioned runs.
#
#   tops sweep studies/conditioned/probe-linear.yaml --out results/conditioned-probes/linear --workers 1
name: probe-linear
algos: [tops-npg]
envs: [tops/Portfolio-v0]
seeds: 5
steps: 400000
eval_interval: 100000
eval_episodes: 20
final_eval_episodes: 100
checkpoint_every: 4
settings: {gamma: 0.9, n_envs: 8, n_steps: 256, lam_range: [0.0, 10.0], lam_encoding: linear, npg_max_kl: 0.05}
