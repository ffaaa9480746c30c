# The conditioned-agent study (docs/studies/conditioned.md), six random MDPs (tops/RandomMDP-v0,
# instances 0-5: 6 states, 3 actions, rewards U[0, 1], gamma 0.9): one agent for every lam in
# [0, 10], trained for 4e5 steps (two single-lam runs of tops verify's 2e5). Run from a checkout's root:
#
#   tops sweep studies/conditioned/tabular-conditioned.yaml --out results/conditioned/tabular-conditioned --workers 2 --seeds-per-process 3
name: tabular-conditioned
algos: [tops-npg, tops-ppo]
envs: [tops/RandomMDP-v0]
seeds: 3
steps: 400000
eval_interval: 100000
eval_episodes: 20
final_eval_episodes: 100
checkpoint_every: 4
settings: {gamma: 0.9, lam_range: [0.0, 10.0]}
grid: {env_kwargs: [{instance: 0}, {instance: 1}, {instance: 2}, {instance: 3}, {instance: 4}, {instance: 5}]}
