"""The PyBullet world: loading a compiled scene, and the physics queries an action needs."""
