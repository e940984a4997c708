"""Argument kinds: is each argument of an observed action the kind of thing its position
takes?  ``move_arm_and_grasp(c1, right_gripper)`` names an object where a gripper goes;
the machine would explain it, and the plan would fail much later ("'c1' is not a
gripper") with no way to take the action back.  The ROS bridge refuses such an action
before the machine sees it.

Kinds (user-facing names; :data:`neuroceril.robot.primitives.PRIMITIVES` uses the internal
ones in brackets):

==========  =====================================================================
gripper     an object of the environment that is a gripper: it has ``gripping`` or
            ``arm``, or its name ends in ``_gripper`` (the demonstrations' convention)
object      an object of the environment that is not a gripper
location    (``place``) an object of the environment that is not a gripper
flag        (``offset``) ``true`` or ``false``
switch      an object that is not a gripper and, when it has an ``identity``, is a
            ``DockSwitch``
number      (``value``) a number
==========  =====================================================================

A primitive's kinds are its signature; an action type that is an intention of the KB
takes the kinds propagated through the schemas (:func:`neuroceril.robot.plan.param_kinds`);
a position whose kind is unknown is not checked.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from typing import Any

from ..formats.demo import LITERALS, Value
from ..formats.kb import KB
from .plan import param_kinds
from .primitives import PRIMITIVES
from .state import BOOLEANS, format_value

__all__ = ["KIND_NAMES", "is_gripper", "signature", "kind_problems"]

#: internal kind -> the name used in messages
KIND_NAMES = {
    "gripper": "gripper",
    "object": "object",
    "place": "location",
    "offset": "flag",
    "switch": "switch",
    "value": "number",
}


def is_gripper(objects: Mapping[str, Mapping[str, Any]], obj: Any) -> bool:
    """Take the environment and a value; return whether it names a gripper."""
    if not isinstance(obj, str) or obj not in objects:
        return False
    props = objects[obj]
    return "gripping" in props or "arm" in props or obj.endswith("_gripper")


def signature(kb: KB, action_type: str, arity: int) -> tuple[str | None, ...]:
    """Take a KB, an action type and its arity; return the kind of each argument (None:
    unknown) -- a primitive's signature, else the first schema of that type and arity."""
    if action_type in PRIMITIVES:
        return PRIMITIVES[action_type]
    for schema, kinds in zip(kb.schemas, param_kinds(kb)):
        if schema.type == action_type and len(schema.params) == arity:
            return tuple(kinds.get(p) for p in schema.params)
    return (None,) * arity


def _what(objects: Mapping[str, Mapping[str, Any]], v: Value) -> str | None:
    """Say what a value is, for 'X is a Y, not a Z' (None: a symbol of nothing known)."""
    if isinstance(v, (int, float)):
        return "a number"
    if v in BOOLEANS:
        return "a flag"
    if v in LITERALS:
        return "a literal"
    if is_gripper(objects, v):
        return "a gripper"
    if str(v) not in objects:
        return None
    ident = objects[str(v)].get("identity")
    return _a(format_value(ident)) if ident is not None else "an object"


def _a(noun: str) -> str:
    return f"{'an' if noun[:1].lower() in 'aeiou' else 'a'} {noun}"


def kind_problems(
    action_type: str,
    args: Sequence[Value],
    objects: Mapping[str, Mapping[str, Any]],
    kb: KB,
    short: Any = repr,
) -> Iterator[tuple[str, str]]:
    """Take an action's type and arguments, the environment (object -> properties) and the
    KB; yield (field, message) for each argument of the wrong kind, e.g.
    ``("args[0]", "'c1' is a Cartridge, not a gripper (grippers: left_gripper, ...)")``.
    ``short`` quotes a value in messages (the bridge passes one that truncates).  The
    arity is not checked here."""
    for j, (v, kind) in enumerate(zip(args, signature(kb, action_type, len(args)))):
        if kind is None:
            continue
        problem = _problem(kind, v, objects)
        if problem is None:
            continue
        name = KIND_NAMES.get(kind, kind)
        what = _what(objects, v)
        got = f"{short(format_value(v))} is {what + ', ' if what else ''}not {_a(name)}"
        yield f"args[{j}]", f"{got}{problem}"


def _problem(kind: str, v: Value, objects: Mapping[str, Mapping[str, Any]]) -> str | None:
    """Return None when v is of the kind, else the message's tail ('' or a hint)."""
    if kind == "gripper":
        if is_gripper(objects, v):
            return None
        grippers = [o for o in objects if is_gripper(objects, o)]
        return f" (grippers: {', '.join(grippers[:8])})" if grippers else ""
    if kind == "offset":
        return None if v in BOOLEANS else " (true or false)"
    if kind == "value":
        return None if isinstance(v, (int, float)) else ""
    is_object = isinstance(v, str) and v in objects and not is_gripper(objects, v)
    if kind in ("object", "place"):
        return None if is_object else ""
    if kind == "switch":
        ident = objects.get(str(v), {}).get("identity") if is_object else None
        return None if is_object and ident in (None, "DockSwitch") else ""
    return None
