"""The bundled kitchens, and resolving a kitchen name, spec path or scene directory to a scene."""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

from kitchen_sim.authoring.compiler import compile_files, write_atomically
from kitchen_sim.authoring.spec import load_spec
from kitchen_sim.authoring.static_checks import blocking_problems
from kitchen_sim.core.errors import SceneError, SpecError, UnknownKitchenError
from kitchen_sim.core.paths import assets_dir


@dataclass(frozen=True)
class Bundled:
    """A kitchen that ships with kitchen_sim.

    Attributes:
        name: Kitchen name.
        env_id: Gymnasium id.
        task: One line describing the task.
        distance: Start-to-goal distance class of Table 1: close, medium or far.
    """

    name: str
    env_id: str
    task: str
    distance: str


BUNDLED: dict[str, Bundled] = {
    k.name: k
    for k in (
        Bundled("grab-apple", "KitchenSim/GrabApple-v0", "pick up the apple", "close"),
        Bundled("lights-off", "KitchenSim/LightsOff-v0", "toggle the light switch off", "far"),
        Bundled("coffee-on", "KitchenSim/CoffeeOn-v0", "toggle the coffee machine on among cups", "close"),
        Bundled("open-fridge", "KitchenSim/OpenFridge-v0", "open the fridge in a skinny kitchen", "far"),
        Bundled("fridge-apple", "KitchenSim/FridgeApple-v0", "open the fridge, then pick up the apple inside",
                "medium"),
    )
}
KITCHEN_NAMES: tuple[str, ...] = tuple(BUNDLED)


def spec_path(name: str) -> Path:
    """Return the committed spec of a bundled kitchen.

    Args:
        name: A bundled kitchen name.

    Returns:
        The spec file.
    """
    return assets_dir() / "scenes" / f"{name}.toml"


def _cache_root() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "kitchen_sim" / "scenes"


def is_spec_path(value: str | os.PathLike[str]) -> bool:
    """Return whether a kitchen argument names a spec file rather than a bundled kitchen.

    Args:
        value: A kitchen name or path.

    Returns:
        True for a ``.toml`` or ``.json`` path.
    """
    return str(value).endswith((".toml", ".json"))


def resolve_scene(kitchen: str | os.PathLike[str]) -> Path:
    """Find the compiled scene directory of a kitchen, compiling a spec file if needed.

    Args:
        kitchen: A bundled name (``grab-apple``), a spec path (``my.toml``) or a compiled scene directory.

    Returns:
        A directory holding ``scene.json`` and the URDFs.

    Raises:
        UnknownKitchenError: If the name is not bundled and no such file exists.
        SpecError: If a spec file is malformed, or its outline, task or start pose is unsound.
    """
    text = str(kitchen)
    if text in BUNDLED:
        return assets_dir() / "kitchens" / text
    path = Path(text)
    if is_spec_path(text):
        if not path.is_file():
            raise UnknownKitchenError(f"{text}: no such spec file")

        spec = load_spec(path)
        # A task no object can do, or a start off the grid, fails here, naming the spec's field, not
        # later inside its compiled files or after the planner has searched its whole budget.
        errors = blocking_problems(spec)
        if errors:
            raise SpecError(f"{errors[0].message} (`kitchen-sim scene validate {text}` lists every problem)",
                            path=text, field=errors[0].field)
        data = path.read_bytes()
        files = compile_files(spec, data)
        digest = hashlib.sha256(b"".join(k.encode() + v for k, v in files.items())).hexdigest()[:20]
        out = _cache_root() / digest
        if not (out / "scene.json").is_file():
            try:
                write_atomically(files, out)
            except OSError:
                raise SceneError(f"{_cache_root()}: the compiled-scene cache cannot be written there; "
                                 "set XDG_CACHE_HOME to a writable directory") from None
        return out
    if path.is_dir() and (path / "scene.json").is_file():
        return path
    raise UnknownKitchenError(
        f"unknown kitchen {text!r}: expected one of {', '.join(KITCHEN_NAMES)}, "
        "a .toml/.json spec, or a scene directory"
    )


def display_name(kitchen: str | os.PathLike[str]) -> str:
    """Return a short name for a kitchen argument: the bundled name or the spec's file stem.

    Args:
        kitchen: A kitchen name or path.

    Returns:
        The name.
    """
    text = str(kitchen)
    return text if text in BUNDLED else Path(text).stem
