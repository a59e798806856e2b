"""What every layer shares, with no PyBullet: actions, the grid and pose, the scene format, errors, files."""
