"""Random kitchen layouts: a room shape and size, furniture along its walls and as islands, and small objects.

Everything is drawn from the numpy ``Generator`` passed in, so a layout is a pure function of its
stream. Pieces are placed by rules that keep a layout buildable, and `scene validate` stays the
judge of the result:

- every piece stands inside the room, touching no other piece;
- a wall piece stands with its back to a wall, its front facing into the room, and keeps a strip
  `FRONT_CLEARANCE` deep in front of it free of other pieces, for the robot and for its door;
- a wall piece stands in a corner or keeps `CORNER_CLEARANCE` from it, so pieces on the two walls of
  a corner never wall off a pocket of floor;
- an island, or a table with its chairs, keeps `FRONT_CLEARANCE` from every other piece.

Small objects stand in slots on counters, islands, tables and the stove, and inside the fridge and
cabinets; the types inside differ from the types on surfaces, so an object inside is hidden until
its door opens.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from kitchen_sim.authoring.builder import Kitchen
from kitchen_sim.authoring.catalogue import CATALOGUE
from kitchen_sim.core.mdp import GRID
from kitchen_sim.core.vocabulary import TYPE_INFO

SHAPES: tuple[str, ...] = ("rect", "l", "u", "galley")
"""Room shapes: a rectangle, an L (a rectangle with a corner cut out), a U (a notch cut into one
side, leaving two arms) and a galley (long and narrow, a corridor between two walls of pieces)."""

FRONT_CLEARANCE = 0.9
"""Metres kept free in front of every wall piece and around every island: room for the robot (0.4 m
across) on the 0.25 m grid, and for a door (at most 0.8 m wide) to swing open."""
CORNER_CLEARANCE = 1.5
"""Metres a wall piece keeps from an end of its wall unless it stands in that corner (`PIECE_GAP` from it):
more than the deepest piece and the strip in front of it, so two pieces on the walls of a corner never
wall off a pocket of floor between them."""
DOOR_DEPTH = 0.07
"""Metres a closed door reaches in front of its piece (the compiler's hinge offset and door thickness)."""
PIECE_GAP = 0.1
"""Metres between neighbouring wall pieces, so an open door (its hinge at the piece's side) clears them."""
SLOT = 0.3
"""Metres between small-object slots on a surface: more than the longest object (0.25 m)."""

PICKUPABLE: tuple[str, ...] = tuple(sorted(t for t, info in TYPE_INFO.items() if info.pickupable))
"""The small-object types a layout draws from."""
COMPACT = 0.16
"""Metres across the widest object type that may go inside a fridge or cabinet."""

# (kind, widths to draw from, depth, height) of the pieces that stand against a wall.
_WALL_KINDS: dict[str, tuple[tuple[float, ...], float, float]] = {
    "fridge": ((0.7, 0.8, 0.9), 0.7, 1.8),
    "sink": ((0.8, 1.0), 0.6, 0.9),
    "stove": ((0.76,), 0.65, 0.9),
    "counter": ((1.0, 1.2, 1.4, 1.6, 1.8), 0.6, 0.9),
    "cabinet": ((0.5, 0.6, 0.8), 0.5, 0.9),
    "garbage_can": ((0.36,), 0.36, 0.5),
}
_NORMAL_FACING = {(0, 1): "north", (1, 0): "east", (0, -1): "south", (-1, 0): "west"}
_SURFACE_KINDS = ("counter", "island", "table", "stove")


@dataclass(frozen=True)
class Rect:
    """An axis-aligned rectangle on the floor, in metres.

    Attributes:
        x0: West edge.
        y0: South edge.
        x1: East edge.
        y1: North edge.
    """

    x0: float
    y0: float
    x1: float
    y1: float

    def overlaps(self, other: Rect) -> bool:
        """Whether the two share some area (touching edges do not count)."""
        eps = 1e-6
        return (self.x0 < other.x1 - eps and other.x0 < self.x1 - eps
                and self.y0 < other.y1 - eps and other.y0 < self.y1 - eps)

    def grown(self, margin: float) -> Rect:
        """The rectangle with ``margin`` added on every side."""
        return Rect(self.x0 - margin, self.y0 - margin, self.x1 + margin, self.y1 + margin)

    @property
    def center(self) -> tuple[float, float]:
        """The centre (x, y)."""
        return ((self.x0 + self.x1) / 2, (self.y0 + self.y1) / 2)


@dataclass(frozen=True)
class Room:
    """A room: a rectangle ``width`` by ``depth`` from the origin, less the notches cut out of it.

    Attributes:
        shape: One of `SHAPES`.
        width: Extent along x, metres.
        depth: Extent along y, metres.
        notches: Rectangles cut out of the rectangle at its border.
        outline: The corners, counter-clockwise.
    """

    shape: str
    width: float
    depth: float
    notches: tuple[Rect, ...]
    outline: tuple[tuple[float, float], ...]

    def holds(self, rect: Rect) -> bool:
        """Whether a rectangle lies inside the room."""
        eps = 1e-6
        inside = rect.x0 >= -eps and rect.y0 >= -eps and rect.x1 <= self.width + eps and rect.y1 <= self.depth + eps
        return inside and not any(rect.overlaps(n) for n in self.notches)

    def walls(self) -> list[tuple[tuple[float, float], tuple[float, float], tuple[int, int]]]:
        """Each outline edge as (first corner, second corner, unit normal pointing into the room)."""
        out = []
        for a, b in zip(self.outline, self.outline[1:] + self.outline[:1], strict=True):
            ux, uy = np.sign(b[0] - a[0]), np.sign(b[1] - a[1])
            # Counter-clockwise, the room lies to the left of each edge.
            out.append((a, b, (int(-uy), int(ux))))
        return out


@dataclass(frozen=True)
class Piece:
    """A piece of furniture as the layout places it.

    Attributes:
        id: Its spec id.
        kind: Catalogue kind.
        rect: Its footprint.
        size: Width, depth, height before rotation by ``facing``.
        facing: The side its front faces.
        hinge: Door hinge side (openable kinds), else None.
        on: The piece it stands on (appliances), else None.
        wall: The outline edge it is mounted on (wall kinds), else None.
        at: Metres along that edge (wall kinds).
    """

    id: str
    kind: str
    rect: Rect
    size: tuple[float, float, float]
    facing: str = "north"
    hinge: str | None = None
    on: str | None = None
    wall: int | None = None
    at: float | None = None


@dataclass(frozen=True)
class Item:
    """A small object as the layout places it.

    Attributes:
        id: Its spec id.
        type: Its object type.
        holder: The piece it stands on or in.
        inside: Whether it is inside (a fridge or cabinet) rather than on top.
        at: Offset (dx, dy) in metres from the holder's centre.
    """

    id: str
    type: str
    holder: str
    inside: bool
    at: tuple[float, float]


@dataclass
class Layout:
    """A kitchen without its task and start: the room, its furniture and its small objects.

    Attributes:
        room: The room.
        pieces: Furniture, in the order the spec lists it.
        items: Small objects.
    """

    room: Room
    pieces: list[Piece] = field(default_factory=list)
    items: list[Item] = field(default_factory=list)

    def kind_count(self, kind: str) -> int:
        """How many pieces of a kind the layout has."""
        return sum(p.kind == kind for p in self.pieces)

    def kitchen(self, name: str, description: str, task: Sequence[tuple[str, str]],
                start: tuple[float, float], heading: int) -> Kitchen:
        """Write the layout, a task and a start pose as a builder kitchen.

        Args:
            name: The kitchen name.
            description: Its one-line description.
            task: Sub-goals as (action, object type).
            start: The robot's start (x, y), on the grid.
            heading: The start heading in degrees.

        Returns:
            The kitchen.
        """
        kitchen = Kitchen(name, description).room(self.room.outline).robot(start, heading)
        for action, object_type in task:
            kitchen.task(action, object_type)
        for p in self.pieces:
            if p.wall is not None:
                kitchen.furniture(p.kind, id=p.id, wall=p.wall, at=p.at)
            else:
                kitchen.furniture(p.kind, id=p.id, center=_round(p.rect.center), size=p.size, facing=p.facing,
                                  hinge=p.hinge, on=p.on)
        for o in self.items:
            kitchen.object(o.type, id=o.id, on=None if o.inside else o.holder, inside=o.holder if o.inside else None,
                           at=_round(o.at))
        return kitchen


def _round(point: tuple[float, float]) -> tuple[float, float]:
    # Rounded so the TOML shows 1.35, not 1.3499999999999999; +0.0 turns -0.0 into 0.0.
    return (round(point[0], 3) + 0.0, round(point[1], 3) + 0.0)


def _grid_steps(rng: np.random.Generator, lo: float, hi: float) -> float:
    """A multiple of the grid from lo to hi, inclusive."""
    return GRID * int(rng.integers(round(lo / GRID), round(hi / GRID) + 1))


# -- rooms ---------------------------------------------------------------------------------------

def draw_room(rng: np.random.Generator, shape: str) -> Room:
    """Draw a room of a shape: its size, and for an L or a U where the cut-out lies and how big it is.

    Args:
        rng: The stream to draw from.
        shape: One of `SHAPES`.

    Returns:
        The room; every corner lies on the 0.25 m grid.

    Raises:
        ValueError: For an unknown shape.
    """
    if shape == "rect":
        return _rect_room(shape, _grid_steps(rng, 4.0, 7.0), _grid_steps(rng, 3.5, 6.0))
    if shape == "galley":
        room = _rect_room(shape, _grid_steps(rng, 6.0, 9.0), _grid_steps(rng, 2.5, 3.0))
        return _transposed(room) if rng.integers(2) else room
    if shape == "l":
        w, d = _grid_steps(rng, 5.5, 8.0), _grid_steps(rng, 5.0, 7.0)
        nw, nd = _grid_steps(rng, 0.4 * w, 0.55 * w), _grid_steps(rng, 0.4 * d, 0.55 * d)
        # The cut-out corner canonically lies north-east; mirroring moves it to any corner.
        outline = ((0, 0), (w, 0), (w, d - nd), (w - nw, d - nd), (w - nw, d), (0, d))
        room = Room(shape, w, d, (Rect(w - nw, d - nd, w, d),), _floats(outline))
        return _mirrored(room, bool(rng.integers(2)), bool(rng.integers(2)))
    if shape == "u":
        w, d = _grid_steps(rng, 6.0, 8.5), _grid_steps(rng, 4.5, 6.5)
        nw, nd = _grid_steps(rng, 0.3 * w, 0.4 * w), _grid_steps(rng, 0.4 * d, 0.55 * d)
        a = GRID * round((w - nw) / 2 / GRID)
        # The notch canonically opens north; mirroring and transposing turn it to any side.
        outline = ((0, 0), (w, 0), (w, d), (a + nw, d), (a + nw, d - nd), (a, d - nd), (a, d), (0, d))
        room = _mirrored(Room(shape, w, d, (Rect(a, d - nd, a + nw, d),), _floats(outline)), False,
                         bool(rng.integers(2)))
        return _transposed(room) if rng.integers(2) else room
    raise ValueError(f"unknown room shape {shape!r} (expected one of: {', '.join(SHAPES)})")


def _floats(outline: Sequence[Sequence[float]]) -> tuple[tuple[float, float], ...]:
    return tuple((float(x), float(y)) for x, y in outline)


def _rect_room(shape: str, w: float, d: float) -> Room:
    return Room(shape, w, d, (), ((0.0, 0.0), (w, 0.0), (w, d), (0.0, d)))


def _mirrored(room: Room, flip_x: bool, flip_y: bool) -> Room:
    def fx(x: float) -> float:
        return room.width - x if flip_x else x

    def fy(y: float) -> float:
        return room.depth - y if flip_y else y

    outline = [(fx(x), fy(y)) for x, y in room.outline]
    if flip_x != flip_y:
        # One mirror turns the corner order clockwise; reversing it restores counter-clockwise.
        outline.reverse()
    notches = tuple(Rect(min(fx(n.x0), fx(n.x1)), min(fy(n.y0), fy(n.y1)), max(fx(n.x0), fx(n.x1)),
                         max(fy(n.y0), fy(n.y1))) for n in room.notches)
    return Room(room.shape, room.width, room.depth, notches, tuple(outline))


def _transposed(room: Room) -> Room:
    """The room mirrored in the line y = x (a reflection, so the corner order is reversed)."""
    outline = [(y, x) for x, y in room.outline]
    outline.reverse()
    notches = tuple(Rect(n.y0, n.x0, n.y1, n.x1) for n in room.notches)
    return Room(room.shape, room.depth, room.width, notches, tuple(outline))


# -- furniture -----------------------------------------------------------------------------------

class _Floor:
    """The pieces placed so far, and the strips kept free in front of them."""

    def __init__(self, room: Room) -> None:
        self.room = room
        self.taken: list[Rect] = []
        self.kept: list[Rect] = []

    def fits(self, rect: Rect, keep: Rect | None) -> bool:
        gapped = rect.grown(PIECE_GAP)
        if (not self.room.holds(rect) or any(gapped.overlaps(r) for r in self.taken)
                or any(rect.overlaps(r) for r in self.kept)):
            return False
        return keep is None or (self.room.holds(keep) and not any(keep.overlaps(r) for r in self.taken))

    def add(self, rect: Rect, keep: Rect | None) -> None:
        self.taken.append(rect)
        if keep is not None:
            self.kept.append(keep)


def _wall_slot(a: tuple[float, float], b: tuple[float, float], normal: tuple[int, int], start: float, width: float,
               depth: float) -> tuple[Rect, Rect]:
    """The footprint of a piece ``start`` metres along a wall, and the strip in front of it."""
    length = float(np.hypot(b[0] - a[0], b[1] - a[1]))
    ux, uy = (b[0] - a[0]) / length, (b[1] - a[1]) / length
    nx, ny = normal
    p0 = (a[0] + ux * start, a[1] + uy * start)
    p1 = (a[0] + ux * (start + width), a[1] + uy * (start + width))
    q0 = (p0[0] + nx * depth, p0[1] + ny * depth)
    q1 = (p1[0] + nx * (depth + FRONT_CLEARANCE), p1[1] + ny * (depth + FRONT_CLEARANCE))
    xs, ys = (p0[0], p1[0], q0[0]), (p0[1], p1[1], q0[1])
    rect = Rect(min(xs), min(ys), max(xs), max(ys))
    front = (q0, q1)
    keep = Rect(min(front[0][0], front[1][0]), min(front[0][1], front[1][1]),
                max(front[0][0], front[1][0]), max(front[0][1], front[1][1]))
    return rect, keep


def _place_wall_piece(rng: np.random.Generator, floor: _Floor, kind: str, ident: str) -> Piece | None:
    widths, depth, height = _WALL_KINDS[kind]
    width = float(widths[int(rng.integers(len(widths)))])
    walls = floor.room.walls()
    for k in rng.permutation(len(walls)):
        a, b, normal = walls[int(k)]
        length = float(np.hypot(b[0] - a[0], b[1] - a[1]))
        last = length - width - PIECE_GAP
        if last < PIECE_GAP:
            continue
        middle = CORNER_CLEARANCE + PIECE_GAP * np.arange(int((length - width - 2 * CORNER_CLEARANCE) / PIECE_GAP
                                                               + 1e-9) + 1)
        starts = np.unique(np.round(np.concatenate([[PIECE_GAP, last], middle]), 3))
        for start in rng.permutation(starts):
            # An openable's closed door is part of its body, so it counts as part of its footprint.
            rect, keep = _wall_slot(a, b, normal, float(start), width, depth + DOOR_DEPTH * CATALOGUE[kind].openable)
            if floor.fits(rect, keep):
                floor.add(rect, keep)
                hinge = ("left", "right")[int(rng.integers(2))] if CATALOGUE[kind].openable else None
                body, _ = _wall_slot(a, b, normal, float(start), width, depth)
                return Piece(ident, kind, _rounded_rect(body), (width, depth, height), _NORMAL_FACING[normal], hinge)
    return None


def _rounded_rect(rect: Rect) -> Rect:
    return Rect(*(round(v, 3) for v in (rect.x0, rect.y0, rect.x1, rect.y1)))


def _place_island(rng: np.random.Generator, floor: _Floor, rects: list[Rect]) -> Rect | None:
    """Find a spot for a group of rectangles given relative to their centre; return the group's box."""
    room = floor.room
    box = Rect(min(r.x0 for r in rects), min(r.y0 for r in rects), max(r.x1 for r in rects), max(r.y1 for r in rects))
    xs = np.arange(-box.x0 + FRONT_CLEARANCE, room.width - box.x1 - FRONT_CLEARANCE + 1e-9, GRID)
    ys = np.arange(-box.y0 + FRONT_CLEARANCE, room.depth - box.y1 - FRONT_CLEARANCE + 1e-9, GRID)
    spots = [(float(x), float(y)) for x in xs for y in ys]
    for index in rng.permutation(len(spots)):
        cx, cy = spots[int(index)]
        placed = Rect(box.x0 + cx, box.y0 + cy, box.x1 + cx, box.y1 + cy)
        clear = placed.grown(FRONT_CLEARANCE)
        if (room.holds(clear) and not any(clear.overlaps(r) for r in floor.taken)
                and not any(placed.overlaps(r) for r in floor.kept)):
            floor.add(placed, None)
            return placed
    return None


def draw_layout(rng: np.random.Generator, shape: str) -> Layout | None:
    """Draw a kitchen's room, furniture and small objects.

    The wall pieces are a fridge, a sink, a stove, one to three counters, up to two cabinets and
    maybe a garbage can; then maybe an island, maybe a table with up to four chairs, maybe a coffee
    machine or a toaster on a counter, maybe a light switch; then two to five objects on surfaces
    and one or two inside the fridge and each cabinet.

    Args:
        rng: The stream to draw from.
        shape: One of `SHAPES`.

    Returns:
        The layout, or None when the drawn room cannot hold the fridge, the sink and a counter.
    """
    room = draw_room(rng, shape)
    layout = Layout(room)
    floor = _Floor(room)
    wanted = ["fridge", "sink", "counter", "stove"] + ["counter"] * int(rng.integers(0, 3)) \
        + ["cabinet"] * int(rng.integers(0, 3)) + ["garbage_can"] * int(rng.integers(0, 2))
    for kind in wanted:
        ident = kind.replace("_", "-") if kind in ("fridge", "sink", "stove", "garbage_can") \
            else f"{kind}-{layout.kind_count(kind) + 1}"
        piece = _place_wall_piece(rng, floor, kind, ident)
        if piece is not None:
            layout.pieces.append(piece)
        elif kind in ("fridge", "sink") or (kind == "counter" and not layout.kind_count("counter")):
            return None
    if rng.random() < 0.6:
        _add_island(rng, floor, layout)
    if rng.random() < 0.6:
        _add_table(rng, floor, layout)
    _add_appliances(rng, layout)
    if rng.random() < 0.5:
        _add_light_switch(rng, layout)
    _add_objects(rng, layout)
    return layout


def _add_island(rng: np.random.Generator, floor: _Floor, layout: Layout) -> None:
    w, d = (1.2, 1.6, 2.0)[int(rng.integers(3))], 0.8
    if rng.integers(2):
        w, d = d, w
    placed = _place_island(rng, floor, [Rect(-w / 2, -d / 2, w / 2, d / 2)])
    if placed is not None:
        facing = "north" if w >= d else "east"
        size = (max(w, d), min(w, d), 0.9)
        layout.pieces.append(Piece("island", "island", _rounded_rect(placed), size, facing))


def _add_table(rng: np.random.Generator, floor: _Floor, layout: Layout) -> None:
    w, d = ((1.2, 0.8), (0.9, 0.9), (1.4, 0.8))[int(rng.integers(3))]
    table = Rect(-w / 2, -d / 2, w / 2, d / 2)
    # Chairs stand 5 cm off the table's sides, facing it: (side's facing, centre offset).
    chair = 0.45
    sides = [("north", (0.0, -d / 2 - 0.05 - chair / 2)), ("south", (0.0, d / 2 + 0.05 + chair / 2)),
             ("east", (-w / 2 - 0.05 - chair / 2, 0.0)), ("west", (w / 2 + 0.05 + chair / 2, 0.0))]
    chosen = [sides[int(k)] for k in sorted(rng.permutation(4)[: int(rng.integers(0, 5))])]
    rects = [table] + [Rect(x - chair / 2, y - chair / 2, x + chair / 2, y + chair / 2) for _, (x, y) in chosen]
    placed = _place_island(rng, floor, rects)
    if placed is None:
        return
    cx, cy = placed.x0 - min(r.x0 for r in rects), placed.y0 - min(r.y0 for r in rects)
    layout.pieces.append(Piece("table", "table", _rounded_rect(Rect(cx - w / 2, cy - d / 2, cx + w / 2, cy + d / 2)),
                               (w, d, 0.75)))
    for n, (facing, (x, y)) in enumerate(chosen, start=1):
        rect = Rect(cx + x - chair / 2, cy + y - chair / 2, cx + x + chair / 2, cy + y + chair / 2)
        layout.pieces.append(Piece(f"chair-{n}", "chair", _rounded_rect(rect), (chair, chair, 0.9), facing))


def _long_axis(rect: Rect) -> tuple[float, float, float]:
    """The unit vector (ux, uy) along a footprint's longer side, and that side's length."""
    w, d = rect.x1 - rect.x0, rect.y1 - rect.y0
    return (1.0, 0.0, w) if w >= d else (0.0, 1.0, d)


def _slots(rect: Rect) -> list[tuple[float, float]]:
    """Offsets from a surface's centre, along its long side, where a small object may stand."""
    ux, uy, length = _long_axis(rect)
    n = int((length - 0.1) / SLOT)
    first = -(n - 1) * SLOT / 2
    return [(ux * (first + k * SLOT), uy * (first + k * SLOT)) for k in range(n)]


def _add_appliances(rng: np.random.Generator, layout: Layout) -> None:
    """Maybe a coffee machine and maybe a toaster, each at an end slot of a counter."""
    counters = [p for p in layout.pieces if p.kind == "counter"]
    for kind, size in (("coffee_machine", (0.25, 0.25, 0.35)), ("toaster", (0.28, 0.18, 0.2))):
        if rng.random() >= 0.4:
            continue
        counter = counters[int(rng.integers(len(counters)))]
        free = [s for s in _slots(counter.rect)[::max(1, len(_slots(counter.rect)) - 1)]
                if not _slot_used(layout, counter.id, s)]
        if not free:
            continue
        dx, dy = free[int(rng.integers(len(free)))]
        cx, cy = counter.rect.center
        x, y = cx + dx, cy + dy
        w, d = (size[0], size[1]) if counter.facing in ("north", "south") else (size[1], size[0])
        rect = Rect(x - w / 2, y - d / 2, x + w / 2, y + d / 2)
        layout.pieces.append(Piece(kind.replace("_", "-"), kind, _rounded_rect(rect), size, counter.facing,
                                   on=counter.id))


def _slot_used(layout: Layout, holder: str, slot: tuple[float, float]) -> bool:
    base = next(p for p in layout.pieces if p.id == holder)
    cx, cy = base.rect.center
    x, y = cx + slot[0], cy + slot[1]
    for p in layout.pieces:
        if p.on == holder and p.rect.grown(SLOT / 2).overlaps(Rect(x, y, x + 1e-3, y + 1e-3)):
            return True
    return any(o.holder == holder and not o.inside and abs(o.at[0] - slot[0]) + abs(o.at[1] - slot[1]) < 1e-6
               for o in layout.items)


def _add_light_switch(rng: np.random.Generator, layout: Layout) -> None:
    """A switch on a wall, where no tall piece (the fridge) stands in front of it."""
    tall = [p.rect for p in layout.pieces if p.kind == "fridge"]
    walls = layout.room.walls()
    for k in rng.permutation(len(walls)):
        a, b, normal = walls[int(k)]
        length = float(np.hypot(b[0] - a[0], b[1] - a[1]))
        spots = np.arange(0.5, length - 0.5 + 1e-9, 0.25)
        for at in rng.permutation(spots):
            rect, _ = _wall_slot(a, b, normal, float(at) - 0.1, 0.2, 0.1)
            if not any(rect.overlaps(r) for r in tall):
                layout.pieces.append(Piece("light-switch", "light_switch", rect, (0.08, 0.02, 0.12), wall=int(k),
                                           at=round(float(at), 3)))
                return


def _inner_slots(piece: Piece) -> list[tuple[float, float]]:
    """Offsets inside a fridge or cabinet, along its width."""
    ux, uy = (1.0, 0.0) if piece.facing in ("north", "south") else (0.0, 1.0)
    half = piece.size[0] / 4
    return [(-ux * half, -uy * half), (ux * half, uy * half)]


def _add_objects(rng: np.random.Generator, layout: Layout) -> None:
    compact = [t for t in PICKUPABLE if max(TYPE_INFO[t].size[:2]) <= COMPACT]
    types = [compact[int(k)] for k in rng.permutation(len(compact))]
    containers = [p for p in layout.pieces if CATALOGUE[p.kind].openable]
    # The types inside are kept apart from those on surfaces, so an object inside is hidden until opened;
    # they are compact ones, which fit two abreast in the narrowest cabinet.
    n_inside = len(containers) + 1
    inside_types = types[:n_inside]
    outside_types = [t for t in PICKUPABLE if t not in inside_types]
    counts: dict[str, int] = {}

    def add(object_type: str, holder: str, inside: bool, at: tuple[float, float]) -> None:
        counts[object_type] = counts.get(object_type, 0) + 1
        stem = "".join("-" + c.lower() if c.isupper() else c for c in object_type).lstrip("-")
        layout.items.append(Item(f"{stem}-{counts[object_type]}", object_type, holder, inside, at))

    for piece in containers:
        slots = _inner_slots(piece)
        for s in rng.permutation(len(slots))[: 1 + int(rng.integers(2)) if piece.kind == "fridge" else 1]:
            add(inside_types[int(rng.integers(len(inside_types)))], piece.id, True, slots[int(s)])
    surfaces = [(p.id, s) for p in layout.pieces if p.kind in _SURFACE_KINDS and p.on is None
                for s in _slots(p.rect)]
    surfaces = [(holder, s) for holder, s in surfaces if not _slot_used(layout, holder, s)]
    for index in rng.permutation(len(surfaces))[: int(rng.integers(2, 6))]:
        holder, slot = surfaces[int(index)]
        add(outside_types[int(rng.integers(len(outside_types)))], holder, False, slot)
