# Global TOPS on a MuJoCo task (docs/studies/global-tops.md), about 30 minutes on 2 cores:
#
#   tops sweep global-pendulum --out results/global-pendulum --workers 2
#   tops plot results/global-pendulum --metric return_mean --metric j_lambda_sigma
#
# TOPS and global TOPS at equal environment steps (InvertedPendulum-v5, lam = 1, library
# defaults): the global variants spend their first 9 x 10 batches of 2048 steps on the search
# over y, each candidate from the initial weights, then continue TOPS from the best.
name: global-pendulum
algos: [tops-npg, tops-global-npg, tops-ppo, tops-global-ppo]
envs: [InvertedPendulum-v5]
seeds: 3
steps: 300000
eval_interval: 10000
eval_episodes: 10
final_eval_episodes: 30
settings: {lam: 1.0, gamma: 0.99}
