"""Training: rsl-rl PPO runner, policy head, configuration and run files."""
