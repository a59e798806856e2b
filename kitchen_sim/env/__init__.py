"""The Gymnasium env: the paper's state encoding, task, reward, and `KitchenEnv` over the PyBullet world."""

from kitchen_sim.env.kitchen_env import KitchenEnv

__all__ = ["KitchenEnv"]
