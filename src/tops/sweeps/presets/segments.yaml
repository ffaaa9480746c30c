# Learning from short segments (docs/studies/risk.md), about 1.5 hours on 2 cores:
#
#   tops sweep segments --out results/risk/segments --workers 2
#   tops plot results/risk/segments --metric return_mean --metric j_lambda_sigma
#
# TOPS-PPO (lam = 1) with every env's stream cut into segments of 200, 50 or 10 steps, after
# exactly that many steps (fixed) or at rate 1/L (geometric, segments of mean length L), against
# whole episodes. Each cut restarts the env and bootstraps from the true next state.
name: segments
algos: [tops-ppo, fixed-200, fixed-50, fixed-10, geometric-200, geometric-50, geometric-10]
variants:
  fixed-200: {algo: tops-ppo, settings: {segment_length: 200}}
  fixed-50: {algo: tops-ppo, settings: {segment_length: 50}}
  fixed-10: {algo: tops-ppo, settings: {segment_length: 10}}
  geometric-200: {algo: tops-ppo, settings: {segment_length: 200, segment_cut: geometric}}
  geometric-50: {algo: tops-ppo, settings: {segment_length: 50, segment_cut: geometric}}
  geometric-10: {algo: tops-ppo, settings: {segment_length: 10, segment_cut: geometric}}
envs: [InvertedPendulum-v5, Hopper-v5]
seeds: 3
steps: 300000
eval_interval: 20000
eval_episodes: 10
final_eval_episodes: 30
settings: {lam: 1.0, gamma: 0.99}
