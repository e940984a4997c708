"""Knowledge-base files (``*.kb``): cause-effect schemas with constraints.

A KB file is a sequence of schema forms (see ``kb/README.md``)::

    (schema (CAUSE PARAM ...)
      (effect (TYPE PARAM ...) [CONSTRAINT])
      (unordered (effect ...) (effect ...) ...)   ; effects that may occur in any order
      ...)

An ``(unordered EFFECT ...)`` group (at least two effects, anywhere in the effect list,
not nested) lets its effects occur in any order; ungrouped effects keep their place.
``Schema.effects`` lists every effect in written order (the groups flattened),
``Schema.groups`` the effect indices of each group and ``Schema.orders()`` every
admissible order (at most :data:`MAX_ORDERS` per schema, checked when the KB loads).

Parameters are variables (symbols); a name repeated anywhere in a schema must unify with
a single value.  Every cause parameter must occur in some effect or be found from the
world: ``(find VAR KIND ...)``, written before the effects, makes VAR (bound by no effect)
one of the objects whose ``identity`` is one of the KINDs at the start of the intention,
for which every constraint holds -- each such value of a cause parameter is a hypothesis
of its own, and a variable only the constraints use needs one (``Schema.finds``).
A constraint is an expression of the small constraint language below; it may use the
schema's variables and the constants ``NIL``, ``true`` and ``false`` (``nil`` is another
spelling of ``NIL``: the parser reads it, quoted or not, as ``NIL``); it is evaluated
(by :mod:`neuroceril.inference.baseline`) against the environment at the start time of
the hypothesis, after all effects have been matched.

=========================  =================================================
``'x`` / ``(quote x)``     the symbol (or number) x
``(eq A B)``               true iff A and B are the same value
``(not A)``                true iff A is false (``NIL`` or ``false``)
``(and A ...)``            all true (short-circuit); ``(and)`` is true
``(or A ...)``             first true value, else ``NIL``; ``(or)`` is ``NIL``
``(try A [B])``            A, or B (default ``NIL``) if A reads a missing
                           object or property
``(prop OBJ 'PROP)``       property PROP of object OBJ in the environment
=========================  =================================================
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import FormatError, error_at
from .reader import Float, Int, Pos, ReaderError, Symbol, is_symbol, pos_of, read_all, to_source

__all__ = [
    "OPERATORS",
    "CONSTANTS",
    "Effect",
    "Schema",
    "KB",
    "parse_kb",
    "load_kb",
    "format_kb",
    "write_kb",
    "constraint_variables",
    "constraint_depth",
    "MAX_CONSTRAINT_DEPTH",
    "MAX_ORDERS",
    "RESERVED_TYPES",
    "reserved_type_problem",
    "schema_cycles",
]

# operator -> (min args, max args or None)
OPERATORS: dict[str, tuple[int, int | None]] = {
    "quote": (1, 1),
    "eq": (2, 2),
    "not": (1, 1),
    "and": (0, None),
    "or": (0, None),
    "try": (1, 2),
    "prop": (2, 2),
}
CONSTANTS = frozenset({"NIL", "nil", "true", "false"})
# The deepest nesting of lists a constraint may have. The machine evaluates a nested
# expression on its stack (lisp/ceril.lisp's tests run some frames deep already); the
# parser and the baseline walk it iteratively or within this depth, so a deeper
# constraint is a load-time error, never a RecursionError or a stack overflow.
MAX_CONSTRAINT_DEPTH = 256
# Names the inference program keeps in a timepoint's table next to the hypotheses it
# keeps there by type (lisp/ceril.lisp, paper section): no type may take one.
RESERVED_TYPES = frozenset({"<next>", "<best>", "<from>", "<len>", "<shown>"})


def reserved_type_problem(name: str) -> str | None:
    """Take the name of an action or intention type; return why it cannot be one, or
    None. Besides RESERVED_TYPES, every name written ``<...>`` is refused: the inference
    program prints such markers (``<in>``, ``<end>`` ...) between the heads it prints and
    keeps ``<absent>`` in its histories, so a type of that form would be misread. The KB
    reader and the demo reader both ask this."""
    if name in RESERVED_TYPES or (len(name) >= 2 and name[0] == "<" and name[-1] == ">"):
        return (
            f"'{name}' is a name the inference program reserves (names written <...> are its own)"
        )
    return None


# The most admissible orders of its effects a schema may have (6! = one group of six).
# Every order is a path the inference program and the baseline may follow, so a schema
# with more is refused when the KB loads rather than making inference slow without limit.
MAX_ORDERS = 720


@dataclass
class Effect:
    """One effect of a schema: an action/intention pattern and an optional constraint.

    ``constraint`` is the reader expression (Symbols, numbers, lists) or None.
    """

    type: str
    params: tuple[str, ...]
    constraint: Any | None = None
    pos: Pos | None = field(default=None, compare=False, repr=False)


@dataclass
class Schema:
    """A cause-effect schema: the cause (intention type and params) and its effects.

    ``effects`` are in written order (unordered groups flattened in place); ``groups``
    holds, for each ``(unordered ...)`` group, the tuple of its effect indices (contiguous,
    at least two). A schema without groups has one order, the written one.
    """

    type: str
    params: tuple[str, ...]
    effects: tuple[Effect, ...]
    groups: tuple[tuple[int, ...], ...] = ()
    pos: Pos | None = field(default=None, compare=False, repr=False)
    # variables found from the world: (variable, the kinds its value may have), in the
    # order written; bound by no effect (kb/README.md, "Variables found from the world")
    finds: tuple[tuple[str, tuple[str, ...]], ...] = ()

    def found(self) -> dict[str, tuple[str, ...]]:
        """Return variable -> kinds of the variables found from the world."""
        return dict(self.finds)

    def __post_init__(self) -> None:
        # a programmatic Schema must obey what parse_kb enforces: orders() relies on it
        last = -1
        for g in self.groups:
            if len(g) < 2 or list(g) != list(range(g[0], g[0] + len(g))) or g[0] <= last:
                raise ValueError(
                    f"schema '{self.type}': groups must be ascending runs of >= 2 "
                    f"consecutive effect indices, in order and disjoint; got {self.groups}"
                )
            last = g[-1]
        if self.groups and last >= len(self.effects):
            raise ValueError(f"schema '{self.type}': group index {last} out of range")

    def order_count(self) -> int:
        """Return the number of admissible orders (the product of the groups' factorials)."""
        return math.prod(math.factorial(len(g)) for g in self.groups)

    def orders(self) -> list[tuple[int, ...]]:
        """Return every admissible order of the effect indices: the written order first,
        then the others in lexicographic order of the index tuples. Each unordered group
        may be permuted within its places; ungrouped effects keep theirs."""
        base = tuple(range(len(self.effects)))
        if not self.groups:
            return [base]
        out = []
        for perms in itertools.product(*(itertools.permutations(g) for g in self.groups)):
            order = list(base)
            for g, perm in zip(self.groups, perms):
                order[g[0] : g[-1] + 1] = perm
            out.append(tuple(order))
        out.sort()  # the written order is the smallest tuple, so it comes first
        return out

    def __str__(self) -> str:
        starts = {g[0]: g for g in self.groups}
        parts: list[str] = []
        k = 0
        while k < len(self.effects):
            g = starts.get(k, (k,))
            text = ", ".join(_effect_label(self.effects[j]) for j in g)
            parts.append(f"{{{text}}}" if len(g) > 1 else text)
            k = g[-1] + 1
        return f"{self.type}({', '.join(self.params)}) -> {', '.join(parts)}"


def _effect_label(e: Effect) -> str:
    return f"{e.type}({', '.join(e.params)})"


@dataclass
class KB:
    """A knowledge base: schemas in file order plus the first-effect index."""

    schemas: list[Schema]
    filename: str = field(default="<string>", compare=False, repr=False)

    @property
    def index(self) -> dict[str, list[Schema]]:
        """Return type -> schemas that can begin with an effect of that type, i.e. whose
        first effect in some admissible order has it (file order, each schema once per
        type). Without unordered groups: the schemas whose FIRST effect has that type."""
        idx: dict[str, list[Schema]] = {}
        for s in self.schemas:
            first = s.groups[0] if s.groups and s.groups[0][0] == 0 else (0,)
            for t in dict.fromkeys(s.effects[k].type for k in first):
                idx.setdefault(t, []).append(s)
        return idx

    def cause_types(self) -> set[str]:
        """Return the set of intention types some schema can infer."""
        return {s.type for s in self.schemas}


def constraint_variables(expr: Any) -> set[str]:
    """Take a constraint expression; return the variable names it reads (not quoted)."""
    out: set[str] = set()
    todo = [expr]
    while todo:  # iterative: a constraint may nest deeply
        x = todo.pop()
        if isinstance(x, Symbol):
            if x.name not in CONSTANTS:
                out.add(x.name)
        elif isinstance(x, list) and x:
            if is_symbol(x[0], "quote"):
                continue
            todo.extend(x[1:])
    return out


def constraint_depth(expr: Any) -> int:
    """Take a constraint expression; return how deep its lists nest (an atom 0, ``(eq a
    b)`` 1). Iterative, so any depth is measured."""
    deepest = 0
    todo = [(expr, 1)]
    while todo:
        x, d = todo.pop()
        if isinstance(x, list) and x:
            deepest = max(deepest, d)
            todo.extend((y, d + 1) for y in x)
    return deepest


def schema_cycles(kb: KB) -> list[list[str]]:
    """Take a KB; return its cycles of one-effect schemas (each a list of types, A
    explained by B ... explained by A), in which an intention may explain an intention
    of its own type over the same actions. The inference program and the baseline both
    end on such a KB (an intention already on the chain below is not inferred again);
    this names them, e.g. for a warning."""
    graph: dict[str, set[str]] = {}
    for s in kb.schemas:
        if len(s.effects) == 1:
            graph.setdefault(s.effects[0].type, set()).add(s.type)
    cycles: list[list[str]] = []
    seen: set[frozenset[str]] = set()
    for root in sorted(graph):
        stack = [(root, [root])]
        while stack:
            node, path = stack.pop()
            for nxt in sorted(graph.get(node, ())):
                if nxt == root:
                    key = frozenset(path)
                    if key not in seen:
                        seen.add(key)
                        cycles.append(path[::-1])
                elif nxt not in path and nxt > root:
                    stack.append((nxt, path + [nxt]))
    return cycles


class _Ctx:
    def __init__(self, filename: str) -> None:
        self.filename = filename

    def err(self, expr: Any, fallback: Any, fld: str, message: str) -> FormatError:
        return error_at(expr, pos_of(fallback), self.filename, fld, message)


def _check_constraint(ctx: _Ctx, x: Any, bound: set[str], fld: str, owner: Any) -> None:
    if isinstance(x, Symbol):
        if x.name == "nil":  # another spelling of NIL: one meaning everywhere
            x.name = "NIL"
        if x.name not in CONSTANTS and x.name not in bound:
            raise ctx.err(
                x,
                owner,
                fld,
                f"unbound variable '{x.name}' (bound: "
                f"{', '.join(sorted(bound)) or 'none'}; quote it for a symbol)",
            )
        return
    if isinstance(x, str):
        raise ctx.err(
            x,
            owner,
            fld,
            "string literals are not part of the constraint language; quote a symbol instead",
        )
    if isinstance(x, (Int, Float)) or (isinstance(x, (int, float)) and not isinstance(x, bool)):
        return
    if not isinstance(x, list) or not x:
        raise ctx.err(x, owner, fld, "empty list in constraint")
    op = x[0]
    if not isinstance(op, Symbol) or op.name not in OPERATORS:
        shown = to_source(op) if isinstance(op, (Symbol, int, float, str)) else "a list"
        raise ctx.err(op, x, fld, f"unknown operator '{shown}' (allowed: {', '.join(OPERATORS)})")
    lo, hi = OPERATORS[op.name]
    n = len(x) - 1
    if n < lo or (hi is not None and n > hi):
        want = str(lo) if lo == hi else (f"{lo}..{hi}" if hi is not None else f">= {lo}")
        raise ctx.err(x, owner, fld, f"'{op.name}' takes {want} argument(s), got {n}")
    if op.name == "quote":
        q = x[1]
        if isinstance(q, list) or (isinstance(q, str) and not isinstance(q, Symbol)):
            raise ctx.err(q, x, fld, "only symbols and numbers may be quoted")
        if isinstance(q, Symbol) and q.name == "nil":
            q.name = "NIL"
        return
    for y in x[1:]:
        _check_constraint(ctx, y, bound, fld, x)


def _params(ctx: _Ctx, form: Any, owner: Any, fld: str, what: str) -> tuple[str, tuple[str, ...]]:
    if not isinstance(form, list) or not form:
        raise ctx.err(form, owner, fld, f"expected ({what} PARAM ...)")
    if not isinstance(form[0], Symbol):
        raise ctx.err(form[0], form, fld, f"expected a {what} name (a symbol)")
    reserved = reserved_type_problem(form[0].name)
    if reserved:
        raise ctx.err(form[0], form, fld, reserved)
    params = []
    for j, p in enumerate(form[1:]):
        if not isinstance(p, Symbol):
            raise ctx.err(p, form, f"{fld}.params[{j}]", "parameters must be symbols")
        if p.name in CONSTANTS:
            raise ctx.err(
                p, form, f"{fld}.params[{j}]", f"'{p.name}' is a constant and cannot be a parameter"
            )
        params.append(p.name)
    return form[0].name, tuple(params)


def _effect(ctx: _Ctx, ef: Any, form: Any, efld: str) -> _RawEffect:
    """Check one ``(effect (TYPE PARAM ...) [CONSTRAINT])`` form; return (type, params,
    constraint or None, the form)."""
    if not isinstance(ef, list) or not ef or not is_symbol(ef[0], "effect"):
        raise ctx.err(
            ef,
            form,
            efld,
            "expected (effect (TYPE PARAM ...) [CONSTRAINT]) or (unordered EFFECT EFFECT ...)",
        )
    if len(ef) not in (2, 3):
        raise ctx.err(
            ef,
            form,
            efld,
            "an effect is (effect (TYPE PARAM ...)) plus at most one "
            "constraint (combine several with 'and')",
        )
    etype, eparams = _params(ctx, ef[1], ef, efld, "effect")
    return etype, eparams, ef[2] if len(ef) == 3 else None, ef


def parse_kb(text: str, filename: str = "<string>") -> KB:
    """Take KB source text and a file name; return the validated KB.

    Raises FormatError naming file:line:col and the field (``schemas[i]...``).
    """
    try:
        # No reader depth limit here: constraints have their own (MAX_CONSTRAINT_DEPTH,
        # checked iteratively below), reported as a constraint error at its place.
        forms = read_all(text, filename, max_depth=None)
    except ReaderError as err:
        raise FormatError.from_reader(err) from err
    ctx = _Ctx(filename)
    schemas = [_schema(ctx, form, f"schemas[{i}]") for i, form in enumerate(forms)]
    return KB(schemas, filename=filename)


_RawEffect = tuple[str, tuple[str, ...], Any, Any]  # type, params, constraint, its form


def _schema(ctx: _Ctx, form: Any, fld: str) -> Schema:
    """One (schema (CAUSE PARAM ...) EFFECT-OR-GROUP ...) form, validated."""
    if not isinstance(form, list) or not form or not is_symbol(form[0], "schema"):
        raise ctx.err(form, None, fld, "expected (schema (CAUSE PARAM ...) (effect ...) ...)")
    if len(form) < 2:
        raise ctx.err(form, None, f"{fld}.cause", "missing cause (CAUSE PARAM ...)")
    ctype, cparams = _params(ctx, form[1], form, f"{fld}.cause", "cause")
    items = list(form[2:])
    finds: list[tuple[str, tuple[str, ...]]] = []
    while items and isinstance(items[0], list) and items[0] and is_symbol(items[0][0], "find"):
        finds.append(_find(ctx, items.pop(0), form, f"{fld}.finds[{len(finds)}]"))
    if not items:
        raise ctx.err(form, None, f"{fld}.effects", f"schema '{ctype}' has no effects")
    raw, groups = _effect_items(ctx, form, fld, ctype, items)
    bound = {p for _, ps, _, _ in raw for p in ps}
    for j, (v, _) in enumerate(finds):
        if v in bound:
            raise ctx.err(
                form[2 + j][1],
                form[2 + j],
                f"{fld}.finds[{j}]",
                f"variable '{v}' is bound by an effect; find is for a variable no effect binds",
            )
        if v in dict(finds[:j]):
            raise ctx.err(form[2 + j][1], form[2 + j], f"{fld}.finds[{j}]", f"'{v}' is found twice")
    bound |= {v for v, _ in finds}
    for j, p in enumerate(cparams):
        if p not in bound:
            raise ctx.err(
                form[1][j + 1],
                form,
                f"{fld}.cause.params[{j}]",
                f"cause parameter '{p}' does not occur in any effect (nor is it found: "
                f"(find {p} KIND ...))",
            )
    effects = []
    for k, (etype, eparams, cons, ef) in enumerate(raw):
        if cons is not None:
            depth = constraint_depth(cons)
            if depth > MAX_CONSTRAINT_DEPTH:
                raise ctx.err(
                    cons,
                    ef,
                    f"{fld}.effects[{k}].constraint",
                    f"constraint nested {depth} deep; at most {MAX_CONSTRAINT_DEPTH}",
                )
            _check_constraint(ctx, cons, bound, f"{fld}.effects[{k}].constraint", ef)
        effects.append(Effect(etype, eparams, cons, pos=pos_of(ef)))
    return Schema(
        ctype, cparams, tuple(effects), tuple(groups), pos=pos_of(form), finds=tuple(finds)
    )


def _find(ctx: _Ctx, f: list[Any], form: Any, fld: str) -> tuple[str, tuple[str, ...]]:
    """One ``(find VAR KIND ...)`` form, checked: a variable and at least one kind."""
    if len(f) < 3:
        raise ctx.err(f, form, fld, "expected (find VAR KIND ...): a variable and its kinds")
    v = f[1]
    if not isinstance(v, Symbol) or v.name in CONSTANTS:
        raise ctx.err(v, f, fld, "the variable found must be a symbol, not a constant")
    kinds = []
    for k in f[2:]:
        if not isinstance(k, Symbol):
            raise ctx.err(k, f, fld, "a kind is a symbol: an identity the value may have")
        kinds.append(k.name)
    return v.name, tuple(kinds)


def _effect_items(
    ctx: _Ctx, form: list[Any], fld: str, ctype: str, items: list[Any]
) -> tuple[list[_RawEffect], list[tuple[int, ...]]]:
    """A schema's effects, in the order written, and its unordered groups (the indices
    of their effects). Raises FormatError for a group nested, of fewer than 2 effects,
    or giving the schema more than MAX_ORDERS orders."""
    raw: list[_RawEffect] = []
    groups: list[tuple[int, ...]] = []
    orders = 1
    for item in items:
        if not (isinstance(item, list) and item and is_symbol(item[0], "unordered")):
            raw.append(_effect(ctx, item, form, f"{fld}.effects[{len(raw)}]"))
            continue
        members = item[1:]
        for m in members:
            if isinstance(m, list) and m and is_symbol(m[0], "unordered"):
                raise ctx.err(m, item, f"{fld}.effects", "unordered groups cannot be nested")
        if len(members) < 2:
            raise ctx.err(
                item,
                form,
                f"{fld}.effects",
                f"an unordered group needs at least 2 effects, got {len(members)}",
            )
        orders *= math.factorial(len(members))
        if orders > MAX_ORDERS:
            raise ctx.err(
                item,
                form,
                f"{fld}.effects",
                f"schema '{ctype}' has {orders:,} admissible orders of its effects "
                f"with this group (of {len(members)}); at most {MAX_ORDERS}",
            )
        groups.append(tuple(range(len(raw), len(raw) + len(members))))
        for m in members:
            raw.append(_effect(ctx, m, form, f"{fld}.effects[{len(raw)}]"))
    return raw, groups


def load_kb(path: str | Path) -> KB:
    """Take a path to a ``.kb`` file; return the validated KB."""
    p = Path(path)
    return parse_kb(p.read_text(encoding="utf-8"), str(p))


def format_kb(
    kb: KB, header: list[str] | None = None, comments: dict[int, list[str]] | None = None
) -> str:
    """Take a KB (plus optional header lines and comment lines keyed by schema index);
    return KB file text that parse_kb reads back to an equal KB."""
    out: list[str] = [f"; {h}".rstrip() for h in (header or [])]
    for i, s in enumerate(kb.schemas):
        if out:
            out.append("")
        for c in (comments or {}).get(i, []):
            out.append(f"; {c}".rstrip())
        out.append(f"(schema ({' '.join((s.type, *s.params))})")
        for v, kinds in s.finds:
            out.append(f"  (find {' '.join((v, *kinds))})")
        starts = {g[0]: g for g in s.groups}
        k = 0
        while k < len(s.effects):
            if k in starts:
                out.append("  (unordered")
                for j in starts[k]:
                    out.append(_effect_text(s.effects[j], "    "))
                out[-1] += ")"
                k = starts[k][-1] + 1
            else:
                out.append(_effect_text(s.effects[k], "  "))
                k += 1
        out[-1] += ")"
    return "\n".join(out) + "\n"


def _effect_text(e: Effect, indent: str) -> str:
    line = f"{indent}(effect ({' '.join((e.type, *e.params))})"
    if e.constraint is not None:
        line += f"\n{indent}  " + to_source(e.constraint)
    return line + ")"


def write_kb(kb: KB, path: str | Path, **kwargs: Any) -> None:
    """Take a KB and a path; write the KB file (kwargs go to format_kb)."""
    Path(path).write_text(format_kb(kb, **kwargs), encoding="utf-8")
