"""PPO training on the batched simulator: profiles, run folders, checkpoints, resume."""
