"""On-policy training: rollout storage and GAE (rollout), the isotropic vector normalizer
(normalize), PPO (ppo), the trust-region projection layers and TRPL objective (trpl), the policy and
critic (networks), acting and mean-action episodes on fixed scenes (episodes), the learner's
collection and update (learner) and where its passes run (executor, processes), the trainer that
runs it with checkpoints and logs (trainer, checkpoint, logger), a run's policy from its checkpoint
(checkpoint.load_policy) and ``hepi train`` (train_cli)."""
