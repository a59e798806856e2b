"""Find the bundled assets, from a checkout or from an installed wheel."""

from __future__ import annotations

from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent.parent


def assets_dir() -> Path:
    """Return the directory holding URDFs, meshes and scene specs.

    A wheel installs the assets as ``kitchen_sim/assets``; a checkout keeps them at the top of the
    repository, beside the package.

    Returns:
        The assets directory.

    Raises:
        FileNotFoundError: If neither location exists.
    """
    for candidate in (_PACKAGE_DIR / "assets", _PACKAGE_DIR.parent / "assets"):
        if (candidate / "robot").is_dir():
            return candidate
    raise FileNotFoundError(f"kitchen_sim assets not found beside {_PACKAGE_DIR}")
