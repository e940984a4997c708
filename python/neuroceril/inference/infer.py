"""Causal inference on the machine: a demonstration and a knowledge base in, the most
parsimonious explanation out.

Takes a :class:`~neuroceril.formats.demo.Demo` and a :class:`~neuroceril.formats.kb.KB`. The KB is
compiled into LISP and put after the inference program (``lisp/ceril.lisp``: the sections
of the chosen accounting, ``PROGRAM_SECTIONS``). The machine runs that program on a
backend and reads the demonstration as its input. Two accountings (``ACCOUNTINGS``):

* ``lean``: the timeline is the tails of a constant list that comes with the program,
  and the machine prints each intention when it infers it; :class:`Log` rebuilds the
  trees from what it printed;
* ``paper``: as Algorithm 1, the timeline is learned at run time and every intention
  stays in the machine's memory until its TRACE reads the explanation back and prints
  it whole; :class:`PaperLog` only parses what it printed.

Both give the same explanation. :func:`explain` runs a whole demonstration;
:class:`OnlineInference` keeps one machine up and feeds it one action at a time.
"""

from __future__ import annotations

import itertools
import math
import re
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

from ..formats.data import data_dir
from ..formats.demo import LITERALS, Action, Demo, canonical_value
from ..formats.errors import FormatError, InputError
from ..formats.explanation import Tree
from ..formats.kb import KB, MAX_CONSTRAINT_DEPTH, Schema, constraint_depth, constraint_variables
from ..formats.reader import SList, Symbol, read_all, to_source
from ..vm.build import INPUT_NAMES, Sizes, lexicon_of
from ..vm.image import symbol_text
from ..vm.machine import Machine, MachineError, RunResult, load, tokens_of

__all__ = [
    "ACCOUNTINGS",
    "DEFAULT_ACCOUNTING",
    "Inference",
    "Log",
    "PaperLog",
    "log_for",
    "demo_inputs",
    "OnlineInference",
    "online_sizes",
    "sizes_for",
    "measured_sizes",
    "expected_learning",
    "demo_facts",
    "program_source",
    "find_candidates",
    "world_exprs",
    "step_exprs",
    "parse_explanation",
    "problems",
    "check_demo",
    "explain",
    "step_budget",
    "stopped_at",
]


# lean: the timeline is COUNTER's tails, the explanation printed as it is inferred;
# paper: the timeline learned at run time, the explanation kept in memory and traced.
# The paper accounting is the default: it is the one like for like with the paper, its
# online machine has no action cap, and on the network its action costs the same at
# any length (the lean program's COUNTER puts a symbol per action in the lexicon, and
# so a namespace block per action: 5 times the neural cost of an action at 1,024).
ACCOUNTINGS = ("lean", "paper")
DEFAULT_ACCOUNTING = "paper"

# The fewest intentions the lean program can name at one timepoint (COUNTER's serials:
# one more than this, or than the steps); past them the run stops with
# too-many-intentions-at-one-timepoint. The paper program names none: it has no limit.
MAX_INTENTIONS_PER_STEP = 32
# What an OnlineInference is built for when not told, far above any demonstration
# (the battery's longest has 39 actions). The neural and check backends' memories are
# sized for ONLINE_ACTIONS: a paper machine sized for 4,096 actions builds in about
# 0.5 s and 0.1 GB, and an action costs what it costs on one sized for 100 (the
# engine's storage follows use, not units). The paper accounting's timeline grows as it
# goes; the lean one's, COUNTER, is part of the program and counts LEAN_ONLINE_ACTIONS.
ONLINE_ACTIONS = 4096
LEAN_ONLINE_ACTIONS = 1024

# fixed: Algorithm 1's order, an intention's effects one after another (the paper's);
# interleaved: its effects may be separated by other intentions' actions, each ending at
# most `window` actions after the one before (README, "Interleaved and unordered"). The
# interleaved program has one accounting: COUNTER's timeline, the explanation in memory.
ORDERS = ("fixed", "interleaved")
DEFAULT_ORDER = "fixed"
DEFAULT_WINDOW = 6


def _check_order(order: str, window: int) -> None:
    if order not in ORDERS:
        raise ValueError(f"unknown order {order!r}; expected one of {', '.join(ORDERS)}")
    if not isinstance(window, int) or isinstance(window, bool) or window < 1:
        raise ValueError(f"the window must be a whole number of actions >= 1, got {window!r}")


def effective_window(window: int, actions: int) -> int:
    """The window the interleaved program is built with for a timeline of `actions`
    actions: `window`, or `actions` if fewer. A next effect ends at most actions - 1
    after the one before it, so a wider window allows nothing more; but the program
    lists 1 .. window (WINDOW), and its budget and memories grow with it."""
    return max(1, min(window, actions))


def _check_accounting(accounting: str) -> None:
    if accounting not in ACCOUNTINGS:
        raise ValueError(
            f"unknown accounting {accounting!r}; expected one of {', '.join(ACCOUNTINGS)}"
        )


def _atom(v: Any) -> str:
    return to_source(v) if not isinstance(v, str) else v


