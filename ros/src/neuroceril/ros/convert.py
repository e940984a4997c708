"""Messages <-> the library's models, with input checks. Imports no ROS module: message
objects are read by attribute, and built with the classes passed in (``types``), so these
functions are tested without ROS.

Errors are :class:`neuroceril.errors.InputError` whose field names the message field,
e.g. ``objects[2].properties[0].name: empty property name``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from neuroceril.demo import LITERALS, Action, Change, Demo, Value
from neuroceril.errors import InputError
from neuroceril.explanation import Tree, format_explanation
from neuroceril.kb import KB
from neuroceril.plan import Command
from neuroceril.world import PRIMITIVES, World, format_value, parse_value

__all__ = [
    "objects_from_msgs",
    "objects_to_msgs",
    "action_from_msg",
    "action_to_msg",
    "demo_from_msgs",
    "explanation_nodes",
    "fill_explanation",
    "command_to_msg",
    "command_from_msg",
]


def _value(text: Any, fld: str) -> Value:
    if not isinstance(text, str):
        raise InputError(f"expected text, got {type(text).__name__}", fld)
    if not text.strip():
        raise InputError("empty value", fld)
    v = parse_value(text)
    if isinstance(v, str) and any(c.isspace() or c in "()'\";" for c in v):
        raise InputError(f"malformed value {text!r} (a symbol or a number)", fld)
    return v


def objects_from_msgs(objects: Sequence[Any], fld: str = "objects") -> dict[str, dict[str, Value]]:
    """Take Object messages; return obj -> prop -> value (ids and names checked)."""
    out: dict[str, dict[str, Value]] = {}
    for i, o in enumerate(objects):
        ofld = f"{fld}[{i}]"
        oid = getattr(o, "id", None)
        if not isinstance(oid, str) or not oid.strip():
            raise InputError(f"bad object id {oid!r}", f"{ofld}.id")
        if not isinstance(_value(oid, f"{ofld}.id"), str):
            raise InputError(f"bad object id {oid!r}: a symbol, not a number", f"{ofld}.id")
        if oid in out:
            raise InputError(f"duplicate object '{oid}'", f"{ofld}.id")
        props: dict[str, Value] = {}
        for j, p in enumerate(getattr(o, "properties", [])):
            pfld = f"{ofld}.properties[{j}]"
            name = getattr(p, "name", "")
            if not isinstance(name, str) or not name.strip():
                raise InputError("empty property name", f"{pfld}.name")
            if name in props:
                raise InputError(f"duplicate property '{name}' of '{oid}'", f"{pfld}.name")
            props[name] = _value(getattr(p, "value", None), f"{pfld}.value")
        out[oid] = props
    return out


def objects_to_msgs(objects: dict[str, dict[str, Value]], types: Any) -> list[Any]:
    """Take obj -> prop -> value and a namespace with Object and Property; return messages."""
    return [
        types.Object(id=o, properties=[types.Property(name=k, value=format_value(v))
                                       for k, v in props.items()])
        for o, props in objects.items()
    ]


def action_from_msg(msg: Any, objects: dict[str, dict[str, Value]], kb: KB) -> Action:
    """Take an Action message, the demonstration's objects and the KB; return the Action.

    Checks: the type is a robot primitive or a type the KB mentions; the arguments match
    the primitive's (or the KB's) arity and are objects, literals or numbers; change
    records name known objects and non-empty properties.
    """
    atype = getattr(msg, "type", "")
    if not isinstance(atype, str) or not atype.strip():
        raise InputError("missing action type", "type")
    known = set(PRIMITIVES) | {e.type for s in kb.schemas for e in s.effects}
    if atype not in known:
        raise InputError(f"unknown action '{atype}' (known: {', '.join(sorted(known))})", "type")
    args = [_value(a, f"args[{j}]") for j, a in enumerate(getattr(msg, "args", []))]
    want = {len(PRIMITIVES[atype])} if atype in PRIMITIVES else {
        len(e.params) for s in kb.schemas for e in s.effects if e.type == atype}
    if len(args) not in want:
        shown = " or ".join(str(n) for n in sorted(want))
        kinds = f" ({', '.join(PRIMITIVES[atype])})" if atype in PRIMITIVES else ""
        raise InputError(f"{atype} takes {shown} arguments{kinds}, got {len(args)}", "args")
    for j, a in enumerate(args):
        if isinstance(a, str) and a not in objects and a not in LITERALS:
            raise InputError(f"unknown object '{a}' (not in the environment)", f"args[{j}]")
    changes = []
    for k, c in enumerate(getattr(msg, "changes", [])):
        obj = getattr(c, "object", "")
        if obj not in objects:
            raise InputError(f"unknown object {obj!r} (not in the environment)",
                             f"changes[{k}].object")
        prop = getattr(c, "property", "")
        if not isinstance(prop, str) or not prop.strip():
            raise InputError("empty property name", f"changes[{k}].property")
        changes.append(Change(obj, prop, _value(getattr(c, "value", None),
                                                f"changes[{k}].value")))
    return Action(atype, tuple(args), changes)


def action_to_msg(action: Action, demo: str, index: int, types: Any) -> Any:
    """Take an Action, the demo name and its index; return an Action message."""
    return types.Action(
        demo=demo, index=index, type=action.type, args=[format_value(a) for a in action.args],
        changes=[types.Change(object=c.obj, property=c.prop, value=format_value(c.value))
                 for c in action.changes])


def demo_from_msgs(env: Any, actions: Sequence[Any], kb: KB) -> Demo:
    """Take an Environment message and Action messages; return the checked Demo."""
    objects = objects_from_msgs(getattr(env, "objects", []), "environment.objects")
    acts = []
    for i, a in enumerate(actions):
        try:
            acts.append(action_from_msg(a, objects, kb))
        except InputError as err:
            raise InputError(err.message, f"actions[{i}].{err.field}") from None
    name = getattr(env, "demo", "") or "demo"
    return Demo(name, name, objects, acts)


def explanation_nodes(trees: Sequence[Tree]) -> list[dict[str, Any]]:
    """Take top-level trees; return their nodes depth first (type, args, label, parent,
    depth, start, end, observed), spans counted in actions."""
    out: list[dict[str, Any]] = []

    def walk(t: Tree, parent: int, depth: int, start: int) -> int:
        me = len(out)
        out.append({"type": t.type, "args": list(t.args), "label": t.label(), "parent": parent,
                    "depth": depth, "start": start, "end": start, "observed": not t.children})
        end = start + 1 if not t.children else start
        for c in t.children:
            end = walk(c, me, depth + 1, end)
        out[me]["end"] = end
        return end

    pos = 0
    for t in trees:
        pos = walk(t, -1, 0, pos)
    return out


def fill_explanation(msg: Any, demo: str, actions: int, trees: Sequence[Tree], types: Any,
                     inference_time: float = 0.0) -> Any:
    """Take an Explanation message (header already set) and the trees; fill it in."""
    msg.demo = demo
    msg.actions = actions
    msg.top_level = [t.label() for t in trees]
    msg.nodes = [types.Intention(**n) for n in explanation_nodes(trees)]
    msg.text = format_explanation(list(trees))
    msg.inference_time = inference_time
    return msg


def command_to_msg(cid: str, command: Command, types: Any) -> Any:
    """Take a command id and a plan Command; return a Command message."""
    return types.Command(id=cid, primitive=command.primitive, arm=command.arm,
                         args=list(command.args))


def command_from_msg(msg: Any, world: World) -> tuple[str, tuple[Value, ...]]:
    """Take a Command message and the world; return (primitive, args with the gripper
    first), ready for World.apply. Raises InputError naming the field."""
    if not getattr(msg, "id", ""):
        raise InputError("missing command id", "command.id")
    prim = getattr(msg, "primitive", "")
    if prim not in PRIMITIVES:
        raise InputError(f"unknown primitive {prim!r} (known: {', '.join(PRIMITIVES)})",
                         "command.primitive")
    try:
        gripper = world.gripper_of_arm(getattr(msg, "arm", ""))
    except KeyError as err:
        raise InputError(str(err.args[0]), "command.arm") from None
    args = [_value(a, f"command.args[{j}]") for j, a in enumerate(getattr(msg, "args", []))]
    want = len(PRIMITIVES[prim]) - 1
    if len(args) != want:
        raise InputError(f"{prim} takes {want} arguments after the arm, got {len(args)}",
                         "command.args")
    return prim, (gripper, *args)
