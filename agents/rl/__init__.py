"""Reinforcement-learning agents: SB3 policies (pure and residual) and their training."""
