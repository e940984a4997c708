"""A Baxter-style world: world files, the world a demonstration implies, and its goal.

The state itself -- a :class:`~neuroceril.robot.state.World` of objects with properties,
and the properties the model understands -- is in :mod:`neuroceril.robot.state`; the four
primitives (``move_arm_and_grasp``, ``move_grasped_object``, ``release``,
``press_dock_toggle``), their preconditions and effects in
:mod:`neuroceril.robot.primitives` (:func:`~neuroceril.robot.primitives.apply` runs one
and raises :class:`Rejected` with the reason).  This module builds on both, and
re-exports the names its callers use with it (``World``, ``Rejected``, ``PRIMITIVES``,
``RELEASED``, ``parse_value``, ``format_value``).

**A world for a demonstration** (:func:`world_for_demo`): the demo's objects, plus what can
be deduced -- grippers get their arm from the name (``left_gripper`` -> ``left``); a drawer's
housing is where the demonstration first moves it (else the dock case) and it starts
closed if that first move opens it; switch ``B_N_2`` releases slot ``B_N_1`` (SMILE's
naming), which is added when the demo does not list it and belongs to drawer ``B``;
objects the demonstration never grasps, and dock cases, slots and switches, are fixed.
Initial locations and switch states are not in a demonstration: an optional world file
(``ros/worlds/NAME.world``, :func:`parse_world`) gives them, and its properties override
the deduced ones.

**The goal a demonstration reached** (:func:`goal_of`): simulate its actions from that
world; the final value of every property that some action set is a goal (a drawer opened
and closed again must end closed), except what the grippers hold (the hands are means,
not ends).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..formats.demo import Action, Demo, Value, same_value
from ..formats.errors import FormatError, error_at
from ..formats.reader import Float, Int, Pos, ReaderError, Symbol, pos_of, read_all, to_source
from .primitives import PRIMITIVES, Rejected, apply
from .state import (
    BOOLEANS,
    FIXED_IDENTITIES,
    NONE,
    RELEASED,
    World,
    format_value,
    parse_value,
)

__all__ = [
    "PRIMITIVES",
    "RELEASED",
    "FIXED_IDENTITIES",
    "Rejected",
    "World",
    "world_from_demo",
    "world_for_demo",
    "parse_world",
    "load_world",
    "format_world",
    "simulate",
    "goal_of",
    "unmet_goals",
    "parse_value",
    "format_value",
]

_SWITCH_NAME = re.compile(r"(.+)_(\d+)_2\Z")
_SLOT_NAME = re.compile(r"(.+)_(\d+)_1\Z")


# ---------------------------------------------------------------------------- deduction


def _first_drawer_moves(demo: Demo) -> dict[str, tuple[str, Value]]:
    """Return drawer -> (place, offset) of the first move_grasped_object that moves it."""
    holding: dict[str, str] = {}
    out: dict[str, tuple[str, Value]] = {}
    for a in demo.actions:
        if a.type == "move_arm_and_grasp" and len(a.args) == 2:
            holding[str(a.args[0])] = str(a.args[1])
        elif a.type == "move_grasped_object" and len(a.args) == 3:
            obj = holding.get(str(a.args[0]))
            if obj is not None and obj not in out:
                out[obj] = (str(a.args[1]), a.args[2])
        elif a.type == "release" and a.args:
            holding.pop(str(a.args[0]), None)
    return out


def world_from_demo(demo: Demo) -> World:
    """Take a Demo; return the world deduced from it (conventions in the module doc)."""
    objs: dict[str, dict[str, Value]] = {o: dict(p) for o, p in demo.objects.items()}
    grasped = {
        str(a.args[1]) for a in demo.actions if a.type == "move_arm_and_grasp" and len(a.args) > 1
    }
    for o, p in objs.items():
        if "gripping" in p or o.endswith("_gripper"):
            p.setdefault("arm", o[: -len("_gripper")] if o.endswith("_gripper") else o)
            p.setdefault("gripping", NONE)
    drawers = [o for o, p in objs.items() if p.get("identity") == "DockDrawer"]
    cases = [o for o, p in objs.items() if p.get("identity") == "DockCase"]
    first = _first_drawer_moves(demo)
    for d in drawers:
        if d in first:
            objs[d].setdefault("housing", first[d][0])
            objs[d].setdefault("open", "false" if first[d][1] == "true" else "true")
        else:
            if cases:
                objs[d].setdefault("housing", cases[0])
            objs[d].setdefault("open", "false")
    for sw in [o for o, p in objs.items() if p.get("identity") == "DockSwitch"]:
        m = _SWITCH_NAME.match(sw)
        if m:
            slot = f"{m.group(1)}_{m.group(2)}_1"
            objs.setdefault(slot, {"identity": "DockSlot"})
            objs[slot].setdefault("switch", sw)
            objs[sw].setdefault("slot", slot)
    for slot in [o for o, p in objs.items() if p.get("identity") == "DockSlot"]:
        m = _SLOT_NAME.match(slot)
        base = m.group(1) if m else None
        if base in objs and objs[base].get("identity") == "DockDrawer":
            objs[slot].setdefault("drawer", base)
        elif len(drawers) == 1:
            objs[slot].setdefault("drawer", drawers[0])
    for o, p in objs.items():
        if "arm" in p or p.get("identity") == "DockDrawer":
            continue
        if p.get("identity") in FIXED_IDENTITIES or o not in grasped:
            p.setdefault("fixed", "true")
    return World(objs)


def world_for_demo(demo: Demo, description: World | None = None) -> World:
    """Take a Demo and an optional world description; return the deduced world with the
    description's objects and properties laid over it."""
    world = world_from_demo(demo)
    if description is not None:
        for o, props in description.objects.items():
            world.objects.setdefault(o, {}).update(props)
    return world


