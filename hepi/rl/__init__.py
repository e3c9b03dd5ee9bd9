"""On-policy training: rollout storage and GAE (rollout), the isotropic vector normalizer
(normalize), PPO (ppo), the trust-region projection layers and TRPL objective (trpl), the
trainer with checkpoints and logs (trainer, checkpoint, logger) and ``hepi train`` (train_cli)."""
