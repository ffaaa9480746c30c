# Why SB3 PPO through tops.integrations.sb3 and tops' own tops-ppo (V critic) differ on
# Hopper-v5 (docs/guide/integrations.md; added after the comparison's results, so exploratory):
# tops-ppo with the V critic at SB3 PPO's own settings (tanh MLP 64x64, no observation
# normalisation, critic and actor step 3e-4, minibatch 64, no KL stop), the same protocol.
#
#   tops sweep sb3-tops-settings --out results/sb3-tops/settings --workers 2
name: sb3-tops-settings
algos: [tops-ppo-v-sb3-settings]
variants:
  tops-ppo-v-sb3-settings: {algo: tops-ppo, settings: {critic: v, net: mlp, hidden: [64, 64], ppo_loss: clip, n_envs: 1, n_steps: 2048, actor_epochs: 10, actor_minibatch: 64, critic_epochs: 10, critic_minibatch: 64, critic_lr: 3.0e-4, actor_lr: 3.0e-4, clip_range: 0.2, target_kl: null, gae_lambda: 0.95, normalize_obs: false, ent_coef: 0.0, max_grad_norm: 0.5}}
envs: [Hopper-v5]
seeds: [2, 3, 4]
steps: 300000
eval_interval: 10000
eval_episodes: 10
final_eval_episodes: 100
checkpoint_every: 5
settings: {lam: 1.0, gamma: 0.99, action_noise: 0.1}
