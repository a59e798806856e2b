"""The package finds its assets from a checkout and from an installed wheel's layout."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from kitchen_sim import paths

ROOT = Path(__file__).resolve().parents[1]


def test_checkout_layout_finds_the_top_level_assets():
    assert paths.assets_dir() == ROOT / "assets"
    assert (paths.assets_dir() / "robot" / "robot.urdf").is_file()


def test_wheel_layout_finds_assets_inside_the_package(tmp_path, monkeypatch):
    package = tmp_path / "site-packages" / "kitchen_sim"
    (package / "assets" / "robot").mkdir(parents=True)
    monkeypatch.setattr(paths, "_PACKAGE_DIR", package)
    assert paths.assets_dir() == package / "assets"


def test_missing_assets_are_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setattr(paths, "_PACKAGE_DIR", tmp_path / "kitchen_sim")
    with pytest.raises(FileNotFoundError, match="assets not found"):
        paths.assets_dir()


def test_the_wheel_maps_assets_into_the_package_and_ships_every_subpackage():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert config["package-dir"]["kitchen_sim.assets"] == "assets"
    packages = set(config["packages"])
    on_disk = {".".join(p.parent.relative_to(ROOT).parts) for p in ROOT.glob("kitchen_sim/**/__init__.py")}
    on_disk |= {".".join(p.parent.relative_to(ROOT).parts) for p in ROOT.glob("agent/**/__init__.py")}
    assert on_disk <= packages, on_disk - packages
    patterns = config["package-data"]["kitchen_sim.assets"]
    suffixes = {p.suffix for p in (ROOT / "assets").rglob("*") if p.is_file()}
    assert suffixes <= {"." + pattern.rsplit(".", 1)[-1] for pattern in patterns}, suffixes
