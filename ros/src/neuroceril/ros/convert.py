"""Messages <-> the library's models, with input checks. Imports no ROS module: message
objects are read by attribute, and built with the classes passed in (``types``), so these
functions are tested without ROS.

Errors are :class:`neuroceril.formats.errors.InputError` whose field names the message field,
e.g. ``objects[2].properties[0].name: empty property name``.  Sizes are bounded by
:class:`Limits` (checked before anything is parsed, so a huge message is refused at
once), and an error quotes at most a short prefix of what it received (:func:`shorten`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

from neuroceril.formats.demo import LITERALS, Action, Change, Demo, Value, canonical_value
from neuroceril.formats.errors import InputError
from neuroceril.formats.explanation import Tree, format_explanation
from neuroceril.formats.kb import KB, reserved_type_problem
from neuroceril.formats.reader import symbol_problem
from neuroceril.robot.kinds import kind_problems
from neuroceril.robot.plan import Command
from neuroceril.robot.world import PRIMITIVES, World, format_value, parse_value

__all__ = [
    "Limits",
    "shorten",
    "check_text",
    "demo_name",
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


@dataclass(frozen=True)
class Limits:
    """Bounds on what one message may carry (the bridge's ``~max_*`` parameters): objects
    in an environment, property records in it (all objects together), arguments and
    change records of an action, actions of a whole demonstration, characters in any one
    text field; and how many characters of a value an error quotes."""

    objects: int = 500
    properties: int = 1000
    args: int = 8
    changes: int = 16
    actions: int = 4096  # infer.ONLINE_ACTIONS: what an online machine is sized for
    string: int = 128
    quote: int = 32

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"Limits.{f.name}: expected a positive integer, got {v!r}")


DEFAULT_LIMITS = Limits()


def shorten(text: Any, limit: int = DEFAULT_LIMITS.quote) -> str:
    """Take a value received in a message; return it quoted for an error message: its
    repr when short, else the repr of its first ``limit`` characters and its length."""
    if not isinstance(text, str):
        text = str(text)
    if len(text) <= limit:
        return repr(text)
    return f"{text[:limit]!r}... ({len(text)} characters)"


def check_text(text: Any, fld: str, limits: Limits = DEFAULT_LIMITS) -> str:
    """Take a text field's value; return it, or raise InputError naming the field when it
    is not text or is longer than ``limits.string``."""
    if not isinstance(text, str):
        raise InputError(f"expected text, got {type(text).__name__}", fld)
    if len(text) > limits.string:
        raise InputError(
            f"{len(text)} characters, more than the limit of {limits.string} "
            f"(~max_string): {shorten(text, limits.quote)}",
            fld,
        )
    return text


def demo_name(text: Any, fld: str, limits: Limits = DEFAULT_LIMITS) -> str:
    """Take a demonstration name field; return it, or raise InputError naming the field
    when it is not text, too long, blank, or has characters that do not print (a name
    the journal, the log and every Ack show: "" would start an explanation no one can
    tell apart)."""
    text = check_text(text, fld, limits)
    if not text.strip():
        raise InputError("missing demonstration name", fld)
    if not text.isprintable():
        raise InputError(
            f"demonstration name {shorten(text, limits.quote)} has characters that do not print",
            fld,
        )
    return text


def _count(items: Sequence[Any], limit: int, what: str, param: str, fld: str) -> None:
    if len(items) > limit:
        raise InputError(f"{len(items)} {what}, more than the limit of {limit} ({param})", fld)


def _value(text: Any, fld: str, limits: Limits = DEFAULT_LIMITS) -> Value:
    text = check_text(text, fld, limits)
    if not text.strip():
        raise InputError("empty value", fld)
    v = parse_value(text)
    problem = _symbol_problem(v) if isinstance(v, str) else None
    if problem:
        raise InputError(
            f"malformed value {shorten(text, limits.quote)} (a symbol or a number: {problem})",
            fld,
        )
    return canonical_value(v)  # nil is NIL, as the demo reader reads it


def _symbol_problem(name: str) -> str | None:
    """Why a name cannot be a symbol of a demonstration, or None: the machine names it in
    its lexicon and prints it, and what it prints is read back, so a name the dialect
    cannot write (``a#b`` would print as ``a`` and a comment) or one of the inference
    program's own (``<end>``) would be misread (the demo format refuses both too)."""
    return symbol_problem(name) or reserved_type_problem(name)


def objects_from_msgs(
    objects: Sequence[Any], fld: str = "objects", limits: Limits = DEFAULT_LIMITS
) -> dict[str, dict[str, Value]]:
    """Take Object messages; return obj -> prop -> value (ids and names checked, sizes
    within ``limits``)."""
    _count(objects, limits.objects, "objects", "~max_objects", fld)
    records = sum(len(getattr(o, "properties", [])) for o in objects)
    _count(range(records), limits.properties, "property records", "~max_properties", fld)
    q = limits.quote
    out: dict[str, dict[str, Value]] = {}
    for i, o in enumerate(objects):
        ofld = f"{fld}[{i}]"
        oid = getattr(o, "id", None)
        if not isinstance(oid, str) or not oid.strip():
            raise InputError(f"bad object id {shorten(oid, q)}", f"{ofld}.id")
        parsed = _value(oid, f"{ofld}.id", limits)
        if not isinstance(parsed, str):
            raise InputError(
                f"bad object id {shorten(oid, q)}: a symbol, not a number", f"{ofld}.id"
            )
        oid = parsed  # as an argument names it: without the blanks around it
        if oid in LITERALS:
            raise InputError(
                f"bad object id {shorten(oid, q)}: a literal value, not an object", f"{ofld}.id"
            )
        if oid in out:
            raise InputError(f"duplicate object {shorten(oid, q)}", f"{ofld}.id")
        props: dict[str, Value] = {}
        for j, p in enumerate(getattr(o, "properties", [])):
            pfld = f"{ofld}.properties[{j}]"
            name = check_text(getattr(p, "name", ""), f"{pfld}.name", limits)
            if not name.strip():
                raise InputError("empty property name", f"{pfld}.name")
            problem = _symbol_problem(name)
            if problem:
                raise InputError(f"bad property name {shorten(name, q)}: {problem}", f"{pfld}.name")
            if name in props:
                raise InputError(
                    f"duplicate property {shorten(name, q)} of {shorten(oid, q)}", f"{pfld}.name"
                )
            props[name] = _value(getattr(p, "value", None), f"{pfld}.value", limits)
        out[oid] = props
    return out


def objects_to_msgs(objects: dict[str, dict[str, Value]], types: Any) -> list[Any]:
    """Take obj -> prop -> value and a namespace with Object and Property; return messages."""
    return [
        types.Object(
            id=o,
            properties=[types.Property(name=k, value=format_value(v)) for k, v in props.items()],
        )
        for o, props in objects.items()
    ]


def action_from_msg(
    msg: Any, objects: dict[str, dict[str, Value]], kb: KB, limits: Limits = DEFAULT_LIMITS
) -> Action:
    """Take an Action message, the demonstration's objects and the KB; return the Action.

    Checks: sizes within ``limits``; the type is a robot primitive or a type the KB
    mentions; the arguments match the primitive's (or the KB's) arity, are objects,
    literals or numbers, and each is of the kind its position takes
    (:mod:`neuroceril.robot.kinds`: gripper, object, location, flag, switch, number); change
    records name known objects and non-empty properties.
    """
    q = limits.quote
    raw_args = list(getattr(msg, "args", []))
    raw_changes = list(getattr(msg, "changes", []))
    _count(raw_args, limits.args, "arguments", "~max_args", "args")
    _count(raw_changes, limits.changes, "change records", "~max_changes", "changes")
    atype = check_text(getattr(msg, "type", ""), "type", limits)
    if not atype.strip():
        raise InputError("missing action type", "type")
    known = set(PRIMITIVES) | {e.type for s in kb.schemas for e in s.effects}
    if atype not in known:
        raise InputError(
            f"unknown action {shorten(atype, q)} (known: {', '.join(sorted(known))})", "type"
        )
    args = [_value(a, f"args[{j}]", limits) for j, a in enumerate(raw_args)]
    want = (
        {len(PRIMITIVES[atype])}
        if atype in PRIMITIVES
        else {len(e.params) for s in kb.schemas for e in s.effects if e.type == atype}
    )
    if len(args) not in want:
        shown = " or ".join(str(n) for n in sorted(want))
        kinds = f" ({', '.join(PRIMITIVES[atype])})" if atype in PRIMITIVES else ""
        raise InputError(f"{atype} takes {shown} arguments{kinds}, got {len(args)}", "args")
    for j, a in enumerate(args):
        if isinstance(a, str) and a not in objects and a not in LITERALS:
            raise InputError(
                f"unknown object {shorten(a, q)} (not in the environment)", f"args[{j}]"
            )
    for fld, message in kind_problems(atype, args, objects, kb, lambda t: shorten(t, q)):
        raise InputError(message, fld)
    changes = []
    for k, c in enumerate(raw_changes):
        obj = check_text(getattr(c, "object", ""), f"changes[{k}].object", limits)
        if obj not in objects:
            raise InputError(
                f"unknown object {shorten(obj, q)} (not in the environment)", f"changes[{k}].object"
            )
        prop = check_text(getattr(c, "property", ""), f"changes[{k}].property", limits)
        if not prop.strip():
            raise InputError("empty property name", f"changes[{k}].property")
        problem = _symbol_problem(prop)
        if problem:
            raise InputError(
                f"bad property name {shorten(prop, q)}: {problem}", f"changes[{k}].property"
            )
        changes.append(
            Change(obj, prop, _value(getattr(c, "value", None), f"changes[{k}].value", limits))
        )
    return Action(atype, tuple(args), changes)


def action_to_msg(action: Action, demo: str, index: int, types: Any) -> Any:
    """Take an Action, the demo name and its index; return an Action message."""
    return types.Action(
        demo=demo,
        index=index,
        type=action.type,
        args=[format_value(a) for a in action.args],
        changes=[
            types.Change(object=c.obj, property=c.prop, value=format_value(c.value))
            for c in action.changes
        ],
    )


def demo_from_msgs(
    env: Any, actions: Sequence[Any], kb: KB, limits: Limits = DEFAULT_LIMITS
) -> Demo:
    """Take an Environment message and Action messages; return the checked Demo."""
    _count(actions, limits.actions, "actions", "~max_actions", "actions")
    objects = objects_from_msgs(getattr(env, "objects", []), "environment.objects", limits)
    acts = []
    for i, a in enumerate(actions):
        try:
            acts.append(action_from_msg(a, objects, kb, limits))
        except InputError as err:
            raise InputError(err.message, f"actions[{i}].{err.field}") from None
    name = demo_name(getattr(env, "demo", ""), "environment.demo", limits)
    return Demo(name, name, objects, acts)


def explanation_nodes(trees: Sequence[Tree]) -> list[dict[str, Any]]:
    """Take top-level trees; return their nodes depth first (type, args, label, parent,
    depth, start, end, observed), spans counted in actions."""
    out: list[dict[str, Any]] = []

    def walk(t: Tree, parent: int, depth: int, start: int) -> int:
        me = len(out)
        out.append(
            {
                "type": t.type,
                "args": list(t.args),
                "label": t.label(),
                "parent": parent,
                "depth": depth,
                "start": start,
                "end": start,
                "observed": not t.children,
            }
        )
        end = start + 1 if not t.children else start
        for c in t.children:
            end = walk(c, me, depth + 1, end)
        out[me]["end"] = end
        return end

    pos = 0
    for t in trees:
        pos = walk(t, -1, 0, pos)
    return out


def fill_explanation(
    msg: Any,
    demo: str,
    actions: int,
    trees: Sequence[Tree],
    types: Any,
    inference_time: float = 0.0,
) -> Any:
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
    return types.Command(
        id=cid, primitive=command.primitive, arm=command.arm, args=list(command.args)
    )


def command_from_msg(
    msg: Any, world: World, limits: Limits = DEFAULT_LIMITS
) -> tuple[str, tuple[Value, ...]]:
    """Take a Command message and the world; return (primitive, args with the gripper
    first), ready for primitives.apply. Raises InputError naming the field."""
    if not check_text(getattr(msg, "id", ""), "command.id", limits):
        raise InputError("missing command id", "command.id")
    prim = check_text(getattr(msg, "primitive", ""), "command.primitive", limits)
    if prim not in PRIMITIVES:
        raise InputError(
            f"unknown primitive {shorten(prim, limits.quote)} (known: {', '.join(PRIMITIVES)})",
            "command.primitive",
        )
    arm = check_text(getattr(msg, "arm", ""), "command.arm", limits)
    try:
        gripper = world.gripper_of_arm(arm)
    except KeyError as err:
        raise InputError(str(err.args[0]), "command.arm") from None
    raw = list(getattr(msg, "args", []))
    _count(raw, limits.args, "arguments", "~max_args", "command.args")
    args = [_value(a, f"command.args[{j}]", limits) for j, a in enumerate(raw)]
    want = len(PRIMITIVES[prim]) - 1
    if len(args) != want:
        raise InputError(
            f"{prim} takes {want} arguments after the arm, got {len(args)}", "command.args"
        )
    return prim, (gripper, *args)
