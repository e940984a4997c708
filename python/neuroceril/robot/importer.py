"""Import CERIL/SMILE transcripts (JSON) as Demos.

Transcript shape: ``{"name": ..., "kind": "demo", "steps": [{"state": {...},
"action": "move arm and grasp", "args": [...]}, ...]}``.  ``state`` is the full world
*before* the step: object id -> type name, plus ``"gripping": [left, right]`` (object id
or ``"nothing"``).

Mapping to our symbolic demos:

* arm indices ``1.0``/``2.0`` become ``left_gripper``/``right_gripper``;
* change records are the differences between the state before step i and the state
  before step i+1 (``gripping`` -> ``(X_gripper gripping OBJ|none)``; a changed type ->
  ``(OBJ identity TYPE)``).  The last step has no following state, so it gets no change
  records, except that with ``close_final_release`` a trailing ``release`` of a gripper
  that still holds something records ``(X_gripper gripping none)``;
* ``move arm and grasp [arm, obj]`` -> ``move_arm_and_grasp(gripper, obj)``;
  ``release [arm]`` -> ``release(gripper)``;
  ``press dock toggle [arm, switch, value]`` -> ``press_dock_toggle(gripper, switch,
  value)`` (the value, e.g. ``2.0``, is kept as a float);
  ``move grasped object [arm, dest, R, t]`` -> ``move_grasped_object(gripper, dest,
  offset)`` where ``offset`` is ``true`` iff the placement translation relative to
  ``dest`` is longer than :data:`OFFSET_THRESHOLD` (0.5 scene units: a drawer pulled
  open, a block set down away from its target's origin, a drive left standing proud of
  its slot).  The threshold is empirical: over the battery's 60 placements the largest
  ``false`` is 0.487 and the smallest ``true`` 0.535;
* ``objects`` holds both grippers (``gripping``) and every object named by an action
  argument, in the transcript's order, with ``identity`` = its type;
* ``objects`` also holds what a gripper holds in the first state (a transcript may start
  with both hands full), with its type;
* with ``serialize`` (default), interleaved two-handed work is made sequential: after
  a grasp, that arm's following actions up to its release are pulled forward, so each
  grasp..release block is contiguous.  The authors' battery demos are written this way,
  because the fixed order (the paper's program) needs contiguous effects.  It assumes
  one busy gripper at a time, and it changes what happened: the authors' two-handed
  swap transcripts, serialised, put a drive into a slot the other drive has not left
  yet.  A block is therefore only pulled forward when the demonstration still runs in
  its deduced world (:func:`neuroceril.robot.world.world_from_demo`: no drive put into a
  drawer before the other hand has opened it, ...); otherwise it stays where it was.
  The interleaved order (issue #13) explains two-handed work as it happened:
  ``serialize=False`` (``neuroceril import --no-serialize``) keeps the transcript's
  order, and both grippers may be busy at once;
* ``objects`` also holds every object a change record names (an object whose type
  changes although no action names it), so that the demo's changes all refer to
  objects it lists.

What is written must be readable: every object id, type and the demo's name become
symbols of the demo format, so one that is not a symbol (``a b``, ``123``, ``x(y``,
``café``, empty ...; :func:`neuroceril.formats.reader.symbol_problem`) or is one of the
format's literals (``none``, ``true`` ...) is refused at its place in the transcript.
Finally the demo is written out and read back with the demo reader
(:func:`neuroceril.formats.demo.parse_demo`); a demo that does not read back as itself
is refused at the step it came from, so the importer never writes what the demo
reader cannot load.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

from ..formats.demo import LITERALS, Action, Change, Demo, Value, format_demo, parse_demo
from ..formats.errors import FormatError
from ..formats.paper import table1_by_demo
from ..formats.reader import symbol_problem
from .world import Rejected, simulate, world_from_demo

__all__ = [
    "TranscriptError",
    "json_positions",
    "OFFSET_THRESHOLD",
    "ARMS",
    "import_transcript",
    "load_transcript",
    "parse_transcript",
    "name_problem",
]

OFFSET_THRESHOLD = 0.5
ARMS = {1: "left_gripper", 2: "right_gripper"}
_GRIPPING_SLOTS = ("left_gripper", "right_gripper")  # order of state["gripping"]
_ACTIONS = {
    "move arm and grasp": "move_arm_and_grasp",
    "move grasped object": "move_grasped_object",
    "release": "release",
    "press dock toggle": "press_dock_toggle",
}


class TranscriptError(ValueError):
    """A bad transcript; str is ``file:line:col: path: message`` when read from a file
    (the place of the offending JSON value), ``file: path: message`` for decoded JSON
    (path like ``steps[3].args[1]``)."""

    def __init__(
        self,
        message: str,
        filename: str,
        path: str,
        line: int | None = None,
        column: int | None = None,
    ) -> None:
        where = f"{filename}:{line}:{column}" if line is not None else filename
        super().__init__(f"{where}: {path}: {message}")
        self.message = message
        self.filename = filename
        self.path = path
        self.line = line
        self.column = column

    def at(self, positions: dict[str, tuple[int, int]]) -> TranscriptError:
        """The same error placed at its path's JSON value, or the nearest enclosing one
        that `positions` (path -> line, column) knows."""
        path = self.path
        while path not in positions and path not in ("", "$"):
            cut = max(path.rfind("."), path.rfind("["))
            path = path[:cut] if cut > 0 else ""
        line, col = positions.get(path, positions.get("$", (1, 1)))
        return TranscriptError(self.message, self.filename, self.path, line, col)


def json_positions(text: str) -> dict[str, tuple[int, int]]:
    """Take JSON text (already known to be valid); return the (line, column) where each
    value starts, keyed by its path as the importer names it: ``$`` the whole document,
    ``steps[3].args[1]``, ``steps[0].state.gripping``. Iterative: any depth."""
    out: dict[str, tuple[int, int]] = {}
    line_starts = [0] + [i + 1 for i, c in enumerate(text) if c == "\n"]

    def place(i: int) -> tuple[int, int]:
        import bisect

        k = bisect.bisect_right(line_starts, i) - 1
        return k + 1, i - line_starts[k] + 1

    decoder = json.JSONDecoder()
    ws = " \t\r\n"
    i = 0
    # A stack of open containers: [kind, path, next index (arrays) or pending key].
    stack: list[list[Any]] = []

    def skip(j: int) -> int:
        while j < len(text) and text[j] in ws:
            j += 1
        return j

    def child_path() -> str:
        if not stack:
            return "$"
        kind, path, extra = stack[-1]
        if kind == "[":
            stack[-1][2] += 1
            return f"{path}[{extra}]"
        return f"{path}.{extra}".lstrip(".") if path != "$" else str(extra)

    i = skip(i)
    while i < len(text):
        c = text[i]
        if c in ",:":
            i = skip(i + 1)
            continue
        if c in "]}":
            stack.pop()
            i = skip(i + 1)
            continue
        if stack and stack[-1][0] == "{" and stack[-1][2] is None:
            key, i = decoder.raw_decode(text, i)  # a member's name
            stack[-1][2] = key
            i = skip(i)
            continue
        path = child_path()
        out[path] = place(i)
        if stack and stack[-1][0] == "{":
            stack[-1][2] = None
        if c in "[{":
            stack.append([c, path, 0 if c == "[" else None])
            i = skip(i + 1)
        else:
            _, end = decoder.raw_decode(text, i)
            i = skip(end)
    out.setdefault("", out.get("$", (1, 1)))
    return out


class _Ctx:
    def __init__(self, filename: str) -> None:
        self.filename = filename

    def err(self, path: str, message: str) -> TranscriptError:
        return TranscriptError(message, self.filename, path)

    def get(self, obj: Any, key: str, path: str, typ: type | tuple[type, ...], what: str) -> Any:
        if not isinstance(obj, dict):
            raise self.err(path, f"expected an object, found {_json_type(obj)}")
        if key not in obj:
            raise self.err(path, f"missing field '{key}'")
        value = obj[key]
        if not isinstance(value, typ) or isinstance(value, bool):
            raise self.err(
                f"{path}.{key}".lstrip("."), f"expected {what}, found {_json_type(value)}"
            )
        return value

    def number(self, x: Any, path: str) -> float:
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
            raise self.err(path, f"expected a number, found {_json_type(x)}")
        return float(x)


def _json_type(x: Any) -> str:
    if x is None:
        return "null"
    if isinstance(x, bool):
        return "a boolean"
    if isinstance(x, (int, float)):
        return f"the number {x}"
    if isinstance(x, str):
        return f"the string {x!r}"
    return "an array" if isinstance(x, list) else "an object"


def _state(ctx: _Ctx, step: Any, path: str) -> dict[str, Any]:
    state = ctx.get(step, "state", path, dict, "an object")
    for k, v in state.items():
        if k == "gripping":
            if not isinstance(v, list) or len(v) != 2 or not all(isinstance(g, str) for g in v):
                raise ctx.err(f"{path}.state.gripping", "expected [left, right] object ids")
        elif not isinstance(v, str):
            raise ctx.err(f"{path}.state.{k}", f"expected a type name, found {_json_type(v)}")
    if "gripping" not in state:
        raise ctx.err(f"{path}.state", "missing field 'gripping'")
    for i, held in enumerate(state["gripping"]):
        if held != "nothing" and (held not in state or held == "gripping"):
            raise ctx.err(
                f"{path}.state.gripping[{i}]",
                f"the {('left', 'right')[i]} gripper holds '{held}', which is not "
                "an object of this state",
            )
    return state


def _arm(ctx: _Ctx, x: Any, path: str) -> str:
    v = ctx.number(x, path)
    if v not in ARMS:
        raise ctx.err(path, f"arm must be 1 (left) or 2 (right), found {x}")
    return ARMS[int(v)]


def _object(ctx: _Ctx, x: Any, state: dict[str, Any], path: str) -> str:
    if not isinstance(x, str):
        raise ctx.err(path, f"expected an object id, found {_json_type(x)}")
    if x not in state or x == "gripping":
        raise ctx.err(path, f"unknown object '{x}' (not in this step's state)")
    _check_name(ctx, x, path, "object id")
    return x


def name_problem(name: str, what: str) -> str | None:
    """Take a name the demo will hold as a symbol and what it is (``object id``, ``type``,
    ``demo name``); return why the demo format cannot hold it, or None if it can."""
    problem = symbol_problem(name)
    if problem:
        return f"{what} {name!r} is not a symbol of the demo format: {problem}"
    if what != "demo name" and name in LITERALS:
        literals = ", ".join(sorted(LITERALS))
        return f"{what} {name!r} is a literal of the demo format (one of {literals})"
    return None


def _check_name(ctx: _Ctx, name: str, path: str, what: str) -> None:
    problem = name_problem(name, what)
    if problem is None and what == "object id" and name in _GRIPPING_SLOTS:
        problem = f"object id {name!r} is the name the importer gives a gripper"
    if problem:
        raise ctx.err(path, problem)


def _translation(ctx: _Ctx, t: Any, path: str) -> list[float]:
    # accept a column vector [[x],[y],[z]] (as recorded) or a flat [x, y, z]
    if not isinstance(t, list) or len(t) != 3:
        raise ctx.err(path, "expected a 3-vector translation")
    out = []
    for i, row in enumerate(t):
        if isinstance(row, list):
            if len(row) != 1:
                raise ctx.err(f"{path}[{i}]", "expected a 1-element row")
            out.append(ctx.number(row[0], f"{path}[{i}][0]"))
        else:
            out.append(ctx.number(row, f"{path}[{i}]"))
    return out


def _rotation(ctx: _Ctx, r: Any, path: str) -> None:
    if not isinstance(r, list) or len(r) != 3:
        raise ctx.err(path, "expected a 3x3 rotation matrix")
    for i, row in enumerate(r):
        if not isinstance(row, list) or len(row) != 3:
            raise ctx.err(f"{path}[{i}]", "expected a row of 3 numbers")
        for j, x in enumerate(row):
            ctx.number(x, f"{path}[{i}][{j}]")


def _nargs(ctx: _Ctx, args: list[Any], n: int, path: str, action: str) -> None:
    if len(args) != n:
        raise ctx.err(path, f"'{action}' takes {n} argument(s), found {len(args)}")


def _convert_action(
    ctx: _Ctx, action: str, args: list[Any], state: dict[str, Any], path: str
) -> tuple[str, tuple[Value, ...], list[str]]:
    """Return (type, args, object ids referenced)."""
    apath = f"{path}.args"
    if action not in _ACTIONS:
        raise ctx.err(f"{path}.action", f"unknown action '{action}' (known: {', '.join(_ACTIONS)})")
    atype = _ACTIONS[action]
    if action == "release":
        _nargs(ctx, args, 1, apath, action)
        return atype, (_arm(ctx, args[0], f"{apath}[0]"),), []
    if action == "move arm and grasp":
        _nargs(ctx, args, 2, apath, action)
        obj = _object(ctx, args[1], state, f"{apath}[1]")
        return atype, (_arm(ctx, args[0], f"{apath}[0]"), obj), [obj]
    if action == "press dock toggle":
        _nargs(ctx, args, 3, apath, action)
        sw = _object(ctx, args[1], state, f"{apath}[1]")
        value = ctx.number(args[2], f"{apath}[2]")
        return atype, (_arm(ctx, args[0], f"{apath}[0]"), sw, value), [sw]
    _nargs(ctx, args, 4, apath, action)
    dest = _object(ctx, args[1], state, f"{apath}[1]")
    _rotation(ctx, args[2], f"{apath}[2]")
    t = _translation(ctx, args[3], f"{apath}[3]")
    offset = "true" if math.sqrt(sum(x * x for x in t)) > OFFSET_THRESHOLD else "false"
    return atype, (_arm(ctx, args[0], f"{apath}[0]"), dest, offset), [dest]


def _held(name: str) -> str:
    return "none" if name == "nothing" else name


def _diff(before: dict[str, Any], after: dict[str, Any], path: str) -> list[tuple[Change, str]]:
    """The change records from state `before` to state `after` (at JSON `path`), each
    with the path of the value it records."""
    changes = []
    pairs = zip(before["gripping"], after["gripping"])
    for k, (slot, (b, a)) in enumerate(zip(_GRIPPING_SLOTS, pairs)):
        if a != b:
            changes.append((Change(slot, "gripping", _held(a)), f"{path}.gripping[{k}]"))
    for obj, typ in after.items():
        if obj != "gripping" and obj in before and before[obj] != typ:
            changes.append((Change(obj, "identity", typ), f"{path}.{obj}"))
    return changes


def _runs(objects: dict[str, dict[str, Value]], actions: list[Action]) -> bool:
    """Whether the actions run, one after another, in the world deduced from them."""
    try:
        simulate(world_from_demo(Demo("check", "check", objects, actions)), actions)
    except Rejected:
        return False
    return True


def _serialize(actions: list[Action], objects: dict[str, dict[str, Value]]) -> list[Action]:
    """Take the actions (and the objects); return them with each arm's grasp..release
    block made contiguous where that keeps the demonstration runnable (module doc).

    Linear in the common case: a block already contiguous leaves the order as it is (and
    the order runs: it is the one that ran), and a block pulled forward is checked over
    its span only, from the world before it, when after the span that world is the
    same either way; else the whole demonstration is simulated again, as before."""
    checked = _runs(objects, actions)  # a transcript our world cannot run: no check
    cur = list(actions)  # the order so far: out + remaining, at index p
    # the world before cur[p] (None without the check); cur always runs in it
    state = world_from_demo(Demo("check", "check", objects, cur)) if checked else None
    p = 0
    while p < len(cur):
        a, take = cur[p], 1
        if a.type == "move_arm_and_grasp":
            block = _block(cur, p)  # indices of the arm's actions up to its release
            if block is not None:
                e = block[-1]
                if e == p + len(block):  # contiguous: nothing moves
                    take += len(block)
                else:
                    inside = set(block)
                    span = [cur[j] for j in block]
                    span += [cur[j] for j in range(p + 1, e + 1) if j not in inside]
                    if not checked or _span_runs(objects, cur, p, e, span, state):
                        cur[p + 1 : e + 1] = span
                        take += len(block)
        if state is not None:
            state = simulate(state, cur[p : p + take])
        p += take
    return cur


def _block(cur: list[Action], p: int) -> list[int] | None:
    """The indices after p of the actions of cur[p]'s arm, up to and with its release;
    None if it is never released."""
    arm, block = cur[p].args[0], []
    for j in range(p + 1, len(cur)):
        b = cur[j]
        if b.args and b.args[0] == arm:
            block.append(j)
            if b.type == "release":
                return block
    return None


def _span_runs(
    objects: dict[str, dict[str, Value]],
    cur: list[Action],
    p: int,
    e: int,
    span: list[Action],
    state: Any,
) -> bool:
    """Does cur run with cur[p + 1 : e + 1] reordered as `span`? `state` is the world
    before cur[p]. The world deduced from the demo depends on the order only through
    each drawer's first move, which moves only if a drawer is grasped in the span; when
    none is, and the span ends in the world it ended in, the rest runs as it ran. Any
    other case is simulated whole (`_runs`)."""
    whole = [*cur[: p + 1], *span, *cur[e + 1 :]]
    drawers = (
        b.type == "move_arm_and_grasp"
        and len(b.args) > 1
        and objects.get(str(b.args[1]), {}).get("identity") == "DockDrawer"
        for b in span
    )
    if any(drawers):
        return _runs(objects, whole)
    before = simulate(state, [cur[p]])
    try:
        after = simulate(before, span)
    except Rejected:
        return False
    if after == simulate(before, cur[p + 1 : e + 1]):
        return True
    return _runs(objects, whole)


def parse_transcript(
    data: Any,
    filename: str = "<json>",
    *,
    serialize: bool = True,
    close_final_release: bool = True,
    name: str | None = None,
) -> Demo:
    """Take decoded transcript JSON (and options); return the equivalent Demo.

    Raises TranscriptError naming the file and the JSON path of the bad field.
    """
    ctx = _Ctx(filename)
    if not isinstance(data, dict):
        raise ctx.err("$", f"expected an object, found {_json_type(data)}")
    kind = data.get("kind", "demo")
    if kind != "demo":
        raise ctx.err(
            "kind",
            f"expected 'demo', found {kind!r} (ground-truth files hold "
            "intentions, not observed actions)",
        )
    steps = ctx.get(data, "steps", "", list, "an array of steps")
    demo_name = _demo_name(ctx, data, filename, name)

    states = [_state(ctx, s, f"steps[{i}]") for i, s in enumerate(steps)]
    actions: list[Action] = []
    # Every object the demo will list, with the JSON path where the transcript names it.
    referenced: list[tuple[str, str]] = []
    for i, step in enumerate(steps):
        path = f"steps[{i}]"
        action = ctx.get(step, "action", path, str, "an action name")
        args = ctx.get(step, "args", path, list, "an array of arguments")
        atype, aargs, objs = _convert_action(ctx, action, args, states[i], path)
        referenced.extend((obj, f"{path}.args") for obj in objs)
        changes = []
        if i + 1 < len(steps):
            for change, where in _diff(states[i], states[i + 1], f"steps[{i + 1}].state"):
                changes.append(change)
                # A change names an object the demo must list even if no action does.
                if change.prop == "identity":
                    referenced.append((change.obj, where))
                    _check_name(ctx, str(change.value), where, "type")
                elif change.value != "none":
                    referenced.append((str(change.value), where))
        actions.append(Action(atype, aargs, changes))
    if close_final_release and actions and actions[-1].type == "release":
        gripper = actions[-1].args[0]
        held = states[-1]["gripping"][_GRIPPING_SLOTS.index(str(gripper))]
        if held != "nothing":
            actions[-1].changes.append(Change(str(gripper), "gripping", "none"))
    objects, named = _objects(ctx, states, referenced)
    step_of = {id(a): i for i, a in enumerate(actions)}
    if serialize:
        actions = _serialize(actions, objects)
    row = table1_by_demo().get(demo_name)
    title = row.task if row else demo_name
    demo = Demo(demo_name, title, objects, actions, filename=filename)
    _reads_back(ctx, demo, [step_of[id(a)] for a in actions], named)
    return demo


def _demo_name(ctx: _Ctx, data: dict[str, Any], filename: str, name: str | None) -> str:
    """The demo's name: `name` if given (ValueError if the format cannot hold it), else
    the transcript's ``name`` field or its file's stem, without a ``demo_`` prefix."""
    if name is not None:
        problem = name_problem(name, "demo name")
        if problem:
            raise ValueError(problem)
        return name
    raw = data.get("name") or Path(filename).stem
    where = "name" if data.get("name") else "$"
    if not isinstance(raw, str):
        raise ctx.err("name", f"expected a string, found {_json_type(raw)}")
    demo_name = raw[5:] if raw.startswith("demo_") else raw
    problem = name_problem(demo_name, "demo name")
    if problem:
        origin = "" if where == "name" else " (from the file name)"
        raise ctx.err(where, f"{problem}{origin}; give another with --name")
    return demo_name


def _objects(
    ctx: _Ctx, states: list[dict[str, Any]], referenced: list[tuple[str, str]]
) -> tuple[dict[str, dict[str, Value]], dict[str, str]]:
    """The demo's objects: both grippers with what they hold first, then every object
    `referenced` (id, JSON path where it is named) or held at the start, in the first
    state's order, then those absent from it, each with its first known type; and the
    JSON path where each object is named. Raises a TranscriptError at its place for an
    id or a type the demo format cannot hold."""
    objects: dict[str, dict[str, Value]] = {}
    named: dict[str, str] = {slot: "steps[0].state.gripping" for slot in _GRIPPING_SLOTS}
    if not states:
        return objects, named
    first = states[0]
    for k, (slot, held) in enumerate(zip(_GRIPPING_SLOTS, first["gripping"])):
        objects[slot] = {"gripping": _held(held)}
        if held != "nothing":  # in hand from the start: an object too
            named.setdefault(held, f"steps[0].state.gripping[{k}]")
    for obj, where in referenced:
        named.setdefault(obj, where)
    for obj, where in named.items():
        if obj not in _GRIPPING_SLOTS:
            _check_name(ctx, obj, where, "object id")
    order = [obj for obj in first if obj in named] + [o for o in named if o not in first]
    for obj in order:
        if obj in _GRIPPING_SLOTS:  # listed already
            continue
        k = next(k for k, st in enumerate(states) if obj in st)
        _check_name(ctx, states[k][obj], f"steps[{k}].state.{obj}", "type")
        objects[obj] = {"identity": states[k][obj]}
    return objects, named


def _reads_back(ctx: _Ctx, demo: Demo, step_of: list[int], named: dict[str, str]) -> None:
    """Write `demo` as demo text and read it back with the demo reader; unless it reads
    back as the same demo, raise a TranscriptError at the step an action came from
    (`step_of`: action index -> step) or where an object is named (`named`: id -> JSON
    path): the importer writes only demos the demo reader loads."""
    try:
        text = format_demo(demo)
    except ValueError as err:  # a value with no source form
        raise ctx.err("$", f"the demo cannot be written: {err}") from None
    try:
        back = parse_demo(text, demo.filename)
    except FormatError as err:
        where = _origin(err.field, demo, step_of, named)
        message = f"the demo written from it would not load: {err.field}: {err.message}"
        raise ctx.err(where, message) from None
    for k, (a, b) in enumerate(zip(demo.actions, back.actions)):
        if a != b:
            raise ctx.err(
                f"steps[{step_of[k]}]", f"the demo written from it reads back as {b}, not {a}"
            )
    for obj, props in demo.objects.items():
        if back.objects.get(obj) != props:
            raise ctx.err(
                named.get(obj, "$"),
                f"the demo written from it reads object {obj!r} back as "
                f"{back.objects.get(obj)}, not {props}",
            )
    if back != demo:
        raise ctx.err("$", "the demo written from it does not read back as itself")


def _origin(fld: str, demo: Demo, step_of: list[int], named: dict[str, str]) -> str:
    """The JSON path a demo field (``actions[3].args[1]``, ``objects[2]``,
    ``objects.box.identity``) came from; ``$`` if it cannot tell."""
    at = re.match(r"actions\[(\d+)\]", fld)
    if at and int(at.group(1)) < len(step_of):
        return f"steps[{step_of[int(at.group(1))]}]"
    ids = list(demo.objects)
    at = re.match(r"objects\[(\d+)\]", fld)
    if at and int(at.group(1)) < len(ids):
        return named.get(ids[int(at.group(1))], "$")
    at = re.match(r"objects\.([^.\[]+)", fld)
    if at:
        return named.get(at.group(1), "$")
    return "$"


def load_transcript(path: str | Path, **options: Any) -> Demo:
    """Take a path to a transcript JSON file (and parse_transcript options); return a Demo."""
    p = Path(path)
    text = p.read_text(encoding="utf-8")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise TranscriptError(
            f"invalid JSON: {err.msg}", str(p), "$", err.lineno, err.colno
        ) from err
    except RecursionError:
        raise TranscriptError("invalid JSON: nested too deeply", str(p), "$", 1, 1) from None
    try:
        return parse_transcript(data, str(p), **options)
    except TranscriptError as err:
        raise err.at(json_positions(text)) from None


import_transcript = load_transcript
