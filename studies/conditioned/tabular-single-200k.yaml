# The conditioned-agent study (docs/studies/conditioned.md), six random MDPs: one agent per lam,
# each trained for 200000 steps, with the same settings as the conditioned agents but for lam_range.
# Run from a checkout's root:
#
#   tops sweep studies/conditioned/tabular-single-200k.yaml --out results/conditioned/tabular-single-200k --workers 2 --seeds-per-process 3
name: tabular-single-200k
algos: [tops-npg, tops-ppo]
envs: [tops/RandomMDP-v0]
seeds: 3
steps: 200000
eval_interval: 100000
eval_episodes: 20
final_eval_episodes: 100
checkpoint_every: 4
settings: {gamma: 0.9}
grid: {env_kwargs: [{instance: 0}, {instance: 1}, {instance: 2}, {instance: 3}, {instance: 4}, {instance: 5}],
       lam: [0.0, 0.3, 1.0, 3.0, 10.0]}
