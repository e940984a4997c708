"""The robot's world as state: objects with properties, and the questions asked of them.

This is the bottom of :mod:`neuroceril.robot`: :mod:`.primitives` (what the four
primitives require and change), :mod:`.world` (world files, the world a demonstration
implies, goals) and :mod:`.plan` build on it, and it imports none of them.

A :class:`World` is a set of objects with named properties, exactly like a demonstration's
``objects`` (so KB constraints read it unchanged), plus the properties that a robot needs
and a demonstration does not record.  Properties the model understands:

==================  ==============================  ===========================================
object              property                        meaning
==================  ==============================  ===========================================
gripper             ``arm`` (left/right)            the arm it belongs to (``*_gripper`` objects)
                    ``gripping`` (object / none)    what it holds
                    ``available`` (true/false)      false: the arm is busy with something else
drawer (DockDrawer) ``housing`` (object)            what it slides in (the dock case)
                    ``open`` (true/false)
slot (DockSlot)     ``drawer``, ``switch``          the drawer it is in, its release switch
                    ``capacity`` (number)           how many drives it holds at once (default 1)
switch (DockSwitch) ``state`` (number)              the toggle value; ``2.0`` releases the slot
                    ``slot``                        the slot it releases
any movable object  ``at`` (object), ``offset``     where it rests; absent: at its start place,
                                                    outside every drawer
anything            ``fixed`` (true)                never grasped (tables, bins, dock parts)
==================  ==============================  ===========================================

The value helpers (:data:`RELEASED`, :data:`NONE`, :data:`BOOLEANS`, :func:`format_value`,
:func:`parse_value`) live here too, since the state's queries and every layer above use
them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ..formats.demo import Value, same_value
from ..formats.reader import Float, Int, ReaderError, read_all

__all__ = [
    "RELEASED",
    "NONE",
    "BOOLEANS",
    "FIXED_IDENTITIES",
    "World",
    "format_value",
    "parse_value",
]

#: the switch value that releases a slot (CERIL's demonstrations press 2.0 before taking a
#: drive out and 1.0 after putting one in)
RELEASED = 2.0
#: what an empty gripper grips
NONE = "none"
BOOLEANS = ("true", "false")
#: identities that are never grasped (the dock's case, slots and switches)
FIXED_IDENTITIES = frozenset({"DockCase", "DockSlot", "DockSwitch"})


def format_value(v: Value) -> str:
    """Take a Value; return its text (floats keep their point: ``2.0``)."""
    return repr(v) if isinstance(v, float) else str(v)


def parse_value(text: str) -> Value:
    """Take a value as text (``c4``, ``2.0``, ``true``); return it as a demo Value
    (numbers become int/float with the reader's rules, anything else stays a str)."""
    text = text.strip()
    try:
        forms = read_all(text)
    except ReaderError:
        return text
    if len(forms) == 1 and isinstance(forms[0], Float):
        return float(forms[0])
    if len(forms) == 1 and isinstance(forms[0], Int):
        return int(forms[0])
    return text


@dataclass
class World:
    """Objects and their properties (see the module docstring)."""

    objects: dict[str, dict[str, Value]] = field(default_factory=dict)

    # ------------------------------------------------------------------ reading
    def copy(self) -> World:
        """Return an independent copy."""
        return World({o: dict(p) for o, p in self.objects.items()})

    def get(self, obj: str, prop: str, default: Value | None = None) -> Value | None:
        """Take an object and a property; return its value (or ``default``)."""
        return self.objects.get(obj, {}).get(prop, default)

    def identity(self, obj: str) -> str | None:
        v = self.get(obj, "identity")
        return None if v is None else str(v)

    def grippers(self) -> list[str]:
        """Return the grippers (objects with an ``arm``), in object order."""
        return [o for o, p in self.objects.items() if "arm" in p]

    def arm_of(self, gripper: str) -> str:
        """Take a gripper; return its arm name (KeyError if it is not a gripper)."""
        if not self.is_gripper(gripper):
            raise KeyError(f"'{gripper}' is not a gripper")
        return str(self.objects[gripper]["arm"])

    def gripper_of_arm(self, arm: str) -> str:
        """Take an arm name; return its gripper (KeyError if there is none)."""
        for g in self.grippers():
            if str(self.objects[g]["arm"]) == arm:
                return g
        raise KeyError(f"no gripper on arm '{arm}' (arms: {', '.join(self.arms())})")

    def arms(self) -> list[str]:
        return [str(self.objects[g]["arm"]) for g in self.grippers()]

    def is_gripper(self, obj: Any) -> bool:
        return isinstance(obj, str) and "arm" in self.objects.get(obj, {})

    def holding(self, gripper: str) -> str | None:
        """Take a gripper; return what it holds (None when empty)."""
        v = self.get(gripper, "gripping", NONE)
        return None if v in (NONE, "NIL", "nil", None) else str(v)

    def holder_of(self, obj: str) -> str | None:
        """Take an object; return the gripper holding it, or None."""
        for g in self.grippers():
            if self.holding(g) == obj:
                return g
        return None

    def available(self, gripper: str) -> bool:
        return self.get(gripper, "available", "true") != "false"

    def is_drawer(self, obj: Any) -> bool:
        return isinstance(obj, str) and self.identity(obj) == "DockDrawer"

    def is_switch(self, obj: Any) -> bool:
        return isinstance(obj, str) and self.identity(obj) == "DockSwitch"

    def is_fixed(self, obj: str) -> bool:
        return self.get(obj, "fixed") == "true" or self.identity(obj) in FIXED_IDENTITIES

    def drawer_open(self, drawer: str) -> bool:
        return self.get(drawer, "open", "false") == "true"

    def drawer_containing(self, obj: str) -> str | None:
        """Take an object or a slot; return the drawer it is inside (None: outside)."""
        seen: set[str] = set()
        cur: str | None = obj
        while cur is not None and cur not in seen:
            seen.add(cur)
            if cur != obj and self.is_drawer(cur):
                return cur
            if self.identity(cur) == "DockSlot":
                d = self.get(cur, "drawer")
                return str(d) if d is not None else None
            nxt = self.get(cur, "at")
            cur = str(nxt) if nxt is not None else None
        return None

    def slot_capacity(self, slot: str) -> int:
        """Take a slot; return how many objects may rest in it at once (its
        ``capacity``, default 1)."""
        v = self.get(slot, "capacity", 1)
        return int(v) if isinstance(v, (int, float)) else 1

    def slot_lock(self, obj: str) -> tuple[str, str, Value] | None:
        """Take an object; return (slot, switch, state) if it sits in a locked slot."""
        slot = self.get(obj, "at")
        if slot is None or self.identity(str(slot)) != "DockSlot":
            return None
        switch = self.get(str(slot), "switch")
        if switch is None:
            return None
        state = self.get(str(switch), "state")
        # The machine's eq: the integer 2 is not the decimal RELEASED (2.0).
        if state is None or same_value(state, RELEASED):
            return None
        return str(slot), str(switch), state

    def env(self) -> dict[str, dict[str, Value]]:
        """Return the objects as a constraint environment (a copy)."""
        return {o: dict(p) for o, p in self.objects.items()}

    def values(self) -> list[Value]:
        """Return every object id and property value in the world, without repeats."""
        out: list[Value] = []
        seen: set[Any] = set()
        for o, props in self.objects.items():
            for v in (o, *props.values()):
                key = (type(v).__name__ if not isinstance(v, (int, float)) else "num", v)
                if key not in seen:
                    seen.add(key)
                    out.append(v)
        return out
