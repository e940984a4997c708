"""The four Baxter primitives: what each requires of the world and what it changes.

:class:`~neuroceril.robot.state.World` holds the state and answers questions about it; this
module is its physics.  :func:`check` tells whether a primitive can run in a world and
:func:`apply` returns the world after it (the simulator executes commands with them, the
planner searches with them; both go through :func:`run`); :func:`effects` gives what a
sequence of primitives sets, without checking anything (the planner's goals, from a
demonstration's actions).  The rules, with the demonstrations' argument order:

* ``move_arm_and_grasp(gripper, obj)`` -- the gripper must be empty and its arm available;
  ``obj`` must not be fixed, held by the other gripper, under another object (something
  resting on it with offset false), inside a closed drawer, or locked in a slot (its
  switch set to a value other than 2.0).
* ``move_grasped_object(gripper, place, offset)`` -- the gripper must hold something;
  ``offset`` is true or false.  A drawer only moves in its housing (offset true = open,
  false = closed; a drawer cannot close on an object that a gripper still holds inside
  it); anything else moves onto ``place`` (not itself, a gripper, a switch or a held
  object), never into a closed drawer, and into a slot only when it has room (a slot
  holds one drive -- its ``capacity``, default 1 -- and a drive a gripper has lifted
  out no longer takes up its slot, so two hands can swap two drives).
* ``release(gripper)`` -- the gripper must hold something.
* ``press_dock_toggle(gripper, switch, value)`` -- an empty gripper of an available arm
  presses a switch of an open drawer; the switch's state becomes ``value``.

A failed precondition raises :class:`Rejected` with the reason.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from ..formats.demo import Value
from .state import BOOLEANS, NONE, RELEASED, World, format_value

__all__ = ["PRIMITIVES", "Rejected", "check", "apply", "run", "effects"]

#: primitive -> the kind of each argument (kinds: gripper, object, place, offset, switch,
#: value; :mod:`neuroceril.robot.kinds` checks them and names them for users)
PRIMITIVES: dict[str, tuple[str, ...]] = {
    "move_arm_and_grasp": ("gripper", "object"),
    "move_grasped_object": ("gripper", "place", "offset"),
    "release": ("gripper",),
    "press_dock_toggle": ("gripper", "switch", "value"),
}


class Rejected(ValueError):
    """A primitive whose preconditions do not hold; ``str`` names it and the reason."""

    def __init__(self, primitive: str, args: Sequence[Value], reason: str) -> None:
        self.primitive = primitive
        self.args = tuple(args)
        self.reason = reason
        shown = ", ".join(format_value(a) for a in args)
        super().__init__(f"{primitive}({shown}): {reason}")


def check(world: World, primitive: str, args: Sequence[Value]) -> None:
    """Take a world, a primitive and its arguments; raise Rejected (with the reason)
    unless it can run now. The world is not changed."""
    run(world, primitive, tuple(args), dry=True)


def apply(world: World, primitive: str, args: Sequence[Value]) -> World:
    """Take a world, a primitive and its arguments; return the world after it (``world``
    unchanged). Raises Rejected (with the reason) when a precondition fails."""
    new = world.copy()
    run(new, primitive, tuple(args), dry=False)
    return new


def run(world: World, primitive: str, args: tuple[Value, ...], dry: bool) -> None:
    """Take a world, a primitive and its arguments; check the preconditions (Rejected when
    one fails) and, unless ``dry``, apply the effects to ``world`` in place."""

    def no(reason: str) -> Rejected:
        return Rejected(primitive, args, reason)

    if primitive not in PRIMITIVES:
        raise no(f"unknown primitive (known: {', '.join(PRIMITIVES)})")
    kinds = PRIMITIVES[primitive]
    if len(args) != len(kinds):
        raise no(f"takes {len(kinds)} argument(s) ({', '.join(kinds)}), got {len(args)}")
    g = args[0]
    if not world.is_gripper(g):
        raise no(f"'{format_value(g)}' is not a gripper (grippers: {', '.join(world.grippers())})")
    assert isinstance(g, str)
    if not world.available(g):
        raise no(f"the {world.arm_of(g)} arm is busy")
    _RULES[primitive](world, g, args[1:], no, dry)


def _grasp(world: World, g: str, rest: tuple[Value, ...], no: Any, dry: bool) -> None:
    (obj,) = rest
    objs = world.objects
    if not isinstance(obj, str) or obj not in objs:
        raise no(f"unknown object '{format_value(obj)}'")
    held = world.holding(g)
    if held is not None:
        raise no(f"{g} already holds {held}")
    if world.is_gripper(obj):
        raise no(f"{obj} is a gripper")
    other = world.holder_of(obj)
    if other is not None:
        raise no(f"{obj} is held by {other}")
    if world.is_fixed(obj):
        raise no(f"{obj} is fixed and cannot be grasped")
    for o in objs:
        if o != obj and world.get(o, "at") == obj and world.get(o, "offset") == "false":
            raise no(f"{o} rests on {obj}")
    if not world.is_drawer(obj):
        d = world.drawer_containing(obj)
        if d is not None and not world.drawer_open(d):
            raise no(f"{obj} is inside the closed drawer {d}")
        lock = world.slot_lock(obj)
        if lock is not None:
            slot, switch, state = lock
            raise no(
                f"{obj} is locked in {slot} (switch {switch} is {format_value(state)}; "
                f"it releases at {format_value(RELEASED)})"
            )
    if not dry:
        objs[g]["gripping"] = obj


def _move(world: World, g: str, rest: tuple[Value, ...], no: Any, dry: bool) -> None:
    place, offset = rest
    objs = world.objects
    held = world.holding(g)
    if held is None:
        raise no(f"{g} holds nothing")
    if offset not in BOOLEANS:
        raise no(f"offset must be true or false, got '{format_value(offset)}'")
    if not isinstance(place, str) or place not in objs:
        raise no(f"unknown place '{format_value(place)}'")
    if world.is_drawer(held):
        _move_drawer(world, held, place, offset, no, dry)
        return
    if place == held:
        raise no(f"cannot move {held} onto itself")
    if world.is_gripper(place) or world.is_switch(place):
        raise no(f"{place} is not a place to put things")
    if world.holder_of(place) is not None:
        raise no(f"{place} is held by {world.holder_of(place)}")
    d = world.drawer_containing(place)
    if d is not None and not world.drawer_open(d):
        raise no(f"cannot move {held} into the closed drawer {d}")
    if world.identity(place) == "DockSlot":
        # a drive lifted out by a gripper no longer takes up the slot
        inside = [
            o
            for o in world.objects
            if o != held and world.get(o, "at") == place and world.holder_of(o) is None
        ]
        room = world.slot_capacity(place)
        if len(inside) >= room:
            raise no(f"{place} is full: it holds {', '.join(inside)} (capacity {room})")
    # a place resting (transitively) on the held object would make a cycle
    cur: Any = place
    seen: set[Any] = set()
    while isinstance(cur, str) and cur not in seen:
        if cur == held:
            raise no(f"{place} rests on {held}")
        seen.add(cur)
        cur = world.get(cur, "at")
    if not dry:
        objs[held]["at"] = place
        objs[held]["offset"] = offset


def _move_drawer(world: World, drawer: str, place: str, offset: Value, no: Any, dry: bool) -> None:
    housing = world.get(drawer, "housing")
    if housing is not None and place != housing:
        raise no(f"the drawer {drawer} only moves in its housing {housing}")
    if offset == "false":
        for other in world.grippers():
            h = world.holding(other)
            if h is not None and h != drawer and world.drawer_containing(h) == drawer:
                raise no(f"cannot close {drawer}: {other} holds {h} inside it")
    if not dry:
        world.objects[drawer]["open"] = offset


def _release(world: World, g: str, rest: tuple[Value, ...], no: Any, dry: bool) -> None:
    if world.holding(g) is None:
        raise no(f"{g} holds nothing")
    if not dry:
        world.objects[g]["gripping"] = NONE


def _press(world: World, g: str, rest: tuple[Value, ...], no: Any, dry: bool) -> None:
    switch, value = rest
    held = world.holding(g)
    if held is not None:
        raise no(f"{g} holds {held}; press with an empty gripper")
    if not world.is_switch(switch):
        raise no(f"'{format_value(switch)}' is not a switch")
    if isinstance(value, str):
        raise no(f"the switch value must be a number, got '{value}'")
    assert isinstance(switch, str)
    slot = world.get(switch, "slot")
    d = world.drawer_containing(str(slot)) if slot is not None else None
    if d is not None and not world.drawer_open(d):
        raise no(f"{switch} is inside the closed drawer {d}")
    if not dry:
        world.objects[switch]["state"] = value


_RULES = {
    "move_arm_and_grasp": _grasp,
    "move_grasped_object": _move,
    "release": _release,
    "press_dock_toggle": _press,
}


def effects(
    world: World,
    actions: Iterable[tuple[str, Sequence[Value]]],
    holding: dict[str, str] | None = None,
) -> dict[tuple[str, str], Value]:
    """Take a world (for what is a drawer), primitives with their arguments and what each
    gripper holds before them; return (object, property) -> the last value they set,
    apart from what grippers hold.  Nothing is checked: these are the changes the
    actions *mean* (a move of an object nobody is known to hold sets nothing), used as
    the goal of a demonstrated intention in a world where its actions may not run.
    ``holding`` is updated in place, so consecutive calls follow the hands."""
    hands = holding if holding is not None else {}
    out: dict[tuple[str, str], Value] = {}
    for primitive, args in actions:
        if primitive not in PRIMITIVES or len(args) != len(PRIMITIVES[primitive]):
            continue
        g = str(args[0])
        if primitive == "move_arm_and_grasp":
            hands[g] = str(args[1])
        elif primitive == "release":
            hands.pop(g, None)
        elif primitive == "press_dock_toggle":
            out[(str(args[1]), "state")] = args[2]
        elif g in hands:
            held = hands[g]
            if world.is_drawer(held):
                out[(held, "open")] = args[2]
            else:
                out[(held, "at")] = args[1]
                out[(held, "offset")] = args[2]
    return out
