# The lam frontier on the noisy-region HalfCheetah (docs/studies/risk.md), about 30 minutes on 2 cores:
#
#   tops sweep frontier-cheetah --out results/risk/cheetah --workers 2
#   tops frontier results/risk/cheetah
#
# Above 0.5 m/s forward speed every step's reward gains N(0, 4^2) noise: at lam = 1 running
# faster pays only beyond 16.5 m/s (tops.tasks.noisy_mujoco). Library defaults, no action noise.
name: frontier-cheetah
algos: [tops-npg, tops-ppo, mvpi-npg, varac-npg, mvp]
envs: [tops/NoisyHalfCheetah-v0]
seeds: 3
steps: 300000
eval_interval: 50000
eval_episodes: 5
final_eval_episodes: 30
settings: {gamma: 0.99}
grid: {lam: [0.0, 0.1, 0.3, 1.0, 3.0, 10.0]}
