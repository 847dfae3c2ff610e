"""PPO from TorchRL parts: models, episode bookkeeping, checkpoints, the training loop."""