# ---------------------------------------------------------------------------- world files


def parse_world(text: str, filename: str = "<string>") -> tuple[str, World]:
    """Take world file text; return (name, World).

    Format: ``(world NAME (objects (ID (PROPERTY VALUE) ...) ...))``.  Values are symbols or
    numbers; ``at``, ``housing``, ``drawer``, ``switch``, ``slot`` and ``gripping`` (unless
    ``none``) must name objects of the file.  Errors are FormatError
    ``file:line:col: field: message``.
    """
    try:
        forms = read_all(text, filename)
    except ReaderError as err:
        raise FormatError.from_reader(err) from err
    start = Pos(filename, 1, 1)
    if len(forms) != 1:
        raise error_at(
            forms[1] if len(forms) > 1 else None,
            start,
            filename,
            "world",
            f"expected exactly one (world ...) form, found {len(forms)}",
        )
    top = forms[0]
    fallback = pos_of(top) or start

    def err(x: Any, fld: str, msg: str) -> FormatError:
        return error_at(x, fallback, filename, fld, msg)

    if not isinstance(top, list) or len(top) < 2 or top[0] != Symbol("world"):
        raise err(top, "world", "expected (world NAME (objects ...))")
    if not isinstance(top[1], Symbol):
        raise err(top[1], "name", "expected the world name (a symbol)")
    name = top[1].name
    if (
        len(top) != 3
        or not isinstance(top[2], list)
        or not top[2]
        or top[2][0] != Symbol("objects")
    ):
        raise err(top, "objects", "expected exactly one field (objects ...)")
    objects, where = _objects(top[2][1:], err)
    _check_values(objects, where, err)
    return name, World(objects)


def _objects(
    entries: list[Any], err: Callable[[Any, str, str], FormatError]
) -> tuple[dict[str, dict[str, Value]], dict[tuple[str, str], Any]]:
    """The (OBJECT (PROPERTY VALUE) ...) entries of a world file -> each object's
    properties, and the expression each (object, property) value was read from (for
    errors)."""
    objects: dict[str, dict[str, Value]] = {}
    where: dict[tuple[str, str], Any] = {}
    for i, entry in enumerate(entries):
        fld = f"objects[{i}]"
        if not isinstance(entry, list) or not entry or not isinstance(entry[0], Symbol):
            raise err(entry, fld, "expected (OBJECT (PROPERTY VALUE) ...)")
        obj = entry[0].name
        if obj in objects:
            raise err(entry[0], fld, f"duplicate object '{obj}'")
        props: dict[str, Value] = {}
        for j, pv in enumerate(entry[1:]):
            pfld = f"objects.{obj}[{j}]"
            if not isinstance(pv, list) or len(pv) != 2 or not isinstance(pv[0], Symbol):
                raise err(pv, pfld, "expected (PROPERTY VALUE)")
            prop = pv[0].name
            if prop in props:
                raise err(pv[0], pfld, f"duplicate property '{prop}' of '{obj}'")
            v = pv[1]
            if isinstance(v, Symbol):
                props[prop] = v.name
            elif isinstance(v, (Int, Float)):
                props[prop] = float(v) if isinstance(v, Float) else int(v)
            else:
                raise err(v, f"objects.{obj}.{prop}", "expected a symbol or a number")
            where[(obj, prop)] = pv[1]
        objects[obj] = props
    return objects, where


