"""sb3_cfql: Causal Flow Q-Learning (CFQL) and Flow Q-Learning (FQL) for Stable-Baselines3."""

__version__ = "0.1.0"
