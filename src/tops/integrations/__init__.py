"""TOPS inside other RL libraries: ``tops.integrations.sb3`` (Stable-Baselines3). The pure pieces
any loop needs are ``tops.augmented_reward`` (Eq. 9) and ``tops.batch_y`` (Eq. 10)."""