def _check_values(
    objects: dict[str, dict[str, Value]],
    where: dict[tuple[str, str], Any],
    err: Callable[[Any, str, str], FormatError],
) -> None:
    """Properties that name objects must name objects of the file; flags must be true
    or false."""
    for (obj, prop), expr in where.items():
        v = objects[obj][prop]
        if prop in ("at", "housing", "drawer", "switch", "slot", "gripping"):
            if prop == "gripping" and v == NONE:
                continue
            if not isinstance(v, str) or v not in objects:
                raise err(expr, f"objects.{obj}.{prop}", f"unknown object '{format_value(v)}'")
        if prop in ("open", "offset", "available", "fixed") and v not in BOOLEANS:
            raise err(expr, f"objects.{obj}.{prop}", f"expected true or false, got '{v}'")


def load_world(path: str | Path) -> tuple[str, World]:
    """Take a path to a ``.world`` file; return (name, World)."""
    p = Path(path)
    return parse_world(p.read_text(encoding="utf-8"), str(p))


def format_world(name: str, world: World) -> str:
    """Take a name and a World; return world file text (parse_world reads it back)."""
    lines = [f"(world {name}", "  (objects"]
    for o, props in world.objects.items():
        inner = " ".join(
            f"({p} {to_source(Symbol(v)) if isinstance(v, str) else to_source(v)})"
            for p, v in props.items()
        )
        lines.append(f"    ({o}{' ' + inner if inner else ''})")
    lines[-1] += "))"
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------- goals


def simulate(world: World, actions: Iterable[Action | tuple[str, Sequence[Value]]]) -> World:
    """Take a world and actions (Actions or (primitive, args)); return the final world.

    Raises Rejected, naming the action's index in ``reason``, when one cannot run.
    """
    for i, a in enumerate(actions):
        ptype, args = (a.type, a.args) if isinstance(a, Action) else (a[0], tuple(a[1]))
        try:
            world = apply(world, ptype, args)
        except Rejected as r:
            raise Rejected(r.primitive, r.args, f"action {i}: {r.reason}") from None
    return world


def goal_of(demo: Demo, world: World | None = None) -> dict[tuple[str, str], Value]:
    """Take a Demo (and its world; deduced when None); return the goal it reached:
    (object, property) -> final value for every property that some action of the
    demonstration set (so a drawer opened and closed again has the goal "closed"; an
    object's ``offset`` goes with its ``at``), except what the grippers hold."""
    cur = world if world is not None else world_from_demo(demo)
    touched: list[tuple[str, str]] = []
    for i, a in enumerate(demo.actions):
        try:
            nxt = apply(cur, a.type, a.args)
        except Rejected as r:
            raise Rejected(r.primitive, r.args, f"action {i}: {r.reason}") from None
        for o, props in nxt.objects.items():
            for p, v in props.items():
                before = cur.get(o, p)
                if (before is None or not same_value(before, v)) and (o, p) not in touched:
                    touched.append((o, p))
        cur = nxt
    for o, p in list(touched):
        if p == "at" and (o, "offset") not in touched and cur.get(o, "offset") is not None:
            touched.append((o, "offset"))
    return {
        (o, p): cur.objects[o][p] for o, p in touched if not (p == "gripping" and cur.is_gripper(o))
    }


def unmet_goals(world: World, goal: Mapping[tuple[str, str], Value]) -> list[str]:
    """Take a world and a goal; return one line per unmet goal (empty: goal reached)."""
    out = []
    for (o, p), v in goal.items():
        have = world.get(o, p)
        if have is None or not same_value(have, v):
            shown = "missing" if have is None else format_value(have)
            out.append(f"{o}.{p} should be {format_value(v)}, is {shown}")
    return out