def _nth(i: int, x: str) -> str:
    """The expression for element i of list x."""
    for _ in range(i // 3):
        x = f"(cdddr {x})"
    return f"({('car', 'cadr', 'caddr')[i % 3]} {x})"


def _substitute(expr: Any, where: dict[str, str]) -> str:
    """A constraint as source, each schema variable replaced by the expression that holds
    its value; quoted data stays as it is."""

    def walk(x: Any) -> str:
        if isinstance(x, Symbol) and x.name in where:
            return where[x.name]
        if isinstance(x, (list, SList)):
            if x and isinstance(x[0], Symbol) and x[0].name == "quote":
                return "'" + _constant(x[1])
            return "(" + " ".join(walk(y) for y in x) + ")"
        return _constant(x)

    return walk(expr)


def _constant(x: Any) -> str:
    """A constant of a constraint as source, in the one spelling the demonstration's
    values are fed in (`canonical_value`: nil is NIL, -0.0 is 0.0), so that the machine's
    eq compares what the baseline compares."""
    if isinstance(x, Symbol):
        return to_source(Symbol(canonical_value(x.name)))
    if isinstance(x, (int, float)) and not isinstance(x, bool):
        return to_source(canonical_value(x))
    return to_source(x)


def _may_raise(expr: Any) -> bool:
    """Can a constraint raise: does it read the world (`prop`) outside a `try` (whose
    default may raise again)? Iterative, as constraints may nest deeply."""
    todo = [expr]
    while todo:
        x = todo.pop()
        if not isinstance(x, (list, SList)) or not x:
            continue
        op = x[0].name if isinstance(x[0], Symbol) else None
        if op == "quote":
            continue
        if op == "prop":
            return True
        todo += x[2:3] if op == "try" else x[1:]
    return False


def _arity_test(n: int) -> str:
    """A test that `args` has exactly n elements."""
    rest = "args"
    for _ in range(n):
        rest = f"(cdr {rest})"
    if n == 0:
        return "(not args)"
    return f"(and (eq (type-of {rest[5:-1]}) 'cons) (not {rest}))"


def _mixed_arities(kb: KB) -> set[str]:
    """The types that occur with more than one number of arguments in the KB (as a cause
    or an effect): their effects test the arity, as unification does."""
    arities: dict[str, set[int]] = {}
    for s in kb.schemas:
        arities.setdefault(s.type, set()).add(len(s.params))
        for e in s.effects:
            arities.setdefault(e.type, set()).add(len(e.params))
    return {t for t, n in arities.items() if len(n) > 1}


def _effect_test(
    schema: Schema,
    i: int,
    bound: list[str],
    last: bool | None = None,
    arity_check: bool = False,
    constraints: list[Any] | None = None,
    found: dict[str, str] | None = None,
    checks: list[str] | None = None,
    exists: list[tuple[list[Any], list[str]]] | None = None,
) -> tuple[str, list[str]]:
    """Effect i's test, compiled: unification against the values bound so far (`bound`,
    newest first, as the bindings list holds them) and the constraints tested here
    (default: the effect's own). `last`: is it the last effect of the order being
    compiled (default: of the written order)?

    Head unification is compiled, as a Prolog compiler compiles clause heads: each
    parameter already bound becomes an eq test against its known place in the bindings,
    each new one is taken from the arguments. Returns the test's source and the bound
    variables after it.

    A variable found from the world (`Schema.finds`) is a constant here: `found` maps
    each of the cause's to the object it is on this path (the constraints come with it
    in their place), `checks` are tests on those objects' kinds, and `exists` the ways to
    give the others values, each its constraints and kind tests: one of them must
    hold."""
    effect = schema.effects[i]
    where: dict[str, str] = {}
    tests: list[str] = []
    fresh: list[str] = []
    if arity_check:  # the KB has heads of this type with other numbers of arguments
        tests.append(_arity_test(len(effect.params)))
    for j, name in enumerate(effect.params):
        arg = _nth(j, "args")
        if name in where:  # repeated here or bound before: the same value
            tests.append(f"(eq {arg} {where[name]})")
        elif name in bound:
            where[name] = _nth(bound.index(name), "bs")
            tests.append(f"(eq {arg} {where[name]})")
        else:
            where[name] = arg
            fresh.append(name)
    if constraints is None:
        constraints = [] if effect.constraint is None else [effect.constraint]
    known = {name: _nth(k, "bs") for k, name in enumerate(bound)} | where | (found or {})
    tests += checks or []
    for c in constraints:
        test = _substitute(c, known)
        # A lookup of a missing object or property outside any try raises; the
        # constraint then does not hold (as in the baseline), it does not stop the run.
        tests.append(f"(try {test} NIL)" if _may_raise(c) else test)
    if exists is not None:
        alts = []
        for cs, kinds in exists:
            parts = kinds + [
                f"(try {_substitute(c, known)} NIL)" if _may_raise(c) else _substitute(c, known)
                for c in cs
            ]
            alts.append(parts[0] if len(parts) == 1 else f"(and {' '.join(parts)})")
        tests.append(alts[0] if len(alts) == 1 else f"(or {' '.join(alts)})")
    if last is None:
        last = i + 1 == len(schema.effects)
    if not last:
        value = "bs"
        for name in fresh:
            value = f"(cons {where[name]} {value})"
        after = list(reversed(fresh)) + bound
    else:  # the last effect yields the intention's head
        for p in schema.params:
            if found and p in found:
                where.setdefault(p, found[p])
            where.setdefault(p, _nth(bound.index(p), "bs") if p in bound else "NIL")
        value = f"(list '{schema.type} {' '.join(where[p] for p in schema.params)})"
        after = bound
    if not tests:
        return f"(lambda (args bs) {value})", after
    cond = tests[0] if len(tests) == 1 else f"(and {' '.join(tests)})"
    return f"(lambda (args bs) (if {cond} {value} 'fail))", after


@dataclass
class _Node:
    """An effect node of the compiled KB: its type, its compiled test and the nodes
    that may follow it."""

    type: str
    test: str
    children: list[_Node] = field(default_factory=list)
    # the children by (type, test): a KB of thousands of schemas that begin differently
    # has as many roots, and finding a path's node by scanning them made compiling it
    # quadratic (12.5 million comparisons for 5,000 schemas)
    index: dict[tuple[str, str], _Node] = field(default_factory=dict, repr=False)

    def source(self, indent: str) -> str:
        groups: dict[str, list[_Node]] = {}
        for c in self.children:
            groups.setdefault(c.type, []).append(c)
        inner = indent + "  "
        nexts = " ".join(
            "(list " + " ".join(c.source(inner) for c in g) + ")" for g in groups.values()
        )
        tail = f"(list {nexts})" if nexts else "NIL"
        return f"\n{indent}(effect '{self.type} {self.test} {tail})"


def _check_depths(kb: KB) -> None:
    """Raise FormatError for a constraint nested deeper than the machine evaluates (a KB
    made in Python; parse_kb refuses such a file itself)."""
    for i, s in enumerate(kb.schemas):
        for k, e in enumerate(s.effects):
            if e.constraint is None:
                continue
            depth = constraint_depth(e.constraint)
            if depth > MAX_CONSTRAINT_DEPTH:
                line, col = (e.pos.line, e.pos.column) if e.pos else (1, 1)
                raise FormatError(
                    f"constraint nested {depth} deep; at most {MAX_CONSTRAINT_DEPTH}",
                    kb.filename,
                    line,
                    col,
                    f"schemas[{i}].effects[{k}].constraint",
                )


def _orders(schema: Schema) -> list[tuple[int, ...]]:
    """The orders in which a schema's effects may occur (its written order only, for a
    schema without unordered groups)."""
    orders = getattr(schema, "orders", None)
    return list(orders()) if orders is not None else [tuple(range(len(schema.effects)))]


def _add_path(root: _Node, schema: Schema, order: tuple[int, ...], mixed: set[str]) -> None:
    """Add the schema's effects in `order` to the trie below `root` (whose children are
    the roots), sharing the nodes it agrees on; effects of a type in `mixed` test their
    arity."""
    bound: list[str] = []
    level = root
    # A constraint is tested at the first effect of the order after which all its
    # variables are bound (any later effect would read the same world: the intention's
    # start); in the written order of a KB that binds them first, at its own effect.
    waiting: list[Any] = []
    for k, i in enumerate(order):
        e = schema.effects[i]
        last = k + 1 == len(order)
        if e.constraint is not None:
            waiting.append(e.constraint)
        ready = {*bound, *e.params}
        now = [c for c in waiting if constraint_variables(c) <= ready]
        waiting = [c for c in waiting if not constraint_variables(c) <= ready]
        test, bound = _effect_test(
            schema, i, bound, last, arity_check=e.type in mixed, constraints=now
        )
        node = level.index.get((e.type, test))
        if node is None:
            node = level.index[e.type, test] = _Node(e.type, test)
            level.children.append(node)
        level = node


# What a variable found from the world may be, by kind: (object, may its identity change
# in the demonstration?) in the world's order (`find_candidates`).
Candidates = dict[str, list[tuple[str, bool]]]
# The most ways one path of a schema may give its found variables values that its
# constraints do not rule out at compile time: each way of the cause's is a node of the
# compiled KB, each of the others' an alternative of one test. And the most ways tried
# at compile time (the product of their candidates).
MAX_GROUNDED = 4096
MAX_TRIED = 1_000_000


def find_candidates(objects: dict[str, dict[str, Any]], actions: list[Action] = ()) -> Candidates:
    """The objects a found variable may take, by kind: every object whose `identity` is
    that kind in `objects` (the start world) or in a change of `actions`; flagged where
    its identity changes (then the test reads it at the intention's start)."""
    kinds: dict[str, dict[str, None]] = {}
    changing = {c.obj for a in actions for c in a.changes if c.prop == "identity"}
    for obj, props in objects.items():
        if "identity" in props:
            kinds.setdefault(str(canonical_value(props["identity"])), {})[obj] = None
    for a in actions:
        for c in a.changes:
            if c.prop == "identity":
                kinds.setdefault(str(canonical_value(c.value)), {})[c.obj] = None
    return {k: [(o, o in changing) for o in objs] for k, objs in kinds.items()}


def _candidates_for(
    kb: KB, objects: dict[str, dict[str, Any]], actions: list[Action] = ()
) -> Candidates | None:
    """The candidates a KB with found variables compiles against (None: it has none)."""
    return find_candidates(objects, actions) if any(s.finds for s in kb.schemas) else None


def _conjuncts(c: Any) -> list[Any]:
    """A constraint's top-level conjuncts (an `and` flattened), each tested where it can."""
    if isinstance(c, (list, SList)) and c and isinstance(c[0], Symbol) and c[0].name == "and":
        return [x for y in c[1:] for x in _conjuncts(y)]
    return [c]


def _ways(
    names: list[str], kinds: dict[str, tuple[str, ...]], cands: Candidates
) -> list[tuple[dict[str, str], list[str]]]:
    """Every way to give the found variables `names` values: (variable -> the object's
    source, the tests of the kinds of those objects whose identity may change)."""
    per: list[list[tuple[str, str | None]]] = []
    for v in names:
        seen: dict[str, str | None] = {}
        for k in kinds[v]:
            for obj, changes in cands.get(k, ()):
                if obj not in seen:
                    test = None
                    if changes:
                        got = f"(try (prop '{_constant(Symbol(obj))} 'identity) NIL)"
                        alts = [f"(eq {got} '{_constant(Symbol(x))})" for x in kinds[v]]
                        test = alts[0] if len(alts) == 1 else f"(or {' '.join(alts)})"
                    seen[obj] = test
        per.append(list(seen.items()))
    out = []
    for combo in itertools.product(*per):
        values = {v: obj for v, (obj, _) in zip(names, combo)}
        out.append((values, [t for _, t in combo if t is not None]))
    return out


_QUOTE = Symbol("quote")


def _grounded(c: Any, values: dict[str, str]) -> Any:
    """A constraint with each found variable in `values` replaced by its object, quoted,
    and what is then constant folded (`_fold`): True or False if it is decided."""

    def sub(x: Any) -> Any:
        if isinstance(x, Symbol):
            return SList([_QUOTE, Symbol(values[x.name])]) if x.name in values else x
        if isinstance(x, (list, SList)) and x:
            if isinstance(x[0], Symbol) and x[0].name == "quote":
                return x
            return SList([x[0], *(sub(y) for y in x[1:])])
        return x

    return _fold(sub(c))


def _quoted(x: Any) -> str | None:
    """The canonical text of a quoted symbol or number, else None."""
    if (
        isinstance(x, (list, SList))
        and len(x) == 2
        and isinstance(x[0], Symbol)
        and x[0].name == "quote"
    ):
        return _constant(x[1])
    return None


def _fold(x: Any) -> Any:
    """Decide what a grounded constraint decides without the world, in a test's place
    (where only truth counts): `eq` of two constants, and the `and`, `or` and `not` of
    decided parts. A static relation read with a found variable is a disjunction over
    its facts, most of which a value decides (`(eq 'kitchen 'hall)`): folded, a path
    tests only what is left. Returns True, False or the expression left."""
    if not isinstance(x, (list, SList)) or not x or not isinstance(x[0], Symbol):
        return x
    op = x[0].name
    if op == "eq":
        a, b = _quoted(x[1]), _quoted(x[2])
        return (a == b) if a is not None and b is not None else x
    if op == "not":
        inner = _fold(x[1])
        return (not inner) if isinstance(inner, bool) else SList([x[0], inner])
    if op in ("and", "or"):
        decisive = op == "or"  # the value that decides the whole
        kept = []
        for y in x[1:]:
            f = _fold(y)
            if f is decisive:
                return decisive
            if f is not (not decisive):
                kept.append(f)
        if not kept:
            return not decisive
        return kept[0] if len(kept) == 1 else SList([x[0], *kept])
    return x


def _add_found_path(
    root: _Node, schema: Schema, order: tuple[int, ...], mixed: set[str], cands: Candidates
) -> None:
    """`_add_path` for a schema with variables found from the world: its constraints
    tested conjunct by conjunct where their variables are bound, those that read a
    found variable at the last effect, one last node for each way of giving the cause's
    found variables values (the candidates of their kinds), the other found variables
    one of their ways in its test. A variable with no candidate adds no last node: the
    hypothesis never completes."""
    kinds = schema.found()
    cause = [v for v in dict.fromkeys(schema.params) if v in kinds]
    other = [v for v, _ in schema.finds if v not in cause]
    sizes = [len(_ways([v], kinds, cands)) for v in cause + other]

    def too_many(n: int, limit: int, what: str) -> FormatError:
        line, col = (schema.pos.line, schema.pos.column) if schema.pos else (1, 1)
        counts = " x ".join(map(str, sizes))
        return FormatError(
            f"schema '{schema.type}' finds {', '.join(cause + other)} among {counts} "
            f"objects: {n:,} ways{what}; at most {limit:,}",
            "<kb>" if schema.pos is None else schema.pos.file,
            line,
            col,
            "finds",
        )

    if math.prod(sizes) > MAX_TRIED:
        raise too_many(math.prod(sizes), MAX_TRIED, "")
    ways = _ways(cause, kinds, cands)
    others = _ways(other, kinds, cands) if other else []
    if not ways or (other and not others):
        return
    made = 0  # the ways the constraints leave, each a node or an alternative
    bound: list[str] = []
    level = root
    waiting: list[Any] = []
    for k, i in enumerate(order):
        e = schema.effects[i]
        last = k + 1 == len(order)
        if e.constraint is not None:
            waiting += _conjuncts(e.constraint)
        arity = e.type in mixed
        if not last:
            ready = {*bound, *e.params}
            now = [c for c in waiting if constraint_variables(c) <= ready]
            waiting = [c for c in waiting if not constraint_variables(c) <= ready]
            test, bound = _effect_test(schema, i, bound, False, arity, now)
            node = level.index.get((e.type, test))
            if node is None:
                node = level.index[e.type, test] = _Node(e.type, test)
                level.children.append(node)
            level = node
            continue
        reads_other = [c for c in waiting if constraint_variables(c) & set(other)]
        plain = [c for c in waiting if not constraint_variables(c) & set(other)]
        for values, checks in ways:
            cs = [_grounded(c, values) for c in plain]
            if False in cs:
                continue  # this value never satisfies the constraints
            exists: list[tuple[list[Any], list[str]]] | None = None
            if other:
                exists = []
                for more, kinds_test in others:
                    alt = [_grounded(c, values | more) for c in reads_other]
                    if False not in alt:
                        exists.append(([c for c in alt if c is not True], kinds_test))
                if not exists:
                    continue
                made += len(exists) - 1
                if any(not a and not t for a, t in exists):
                    exists = None  # one way holds whatever the world: nothing to test
            made += 1
            if made > MAX_GROUNDED:
                continue  # counted, for the error below
            test, _ = _effect_test(
                schema,
                i,
                bound,
                True,
                arity,
                [c for c in cs if c is not True],
                found={v: "'" + _constant(Symbol(o)) for v, o in values.items()},
                checks=checks,
                exists=exists,
            )
            if (e.type, test) not in level.index:
                level.index[e.type, test] = node = _Node(e.type, test)
                level.children.append(node)
        if made > MAX_GROUNDED:
            raise too_many(made, MAX_GROUNDED, " that the constraints leave")


def kb_source(kb: KB, candidates: Candidates | None = None) -> str:
    """The knowledge base compiled into the program, as a trie of effect nodes whose
    roots are registered under their types with `evokes`; `expects` makes the table of
    hypotheses waiting for each type that follows another.

    Schemas that begin with the same effects share those nodes, as rules share the
    nodes of their common conditions in a Rete network: a test is the same when its
    compiled source is (it names places in the bindings, not variables). So one
    hypothesis stands for all the schemas that agree so far, and it is tested once.
    A schema with unordered effects is a path per admissible order (`Schema.orders`):
    orders that agree on their first effects share those nodes too.

    A schema with variables found from the world (`Schema.finds`) is compiled against
    `candidates` (`find_candidates` of the demonstration's world): a path per way of
    giving its cause's found variables values, whose last test checks the constraints
    on them at the intention's start. So several values are several hypotheses, and
    the inference program is the same for every KB."""
    _check_depths(kb)
    top = _Node("", "")  # its children are the roots
    mixed = _mixed_arities(kb)
    for s in kb.schemas:
        if s.finds and candidates is None:
            raise ValueError(
                f"schema '{s.type}' finds a variable from the world: its KB compiles "
                "against the world's objects (candidates)"
            )
        for order in _orders(s):
            if s.finds:
                assert candidates is not None
                _add_found_path(top, s, order, mixed, candidates)
            else:
                _add_path(top, s, order, mixed)
    roots = top.children
    out = [f"; {s}" for s in kb.schemas]
    # `evokes` puts a node in front of its type's list: register them last to first.
    out += [f"(evokes '{n.type} {n.source('  ')})" for n in reversed(roots)]
    waited: list[str] = []  # the types of effects that follow another
    known: set[str] = set()  # waited's, for a test in constant time
    stack = list(roots)
    while stack:
        n = stack.pop()
        new = [c.type for c in n.children if c.type not in known]
        waited += new
        known.update(new)
        stack += n.children
    out += [f"(expects '{t})" for t in waited]
    return "\n".join(out)


def world_exprs(objects: dict[str, dict[str, Any]]) -> list[Any]:
    """The start of the machine's input: the symbol `begin` (the inference, and its
    metrics, start here), then the initial environment, one (object property value)
    fact per read, so that each fact's cells die once it is noted."""
    return [BEGIN_INPUT] + [
        _data([obj, prop, val]) for obj, props in objects.items() for prop, val in props.items()
    ]


def step_exprs(a: Action) -> list[Any]:
    """One demonstration step as the machine reads it: the symbol `step`, the action
    (type arg ...), then its changes as facts (object property value)."""
    return [STEP, _data([a.type, *a.args]), *(_data([c.obj, c.prop, c.value]) for c in a.changes)]


def demo_inputs(demo: Demo) -> list[Any]:
    """A whole demonstration as the machine reads it: `begin`, the world, every step and
    `explain`."""
    return [
        *world_exprs(demo.objects),
        *(x for a in demo.actions for x in step_exprs(a)),
        EXPLAIN,
    ]


def _data(x: Any) -> Any:
    """A fact or an action as the machine reads it: its values in their one spelling
    (`canonical_value`), symbols as Symbols."""
    if isinstance(x, list):
        return SList(_data(y) for y in x)
    x = canonical_value(x)
    return x if not isinstance(x, str) else Symbol(x)


def program_source(
    kb: KB,
    max_actions: int | None = None,
    accounting: str = DEFAULT_ACCOUNTING,
    *,
    order: str = DEFAULT_ORDER,
    window: int = DEFAULT_WINDOW,
    candidates: Candidates | None = None,
) -> str:
    """The program the machine runs: the inference program (the accounting's sections of
    lisp/ceril.lisp, PROGRAM_SECTIONS) and the compiled KB, then a loop that serves its
    input (see `world_exprs` and `step_exprs`): `begin`, on which the inference starts; a
    fact, which holds from the latest timepoint on; the symbol `step` and an action, which
    it observes; `explain`, on which it prints the explanation so far, or `update`, on
    which it prints what changed in it since the last update.

    The lean program's timeline, COUNTER, counts `max_actions` steps (required); the
    paper program has no such limit and ignores it. The demonstration is data of the
    run, not of the program: its memories count. On the interleaved `order` the
    accounting is ignored: its program has one (COUNTER for `max_actions` steps, and
    WINDOW, the list 1 .. `window`)."""
    _check_accounting(accounting)
    _check_order(order, window)
    if order == "interleaved":
        if max_actions is None:
            raise ValueError("the interleaved program needs max_actions: its timeline is COUNTER")
        window_list = " ".join(map(str, range(1, effective_window(window, max_actions) + 1)))
        return "\n".join(
            [
                counter_source(max_actions),
                f"(var WINDOW '({window_list}))",
                _ceril("interleaved"),
                kb_source(kb, candidates),
                _SERVE,
            ]
        )
    parts = [_ceril(accounting), kb_source(kb, candidates), _SERVE]
    if accounting == "lean":
        if max_actions is None:
            raise ValueError("the lean program needs max_actions: its timeline is COUNTER")
        parts.insert(0, counter_source(max_actions, digits=True))
    return "\n".join(parts)


_SERVE = """(loop (let ((s (read)))
        (cond ((eq s 'step) (observe (read)))
              ((listp s) (note s))
              ((eq s 'update) (update))
              ((eq s 'explain) (explanation))
              ((eq s 'trees) (trees))
              ((eq s 'begin) (start)))))
"""
BEGIN_INPUT = Symbol("begin")
EXPLAIN = Symbol("explain")
TREES = Symbol("trees")
UPDATE = Symbol("update")
STEP = Symbol("step")


def counter_source(steps: int, digits: bool = False) -> str:
    """COUNTER, the lean and interleaved programs' timeline, lengths and serials: the
    numbers 0 .. n, with n the number of steps or, if more, the most intentions one step
    may yield. With `digits` (the lean program's) each number i is written as its two
    digits in base B = `counter_base(steps)`, (i // B, i % B, <index>), and HIGH lists
    the high digits: the lexicon then holds B digits however long the timeline. (The
    marker ends the list so that no cell of it, e.g. (5), equals one that the input
    makes, which would then share its attractor and not be counted.)"""
    n = max(steps, MAX_INTENTIONS_PER_STEP)
    if not digits:
        return f"(var COUNTER '({' '.join(map(str, range(n + 1)))}))"
    b = counter_base(steps)
    pairs = " ".join(f"({i // b} {i % b} {INDEX})" for i in range(n + 1))
    return f"(var COUNTER '({pairs}))\n(var HIGH '({' '.join(map(str, range(n // b + 1)))}))"


INDEX = "<index>"  # the end of an index of the lean program's timeline


def counter_base(steps: int) -> int:
    """The base of the lean program's two-digit indices for a timeline of `steps` steps:
    more than MAX_INTENTIONS_PER_STEP, so that a serial is one low digit, and more than
    the square root of the steps, so that two digits reach the last one."""
    n = max(steps, MAX_INTENTIONS_PER_STEP)
    return max(MAX_INTENTIONS_PER_STEP + 1, math.isqrt(n) + 1)


_SECTION = re.compile(r"^;;;; (\w+)[ \t]*$", re.M)


def ceril_sections() -> dict[str, str]:
    """lisp/ceril.lisp by section: its header comment ("header"), then each section by
    its name ("common", "counter", "lean", "paper", "fixed", "interleaved"). Raises
    ValueError naming the file and the sections of PROGRAM_SECTIONS it lacks."""
    path = data_dir("lisp") / "ceril.lisp"
    parts = _SECTION.split(path.read_text())
    out = {"header": parts[0]}
    out.update(zip(parts[1::2], parts[2::2]))
    missing = {s for names in PROGRAM_SECTIONS.values() for s in names} - set(out)
    if missing:
        raise ValueError(f"{path} lacks the section(s) {', '.join(sorted(missing))}")
    return out


# The sections of lisp/ceril.lisp each program takes, in this order (see the file's
# header): an accounting's timeline and records, then Algorithm 1 written once for both
# ("fixed"); the interleaved order's program has an accounting of its own.
PROGRAM_SECTIONS = {
    "lean": ("common", "counter", "lean", "fixed"),
    "paper": ("common", "paper", "fixed"),
    "interleaved": ("common", "counter", "interleaved"),
}


def _ceril(program: str = DEFAULT_ACCOUNTING) -> str:
    """The inference program's source for an accounting ("lean", "paper") on the fixed
    order, or for the "interleaved" order: its sections, in PROGRAM_SECTIONS' order."""
    sections = ceril_sections()
    return "".join(sections[s] for s in PROGRAM_SECTIONS[program])


Record = tuple[int, ...]  # (i,): the i-th observation; (i, k): the k-th intention at i
_IN, _OUT, _I = Symbol("<in>"), Symbol("<out>"), Symbol("<i>")
_EXPLANATION, _UPDATE, _TREES, _END, _DROP = (
    Symbol("<explanation>"),
    Symbol("<update>"),
    Symbol("<trees>"),
    Symbol("<end>"),
    Symbol("<drop>"),
)


class _Cover:
    """The top-level cover as a machine last printed it: a full explanation, or an
    update (the new records, newest first, then one <drop> per record of the previous
    cover that left it). Keeps the cover's trees, oldest first."""

    def __init__(self) -> None:
        self.records: list[Any] | None = None
        self.cover_trees: list[Tree] = []

    def _tree_of(self, rec: Any) -> Tree:
        raise NotImplementedError

    def _one(self, x: Any, items: Iterator[Any]) -> Any:
        raise NotImplementedError

    def _full(self, items: Iterator[Any]) -> None:
        recs = []
        for x in items:
            if x == _END:
                break
            recs.append(self._one(x, items))
        self.records = recs[::-1]
        self.cover_trees = [self._tree_of(r) for r in self.records]

    def _update(self, items: Iterator[Any]) -> None:
        new, drops = [], 0
        for x in items:
            if x == _END:
                break
            if x == _DROP:
                drops += 1
            else:
                new.append(self._one(x, items))
        if self.records is None:
            self.records = []
        keep = len(self.records) - drops
        if keep < 0:
            raise ValueError(
                f"the machine dropped {drops} records of a cover of {len(self.records)}"
            )
        # In place: an update changes the end of the cover, and copying the rest made
        # every action cost more the longer the demonstration.
        del self.records[keep:]
        self.records += new[::-1]
        del self.cover_trees[keep:]
        self.cover_trees += [self._tree_of(r) for r in new[::-1]]

    def trees(self) -> list[Tree]:
        """The latest explanation's top-level trees, oldest first ([] if none yet)."""
        return list(self.cover_trees)

    @property
    def cover(self) -> list[Any] | None:
        return self.records


class Log(_Cover):
    """What the lean machine printed about intentions, read as it comes: each
    intention's head and children when it was inferred, and the latest explanation's
    records (a full one, or the updates since).

    `actions` are the demonstration's actions: the record of an observation is its index.
    The machine prints an index as its two digits, (high low), in base `base` (the
    program's counter_base).
    """

    def __init__(self, actions: list[Action], base: int) -> None:
        super().__init__()
        self.actions = actions
        self.base = base
        self.intentions: dict[Record, tuple[Any, list[Record]]] = {}
        self._made: dict[Record, Tree] = {}

    def read(self, printed: list[Any]) -> None:
        """Take the expressions of one run's output; note its intentions and explanation."""
        items = iter(printed)
        for x in items:
            if x == _IN:
                rec = _record(next(items), items, self.base)
                head = next(items)
                self.intentions[rec] = (head, _records(items, "<out>", self.base))
            elif x == _EXPLANATION:
                self._full(items)
            elif x == _UPDATE:
                self._update(items)

    def _one(self, x: Any, items: Iterator[Any]) -> Record:
        return _record(x, items, self.base)

    def _tree_of(self, rec: Record) -> Tree:
        return self.tree(rec)

    def tree(self, rec: Record) -> Tree:
        if len(rec) == 1:
            a = self.actions[rec[0] - 1]
            return Tree(a.type, tuple(_atom(v) for v in a.args))
        made = self._made.get(rec)
        if made is None:
            head, kids = self.intentions[rec]
            made = Tree(
                _atom(head[0]),
                tuple(_atom(a) for a in head[1:]),
                tuple(map(self.tree, kids[::-1])),
            )
            self._made[rec] = made
        return made


class PaperLog(_Cover):
    """What the paper machine read back from its memory: on `explain` (its TRACE) the
    heads of the top-level cover; on `trees` and `update` each top-level record whole
    -- an observation as its head (type arg ...), an intention as (head child ...),
    children newest first."""

    def __init__(self) -> None:
        super().__init__()
        self.heads: list[str] | None = None  # the last TRACE's, oldest first

    def read(self, printed: list[Any]) -> None:
        """Take the expressions of one run's output; note its explanation."""
        items = iter(printed)
        for x in items:
            if x == _EXPLANATION:
                heads = []
                for h in items:
                    if h == _END:
                        break
                    heads.append(_head_label(h))
                self.heads = heads[::-1]
            elif x == _TREES:
                self._full(items)
            elif x == _UPDATE:
                self._update(items)

    def _one(self, x: Any, items: Iterator[Any]) -> Any:
        if not isinstance(x, (list, SList)) or not x:
            raise ValueError(f"the machine printed {to_source(x)!r} for a record")
        return x

    def _tree_of(self, rec: Any) -> Tree:
        return paper_tree(rec)


class InterleavedLog:
    """What the interleaved machine read back from its memory: on `explain`, `trees` and
    `update` the whole cover of its cheapest configuration, each record whole -- an
    observation as its index, an intention as <in> head child ... <out>, children
    newest first. The trees are listed in the order of their first actions (the machine
    keeps its cover in the order its records were made)."""

    def __init__(self, actions: list[Action]) -> None:
        self.actions = actions
        self.cover_trees: list[Tree] = []
        self.cover_steps: list[list[int]] = []  # each tree's actions (1-based), leaf order

    def read(self, printed: list[Any]) -> None:
        """Take the expressions of one run's output; note its latest explanation."""
        items = iter(printed)
        for x in items:
            if x in (_EXPLANATION, _UPDATE, _TREES):
                recs = []
                for y in items:
                    if y == _END:
                        break
                    recs.append(self._record(y, items))
                recs.sort(key=lambda r: min(r[1]))
                self.cover_trees = [t for t, _ in recs]
                self.cover_steps = [steps for _, steps in recs]

    def _record(self, x: Any, items: Iterator[Any]) -> tuple[Tree, list[int]]:
        """A record as a Tree, and the indices of its actions in leaf order."""
        if x != _IN:
            i = int(x)
            if not 1 <= i <= len(self.actions):
                raise ValueError(f"the machine printed the record {i} of {len(self.actions)}")
            a = self.actions[i - 1]
            return Tree(a.type, tuple(_atom(v) for v in a.args)), [i]
        head = next(items)
        kids = []
        for y in items:
            if y == _OUT:
                break
            kids.append(self._record(y, items))
        kids.reverse()
        tree = Tree(_atom(head[0]), tuple(_atom(a) for a in head[1:]), tuple(t for t, _ in kids))
        return tree, [i for _, steps in kids for i in steps]

    def trees(self) -> list[Tree]:
        """The latest explanation's top-level trees, in the order of their first actions."""
        return list(self.cover_trees)


def paper_tree(rec: Any) -> Tree:
    """A record as the paper machine prints it, as a Tree: (type arg ...) an observed
    action, ((type arg ...) child ...) an intention with its children newest first."""
    head = rec[0]
    if isinstance(head, (list, SList)):
        kids = tuple(paper_tree(k) for k in reversed(rec[1:]))
        return Tree(_atom(head[0]), tuple(_atom(a) for a in head[1:]), kids)
    return Tree(_atom(head), tuple(_atom(a) for a in rec[1:]))


def _head_label(head: Any) -> str:
    """A head (type arg ...) as the label of its tree."""
    return Tree(_atom(head[0]), tuple(_atom(a) for a in head[1:])).label()


def log_for(
    accounting: str, actions: list[Action], order: str = DEFAULT_ORDER, steps: int | None = None
) -> Log | PaperLog | InterleavedLog:
    """The reader of what a machine of that accounting (and order) prints; `steps`: the
    steps its timeline counts (the lean program's max_actions; len(actions) if None)."""
    _check_accounting(accounting)
    if order == "interleaved":
        return InterleavedLog(actions)
    if accounting == "lean":
        return Log(actions, counter_base(len(actions) if steps is None else steps))
    return PaperLog()


def _index(x: Any, base: int) -> int:
    """An index as the lean machine prints it, (high low <index>), as a number."""
    if not isinstance(x, (list, SList)) or len(x) != 3 or x[2] != Symbol(INDEX):
        raise ValueError(f"the machine printed {x!r} where an index (high low {INDEX}) belongs")
    return int(x[0]) * base + int(x[1])


def _record(x: Any, items: Iterator[Any], base: int) -> Record:
    if x == _I:
        return (_index(next(items), base), _index(next(items), base))
    return (_index(x, base),)


def _records(items: Iterator[Any], stop: str, base: int) -> list[Record]:
    """Records as the machine prints them, up to the symbol `stop`."""
    out: list[Record] = []
    for x in items:
        if x == Symbol(stop):
            break
        out.append(_record(x, items, base))
    return out


def parse_explanation(
    printed: list[Any],
    actions: list[Action],
    accounting: str = DEFAULT_ACCOUNTING,
    order: str = DEFAULT_ORDER,
) -> list[Tree]:
    """The top-level trees of the last explanation in a run's printed output. The paper
    machine's TRACE prints only the cover's heads: its output must include what the
    machine printed when fed TREES after it (as `explain` does), else ValueError."""
    log = log_for(accounting, actions, order)
    log.read(printed)
    trees = log.trees()
    if isinstance(log, PaperLog) and log.heads is not None:
        labels = [t.label() for t in trees]
        if labels != log.heads:
            raise ValueError(
                f"the output has the cover {log.heads} but trees {labels}: a paper machine "
                "prints its trees only when fed TREES after the explanation"
            )
    return trees


# The most arguments an action may have: the machine's reader takes a list's elements on
# its call stack (Sizes.stack_depth = 510 frames), and a longer list stops the run with a
# stack overflow (the paper program read 505 arguments of an action, not 506).
MAX_ACTION_ARGS = 400


def problems(
    kb: KB, objects: dict[str, dict[str, Any]], action: Action
) -> Iterator[tuple[str, str]]:
    """What is wrong with an action, as (field, message) pairs: arguments or change
    records naming unknown objects, or an arity other than the knowledge base's for
    that action type. An action type no schema mentions is fine: it explains itself."""
    if len(action.args) > MAX_ACTION_ARGS:
        yield (
            "args",
            (
                f"{len(action.args)} arguments; the machine reads at most {MAX_ACTION_ARGS} "
                "(it reads a list on its call stack, whose 510 frames hold about 505 elements)"
            ),
        )
    arities = {len(e.params) for s in kb.schemas for e in s.effects if e.type == action.type}
    arities |= {len(s.params) for s in kb.schemas if s.type == action.type}
    if arities and len(action.args) not in arities:
        want = " or ".join(str(n) for n in sorted(arities))
        yield "args", f"{action.type} takes {want} arguments in the KB, got {len(action.args)}"
    for j, a in enumerate(action.args):
        if isinstance(a, str) and a not in objects and a not in LITERALS:
            yield f"args[{j}]", f"unknown object {a!r}"
    for j, c in enumerate(action.changes):
        if c.obj not in objects:
            yield f"changes[{j}]", f"unknown object {c.obj!r}"


def check_demo(demo: Demo, kb: KB) -> None:
    """Raise FormatError at the first action of the demonstration the KB cannot take."""
    for i, a in enumerate(demo.actions):
        for fld, msg in problems(kb, demo.objects, a):
            line, col = (a.pos.line, a.pos.column) if a.pos else (1, 1)
            raise FormatError(msg, demo.filename, line, col, f"actions[{i}].{fld}")


@dataclass
class Inference:
    """An explanation and the run that produced it. `run` is the inference, counted from
    `begin` to its TRACE; on the paper accounting `presentation` is the machine reading
    the explanation's trees back from memory afterwards (not counted)."""

    trees: list[Tree]
    run: RunResult
    accounting: str = DEFAULT_ACCOUNTING
    presentation: RunResult | None = None
    order: str = DEFAULT_ORDER
    window: int | None = None
    # Interleaved: each top-level tree's actions (1-based), in its leaf order; None on
    # the fixed order, whose trees cover consecutive actions in order.
    steps: list[list[int]] | None = None
    # Wall seconds: "build" (the network), "setup" (the program, up to its first read),
    # "inference" (the counted window), "presentation" (the trees read back); and the
    # same in this process's CPU seconds.
    seconds: dict[str, float] = field(default_factory=dict)
    cpu_seconds: dict[str, float] = field(default_factory=dict)
    # Where a failed run was: "FILE:LINE:COL: actions[i] label" of the input the machine
    # read last (see `stopped_at`), "" if it did not fail or it stopped in the setup.
    where: str = ""
    budget: int | None = None  # the run's step budget (timesteps)

    @property
    def stop_message(self) -> str:
        """Why a failed run stopped and where: the error (or the step budget spent), after
        the place of the input the machine was processing. "" for a run that is ok."""
        if self.ok:
            return ""
        run = self.presentation if self.run.reason == "input_exhausted" else self.run
        why = self.error
        if why is None and run is not None and run.mismatch is not None:
            why = f"check backend mismatch at {run.mismatch}"
        if why is None and run is not None and run.reason == "max_steps":
            spent = f" of {self.budget:,} timesteps" if self.budget else ""
            why = f"the step budget{spent} is spent (--max-steps raises it)"
        why = why or (run.reason if run is not None else "stopped")
        return f"{self.where}: {why}" if self.where else why

    @property
    def error(self) -> str | None:
        """Why the run stopped, if it failed: the inference program's own reason when it
        gave one (see STOPS), else the machine's error."""
        for r in (self.run, self.presentation):
            if r is not None and r.error is not None:
                return next((t for t in r.tokens if t in STOPS), r.error)
        return None

    @property
    def ok(self) -> bool:
        """The machine observed the whole demonstration and explained it: it waits for
        more input, with no error and (on check) no mismatch."""
        return all(
            r.error is None and r.mismatch is None and r.reason == "input_exhausted"
            for r in (self.run, self.presentation)
            if r is not None
        )


def explain(
    demo: Demo,
    kb: KB,
    backend: str = "emulated",
    *,
    accounting: str = DEFAULT_ACCOUNTING,
    seed: int = 0,
    sizes: Sizes | None = None,
    progress: Callable[[int], object] | None = None,
    layout: str = "unified",
    order: str = DEFAULT_ORDER,
    window: int = DEFAULT_WINDOW,
    max_steps: int | None = None,
) -> Inference:
    """Run the inference program of an accounting (`ACCOUNTINGS`) on the demonstration;
    return its explanation. Raises FormatError for an action the KB cannot take (see
    `problems`) or a KB the program cannot compile, and MachineError, naming the input
    being processed (file:line:col, see `stopped_at`), for a machine that stopped itself
    (a stack overflow, a full memory); a run past its step budget (`max_steps`, by
    default `step_budget`) returns, not ok, with `where` and `stop_message` set.
    `progress` is called with each batch of timesteps done, and with 0 as the timed
    inference begins (after the setup's batches and the setup's own bookkeeping). On the
    neural and check backends, memories without given `sizes` follow the sizing rule
    (`sizes_for`). The run's metrics count
    from `begin` on (the demonstration's world included) to the end of the TRACE; its
    setup is `metrics["setup_timesteps"]`. `layout` is the machine's memory layout (unified, or
    separated: neuroceril.vm.build). `order` and `window`: see ORDERS; on the interleaved
    order the explanation is read back whole, as on the paper accounting, and the
    accounting is that program's own."""
    _check_accounting(accounting)
    _check_order(order, window)
    check_demo(demo, kb)
    source = program_source(
        kb,
        len(demo.actions),
        accounting,
        order=order,
        window=window,
        candidates=_candidates_for(kb, demo.objects, demo.actions),
    )
    # The program nests a constraint (at most MAX_CONSTRAINT_DEPTH, checked when the KB
    # loads) inside its tests: deeper than the reader allows text from a user's file.
    program = read_all(source, f"<{demo.name}>", max_depth=None)
    if sizes is None and backend != "emulated":
        sizes = _sizes(
            program,
            len(demo.actions),
            demo_facts(demo),
            accounting,
            order,
            window,
            demo_inputs(demo),
        )
    budget = step_budget(demo, order, window) if max_steps is None else max_steps
    seconds: dict[str, float] = {}
    cpu: dict[str, float] = {}
    clock = (time.perf_counter(), time.process_time())

    def lap(name: str) -> None:
        nonlocal clock
        now = (time.perf_counter(), time.process_time())
        seconds[name], cpu[name] = now[0] - clock[0], now[1] - clock[1]
        clock = now

    machine = Machine(program, backend, seed=seed, sizes=sizes, max_steps=budget, layout=layout)
    if max_steps is None:  # the setup spends on the program too: a large KB takes long
        budget = machine.max_steps = budget + BUDGET_PER_CELL * len(machine.built.image.cells)
    lap("build")
    try:
        setup = machine.feed([], progress=progress)  # the program, up to its first (read)
    except MachineError as err:
        raise MachineError(f"{kb.filename}: while the machine set up the KB: {err}") from err
    lap("setup")
    if progress is not None:
        progress(0)  # the inference's clock starts here: a timer of batches can cut there
    win = window if order == "interleaved" else None
    if setup.reason != "input_exhausted" or setup.error or setup.mismatch:
        return Inference(
            [],
            setup,
            accounting,
            seconds=seconds,
            cpu_seconds=cpu,
            order=order,
            window=win,
            where=f"{kb.filename}: while the machine set up the KB",
            budget=budget,
        )
    inputs = demo_inputs(demo)
    try:
        run = machine.feed(inputs, progress=progress)
    except MachineError as err:
        raise MachineError(f"{stopped_at(machine, inputs, demo, kb)}: {err}") from err
    inf = Inference([], run, accounting, order=order, window=win, budget=budget)
    lap("inference")
    inf.seconds, inf.cpu_seconds = seconds, cpu
    if not inf.ok:
        inf.where = stopped_at(machine, inputs, demo, kb)
        return inf
    log = log_for(accounting, demo.actions, order)
    log.read(read_all(inf.run.output))
    if isinstance(log, PaperLog):
        _present(machine, log, inf)
        lap("presentation")
        if not inf.ok:
            return inf
    inf.trees = log.trees()
    if isinstance(log, InterleavedLog):
        inf.steps = log.cover_steps
    return inf


# What a run spends, for its step budget: about 15,000 timesteps an action on the fixed
# order; on the interleaved one up to about 220,000 at window 6 with il.kb (um) and
# 1,900,000 at window 7 with kb/unordered.kb (hands_clear_and_refill), growing with the
# window (the budget keeps the margin it had when they cost 3x more); and about 1,000 a
# fact the machine notes (the world's properties and the changes: 10,078,301 timesteps
# for a world of 10,000 objects of one property).
BUDGET_PER_ACTION = 200_000
BUDGET_PER_ACTION_INTERLEAVED = 10_000_000
BUDGET_PER_FACT = 5_000
# and the setup about 24 a cell of the program (3,371,916 timesteps for the 143,452
# cells of a KB of 2,500 three-effect schemas), which the budget of each feed covers
BUDGET_PER_CELL = 200
MIN_BUDGET = 50_000_000


def step_budget(demo: Demo, order: str = DEFAULT_ORDER, window: int = DEFAULT_WINDOW) -> int:
    """Take a demonstration, the order and window; return the timesteps its run may take
    before it is stopped: what its actions and its facts spend, with a margin."""
    if order == "fixed":
        per_action = BUDGET_PER_ACTION
    else:
        w = effective_window(window, len(demo.actions))
        per_action = int(BUDGET_PER_ACTION_INTERLEAVED * (w / DEFAULT_WINDOW) ** 2)
    spend = per_action * len(demo.actions) + BUDGET_PER_FACT * demo_facts(demo)
    return max(MIN_BUDGET, spend)


def stopped_at(machine: Machine, inputs: list[Any], demo: Demo, kb: KB) -> str:
    """Take a machine that stopped while reading `inputs` (demo_inputs of `demo`) and the
    KB; return where it was: ``FILE:LINE:COL: actions[i] label`` of the action whose
    input it read last (its step, its arguments or its changes), ``FILE: the world
    (objects.OBJ.PROP)`` for a fact of the initial world, ``FILE: after the last action``
    once all was read. A stop in a chain of intentions deeper than the machine's stack
    also names the KB's schema there (see `_completion_chain`)."""
    pending = machine.networks()[0].pending_inputs
    consumed = len(tokens_of(inputs)) - pending
    facts = [(obj, prop) for obj, props in demo.objects.items() for prop in props]
    i, seen, what = -1, 0, None  # i: the action whose input it was (-1: the world)
    for j, x in enumerate(inputs):
        if x is STEP:
            i += 1
        seen += len(tokens_of([x]))
        if seen >= consumed:
            what = (j, x)
            break
    if what is None or what[1] is EXPLAIN:
        return f"{demo.filename}: after the last action, while explaining"
    if i < 0:
        j = what[0] - 1  # inputs[0] is BEGIN
        if 0 <= j < len(facts):
            obj, prop = facts[j]
            return f"{demo.filename}: the world (objects.{obj}.{prop})"
        return f"{demo.filename}: the world"
    a = demo.actions[i]
    line, col = (a.pos.line, a.pos.column) if a.pos else (1, 1)
    where = f"{demo.filename}:{line}:{col}: actions[{i}] {a}"
    chain = _completion_chain(kb, a.type)
    if len(chain) > CHAIN_NOTED:
        k, s = chain[-1]
        at = f"{kb.filename}:{s.pos.line}:{s.pos.column}" if s.pos else kb.filename
        where += (
            f" (it completes a chain of {len(chain)} intentions at once in the KB, up to "
            f"schemas[{k}] {s.type} at {at})"
        )
    return where


# A chain of intentions completed by one record (an action that is the last effect of
# A, which is the last effect of B ...) nests on the machine's stack: the paper program
# holds 125 such over one action in its 510 frames. Longer than this, a stop names it.
CHAIN_NOTED = 64


def _completion_chain(kb: KB, type_: str) -> list[tuple[int, Schema]]:
    """The longest chain of schemas that a record of `type_` completes at once: each
    schema's last effect (in written order) has the type of the one before. Returns
    (index, schema) pairs, innermost first; iterative, and each type once."""
    by_last: dict[str, list[tuple[int, Schema]]] = {}
    for k, s in enumerate(kb.schemas):
        if s.effects:
            by_last.setdefault(s.effects[-1].type, []).append((k, s))
    chain: list[tuple[int, Schema]] = []
    seen = {type_}
    t = type_
    while True:  # follow the first schema of each type: the depth, not every branch
        nxt = next(((k, s) for k, s in by_last.get(t, ()) if s.type not in seen), None)
        if nxt is None:
            return chain
        chain.append(nxt)
        seen.add(nxt[1].type)
        t = nxt[1].type


def _present(machine: Machine, log: PaperLog, inf: Inference) -> None:
    """Have the machine print the trees it keeps in memory (the paper accounting's
    presentation, uncounted: its metrics are its own, and need not go over the
    inference's events again) into `log`, and check them against the cover TRACE
    printed. Sets `inf.presentation`; leaves `log` as it was if that run failed."""
    machine.built.net.clear_events()
    inf.presentation = machine.feed([TREES])
    if not inf.ok:
        return
    log.read(read_all(inf.presentation.output))
    labels = [t.label() for t in log.trees()]
    if labels != log.heads:
        raise MachineError(
            f"the trees read back ({labels}) are not the cover TRACE printed ({log.heads})"
        )


# What the lean program prints before it raises on a limit of its counters.
STOPS = ("too-many-intentions-at-one-timepoint", "more-steps-than-the-program-counts")

# The sizing rule: what the inference program learns, at most, measured from its first
# timestep (setup included), with a margin: per observed action, per fact of the world
# or of its changes, and per program cell for its setup. `sizes_for` multiplies the sum
# by HEADROOM. tests/test_infer.py checks it, and that it is not twice too generous, for
# every battery demo and for the synthetic ones of benchmarks/scaling.py up to 1,000
# actions (what they learn is 0.56-0.71 of the rule's attractors and 0.64-0.89 of its
# namespaces); online, an update per action adds about 7 namespaces (`online_sizes`).
# (Namespaces per action rose from 30 and 36 when the two accountings came to share
# lisp/ceril.lisp's `fixed` section: what an accounting does its own way is a call
# there, and a call's frame is a namespace.)
PER_ACTION = {
    "lean": {"attractors": 20, "namespaces": 40},
    "paper": {"attractors": 22, "namespaces": 36},
    # at window 6 (DEFAULT_WINDOW); measured at most 216 and 2,036 on the battery's demos
    "interleaved": {"attractors": 240, "namespaces": 2400},
}
PER_FACT = {"attractors": 6, "namespaces": 6}
SETUP_PER_CELL = {"attractors": 0.1, "namespaces": 0.05}
HEADROOM = 1.5


def expected_learning(
    program: list[Any], actions: int, facts: int, accounting: str = DEFAULT_ACCOUNTING
) -> dict[str, int]:
    """What a run of the inference program over `actions` actions and `facts` facts (the
    world's initial properties and the actions' changes) learns at most, by the rule
    above: {"attractors": ..., "namespaces": ...}. `accounting` may also be
    "interleaved", the rule for the interleaved order's program."""
    if accounting not in PER_ACTION:
        _check_accounting(accounting)
    image, _ = load(program)
    cells = len(image.cells)
    per_action = PER_ACTION[accounting]
    return {
        k: int(SETUP_PER_CELL[k] * cells + per_action[k] * actions + PER_FACT[k] * facts)
        for k in per_action
    }


def sizes_for(
    program: list[Any],
    actions: int,
    facts: int,
    headroom: float = HEADROOM,
    codes: str = "orthogonal",
    accounting: str = DEFAULT_ACCOUNTING,
    inputs: list[Any] | None = None,
    more_names: int = 0,
    least_names: int = 0,
) -> Sizes:
    """Memory sizes for the inference program over `actions` actions and `facts` facts,
    with no rehearsal: the rule's counts (`expected_learning`) times `headroom`, and
    names for the symbols of `inputs` (the expressions the machine will read) that the
    program does not have, plus `more_names` for symbols of input not yet known, and at
    least `least_names` (if `inputs` is not given, the lexicon's room for new symbols,
    INPUT_NAMES). The builder
    gives the lexicon twice the units of the symbols so counted (an object of 50
    properties brings 100 new ones): loaded near full, it loses attractors."""
    image, _ = load(program)
    need = expected_learning(program, actions, facts, accounting)
    fresh = None
    if inputs is not None:
        fresh = max(least_names, len(_symbols(inputs) - set(lexicon_of(image))) + more_names)
    return Sizes.for_counts(
        image,
        need["attractors"],
        need["namespaces"],
        codes=codes,
        headroom=headroom,
        input_names=fresh,
    )


def measured_sizes(demo: Demo, kb: KB, learned: dict[str, int]) -> Sizes:
    """Memory sizes for the fixed order's paper program on `demo` from what a run of it
    learned (`learned`: an emulated run's metrics, attractors and namespaces) on top of
    the sizing rule's counts: for a KB whose actions test far more hypotheses than the
    battery's, which the rule's per-action counts do not foresee."""
    source = program_source(
        kb, len(demo.actions), candidates=_candidates_for(kb, demo.objects, demo.actions)
    )
    program = read_all(source, f"<{demo.name}>", max_depth=None)
    need = expected_learning(program, len(demo.actions), demo_facts(demo))
    image, _ = load(program)
    return Sizes.for_counts(
        image,
        need["attractors"] + learned.get("attractors", 0),
        need["namespaces"] + learned.get("namespaces", 0),
        headroom=HEADROOM,
        input_names=len(_symbols(demo_inputs(demo)) - set(lexicon_of(image))),
    )


def _symbols(exprs: Any) -> set[str]:
    """The names of the atoms in expressions: symbols, and numbers by their text (a
    number is an atom of the lexicon too, and a name a binding can be made under, so it
    takes a block of the namespace registers like a symbol)."""
    if isinstance(exprs, Symbol):
        return {exprs.name}
    if isinstance(exprs, (list, SList)):
        return set().union(*map(_symbols, exprs)) if exprs else set()
    if isinstance(exprs, (int, float)) and not isinstance(exprs, bool):
        return {symbol_text(exprs)}
    return set()


def _sizes(
    program: list[Any],
    actions: int,
    facts: int,
    accounting: str,
    order: str,
    window: int,
    inputs: list[Any] | None = None,
    more_names: int = 0,
    least_names: int = 0,
) -> Sizes:
    """The sizing rule for a run of either order (see sizes_for). The interleaved
    program keeps more configurations the wider its window: past DEFAULT_WINDOW the
    rule's headroom grows with the window's square (a bound the self-check guards: a
    space too small raises CapacityError naming its region)."""
    names = {"inputs": inputs, "more_names": more_names, "least_names": least_names}
    if order != "interleaved":
        return sizes_for(program, actions, facts, accounting=accounting, **names)
    w = effective_window(window, actions)
    headroom = HEADROOM * max(1.0, (w / DEFAULT_WINDOW) ** 2)
    return sizes_for(program, actions, facts, headroom, accounting="interleaved", **names)


def demo_facts(demo: Demo) -> int:
    """The facts a demonstration gives the machine: its world's properties and changes."""
    return sum(len(p) for p in demo.objects.values()) + sum(len(a.changes) for a in demo.actions)


def online_sizes(
    program: list[Any],
    objects: dict[str, dict[str, Any]],
    actions: int,
    accounting: str = DEFAULT_ACCOUNTING,
    order: str = DEFAULT_ORDER,
    window: int = DEFAULT_WINDOW,
) -> Sizes:
    """Memory sizes for a machine that will observe about `actions` actions in a world of
    `objects` (the sizing rule, with two changes per action, which also covers an
    update per action), with names for the world's new symbols and half INPUT_NAMES more
    for what the actions will bring (at least INPUT_NAMES in all)."""
    facts = sum(len(p) for p in objects.values()) + 2 * actions
    world = world_exprs(objects)
    more = INPUT_NAMES // 2
    return _sizes(program, actions, facts, accounting, order, window, world, more, INPUT_NAMES)


_COUNTED = ("attractors", "transitions", "bindings", "namespaces")


class OnlineInference:
    """Explanation as the demonstration happens: one machine runs the inference program,
    which reads each step when it is given and prints what changed in the best
    explanation (an `update`: the new part of the cover and how much of the old one it
    replaced), so an action costs the same whether it is the 10th or the 1,000th.

    The initial environment is fixed when the machine is built. The paper accounting's
    timeline grows as the demonstration goes on: there is no limit on its length unless
    `max_actions` sets one. The lean accounting's timeline is part of the program: it is
    built for `max_actions` actions (LEAN_ONLINE_ACTIONS if not given); so is the
    interleaved order's, whose update prints the whole cover, not its change. On the neural
    and check backends, memories without given `sizes` are sized for `expected_actions`
    (if not given ONLINE_ACTIONS, or the lean machine's `max_actions`; see
    `online_sizes`), and a run past what they hold stops with a MachineError that says
    so. `observe` takes one action, checks it (InputError naming the
    field), and returns the explanation of the demonstration so far. `run` is the
    latest RunResult, its metrics summed from `begin` on; `step_metrics` are the latest
    action's alone (its timesteps included)."""

    def __init__(
        self,
        kb: KB,
        objects: dict[str, dict[str, Any]],
        backend: str = "emulated",
        *,
        seed: int = 0,
        sizes: Sizes | None = None,
        max_actions: int | None = None,
        expected_actions: int | None = None,
        accounting: str = DEFAULT_ACCOUNTING,
        order: str = DEFAULT_ORDER,
        window: int = DEFAULT_WINDOW,
    ) -> None:
        _check_accounting(accounting)
        _check_order(order, window)
        self.kb = kb
        self.accounting = accounting
        self.order = order
        self.window = window
        self.objects = {o: dict(p) for o, p in objects.items()}
        if max_actions is None and (accounting == "lean" or order == "interleaved"):
            max_actions = LEAN_ONLINE_ACTIONS
        self.max_actions = max_actions
        if expected_actions is None:
            expected_actions = min(ONLINE_ACTIONS, max_actions or ONLINE_ACTIONS)
        self.expected_actions = expected_actions
        source = program_source(
            kb,
            max_actions,
            accounting,
            order=order,
            window=window,
            candidates=_candidates_for(kb, self.objects),
        )
        program = read_all(source, "<online>", max_depth=None)  # as in explain
        if sizes is None and backend != "emulated":
            sizes = online_sizes(program, self.objects, expected_actions, accounting, order, window)
        self.machine = Machine(program, backend, seed=seed, sizes=sizes)
        self.actions: list[Action] = []
        self.log = log_for(accounting, self.actions, order, steps=max_actions)
        self.trees: list[Tree] = []
        self.totals = dict.fromkeys((*_COUNTED, "timesteps"), 0)
        self.step_metrics: dict[str, int] = {}
        self.run: RunResult = self._feed(world_exprs(self.objects))

    def _feed(self, exprs: list[Any]) -> RunResult:
        # The machine's events are cleared before each feed, so that its metrics cost
        # the feed, not the run so far; they are summed here.
        before = self.machine.timesteps
        self.machine.built.net.clear_events()
        sized = ""
        if self.machine.backend != "emulated":
            sized = f"; its memories were sized for {self.expected_actions} actions"
        try:
            res = self.machine.feed(exprs)
        except MachineError as err:  # a self-check or a full pattern space
            raise MachineError(
                f"the inference machine stopped at action {len(self.actions)}: {err}{sized}"
            ) from err
        if res.error or res.mismatch or res.reason != "input_exhausted":
            stop = next((t for t in res.tokens if t in STOPS), None)
            what = stop or res.error or (res.mismatch and f"check mismatch: {res.mismatch}")
            what = what or res.reason
            hint = ""
            if self.machine.backend == "neural" and res.error:
                hint = " (on the neural backend: likely memories too small for the run; check)"
            raise MachineError(f"the inference machine stopped: {what}{hint}{sized}")
        step = {k: int(res.metrics.get(k, 0)) for k in _COUNTED}
        begun = "setup_timesteps" in self.totals
        step["timesteps"] = res.timesteps - (before if begun else res.metrics["setup_timesteps"])
        if not begun:
            self.totals["setup_timesteps"] = int(res.metrics["setup_timesteps"])
        for k, v in step.items():
            self.totals[k] += v
        self.step_metrics = step
        res.metrics = dict(self.totals)
        return res

    def observe(self, action: Action) -> list[Tree]:
        """Take the next action; return the best explanation of all actions so far."""
        n = len(self.actions)
        if self.max_actions is not None and n == self.max_actions:
            raise InputError(f"this machine was built for {n} actions", f"action {n}")
        for fld, msg in problems(self.kb, self.objects, action):
            raise InputError(msg, f"action {n}: {fld}")
        self.run = self._feed([*step_exprs(action), UPDATE])
        self.actions.append(action)
        self.log.read(read_all(self.run.output))
        self.trees = self.log.trees()
        return self.trees
