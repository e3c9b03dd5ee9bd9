"""On-policy training: rollout storage and GAE (rollout), the isotropic vector normalizer
(normalize), PPO (ppo), the trust-region projection layers and TRPL objective (trpl), mean-action
episodes on fixed scenes (episodes), the trainer with checkpoints and logs (trainer, checkpoint,
logger), a run's policy from its checkpoint (checkpoint.load_policy) and ``hepi train`` (train_cli)."""
