"""Demonstration files (``*.demo``): in-memory model, parser, validator and writer.

A demo file holds one form (see ``demos/README.md``)::

    (demo NAME
      (title "Human readable title")
      (objects (OBJ (PROP VALUE) ...) ...)
      (actions
        (step (ACTION ARG ...) (change OBJ PROP VALUE) ...)
        ...))

In memory, symbols become plain ``str`` and numbers ``int``/``float``; string literals
are only allowed in ``title``.  Validation rules for object references:

* every change record's object must be listed in ``objects``;
* every symbol used as an action argument must be an object listed in ``objects``,
  except the literal symbols in :data:`LITERALS` (``true``, ``false``, ``none``, ``NIL``);
  numbers are always values.  Hence an unknown id, or a typo, is reported, not guessed;
* an action type may not be a name the inference program reserves
  (:data:`neuroceril.formats.kb.RESERVED_TYPES`, refused in KBs too).

Values have one equality everywhere (the baseline, the machine, the planner), given by
:func:`value_key`: a symbol equals the symbol of the same name, and ``nil`` is another
spelling of ``NIL`` (the parser reads it as ``NIL``); a number equals a number of the
same kind and value -- ``2.0``, ``2.00`` and ``2e0`` are one decimal, but the integer
``2`` is another value, as in LISP's ``eql`` and on the machine, which names a number by
its kind's canonical text.  A decimal must be finite.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple, Union

from .errors import FormatError, error_at
from .kb import reserved_type_problem
from .reader import Float, Int, Pos, ReaderError, SList, Symbol, pos_of, read_all, to_source

__all__ = [
    "Value",
    "LITERALS",
    "Change",
    "Action",
    "Demo",
    "parse_demo",
    "load_demo",
    "format_demo",
    "write_demo",
    "environment_states",
    "canonical_value",
    "value_key",
    "same_value",
]

Value = Union[str, int, float]
LITERALS = frozenset({"true", "false", "none", "NIL", "nil"})


def canonical_value(v: Value) -> Value:
    """Take a value; return its one spelling: ``nil`` becomes ``NIL`` and ``-0.0`` the
    decimal ``0.0``; anything else is returned as it is. What the parsers store, and what
    the inference program is fed (a value made in Python need not be canonical)."""
    if isinstance(v, str):
        return "NIL" if v == "nil" else v
    if isinstance(v, float) and v == 0.0:
        return 0.0
    return v


def value_key(v: Value) -> tuple[str, Value]:
    """Take a value; return its identity under the formats' one equality: (kind, value)
    with kind ``symbol``, ``integer`` or ``decimal``. Python's ``2 == 2.0`` is not ours:
    an integer never equals a decimal (see the module docstring)."""
    v = canonical_value(v)
    if isinstance(v, bool):  # no source form; never equal to the numbers 0 and 1
        return ("bool", v)
    if isinstance(v, int):
        return ("integer", v)
    if isinstance(v, float):
        return ("decimal", v)
    return ("symbol", v)


def same_value(a: Value, b: Value) -> bool:
    """Take two values; return True when they are the same value (see :func:`value_key`)."""
    return value_key(a) == value_key(b)


class Change(NamedTuple):
    """One change record: object ``obj``'s property ``prop`` becomes ``value``."""

    obj: str
    prop: str
    value: Value


@dataclass
class Action:
    """An observed primitive action with the change records it caused."""

    type: str
    args: tuple[Value, ...]
    changes: list[Change] = field(default_factory=list)
    pos: Pos | None = field(default=None, compare=False, repr=False)

    def __str__(self) -> str:
        return f"{self.type}({', '.join(_show(a) for a in self.args)})"


@dataclass
class Demo:
    """A demonstration: initial objects and the sequence of actions."""

    name: str
    title: str
    objects: dict[str, dict[str, Value]]
    actions: list[Action]
    filename: str = field(default="<string>", compare=False, repr=False)


def _show(v: Value) -> str:
    return repr(v) if isinstance(v, float) else str(v)


def environment_states(demo: Demo) -> list[dict[str, dict[str, Value]]]:
    """Take a Demo; return len(actions)+1 environment states (state t precedes action t)."""
    state = {obj: dict(props) for obj, props in demo.objects.items()}
    states = [state]
    for action in demo.actions:
        state = {obj: dict(props) for obj, props in state.items()}
        for change in action.changes:
            state.setdefault(change.obj, {})[change.prop] = change.value
        states.append(state)
    return states


# ---------------------------------------------------------------------------- parsing


