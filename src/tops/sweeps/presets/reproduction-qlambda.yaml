# TOPS with the Q~ critic fit to lambda-returns (td_target=lambda) instead of Eq. 13's one-step
# target, on the three locomotion tasks where the one-step Q~ critic trailed most in the
# reproduction study (docs/studies/reproduction.md), about 1 hour on 2 cores:
#
#   tops sweep reproduction-qlambda --out results/reproduction/qlambda --workers 2
#
# Each run is the study's tops-npg-q / tops-ppo-q final run (same selected step sizes, critic
# step sizes, seeds 2-4, 3e5 steps, evaluation) with only td_target changed, so it compares
# seed for seed with results/reproduction/selected.
name: reproduction-qlambda
algos: [tops-npg-qlambda, tops-ppo-qlambda]
variants:
  tops-npg-qlambda: {algo: tops-npg, settings: {critic: q, td_target: lambda}}
  tops-ppo-qlambda: {algo: tops-ppo, settings: {critic: q, td_target: lambda}}
envs: [HalfCheetah-v5, Hopper-v5, Walker2d-v5]
seeds: [2, 3, 4]
steps: 300000
eval_interval: 10000
eval_episodes: 10
final_eval_episodes: 100
checkpoint_every: 5
settings: {lam: 1.0, gamma: 0.99, action_noise: 0.1}
# the step sizes the study selected for tops-npg-q / tops-ppo-q (docs/studies/reproduction/selection.md)
actor_env_settings:
  npg:
    HalfCheetah-v5: {npg_max_kl: 3.0e-2, critic_lr: 5.0e-4}
    Hopper-v5: {npg_max_kl: 3.0e-2, critic_lr: 1.0e-2}
    Walker2d-v5: {npg_max_kl: 3.0e-1, critic_lr: 5.0e-3}
  ppo:
    HalfCheetah-v5: {actor_lr: 7.5e-4, critic_lr: 2.5e-4}
    Hopper-v5: {actor_lr: 2.5e-4, critic_lr: 2.5e-3}
    Walker2d-v5: {actor_lr: 2.5e-4, critic_lr: 2.5e-3}
