"""HDDL (the hierarchical planning language of IPC 2020): domain, problem and plan readers.

What is read, and what is refused with a named error at its ``file:line:col``
(:class:`~neuroceril.formats.errors.FormatError`, never a traceback, never a silent drop):

* **domain** -- ``(define (domain NAME) ...)`` with ``:requirements`` (read, not
  enforced), ``:types`` (a hierarchy under ``object``), ``:constants``, ``:predicates``,
  ``:task``, ``:method`` (``:parameters :task :subtasks/:tasks/:ordered-subtasks/
  :ordered-tasks :ordering :constraints :precondition``) and ``:action``
  (``:parameters :precondition :effect``).  Conditions: atoms, ``=``, ``not``, ``and``,
  ``or``, ``forall`` and ``exists`` (which the importer grounds over the problem's
  objects); effects: atoms, ``(not ATOM)`` and ``and``.  Refused by name: ``imply``,
  ``when`` (conditional effects), ``forall`` in an effect, numeric fluents
  (``:functions``, ``increase`` ...), ``either`` types, durative actions, and any other
  keyword.
* **problem** -- ``(define (problem NAME) (:domain D) (:objects ...) (:htn ...) (:init
  ...) (:goal ...))``; ``:htn`` takes ``:parameters`` (only ``()``), the subtask forms
  above and ``:ordering``.
* **plan** -- the IPC 2020 plan format: ``==>``, one primitive action a line (``ID name
  arg ...``, the name and arguments optionally in parentheses), optionally ``root ID
  ...`` and decomposition lines (``ID task arg ... -> method ID ...``), then ``<==``.
  Lines before ``==>`` (a planner's log) are skipped.  The plan corpus of IPC 2020
  (``ipc-2020-plans``) writes a plan on one line instead -- ``name[a,b];name2[]`` after
  two lines naming the domain and problem files -- and that is read too.

Names are case-insensitive in HDDL: every name is read in lower case.  A subtask network
keeps its order as written, with ``order`` set from ``:ordered-subtasks`` or a total order
the ``:ordering`` constraints imply (``None``: the subtasks are unordered, no constraint;
a partial order that is neither is refused here, where it is written).

**Why a reader of our own, not unified-planning.**  The ``unified-planning`` package
(1.3.0 on the registry) reads HDDL into its own problem model.  Measured here (one core,
domain and problem of the IPC 2020 total-order set): its errors do carry a line and
column, but not the file, nor which field (an unknown predicate is ``Not able to handle:
(truck-is ?t ?from) found at line: 31, col 24 ...``), and its model keeps no source
positions, so the importer could not point at the method whose precondition the KB
cannot express; it accepts much that the KB cannot hold (numeric fluents, conditional
effects, ``forall``), each of which would still need a check and a named error of our
own on its model; it is slow to load and to read (importing it takes 4.8 s; Transport
pfile01 0.69 s against this reader's 0.007 s, Childsnack p01 0.55 s against 0.023 s,
Minecraft-Player p-003 with 6,689 facts 28.5 s against 0.44 s); and it weighs 246 MB
installed with what it pulls in (pyparsing, networkx, ConfigSpace and with it numpy and
scipy).  Its plan reader takes the ``(action arg ...)`` lines of a classical plan, not
the IPC 2020 hierarchical format with its decomposition, which is read here in about 120
lines.  So the project keeps its own reader, with no dependency, and names every error
``file:line:col: field: message`` like its other formats.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Union

from .errors import FormatError
from .reader import MAX_DEPTH, Pos, SList, Symbol

__all__ = [
    "Atom",
    "Formula",
    "Task",
    "Method",
    "Operator",
    "Domain",
    "Problem",
    "PlanStep",
    "Decomposition",
    "Plan",
    "read_hddl",
    "parse_domain",
    "parse_problem",
    "parse_plan",
    "load_domain",
    "load_problem",
    "load_plan",
    "ROOT_TYPE",
]

ROOT_TYPE = "object"

# HDDL names: letters, digits and - _ plus ?-variables and :keywords.  Anything else
# (a quote, a bracket, a non-ASCII letter) is a syntax error at its place.
_TOKEN = re.compile(
    r"(?P<nl>\n)|(?P<blank>[ \t\r\f\v]+)|(?P<comment>;[^\n]*)"
    r"|(?P<punct>[()])|(?P<name>[A-Za-z0-9_\-?:.<>=+*/!@]+)"
)


def _err(pos: Pos | None, fld: str, message: str, filename: str = "<string>") -> FormatError:
    if pos is None:
        return FormatError(message, filename, 1, 1, fld)
    return FormatError(message, pos.file, pos.line, pos.column, fld)


def read_hddl(text: str, filename: str = "<string>") -> list[Any]:
    """Take HDDL text (and its file name); return its s-expressions (``SList`` of
    ``Symbol``, names in lower case, each with its ``pos``).  Raises FormatError (field
    ``syntax``) for a character HDDL has no use for, a stray ``)``, an unclosed ``(`` or
    lists nested deeper than the project's readers take (reader.MAX_DEPTH, 256: what
    reads the expressions recurses; IPC 2020's deepest file nests 6)."""
    out: list[Any] = []
    stack: list[SList] = []
    i, n, line, start = 0, len(text), 1, 0
    while i < n:
        m = _TOKEN.match(text, i)
        if m is None:
            c = text[i]
            shown = c if c.isprintable() else repr(c)
            raise FormatError(
                f"unexpected character '{shown}'", filename, line, i - start + 1, "syntax"
            )
        kind = m.lastgroup
        if kind == "nl":
            i = start = i + 1
            line += 1
            continue
        if kind in ("blank", "comment"):
            i = m.end()
            continue
        pos = Pos(filename, line, i - start + 1)
        if kind == "punct":
            if text[i] == "(":
                if len(stack) >= MAX_DEPTH:
                    raise FormatError(
                        f"nesting deeper than {MAX_DEPTH} lists",
                        filename,
                        pos.line,
                        pos.column,
                        "syntax",
                    )
                lst = SList()
                lst.pos = pos
                stack.append(lst)
            else:
                if not stack:
                    raise FormatError("unexpected ')'", filename, pos.line, pos.column, "syntax")
                done = stack.pop()
                (stack[-1] if stack else out).append(done)
            i += 1
        else:
            s = Symbol(m.group().lower(), pos)
            (stack[-1] if stack else out).append(s)
            i = m.end()
    if stack:
        p = stack[-1].pos
        assert p is not None
        raise FormatError("unclosed '('", filename, p.line, p.column, "syntax")
    return out


# ---------------------------------------------------------------------------- model

Term = str  # a variable "?x" or a constant/object name


def is_var(t: Term) -> bool:
    """Take a term; return whether it is a variable (``?x``)."""
    return t.startswith("?")


@dataclass(frozen=True)
class Atom:
    """A predicate, task or action applied to terms: ``(name arg ...)``."""

    name: str
    args: tuple[Term, ...]
    pos: Pos | None = field(default=None, compare=False, repr=False)

    def __str__(self) -> str:
        return f"({' '.join((self.name, *self.args))})"


# A condition: ("atom", Atom) | ("=", Term, Term) | ("not", F) | ("and", [F]) | ("or", [F])
# | ("forall" or "exists", [(variable, type)], F), each tuple followed by its position as
# the last element.
Formula = tuple[Any, ...]


@dataclass
class Task:
    """A compound task declared with ``:task``."""

    name: str
    params: list[tuple[str, str]]  # (variable, type)
    pos: Pos | None = None


@dataclass
class Network:
    """A task network: subtasks (id, atom) in written order and their order."""

    subtasks: list[tuple[str, Atom]]
    order: list[int] | None  # indices in execution order; None: unordered
    constraints: Formula | None = None


@dataclass
class Method:
    """A method: how a compound task decomposes."""

    name: str
    params: dict[str, str]  # variable -> type
    task: Atom
    network: Network
    precondition: Formula | None
    pos: Pos | None = None


@dataclass
class Operator:
    """A primitive action: parameters, precondition, add and delete effects."""

    name: str
    params: list[tuple[str, str]]
    precondition: Formula | None
    adds: list[Atom]
    deletes: list[Atom]
    pos: Pos | None = None


@dataclass
class Domain:
    """An HDDL domain."""

    name: str
    types: dict[str, str | None]  # type -> parent (object -> None)
    constants: dict[str, str]
    predicates: dict[str, list[tuple[str, str]]]
    tasks: dict[str, Task]
    methods: list[Method]
    actions: dict[str, Operator]
    filename: str = "<string>"
    predicate_pos: dict[str, Pos | None] = field(default_factory=dict)

    def subtypes(self, t: str) -> set[str]:
        """Take a type; return it and every type below it."""
        out = {t}
        grew = True
        while grew:
            grew = False
            for s, parent in self.types.items():
                if parent in out and s not in out:
                    out.add(s)
                    grew = True
        return out

    def is_subtype(self, a: str, b: str) -> bool:
        """Take two types; return whether a is b or below it."""
        seen: set[str] = set()
        cur: str | None = a
        while cur is not None and cur not in seen:
            if cur == b:
                return True
            seen.add(cur)
            cur = self.types.get(cur)
        return b == ROOT_TYPE


@dataclass
class Problem:
    """An HDDL problem."""

    name: str
    domain: str
    objects: dict[str, str]
    htn: Network | None
    init: list[Atom]
    goal: Formula | None
    filename: str = "<string>"
    object_pos: dict[str, Pos | None] = field(default_factory=dict)
    # the :htn's parameters (variable -> type): root task arguments the problem leaves
    # open, which the plan instantiates
    htn_params: dict[str, str] = field(default_factory=dict)


@dataclass
class PlanStep:
    """A primitive action of a plan: its id in the plan file and the ground atom."""

    id: int
    atom: Atom


@dataclass
class Decomposition:
    """A decomposition line: compound task ``id`` ``atom`` by ``method`` into ``children``."""

    id: int
    atom: Atom
    method: str
    children: list[int]
    pos: Pos | None = None


@dataclass
class Plan:
    """A plan: primitive actions in order, and the decomposition where the file gives it."""

    steps: list[PlanStep]
    roots: list[int] | None
    decompositions: dict[int, Decomposition]
    filename: str = "<string>"
    roots_pos: Pos | None = None


# ---------------------------------------------------------------------------- helpers

Expr = Union[Symbol, SList]


def _is(x: Any, name: str) -> bool:
    return isinstance(x, Symbol) and x.name == name


def _name(x: Any, fld: str, what: str) -> str:
    if not isinstance(x, Symbol):
        raise _err(getattr(x, "pos", None), fld, f"expected {what} (a name), found a list")
    if x.name.startswith((":", "?")):
        raise _err(x.pos, fld, f"expected {what}, found '{x.name}'")
    return x.name


def _keyword_pairs(items: list[Any], fld: str, allowed: tuple[str, ...]) -> dict[str, Any]:
    """``:key value :key value ...`` -> key -> value (value a list or a name)."""
    out: dict[str, Any] = {}
    k = 0
    while k < len(items):
        key = items[k]
        if not isinstance(key, Symbol) or not key.name.startswith(":"):
            raise _err(getattr(key, "pos", None), fld, "expected a :keyword")
        if key.name not in allowed:
            raise _err(
                key.pos,
                f"{fld}.{key.name}",
                f"'{key.name}' is not supported here (supported: {', '.join(allowed)})",
            )
        if key.name in out:
            raise _err(key.pos, f"{fld}.{key.name}", f"duplicate '{key.name}'")
        if k + 1 >= len(items):
            raise _err(key.pos, f"{fld}.{key.name}", f"'{key.name}' has no value")
        out[key.name] = items[k + 1]
        k += 2
    return out


def _typed_list(form: Any, fld: str, variables: bool) -> list[tuple[str, str, Pos | None]]:
    """``a b - t c`` -> [(a, t), (b, t), (c, object)] with each name's position.

    ``variables``: the names must be ``?x`` (parameters) or must not be (objects)."""
    if not isinstance(form, list):
        raise _err(getattr(form, "pos", None), fld, "expected a list of typed names ( ... )")
    out: list[tuple[str, str, Pos | None]] = []
    pending: list[Symbol] = []
    k = 0
    while k < len(form):
        x = form[k]
        if _is(x, "-"):
            if not pending:
                raise _err(x.pos, fld, "'-' with no name before it")
            if k + 1 >= len(form):
                raise _err(x.pos, fld, "'-' with no type after it")
            t = form[k + 1]
            if isinstance(t, list):
                if t and _is(t[0], "either"):
                    raise _err(t.pos, fld, "'either' types are not supported")
                raise _err(t.pos, fld, "expected a type name after '-'")
            tname = _name(t, fld, "a type")
            out.extend((p.name, tname, p.pos) for p in pending)
            pending = []
            k += 2
            continue
        if not isinstance(x, Symbol):
            raise _err(x.pos, fld, "expected a name, found a list")
        if variables != is_var(x.name) or x.name.startswith(":"):
            want = "a variable ?name" if variables else "a name (not a ?variable)"
            raise _err(x.pos, fld, f"expected {want}, found '{x.name}'")
        pending.append(x)
        k += 1
    out.extend((p.name, ROOT_TYPE, p.pos) for p in pending)
    seen: dict[str, Pos | None] = {}
    for name, _, pos in out:
        if name in seen:
            raise _err(pos, fld, f"'{name}' is declared twice")
        seen[name] = pos
    return out


def _atom(x: Any, fld: str, what: str = "an atom (NAME ARG ...)") -> Atom:
    if not isinstance(x, list) or not x or not isinstance(x[0], Symbol):
        raise _err(getattr(x, "pos", None), fld, f"expected {what}")
    name = _name(x[0], fld, "a name")
    args = []
    for j, a in enumerate(x[1:]):
        if not isinstance(a, Symbol):
            raise _err(a.pos, f"{fld}.args[{j}]", "expected a name or ?variable, found a list")
        args.append(a.name)
    return Atom(name, tuple(args), x.pos)


_UNSUPPORTED_CONDITIONS = {
    "imply": "implications (imply) are not supported",
    "when": "conditional effects (when) are not supported",
    "<": "numeric comparisons are not supported (no numeric fluents)",
    ">": "numeric comparisons are not supported (no numeric fluents)",
    "<=": "numeric comparisons are not supported (no numeric fluents)",
    ">=": "numeric comparisons are not supported (no numeric fluents)",
    "increase": "numeric effects (increase) are not supported (no numeric fluents)",
    "decrease": "numeric effects (decrease) are not supported (no numeric fluents)",
    "assign": "numeric effects (assign) are not supported (no numeric fluents)",
    "scale-up": "numeric effects are not supported (no numeric fluents)",
    "scale-down": "numeric effects are not supported (no numeric fluents)",
}


def _condition(x: Any, fld: str) -> Formula | None:
    """A goal description: atoms, =, not, and, or.  ``()`` and ``(and)`` are None."""
    if not isinstance(x, list):
        raise _err(getattr(x, "pos", None), fld, "expected a condition ( ... )")
    if not x:
        return None
    head = x[0]
    if isinstance(head, Symbol) and head.name in _UNSUPPORTED_CONDITIONS:
        raise _err(head.pos, fld, _UNSUPPORTED_CONDITIONS[head.name])
    if _is(head, "forall") or _is(head, "exists"):
        # (forall (?x - t ...) C): the importer grounds it over the problem's objects
        if len(x) != 3:
            raise _err(x.pos, fld, f"'{head.name}' takes (VARIABLES) and one condition")
        qvars = [(v, t) for v, t, _ in _typed_list(x[1], f"{fld}.{head.name}", True)]
        inner = _condition(x[2], f"{fld}.{head.name}")
        if inner is None:
            return None
        return (head.name, qvars, inner, x.pos)
    if _is(head, "and") or _is(head, "or"):
        parts = [_condition(y, f"{fld}[{i}]") for i, y in enumerate(x[1:])]
        kept = [p for p in parts if p is not None]
        if _is(head, "and") and not kept:
            return None
        return (head.name, kept, x.pos)
    if _is(head, "not"):
        if len(x) != 2:
            raise _err(x.pos, fld, "'not' takes one condition")
        inner = _condition(x[1], f"{fld}.not")
        if inner is None:
            raise _err(x.pos, fld, "'not' of an empty condition")
        return ("not", inner, x.pos)
    if _is(head, "="):
        if len(x) != 3 or not all(isinstance(a, Symbol) for a in x[1:]):
            raise _err(x.pos, fld, "'=' takes two names or ?variables")
        return ("=", x[1].name, x[2].name, x.pos)
    return ("atom", _atom(x, fld), x.pos)


def _effect(x: Any, fld: str) -> tuple[list[Atom], list[Atom]]:
    """An effect: atoms (added), (not ATOM) (deleted), and; return (adds, deletes)."""
    if not isinstance(x, list):
        raise _err(getattr(x, "pos", None), fld, "expected an effect ( ... )")
    if not x:
        return [], []
    head = x[0]
    if isinstance(head, Symbol) and head.name in _UNSUPPORTED_CONDITIONS:
        raise _err(head.pos, fld, _UNSUPPORTED_CONDITIONS[head.name])
    if _is(head, "forall"):
        raise _err(head.pos, fld, "universal effects (forall) are not supported")
    if isinstance(head, Symbol) and head.name in ("or", "exists", "="):
        raise _err(head.pos, fld, f"'{head.name}' is not an effect")
    if _is(head, "and"):
        adds: list[Atom] = []
        dels: list[Atom] = []
        for i, y in enumerate(x[1:]):
            a, d = _effect(y, f"{fld}[{i}]")
            adds += a
            dels += d
        return adds, dels
    if _is(head, "not"):
        if len(x) != 2:
            raise _err(x.pos, fld, "'not' takes one atom")
        return [], [_atom(x[1], f"{fld}.not")]
    return [_atom(x, fld)], []


def _network(keys: dict[str, Any], fld: str) -> tuple[Network, list[tuple[str, Atom]]]:
    """The subtask network of a method or of a problem's :htn."""
    forms = [k for k in (":subtasks", ":tasks", ":ordered-subtasks", ":ordered-tasks") if k in keys]
    if len(forms) > 1:
        raise _err(keys[forms[1]].pos, f"{fld}.{forms[1]}", f"both {forms[0]} and {forms[1]}")
    subtasks: list[tuple[str, Atom]] = []
    ordered = bool(forms) and forms[0].startswith(":ordered")
    if forms:
        body = keys[forms[0]]
        sfld = f"{fld}.{forms[0]}"
        if not isinstance(body, list):
            raise _err(body.pos, sfld, "expected a list of subtasks")
        items = list(body[1:]) if body and _is(body[0], "and") else [body] if body else []
        for i, item in enumerate(items):
            ifld = f"{sfld}[{i}]"
            if (
                isinstance(item, list)
                and len(item) == 2
                and isinstance(item[0], Symbol)
                and isinstance(item[1], list)
            ):
                sid = _name(item[0], ifld, "a subtask id")
                atom = _atom(item[1], ifld, "a subtask (TASK ARG ...)")
            else:
                sid = f"_{i}"
                atom = _atom(item, ifld, "a subtask (TASK ARG ...) or (ID (TASK ARG ...))")
            if any(s == sid for s, _ in subtasks):
                raise _err(item.pos, ifld, f"duplicate subtask id '{sid}'")
            subtasks.append((sid, atom))
    order: list[int] | None = list(range(len(subtasks))) if ordered else None
    if ":ordering" in keys:
        ofld = f"{fld}.:ordering"
        pairs = _ordering(keys[":ordering"], ofld, [s for s, _ in subtasks])
        if pairs:
            if ordered:
                raise _err(keys[":ordering"].pos, ofld, "ordering constraints on :ordered-subtasks")
            order = _total_order(pairs, [s for s, _ in subtasks], keys[":ordering"].pos, ofld)
    if order is None and len(subtasks) < 2:
        order = list(range(len(subtasks)))
    cons = None
    if ":constraints" in keys:
        cons = _condition(keys[":constraints"], f"{fld}.:constraints")
    return Network(subtasks, order, cons), subtasks


def _ordering(x: Any, fld: str, ids: list[str]) -> list[tuple[int, int]]:
    if not isinstance(x, list):
        raise _err(x.pos, fld, "expected (and (< ID ID) ...)")
    items = list(x[1:]) if x and _is(x[0], "and") else [x] if x else []
    pairs = []
    for i, c in enumerate(items):
        if (
            not isinstance(c, list)
            or len(c) != 3
            or not isinstance(c[0], Symbol)
            or not all(isinstance(a, Symbol) for a in c[1:])
        ):
            raise _err(getattr(c, "pos", None), f"{fld}[{i}]", "expected (< ID ID)")
        if c[0].name not in ("<", ">"):
            raise _err(c[0].pos, f"{fld}[{i}]", f"unknown ordering '{c[0].name}' (only < and >)")
        ab = []
        for a in c[1:]:
            if a.name not in ids:
                raise _err(a.pos, f"{fld}[{i}]", f"unknown subtask id '{a.name}'")
            ab.append(ids.index(a.name))
        pairs.append((ab[0], ab[1]) if c[0].name == "<" else (ab[1], ab[0]))
    return pairs


def _total_order(
    pairs: list[tuple[int, int]], ids: list[str], pos: Pos | None, fld: str
) -> list[int]:
    """The one order the ``<`` pairs allow, or a named error: a cycle, or a partial order
    (two subtasks whose order no constraint fixes)."""
    n = len(ids)
    after = {i: set() for i in range(n)}
    indeg = [0] * n
    for a, b in set(pairs):
        after[a].add(b)
        indeg[b] += 1
    order: list[int] = []
    ready = [i for i in range(n) if indeg[i] == 0]
    while ready:
        if len(ready) > 1:
            raise _err(
                pos,
                fld,
                f"partial order: no constraint orders {ids[ready[0]]} and {ids[ready[1]]} "
                "(only total orders and unordered networks are supported)",
            )
        i = ready.pop()
        order.append(i)
        for j in sorted(after[i]):
            indeg[j] -= 1
            if indeg[j] == 0:
                ready.append(j)
    if len(order) < n:
        raise _err(pos, fld, "the ordering constraints form a cycle")
    return order


def _define(forms: list[Any], filename: str, what: str) -> tuple[str, list[Any], Any]:
    if not forms:
        raise FormatError(f"empty file: expected (define ({what} NAME) ...)", filename, 1, 1, what)
    if len(forms) > 1:
        p = forms[1].pos
        raise _err(p, what, f"expected one (define ...) form, found {len(forms)}")
    top = forms[0]
    if (
        not isinstance(top, list)
        or len(top) < 2
        or not _is(top[0], "define")
        or not isinstance(top[1], list)
        or len(top[1]) != 2
        or not _is(top[1][0], what)
    ):
        raise _err(getattr(top, "pos", None), what, f"expected (define ({what} NAME) ...)")
    return _name(top[1][1], what, f"the {what} name"), list(top[2:]), top


def _sections(body: list[Any], fld: str) -> list[tuple[str, SList]]:
    out = []
    for i, sec in enumerate(body):
        if not isinstance(sec, list) or not sec or not isinstance(sec[0], Symbol):
            raise _err(getattr(sec, "pos", None), f"{fld}[{i}]", "expected a section (:NAME ...)")
        out.append((sec[0].name, sec))
    return out


_UNSUPPORTED_SECTIONS = {
    ":functions": "numeric fluents (:functions) are not supported",
    ":durative-action": "durative actions are not supported",
    ":derived": "derived predicates (:derived) are not supported",
    ":constraints": "state trajectory constraints are not supported",
    ":metric": "plan metrics (:metric) are not supported",
}


# ---------------------------------------------------------------------------- domain


def parse_domain(text: str, filename: str = "<string>") -> Domain:
    """Take HDDL domain text and its file name; return the Domain (FormatError naming
    file:line:col and the field for anything wrong or unsupported)."""
    name, body, _ = _define(read_hddl(text, filename), filename, "domain")
    d = Domain(name, {ROOT_TYPE: None}, {}, {}, {}, [], {}, filename=filename)
    method_forms: list[SList] = []
    for key, sec in _sections(body, "domain"):
        fld = f"domain.{key}"
        if key in _UNSUPPORTED_SECTIONS:
            raise _err(sec[0].pos, fld, _UNSUPPORTED_SECTIONS[key])
        if key == ":requirements":
            continue
        if key == ":types":
            for t, parent, _ in _typed_list(list(sec[1:]), fld, variables=False):
                if t == ROOT_TYPE:
                    continue
                d.types[t] = parent
            for parent in list(d.types.values()):
                if parent is not None and parent not in d.types:
                    d.types[parent] = ROOT_TYPE
            for t in d.types:
                seen = set()
                cur: str | None = t
                while cur is not None:
                    if cur in seen:
                        raise _err(sec.pos, fld, f"type '{t}' is its own ancestor")
                    seen.add(cur)
                    cur = d.types.get(cur)
        elif key == ":constants":
            for c, t, pos in _typed_list(list(sec[1:]), fld, variables=False):
                _known_type(d, t, pos, fld)
                d.constants[c] = t
        elif key == ":predicates":
            for i, p in enumerate(sec[1:]):
                pfld = f"{fld}[{i}]"
                if not isinstance(p, list) or not p:
                    raise _err(getattr(p, "pos", None), pfld, "expected (NAME ?x - type ...)")
                pname = _name(p[0], pfld, "a predicate name")
                if pname in d.predicates:
                    raise _err(p[0].pos, pfld, f"predicate '{pname}' is declared twice")
                params = _typed_list(list(p[1:]), pfld, variables=True)
                for _, t, pos in params:
                    _known_type(d, t, pos, pfld)
                d.predicates[pname] = [(v, t) for v, t, _ in params]
                d.predicate_pos[pname] = p.pos
        elif key == ":task":
            tname = _name(sec[1] if len(sec) > 1 else sec, fld, "a task name")
            tfld = f"domain.tasks.{tname}"
            keys = _keyword_pairs(list(sec[2:]), tfld, (":parameters",))
            params = _typed_list(keys.get(":parameters", SList()), f"{tfld}.:parameters", True)
            for _, t, pos in params:
                _known_type(d, t, pos, tfld)
            if tname in d.tasks:
                raise _err(sec[1].pos, tfld, f"task '{tname}' is declared twice")
            d.tasks[tname] = Task(tname, [(v, t) for v, t, _ in params], sec.pos)
        elif key == ":method":
            method_forms.append(sec)
        elif key == ":action":
            op = _operator(d, sec)
            if op.name in d.actions:
                raise _err(sec[1].pos, f"domain.actions.{op.name}", "action declared twice")
            d.actions[op.name] = op
        else:
            raise _err(sec[0].pos, fld, f"unknown or unsupported section '{key}'")
    for name_ in d.tasks:
        if name_ in d.actions:
            raise _err(d.tasks[name_].pos, f"domain.tasks.{name_}", "a task and an action share it")
    for sec in method_forms:
        d.methods.append(_method(d, sec))
    for op in d.actions.values():
        _check_operator(d, op)
    return d


def _known_type(d: Domain, t: str, pos: Pos | None, fld: str) -> None:
    if t not in d.types:
        raise _err(pos, fld, f"unknown type '{t}' (declared: {', '.join(sorted(d.types))})")


def _operator(d: Domain, sec: SList) -> Operator:
    aname = _name(sec[1] if len(sec) > 1 else sec, "domain.:action", "an action name")
    fld = f"domain.actions.{aname}"
    keys = _keyword_pairs(list(sec[2:]), fld, (":parameters", ":precondition", ":effect"))
    params = _typed_list(keys.get(":parameters", SList()), f"{fld}.:parameters", True)
    for _, t, pos in params:
        _known_type(d, t, pos, fld)
    pre = (
        _condition(keys[":precondition"], f"{fld}.:precondition")
        if ":precondition" in keys
        else None
    )
    adds, dels = _effect(keys[":effect"], f"{fld}.:effect") if ":effect" in keys else ([], [])
    return Operator(aname, [(v, t) for v, t, _ in params], pre, adds, dels, sec.pos)


def _check_atom(
    d: Domain, a: Atom, scope: dict[str, str], fld: str, kinds: tuple[str, ...]
) -> list[tuple[str, str]]:
    """Check an atom's name (a predicate / task / action, as `kinds` allows), arity and
    terms (variables or objects of `scope`, constants of the domain); return its
    declared parameters."""
    if "predicate" in kinds and a.name in d.predicates:
        params = d.predicates[a.name]
    elif "task" in kinds and a.name in d.tasks:
        params = d.tasks[a.name].params
    elif "action" in kinds and a.name in d.actions:
        params = d.actions[a.name].params
    else:
        what = " or ".join(kinds)
        raise _err(a.pos, fld, f"unknown {what} '{a.name}'")
    if len(params) != len(a.args):
        raise _err(a.pos, fld, f"'{a.name}' takes {len(params)} argument(s), got {len(a.args)}")
    for j, t in enumerate(a.args):
        if is_var(t):
            if t not in scope:
                raise _err(a.pos, f"{fld}.args[{j}]", f"unknown variable '{t}' (not a parameter)")
        elif t not in d.constants and t not in scope:
            raise _err(a.pos, f"{fld}.args[{j}]", f"unknown constant '{t}'")
    return params


def _check_formula(d: Domain, f: Formula | None, scope: dict[str, str], fld: str) -> None:
    if f is None:
        return
    if f[0] == "atom":
        _check_atom(d, f[1], scope, fld, ("predicate",))
    elif f[0] == "=":
        for t in f[1:3]:
            if is_var(t) and t not in scope:
                raise _err(f[3], fld, f"unknown variable '{t}' (not a parameter)")
    elif f[0] == "not":
        _check_formula(d, f[1], scope, fld)
    elif f[0] in ("forall", "exists"):
        for _, t in f[1]:
            _known_type(d, t, f[3], fld)
        _check_formula(d, f[2], {**scope, **dict(f[1])}, fld)
    else:
        for g in f[1]:
            _check_formula(d, g, scope, fld)


def _check_operator(d: Domain, op: Operator) -> None:
    fld = f"domain.actions.{op.name}"
    scope = dict(op.params)
    _check_formula(d, op.precondition, scope, f"{fld}.:precondition")
    for a in op.adds + op.deletes:
        _check_atom(d, a, scope, f"{fld}.:effect", ("predicate",))


def _method(d: Domain, sec: SList) -> Method:
    mname = _name(sec[1] if len(sec) > 1 else sec, "domain.:method", "a method name")
    fld = f"domain.methods.{mname}"
    allowed = (
        ":parameters",
        ":task",
        ":subtasks",
        ":tasks",
        ":ordered-subtasks",
        ":ordered-tasks",
        ":ordering",
        ":constraints",
        ":precondition",
    )
    keys = _keyword_pairs(list(sec[2:]), fld, allowed)
    params = _typed_list(keys.get(":parameters", SList()), f"{fld}.:parameters", True)
    for _, t, pos in params:
        _known_type(d, t, pos, fld)
    scope = {v: t for v, t, _ in params}
    if ":task" not in keys:
        raise _err(sec.pos, f"{fld}.:task", "missing :task")
    task = _atom(keys[":task"], f"{fld}.:task")
    if task.name not in d.tasks:
        raise _err(task.pos, f"{fld}.:task", f"unknown task '{task.name}'")
    _check_atom(d, task, scope, f"{fld}.:task", ("task",))
    net, subtasks = _network(keys, fld)
    for i, (_, a) in enumerate(subtasks):
        _check_atom(d, a, scope, f"{fld}.subtasks[{i}]", ("task", "action"))
    pre = None
    if ":precondition" in keys:
        pre = _condition(keys[":precondition"], f"{fld}.:precondition")
        _check_formula(d, pre, scope, f"{fld}.:precondition")
    _check_formula(d, net.constraints, scope, f"{fld}.:constraints")
    return Method(mname, scope, task, net, pre, sec.pos)


def load_domain(path: str | Path) -> Domain:
    """Take a path to an HDDL domain file; return the Domain."""
    p = Path(path)
    return parse_domain(p.read_text(encoding="utf-8"), str(p))


# ---------------------------------------------------------------------------- problem


def parse_problem(text: str, domain: Domain, filename: str = "<string>") -> Problem:
    """Take HDDL problem text, its domain and file name; return the Problem (checked
    against the domain: known objects, predicates, tasks and arities)."""
    name, body, _ = _define(read_hddl(text, filename), filename, "problem")
    prob = Problem(name, "", {}, None, [], None, filename=filename)
    for key, sec in _sections(body, "problem"):
        fld = f"problem.{key}"
        if key in _UNSUPPORTED_SECTIONS:
            raise _err(sec[0].pos, fld, _UNSUPPORTED_SECTIONS[key])
        if key == ":domain":
            prob.domain = _name(sec[1] if len(sec) > 1 else sec, fld, "the domain name")
            if prob.domain != domain.name:
                raise _err(
                    sec[1].pos,
                    fld,
                    f"the problem is for domain '{prob.domain}', not '{domain.name}'",
                )
        elif key == ":requirements":
            continue
        elif key == ":objects":
            for o, t, pos in _typed_list(list(sec[1:]), fld, variables=False):
                _known_type(domain, t, pos, fld)
                if o in domain.constants:
                    raise _err(pos, fld, f"'{o}' is a constant of the domain already")
                prob.objects[o] = t
                prob.object_pos[o] = pos
        elif key == ":htn":
            keys = _keyword_pairs(
                list(sec[1:]),
                fld,
                (
                    ":parameters",
                    ":subtasks",
                    ":tasks",
                    ":ordered-subtasks",
                    ":ordered-tasks",
                    ":ordering",
                    ":constraints",
                ),
            )
            if ":parameters" in keys:
                for v, t, pos in _typed_list(keys[":parameters"], f"{fld}.:parameters", True):
                    _known_type(domain, t, pos, f"{fld}.:parameters")
                    prob.htn_params[v] = t
            net, _ = _network(keys, fld)
            prob.htn = net
        elif key == ":init":
            for i, a in enumerate(sec[1:]):
                if isinstance(a, list) and a and _is(a[0], "="):
                    raise _err(a.pos, f"{fld}[{i}]", "numeric fluents are not supported")
                prob.init.append(_atom(a, f"{fld}[{i}]"))
        elif key == ":goal":
            prob.goal = _condition(sec[1] if len(sec) > 1 else SList(), fld)
        else:
            raise _err(sec[0].pos, fld, f"unknown or unsupported section '{key}'")
    scope = {**domain.constants, **prob.objects}
    for i, a in enumerate(prob.init):
        _check_atom(domain, a, scope, f"problem.:init[{i}]", ("predicate",))
        for t in a.args:
            if is_var(t):
                raise _err(a.pos, f"problem.:init[{i}]", f"variable '{t}' in :init")
    if prob.htn is not None:
        htn_scope = {**scope, **prob.htn_params}
        for i, (_, a) in enumerate(prob.htn.subtasks):
            _check_atom(domain, a, htn_scope, f"problem.:htn.subtasks[{i}]", ("task", "action"))
    _check_formula(domain, prob.goal, scope, "problem.:goal")
    return prob


def load_problem(path: str | Path, domain: Domain) -> Problem:
    """Take a path to an HDDL problem file and its Domain; return the Problem."""
    p = Path(path)
    return parse_problem(p.read_text(encoding="utf-8"), domain, str(p))


# ---------------------------------------------------------------------------- plan

_WORD = re.compile(r"[^\s()]+|[()]")


def _words(line: str, lineno: int, filename: str) -> list[tuple[str, Pos]]:
    return [(m.group(), Pos(filename, lineno, m.start() + 1)) for m in _WORD.finditer(line)]


def _plan_atom(words: list[tuple[str, Pos]], fld: str, pos: Pos) -> Atom:
    """``name arg ...`` or ``(name arg ...)`` -> an Atom."""
    if words and words[0][0] == "(":
        if words[-1][0] != ")":
            raise _err(words[0][1], fld, "unclosed '('")
        words = words[1:-1]
    if not words:
        raise _err(pos, fld, "expected a task or action name")
    for w, p in words:
        if w in ("(", ")"):
            raise _err(p, fld, f"unexpected '{w}'")
    return Atom(words[0][0].lower(), tuple(w.lower() for w, _ in words[1:]), words[0][1])


def _plan_id(word: str, pos: Pos, fld: str) -> int:
    if not word.isdigit():
        raise _err(pos, fld, f"expected a step id (a number), found '{word}'")
    return int(word)


def parse_plan(text: str, filename: str = "<string>") -> Plan:
    """Take a plan in the IPC 2020 format (or the plan corpus' one-line format) and its
    file name; return the Plan.  Checks the format only (ids unique, children and roots
    known); whether it fits the domain is the importer's check."""
    lines = text.splitlines()
    begin = next((i for i, ln in enumerate(lines) if ln.strip() == "==>"), None)
    if begin is None:
        corpus = _corpus_plan(lines, filename)
        if corpus is not None:
            return corpus
        raise FormatError(
            "no '==>' line: not a plan in the IPC 2020 format", filename, 1, 1, "plan"
        )
    plan = Plan([], None, {}, filename=filename)
    ids: dict[int, Pos] = {}
    ended = False
    for i in range(begin + 1, len(lines)):
        lineno = i + 1
        raw = lines[i].split(";", 1)[0]
        if raw.strip() == "<==":
            ended = True
            break
        words = _words(raw, lineno, filename)
        if not words:
            continue
        fld = f"plan.line[{lineno}]"
        head, hpos = words[0]
        if head.lower() == "root":
            if plan.roots is not None:
                raise _err(hpos, fld, "a second 'root' line")
            plan.roots = [_plan_id(w, p, fld) for w, p in words[1:]]
            plan.roots_pos = hpos
            continue
        sid = _plan_id(head, hpos, fld)
        if sid in ids:
            raise _err(hpos, fld, f"step id {sid} is used twice (first on line {ids[sid].line})")
        ids[sid] = hpos
        arrow = next((k for k, (w, _) in enumerate(words) if w == "->"), None)
        if arrow is None:
            if plan.roots is not None:
                raise _err(hpos, fld, "a primitive action after the 'root' line")
            plan.steps.append(PlanStep(sid, _plan_atom(words[1:], fld, hpos)))
            continue
        if arrow + 1 >= len(words):
            raise _err(words[arrow][1], fld, "'->' with no method after it")
        atom = _plan_atom(words[1:arrow], fld, hpos)
        method = words[arrow + 1][0].lower()
        kids = [_plan_id(w, p, fld) for w, p in words[arrow + 2 :]]
        plan.decompositions[sid] = Decomposition(sid, atom, method, kids, hpos)
    if not ended:
        raise FormatError("no '<==' line after the plan", filename, len(lines) or 1, 1, "plan")
    for dec in plan.decompositions.values():
        for k in dec.children:
            if k not in ids:
                raise _err(
                    dec.pos, f"plan.line[{dec.pos.line if dec.pos else 0}]", f"unknown step id {k}"
                )
    if plan.roots is not None:
        for r in plan.roots:
            if r not in plan.decompositions:
                raise _err(plan.roots_pos, "plan.root", f"root {r} is not a decomposition line")
    elif plan.decompositions:
        first = next(iter(plan.decompositions.values()))
        raise _err(first.pos, "plan.root", "decomposition lines without a 'root' line")
    return plan


_CORPUS_ACTION = re.compile(r"([^\[\];]+)\[([^\]]*)\]")


def _corpus_plan(lines: list[str], filename: str) -> Plan | None:
    """The plan corpus' format: domain file, problem file, ``a[x,y];b[]``; None if not."""
    if len(lines) < 3 or not lines[2].strip() or "[" not in lines[2]:
        return None
    plan = Plan([], None, {}, filename=filename)
    text = lines[2]
    k = 0
    for i, part in enumerate(text.split(";")):
        col = k + 1 + (len(part) - len(part.lstrip()))
        k += len(part) + 1
        part = part.strip()
        if not part:
            continue
        m = _CORPUS_ACTION.fullmatch(part)
        if m is None:
            raise FormatError("expected name[arg,...]", filename, 3, col, f"plan.actions[{i}]")
        args = tuple(a.strip().lower() for a in m.group(2).split(",") if a.strip())
        plan.steps.append(
            PlanStep(i, Atom(m.group(1).strip().lower(), args, Pos(filename, 3, col)))
        )
    return plan


def load_plan(path: str | Path) -> Plan:
    """Take a path to a plan file; return the Plan."""
    p = Path(path)
    return parse_plan(p.read_text(encoding="utf-8"), str(p))
