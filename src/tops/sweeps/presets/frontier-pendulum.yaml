# The lam frontier on the noisy-region InvertedPendulum (docs/studies/risk.md), about 1 hour on 2 cores:
#
#   tops sweep frontier-pendulum --out results/risk/pendulum --workers 2
#   tops frontier results/risk/pendulum
#
# Right of x = 0.01 the cart earns 2 per step instead of 1, with N(0, 2^2) noise: the region pays
# off for lam < 1/4 (tops.tasks.noisy_mujoco). Library defaults, no action noise.
name: frontier-pendulum
algos: [tops-npg, tops-ppo, mvpi-npg, varac-npg, mvp]
envs: [tops/NoisyInvertedPendulum-v0]
seeds: 3
steps: 100000
eval_interval: 20000
eval_episodes: 5
final_eval_episodes: 30
settings: {gamma: 0.99}
grid: {lam: [0.0, 0.1, 0.3, 1.0, 3.0, 10.0]}
