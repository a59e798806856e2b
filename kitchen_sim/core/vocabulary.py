"""The seed vocabulary: object types, properties, capabilities and their encoding tables.

The tables are the single source of truth for the one-hot observation. Each table is paired
with a generated inverse, so adding a type or a property cannot desynchronise the encoding.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

from kitchen_sim.core.actions import Actions

OBJECT_TYPES: tuple[str, ...] = (
    "Apple",
    "Bowl",
    "Bread",
    "ButterKnife",
    "Cabinet",
    "CoffeeMachine",
    "Cup",
    "Egg",
    "Faucet",
    "Fork",
    "Fridge",
    "GarbageCan",
    "Knife",
    "LightSwitch",
    "Potato",
    "SaltShaker",
    "Sink",
    "Toaster",
)
PROPERTIES: tuple[str, ...] = (
    "isBroken",
    "isColdSource",
    "isCooked",
    "isDirty",
    "isFilledWithLiquid",
    "isHeatSource",
    "isInteractable",
    "isMoving",
    "isOpen",
    "isPickedUp",
    "isSliced",
    "isToggled",
    "isUsedUp",
)
TYPE_TO_IDX: dict[str, int] = dict(zip(OBJECT_TYPES, range(len(OBJECT_TYPES)), strict=True))
IDX_TO_TYPE: dict[int, str] = dict(zip(TYPE_TO_IDX.values(), TYPE_TO_IDX.keys(), strict=True))
PROPERTY_TO_IDX: dict[str, int] = dict(zip(PROPERTIES, range(len(PROPERTIES)), strict=True))
IDX_TO_PROPERTY: dict[int, str] = dict(zip(PROPERTY_TO_IDX.values(), PROPERTY_TO_IDX.keys(), strict=True))



class Capability(NamedTuple):
    """One thing an object can have done to it.

    Attributes:
        name: The flag naming it on an object type or object (``"openable"``).
        actions: The interaction actions it permits.
        state: The dynamic property those actions change.
        phrase: What can be done, for messages (``"opened and closed"``).
    """

    name: str
    actions: tuple[Actions, ...]
    state: str
    phrase: str


CAPABILITIES: tuple[Capability, ...] = (
    Capability("pickupable", (Actions.PickupObject, Actions.DropHandObject), "isPickedUp", "picked up and dropped"),
    Capability("openable", (Actions.OpenObject, Actions.CloseObject), "isOpen", "opened and closed"),
    Capability("toggleable", (Actions.ToggleObjectOn, Actions.ToggleObjectOff), "isToggled", "toggled on and off"),
)
"""Every capability: the one table that says which actions and which state each one governs."""
CAPABILITY_OF: dict[Actions, Capability] = {action: c for c in CAPABILITIES for action in c.actions}
"""The capability an interaction action needs of the object it acts on."""
CAPABILITY_OF_STATE: dict[str, Capability] = {c.state: c for c in CAPABILITIES}
"""The capability that governs each dynamic property."""
#: Properties that actions change; the others are fixed per object by its spec.
DYNAMIC_PROPERTIES: frozenset[str] = frozenset(c.state for c in CAPABILITIES)


class Capable:
    """What an object type, or an object, can have done to it: its capability flags, asked as methods.

    A class mixing this in has the boolean attributes ``pickupable``, ``openable`` and ``toggleable``.
    """

    pickupable: bool
    openable: bool
    toggleable: bool

    def can(self, action: Actions) -> bool:
        """Whether an interaction action can act on this.

        Args:
            action: An interaction action.

        Returns:
            True if this has the capability the action needs.
        """
        return getattr(self, CAPABILITY_OF[action].name)

    def can_change(self, state: str) -> bool:
        """Whether an action can change a dynamic property of this (``isOpen`` of an openable, say).

        Args:
            state: A property of `DYNAMIC_PROPERTIES`.

        Returns:
            True if this has the capability that governs the property.
        """
        return getattr(self, CAPABILITY_OF_STATE[state].name)

    def abilities(self) -> tuple[Capability, ...]:
        """The capabilities this has, in `CAPABILITIES` order."""
        return tuple(c for c in CAPABILITIES if getattr(self, c.name))


@dataclass(frozen=True)
class TypeInfo(Capable):
    """What an object type can do, and how it looks.

    Attributes:
        pickupable: Whether PickupObject and DropHandObject apply.
        openable: Whether OpenObject and CloseObject apply.
        toggleable: Whether ToggleObjectOn and ToggleObjectOff apply.
        fixed_properties: Properties every object of this type has from the start.
        size: Bounding size (x, y, z) in metres of a small object; furniture sizes come from the spec.
        shape: Primitive used for a small object's geometry: "box", "sphere" or "cylinder".
        rgba: Display colour.
    """

    pickupable: bool = False
    openable: bool = False
    toggleable: bool = False
    fixed_properties: frozenset[str] = frozenset()
    size: tuple[float, float, float] = (0.1, 0.1, 0.1)
    shape: str = "box"
    rgba: tuple[float, float, float, float] = (0.6, 0.6, 0.6, 1.0)


_HANDY = frozenset({"isInteractable"})

TYPE_INFO: dict[str, TypeInfo] = {
    "Apple": TypeInfo(pickupable=True, fixed_properties=_HANDY, size=(0.08, 0.08, 0.08), shape="sphere",
                      rgba=(0.85, 0.1, 0.1, 1)),
    "Bowl": TypeInfo(pickupable=True, fixed_properties=_HANDY, size=(0.16, 0.16, 0.07), shape="cylinder",
                     rgba=(0.9, 0.9, 0.8, 1)),
    "Bread": TypeInfo(pickupable=True, fixed_properties=_HANDY, size=(0.25, 0.12, 0.1), rgba=(0.8, 0.6, 0.3, 1)),
    "ButterKnife": TypeInfo(pickupable=True, fixed_properties=_HANDY, size=(0.2, 0.03, 0.02),
                            rgba=(0.75, 0.75, 0.8, 1)),
    "Cabinet": TypeInfo(openable=True, fixed_properties=_HANDY, rgba=(0.55, 0.4, 0.25, 1)),
    "CoffeeMachine": TypeInfo(toggleable=True, fixed_properties=_HANDY | {"isHeatSource"},
                              rgba=(0.15, 0.15, 0.15, 1)),
    "Cup": TypeInfo(pickupable=True, fixed_properties=_HANDY, size=(0.08, 0.08, 0.1), shape="cylinder",
                    rgba=(0.2, 0.5, 0.9, 1)),
    "Egg": TypeInfo(pickupable=True, fixed_properties=_HANDY, size=(0.05, 0.05, 0.06), shape="sphere",
                    rgba=(0.95, 0.92, 0.85, 1)),
    "Faucet": TypeInfo(toggleable=True, fixed_properties=_HANDY, rgba=(0.7, 0.7, 0.75, 1)),
    "Fork": TypeInfo(pickupable=True, fixed_properties=_HANDY, size=(0.18, 0.03, 0.02), rgba=(0.75, 0.75, 0.8, 1)),
    "Fridge": TypeInfo(openable=True, fixed_properties=_HANDY | {"isColdSource"}, rgba=(0.92, 0.92, 0.95, 1)),
    "GarbageCan": TypeInfo(fixed_properties=frozenset(), rgba=(0.3, 0.35, 0.3, 1)),
    "Knife": TypeInfo(pickupable=True, fixed_properties=_HANDY, size=(0.25, 0.03, 0.02), rgba=(0.6, 0.6, 0.65, 1)),
    "LightSwitch": TypeInfo(toggleable=True, fixed_properties=_HANDY, rgba=(0.95, 0.95, 0.9, 1)),
    "Potato": TypeInfo(pickupable=True, fixed_properties=_HANDY, size=(0.1, 0.07, 0.06), shape="sphere",
                       rgba=(0.6, 0.45, 0.25, 1)),
    "SaltShaker": TypeInfo(pickupable=True, fixed_properties=_HANDY, size=(0.04, 0.04, 0.1), shape="cylinder",
                           rgba=(0.95, 0.95, 0.95, 1)),
    "Sink": TypeInfo(fixed_properties=frozenset(), rgba=(0.8, 0.82, 0.85, 1)),
    "Toaster": TypeInfo(toggleable=True, fixed_properties=_HANDY | {"isHeatSource"}, rgba=(0.7, 0.2, 0.2, 1)),
}

if set(TYPE_INFO) != set(OBJECT_TYPES):  # pragma: no cover - guards edits to the tables
    raise RuntimeError("TYPE_INFO and OBJECT_TYPES disagree")


def encode_type(name: str) -> int:
    """Return the row index of an object type.

    Args:
        name: An object type from `OBJECT_TYPES`.

    Returns:
        The type's index.

    Raises:
        ValueError: If the type is not in the vocabulary.
    """
    try:
        return TYPE_TO_IDX[name]
    except KeyError:
        raise ValueError(f"Unknown object type: {name!r}") from None


def decode_type(index: int) -> str:
    """Return the object type at a row index.

    Args:
        index: A row index in `range(len(OBJECT_TYPES))`.

    Returns:
        The type's name.

    Raises:
        ValueError: If the index is out of range.
    """
    try:
        return IDX_TO_TYPE[index]
    except KeyError:
        raise ValueError(f"Unknown object type index: {index!r}") from None
