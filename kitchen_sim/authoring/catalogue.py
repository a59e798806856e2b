"""The furniture catalogue: what each kind is, where it stands, and the boxes it is built from.

Geometry is given in the piece's local frame: x along its width, y along its depth with the front
face at +y, z up from its base. ``facing`` in the spec rotates local +y onto a world direction.
"""

from __future__ import annotations

from dataclasses import dataclass

from kitchen_sim.core.vocabulary import TYPE_INFO

FACINGS: tuple[str, ...] = ("north", "east", "south", "west")
#: Yaw in degrees that turns local +y (the front) to face each direction.
FACING_YAW: dict[str, int] = {"north": 0, "east": -90, "south": 180, "west": 90}

DOOR_THICKNESS = 0.04
WALL = 0.04
"""Thickness of the shell of hollow (openable) furniture."""


@dataclass(frozen=True)
class Part:
    """One collision and visual primitive.

    Attributes:
        shape: ``box``, ``cylinder`` or ``sphere``.
        center: Centre in the link frame, metres.
        size: Full extents (x, y, z) for a box; (radius, radius, length) for a cylinder; (radius,)*3 for a sphere.
    """

    shape: str
    center: tuple[float, float, float]
    size: tuple[float, float, float]


@dataclass(frozen=True)
class Kind:
    """A catalogue entry.

    Attributes:
        object_type: Seed object type the piece is, or None for structure (counters, tables).
        placement: ``floor``, ``surface`` (stands on another piece) or ``wall``.
        default_size: Default width, depth and height in metres.
        receptacle: Whether small objects can be placed ``on`` it.
        default_height: Default mounting height of the centre (wall-mounted kinds), metres.
    """

    object_type: str | None
    placement: str
    default_size: tuple[float, float, float]
    receptacle: bool = False
    default_height: float | None = None

    @property
    def openable(self) -> bool:
        """Whether it has a door on a revolute joint: whether its object type is openable."""
        return self.object_type is not None and TYPE_INFO[self.object_type].openable


CATALOGUE: dict[str, Kind] = {
    "counter": Kind(None, "floor", (1.0, 0.6, 0.9), receptacle=True),
    "island": Kind(None, "floor", (1.6, 0.8, 0.9), receptacle=True),
    "table": Kind(None, "floor", (1.2, 0.8, 0.75), receptacle=True),
    "chair": Kind(None, "floor", (0.45, 0.45, 0.9)),
    "cabinet": Kind("Cabinet", "floor", (0.6, 0.5, 0.9), receptacle=True),
    "wall_shelf": Kind(None, "wall", (0.9, 0.3, 0.03), receptacle=True, default_height=1.5),
    "fridge": Kind("Fridge", "floor", (0.8, 0.7, 1.8)),
    "stove": Kind(None, "floor", (0.76, 0.65, 0.9), receptacle=True),
    "sink": Kind("Sink", "floor", (1.0, 0.6, 0.9), receptacle=True),
    "coffee_machine": Kind("CoffeeMachine", "surface", (0.25, 0.25, 0.35)),
    "toaster": Kind("Toaster", "surface", (0.28, 0.18, 0.2)),
    "garbage_can": Kind("GarbageCan", "floor", (0.36, 0.36, 0.5)),
    "light_switch": Kind("LightSwitch", "wall", (0.08, 0.02, 0.12), default_height=1.2),
}


def _box(cx: float, cy: float, cz: float, sx: float, sy: float, sz: float) -> Part:
    return Part("box", (cx, cy, cz), (sx, sy, sz))


def body_parts(kind: str, size: tuple[float, float, float]) -> list[Part]:
    """Return the parts of a piece's fixed body (its base link).

    Args:
        kind: Catalogue kind.
        size: Width, depth, height in metres.

    Returns:
        The parts, in the local frame.
    """
    w, d, h = size
    if kind in ("fridge", "cabinet"):
        shelf = [] if kind == "cabinet" else [_box(0, 0, 0.45 * h, w - 2 * WALL, d - WALL, WALL)]
        return [
            _box(0, -d / 2 + WALL / 2, h / 2, w, WALL, h),
            _box(-w / 2 + WALL / 2, WALL / 2, h / 2, WALL, d - WALL, h),
            _box(w / 2 - WALL / 2, WALL / 2, h / 2, WALL, d - WALL, h),
            _box(0, WALL / 2, WALL / 2, w - 2 * WALL, d - WALL, WALL),
            _box(0, WALL / 2, h - WALL / 2, w - 2 * WALL, d - WALL, WALL),
            *shelf,
        ]
    if kind == "table":
        leg = 0.05
        parts = [_box(0, 0, h - 0.02, w, d, 0.04)]
        for sx in (-1, 1):
            for sy in (-1, 1):
                parts.append(_box(sx * (w / 2 - leg), sy * (d / 2 - leg), (h - 0.04) / 2, leg, leg, h - 0.04))
        return parts
    if kind == "chair":
        leg, seat = 0.04, 0.45
        parts = [_box(0, 0, seat, w, d, 0.04), _box(0, -d / 2 + 0.02, (seat + h) / 2, w, 0.04, h - seat)]
        for sx in (-1, 1):
            for sy in (-1, 1):
                parts.append(_box(sx * (w / 2 - leg), sy * (d / 2 - leg), seat / 2, leg, leg, seat))
        return parts
    if kind == "garbage_can":
        return [Part("cylinder", (0, 0, h / 2), (w / 2, w / 2, h))]
    if kind == "light_switch":
        return [_box(0, d / 2, 0, w, d, h)]
    if kind == "wall_shelf":
        return [_box(0, d / 2, -h / 2, w, d, h)]
    return [_box(0, 0, h / 2, w, d, h)]


def surface_height(kind: str, size: tuple[float, float, float]) -> float:
    """Return the height of the surface small objects rest on, above the piece's base.

    Args:
        kind: Catalogue kind.
        size: Width, depth, height in metres.

    Returns:
        Height in metres of the top (or, for openable kinds, of the shelf or inner floor).
    """
    h = size[2]
    if kind == "fridge":
        return 0.45 * h + WALL / 2
    if kind == "cabinet":
        return WALL
    if kind == "wall_shelf":
        return 0.0
    return h


def door_part(size: tuple[float, float, float], hinge: str) -> tuple[tuple[float, float, float], Part, int]:
    """Return the door of an openable piece.

    Args:
        size: Width, depth, height of the piece in metres.
        hinge: ``left`` or ``right``, seen from the front.

    Returns:
        The hinge position in the body frame, the door part in the hinge frame, and the joint axis
        sign (+1 or -1 about z) that swings the door outward for a positive angle.
    """
    w, d, h = size
    # Seen from the front (looking along -y), the viewer's right hand is local -x.
    side = -1.0 if hinge == "right" else 1.0
    hinge_at = (side * w / 2, d / 2 + DOOR_THICKNESS / 2 + 0.005, 0.02)
    door = _box(-side * w / 2, 0.0, (h - 0.02) / 2, w, DOOR_THICKNESS, h - 0.02)
    return hinge_at, door, 1 if hinge == "right" else -1