class _Ctx:
    def __init__(self, filename: str, top: Any) -> None:
        self.filename = filename
        self.fallback = pos_of(top)

    def err(self, expr: Any, fld: str, message: str) -> FormatError:
        return error_at(expr, self.fallback, self.filename, fld, message)

    def value(self, x: Any, fld: str) -> Value:
        if isinstance(x, Symbol):
            self.unreserved(x, fld)
            return canonical_value(x.name)
        if isinstance(x, (Int, Float)) or (isinstance(x, (int, float)) and not isinstance(x, bool)):
            return canonical_value(float(x)) if isinstance(x, float) else int(x)
        kind = "a list" if isinstance(x, list) else "a string"
        raise self.err(x, fld, f"expected a symbol or a number, found {kind}")

    def symbol(self, x: Any, fld: str, what: str) -> str:
        if not isinstance(x, Symbol):
            raise self.err(x, fld, f"expected {what} (a symbol), found {_kind(x)}")
        self.unreserved(x, fld)
        return x.name

    def unreserved(self, x: Symbol, fld: str) -> None:
        """Refuse a name of the inference program's own (``<next>``, ``<end>`` ...): as a
        type it would take a timepoint table's entry, as a value it would be read as one
        of the markers the program prints or keeps."""
        problem = reserved_type_problem(x.name)
        if problem:
            raise self.err(x, fld, problem)


def _kind(x: Any) -> str:
    if isinstance(x, list):
        return "a list"
    if isinstance(x, str):
        return "a string"
    if isinstance(x, (int, float)):
        return "a number"
    return type(x).__name__


def collect_fields(
    ctx: _Ctx,
    forms: list[Any],
    allowed: tuple[str, ...],
    required: tuple[str, ...],
    owner: Any,
    owner_field: str,
) -> dict[str, SList]:
    """Take field forms ``(NAME ...)``; return NAME -> form, reporting missing/dupes."""
    found: dict[str, SList] = {}
    for i, form in enumerate(forms):
        if not isinstance(form, list) or not form or not isinstance(form[0], Symbol):
            raise ctx.err(form, f"{owner_field}[{i}]", "expected a field like (title ...)")
        name = form[0].name
        if name not in allowed:
            raise ctx.err(form[0], name, f"unknown field '{name}' (allowed: {', '.join(allowed)})")
        if name in found:
            first = pos_of(found[name])
            raise ctx.err(
                form[0],
                name,
                f"duplicate field '{name}'" + (f" (first at line {first.line})" if first else ""),
            )
        found[name] = form
    for name in required:
        if name not in found:
            raise ctx.err(owner, name, f"missing field '{name}'")
    return found


def parse_demo(text: str, filename: str = "<string>") -> Demo:
    """Take demo source text and a file name; return the validated Demo.

    Raises FormatError naming file:line:col and the field for any problem.
    """
    top = _top_form(text, filename)
    ctx = _Ctx(filename, top)
    if (
        not isinstance(top, list)
        or not top
        or not isinstance(top[0], Symbol)
        or top[0].name != "demo"
    ):
        raise ctx.err(top, "demo", "expected a form (demo NAME ...)")
    if len(top) < 2:
        raise ctx.err(top, "name", "missing demo name after 'demo'")
    name = ctx.symbol(top[1], "name", "the demo name")
    fields = collect_fields(
        ctx,
        list(top[2:]),
        ("title", "objects", "actions"),
        ("title", "objects", "actions"),
        top,
        "demo",
    )
    title = _title(ctx, fields["title"])
    objects = _objects(ctx, fields["objects"])
    actions = [
        _step(ctx, step, f"actions[{i}]", objects) for i, step in enumerate(fields["actions"][1:])
    ]
    return Demo(name, title, objects, actions, filename=filename)


def _top_form(text: str, filename: str) -> Any:
    """The one form of a demo file (reader errors become FormatErrors)."""
    try:
        forms = read_all(text, filename)
    except ReaderError as err:
        raise FormatError.from_reader(err) from err
    if len(forms) != 1:
        where = forms[1] if len(forms) > 1 else None
        raise error_at(
            where,
            Pos(filename, 1, 1),
            filename,
            "demo",
            f"expected exactly one (demo ...) form, found {len(forms)}",
        )
    return forms[0]


def _title(ctx: _Ctx, form: SList) -> str:
    """``(title "text")`` -> the text."""
    if len(form) != 2 or not isinstance(form[1], str) or isinstance(form[1], Symbol):
        raise ctx.err(form, "title", 'expected (title "text")')
    return str(form[1])


