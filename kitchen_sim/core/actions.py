"""The 12 discrete actions of the seed, in the seed's order."""

from __future__ import annotations

from enum import IntEnum


class Actions(IntEnum):
    """Discrete actions: six moves, then six interactions."""

    MoveAhead = 0
    MoveBack = 1
    MoveRight = 2
    MoveLeft = 3
    RotateRight = 4
    RotateLeft = 5
    PickupObject = 6
    DropHandObject = 7
    OpenObject = 8
    CloseObject = 9
    ToggleObjectOn = 10
    ToggleObjectOff = 11


ACTIONS: tuple[Actions, ...] = tuple(Actions)
INTERACTION_ACTIONS: tuple[Actions, ...] = ACTIONS[6:]


def to_action(value: object) -> Actions:
    """Convert an int, numpy integer, name or `Actions` to an `Actions` member.

    Args:
        value: The action to convert.

    Returns:
        The matching action.

    Raises:
        ValueError: If the value names no action.
    """
    if isinstance(value, str):
        try:
            return Actions[value]
        except KeyError:
            raise ValueError(f"Unknown action: {value}") from None
    try:
        index = int(value)  # type: ignore[call-overload]
    except (TypeError, ValueError):
        raise ValueError(f"Unknown action: {value}") from None
    if index != value or not 0 <= index < len(ACTIONS):
        raise ValueError(f"Unknown action: {value}")
    return ACTIONS[index]