def _objects(ctx: _Ctx, form: SList) -> dict[str, dict[str, Value]]:
    """``(objects (OBJECT (PROPERTY VALUE) ...) ...)`` -> object -> property -> value."""
    objects: dict[str, dict[str, Value]] = {}
    for i, entry in enumerate(form[1:]):
        fld = f"objects[{i}]"
        if not isinstance(entry, list) or not entry:
            raise ctx.err(entry, fld, "expected (OBJECT (PROPERTY VALUE) ...)")
        obj = ctx.symbol(entry[0], fld, "an object id")
        if obj in LITERALS:
            raise ctx.err(entry[0], fld, f"'{obj}' is a literal value and cannot name an object")
        if obj in objects:
            raise ctx.err(entry[0], fld, f"duplicate object '{obj}'")
        props: dict[str, Value] = {}
        for j, pv in enumerate(entry[1:]):
            pfld = f"objects.{obj}[{j}]"
            if not isinstance(pv, list) or len(pv) != 2:
                raise ctx.err(pv, pfld, "expected (PROPERTY VALUE)")
            prop = ctx.symbol(pv[0], pfld, "a property name")
            if prop in props:
                raise ctx.err(pv[0], pfld, f"duplicate property '{prop}' of '{obj}'")
            props[prop] = ctx.value(pv[1], f"objects.{obj}.{prop}")
        objects[obj] = props
    return objects


def _step(ctx: _Ctx, step: Any, fld: str, objects: dict[str, dict[str, Value]]) -> Action:
    """``(step (ACTION ARG ...) (change OBJECT PROPERTY VALUE) ...)`` -> an Action whose
    arguments and changed objects are all declared in `objects`."""
    if (
        not isinstance(step, list)
        or len(step) < 2
        or not isinstance(step[0], Symbol)
        or step[0].name != "step"
    ):
        raise ctx.err(step, fld, "expected (step (ACTION ARG ...) (change ...) ...)")
    act = step[1]
    if not isinstance(act, list) or not act:
        raise ctx.err(act, f"{fld}.action", "expected (ACTION ARG ...)")
    atype = ctx.symbol(act[0], f"{fld}.action", "an action type")
    args: list[Value] = []
    for j, a in enumerate(act[1:]):
        v = ctx.value(a, f"{fld}.args[{j}]")
        if isinstance(v, str) and v not in LITERALS and v not in objects:
            raise ctx.err(a, f"{fld}.args[{j}]", f"unknown object '{v}' (not in objects)")
        args.append(v)
    changes: list[Change] = []
    for k, ch in enumerate(step[2:]):
        cfld = f"{fld}.changes[{k}]"
        if (
            not isinstance(ch, list)
            or len(ch) != 4
            or not isinstance(ch[0], Symbol)
            or ch[0].name != "change"
        ):
            raise ctx.err(ch, cfld, "expected (change OBJECT PROPERTY VALUE)")
        obj = ctx.symbol(ch[1], f"{cfld}.object", "an object id")
        if obj not in objects:
            raise ctx.err(ch[1], f"{cfld}.object", f"unknown object '{obj}' (not in objects)")
        prop = ctx.symbol(ch[2], f"{cfld}.property", "a property name")
        changes.append(Change(obj, prop, ctx.value(ch[3], f"{cfld}.value")))
    return Action(atype, tuple(args), changes, pos=pos_of(step))


def load_demo(path: str | Path) -> Demo:
    """Take a path to a ``.demo`` file; return the validated Demo."""
    p = Path(path)
    return parse_demo(p.read_text(encoding="utf-8"), str(p))


# ---------------------------------------------------------------------------- writing


def _atom_src(v: Value) -> str:
    return to_source(Symbol(v)) if isinstance(v, str) else to_source(v)


def format_demo(
    demo: Demo, header: list[str] | None = None, step_comments: dict[int, str] | None = None
) -> str:
    """Take a Demo (plus optional header comment lines and comments keyed by step index);
    return the demo file text, which parse_demo reads back to an equal Demo."""
    out: list[str] = []
    for line in header if header is not None else [demo.title]:
        out.append(f"; {line}".rstrip())
    out.append(f"(demo {_atom_src(demo.name)}")
    out.append(f"  (title {to_source(demo.title)})")
    if demo.objects:
        out.append("  (objects")
        for obj, props in demo.objects.items():
            inner = " ".join(f"({_atom_src(p)} {_atom_src(v)})" for p, v in props.items())
            out.append(f"    ({_atom_src(obj)}{' ' + inner if inner else ''})")
        out[-1] += ")"
    else:
        out.append("  (objects)")
    if demo.actions:
        out.append("  (actions")
        for i, a in enumerate(demo.actions):
            if step_comments and i in step_comments:
                out.append(f"    ; {step_comments[i]}")
            call = " ".join(_atom_src(x) for x in (a.type, *a.args))
            line = f"    (step ({call})"
            for c in a.changes:
                line += f" (change {_atom_src(c.obj)} {_atom_src(c.prop)} {_atom_src(c.value)})"
            out.append(line + ")")
        out[-1] += "))"
    else:
        out.append("  (actions))")
    return "\n".join(out) + "\n"


def write_demo(demo: Demo, path: str | Path, **kwargs: Any) -> None:
    """Take a Demo and a path; write the demo file (kwargs go to format_demo)."""
    Path(path).write_text(format_demo(demo, **kwargs), encoding="utf-8")
