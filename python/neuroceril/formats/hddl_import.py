"""An HDDL domain, problem and plan as a knowledge base, a demonstration and the truth.

:func:`import_hddl` maps what today's formats can express and refuses the rest with a
named error at its ``file:line:col`` (docs/formats.md, section HDDL, says the mapping):

* **World.** HDDL's world is a set of ground facts; ours is object -> property ->
  value.  Every object (the problem's objects and the domain's constants) has
  ``identity`` = its declared type.  A predicate is held as:

  - nullary ``(p)``: property ``p`` of the object ``_world`` (a name HDDL cannot give an
    object, since HDDL names begin with a letter) = ``true``/``false``;
  - unary ``(p x)``: property ``p`` of ``x`` = ``true``/``false``;
  - unary ``(p x)`` that actions keep true of one object at a time (a group of
    predicates keeps one fact in the world: the robot's room, the block held): property
    ``p`` of ``_world`` = ``x``, so a method finds ``x`` from the world;
  - binary ``(p x y)`` when the domain makes it *functional* in ``x`` (a group of
    adds ``(p x y)`` deletes some ``(p x z)`` too, or no action adds it, and ``:init``
    gives each ``x`` at most one ``y``): property ``p`` of ``x`` = ``y``, ``none`` once
    deleted;
  - binary ``(p x y)`` functional in ``y`` only: property ``p`` of ``y`` = ``x``;
  - N-ary ``(p x y z ...)`` functional in ``x``: properties ``p.2``, ``p.3`` ... of ``x``;
  - any other ``(p x y ...)``: property ``p/y/...`` of ``x`` = ``true``/``false``.  The
    world keeps every fact this way; a KB constraint cannot name a property from a
    variable, so a method precondition that reads such a predicate with a variable
    beyond its first argument reads the fact's property for each object that variable
    may be, picked by an equality (at most MAX_STATIC; more is a named error that says
    why ``p`` is not functional), and a static ``p`` (in no action's effects) is one of
    its ``:init`` facts, a disjunction of equalities.

  Absent properties are false: the start world lists the facts that hold.

* **Knowledge base.** One schema per method (cause: the method's task; effects: its
  subtasks in order, an ``(unordered ...)`` group for an unordered network); the
  method's precondition, ``:constraints`` and typed parameters become the first effect's
  constraint, read at the start of the intention as HDDL reads a method's precondition.
  A variable that no subtask binds is found from the world where a functional
  precondition names it (``(at ?v ?l)`` with ``?v`` bound gives ``?l`` = ``(prop ?v
  'at)``); otherwise -- and always for a task parameter -- it is found as a planner
  finds it, ``(find ?l TYPE ...)``: an object of its type at the intention's start that
  satisfies the precondition, each one a hypothesis of its own for a task parameter. A
  method without subtasks yields no schema (it produces no action to observe); its task
  is *nullable*, and every method with a nullable subtask also yields the schemas with
  that subtask left out (as a grammar drops its empty productions). The empty method's
  precondition is read at the intention's start where the left-out subtasks come first;
  elsewhere it is not checked, the one approximation of the mapping, said here and in
  the docs. ``forall`` and ``exists`` are grounded over the problem's objects first (an
  ``and``, an ``or``).

* **Demonstration.** The plan's primitive actions in order, each checked against the
  domain (known action, arity, argument types, precondition in the world it runs in),
  with the changes its delete-then-add effects make; the goal must hold at the end.

* **Truth.** ``root_tasks``: the root tasks as the plan instantiates them (its ``root``
  line where it has one, else the problem's ``:htn``, an argument its ``:parameters``
  leave open written ``?x``), in order; ``tree``: the
  decomposition where the plan gives it (else ``null``), checked: each line's method
  binds its task and its children, and its precondition holds before its first action.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass, field
from typing import Any

from .demo import LITERALS, Action, Change, Demo, Value, format_demo, parse_demo
from .errors import FormatError
from .hddl import ROOT_TYPE, Atom, Domain, Formula, Method, Plan, Problem, is_var
from .kb import KB, Effect, Schema, format_kb, parse_kb, reserved_type_problem
from .reader import Pos, SList, Symbol, symbol_problem

__all__ = [
    "Imported",
    "Encoding",
    "import_hddl",
    "value_props",
    "WORLD_OBJECT",
    "TYPE_PROPERTY",
    "MAX_VARIANTS",
    "MAX_UNORDERED",
    "MAX_GROUND",
    "MAX_STATIC",
]

WORLD_OBJECT = "_world"
TYPE_PROPERTY = "identity"
# A method with k nullable subtasks yields up to 2**k schemas; past this many the KB
# would grow without bound for a domain of many optional steps, so it is refused.
MAX_VARIANTS = 64
# The KB's limit on one schema's admissible orders (kb.MAX_ORDERS = 720 = 6!).
MAX_UNORDERED = 6
# A forall/exists is grounded over the problem's objects; past this many instances of
# one quantifier the constraint would be too large to evaluate on the machine.
MAX_GROUND = 10_000
# A static relation read with variables is a disjunction over its facts; past this many
# the constraint would cost the machine too much on every hypothesis.
MAX_STATIC = 1_000
# The most predicates a group that makes a predicate functional may have (searched).
MAX_GROUP = 6


def _err(pos: Pos | None, fld: str, message: str, filename: str) -> FormatError:
    if pos is None:
        return FormatError(message, filename, 1, 1, fld)
    return FormatError(message, pos.file, pos.line, pos.column, fld)


@dataclass
class Encoding:
    """How each predicate is held in the object -> property -> value world."""

    # predicate -> nullary | unary | singleton | functional | inverse | relation
    kind: dict[str, str]
    why_not_functional: dict[str, str] = field(default_factory=dict)
    # a relation no action adds or deletes -> its facts (the same in every world)
    static: dict[str, list[tuple[str, ...]]] = field(default_factory=dict)
    # each predicate's argument types, and the objects of each type (its subtypes'
    # included): what a changing relation's variable may be
    arg_types: dict[str, list[str]] = field(default_factory=dict)
    objects_of: dict[str, list[str]] = field(default_factory=dict)


def _encoding(d: Domain, prob: Problem) -> Encoding:
    enc = Encoding({})
    changed = {a.name for op in d.actions.values() for a in op.adds + op.deletes}
    for p, params in d.predicates.items():
        n = len(params)
        if n == 0:
            enc.kind[p] = "nullary"
        elif n == 1:
            # true of one object at a time as actions change it (the robot's room):
            # held on _world, so a method finds the object from the world
            one = p in changed and _not_functional(d, prob, p, None) is None
            enc.kind[p] = "singleton" if one else "unary"
        elif n == 2:
            why = _not_functional(d, prob, p, 0)
            why_inverse = _not_functional(d, prob, p, 1) if why is not None else None
            if why is None:
                enc.kind[p] = "functional"
            elif why_inverse is None:
                enc.kind[p] = "inverse"
            else:
                enc.kind[p] = "relation"
                enc.why_not_functional[p] = f"{why}; nor the other way round: {why_inverse}"
        else:
            why = _not_functional(d, prob, p, 0)
            enc.kind[p] = "functional" if why is None else "relation"
            if why is not None:
                enc.why_not_functional[p] = why
    for p, kind in enc.kind.items():
        if kind == "relation" and p not in changed:
            enc.static[p] = sorted(a.args for a in prob.init if a.name == p)
    enc.arg_types = {p: [t for _, t in params] for p, params in d.predicates.items()}
    typed = {**d.constants, **prob.objects}
    for t in d.types:
        below = d.subtypes(t)
        enc.objects_of[t] = sorted(o for o, ot in typed.items() if ot in below)
    return enc


def _not_functional(d: Domain, prob: Problem, p: str, key: int | None) -> str | None:
    """Why predicate p is not functional in argument `key` (0: each first argument has
    at most one fact of p, 1: each second argument), or None when it is.

    p is functional when some group G of predicates that holds p keeps the invariant
    "each object is the key argument of at most one fact of G": :init keeps it, and
    every action that adds a fact of G for a key deletes one of G for the same key that
    its precondition requires (so it held, and was the only one), and never adds two for
    one key.  Two parameters that name one object could still break it; the importer's
    run of the plan checks every state for that.  G = {p} is the usual
    move (delete the old place, add the new); a larger G is found by search (Blocksworld:
    a block is on one block, on the table or held, so ``on`` is functional)."""
    groups: list[frozenset[str]] = [frozenset({p})]
    first_why: str | None = None
    tried: set[frozenset[str]] = set()
    while groups:
        g = groups.pop()
        if g in tried or len(g) > MAX_GROUP:
            continue
        tried.add(g)
        why, grow = _group_problem(d, prob, g, key)
        if why is None:
            return None
        first_why = first_why or why
        groups.extend(g | {q} for q in sorted(grow, reverse=True))
    return first_why


def _group_problem(
    d: Domain, prob: Problem, g: frozenset[str], key: int | None
) -> tuple[str | None, set[str]]:
    """Why group g does not keep its invariant (see _not_functional), or None; and the
    predicates that could witness the first failing add if they joined g.  With `key`
    None the invariant is "at most one fact of g in the world" (a robot in one room)."""

    def k_of(a: Atom) -> str | None:
        return None if key is None else a.args[key]

    if key is not None and any(len(d.predicates[q]) <= key for q in g):
        return "a member has no such argument", set()
    for op in d.actions.values():
        pre = [c[1] for c in _conjuncts(op.precondition) if c[0] == "atom"]
        adds = sorted(set(a for a in op.adds if a.name in g), key=str)
        for k in sorted({k_of(a) or "" for a in adds}):
            same = [a for a in adds if (k_of(a) or "") == k]
            if len(same) > 1:
                shown = " and ".join(map(str, same))
                whom = f"both for {k}" if key is not None else "at once"
                return f"action '{op.name}' adds {shown}, {whom}", set()
        for a in adds:
            k = k_of(a)
            witnesses = [
                x for x in op.deletes if key is None or (len(x.args) > key and x.args[key] == k)
            ]
            if any(x.name in g and x in pre for x in witnesses):
                continue
            if key is None:
                why = f"action '{op.name}' adds {a} without deleting another of its kind"
            else:
                hole = " ".join("_" if j != key else str(k) for j in range(len(a.args)))
                why = f"action '{op.name}' adds {a} without deleting another ({a.name} {hole})"
            return why, {x.name for x in witnesses if x in pre and x.name not in g}
    seen: dict[str, Atom] = {}
    for a in prob.init:
        if a.name in g:
            k = k_of(a) or ""
            if k in seen and seen[k] != a:
                where = f"{k} two values" if key is not None else "two of them"
                return f":init gives {where} ({seen[k]} and {a})", set()
            seen[k] = a
    return None, set()


def value_props(p: str, arity: int) -> list[str]:
    """The properties that hold the arguments after the first of a predicate functional
    in its first argument: ``p`` for a binary one, ``p.2`` ... ``p.N`` for an N-ary one."""
    return [p] if arity == 2 else [f"{p}.{k + 1}" for k in range(1, arity)]


def _props(enc: Encoding, a: Atom) -> list[tuple[str, str, Value]]:
    """A ground fact -> the (object, property, value) that say it holds."""
    kind = enc.kind[a.name]
    if kind == "nullary":
        return [(WORLD_OBJECT, a.name, "true")]
    if kind == "unary":
        return [(a.args[0], a.name, "true")]
    if kind == "singleton":
        return [(WORLD_OBJECT, a.name, a.args[0])]
    if kind == "functional":
        names = value_props(a.name, len(a.args))
        return [(a.args[0], n, v) for n, v in zip(names, a.args[1:])]
    if kind == "inverse":
        return [(a.args[1], a.name, a.args[0])]
    return [(a.args[0], "/".join((a.name, *a.args[1:])), "true")]


def _world(enc: Encoding, facts: set[Atom]) -> dict[tuple[str, str], Value]:
    out: dict[tuple[str, str], Value] = {}
    for a in sorted(facts, key=str):
        for obj, prop, val in _props(enc, a):
            out[(obj, prop)] = val
    return out


# ---------------------------------------------------------------------------- quantifiers


def _subst(f: Formula, m: dict[str, str]) -> Formula:
    tag = f[0]
    if tag == "atom":
        a = f[1]
        return ("atom", Atom(a.name, tuple(m.get(t, t) for t in a.args), a.pos), f[2])
    if tag == "=":
        return ("=", m.get(f[1], f[1]), m.get(f[2], f[2]), f[3])
    if tag == "not":
        return ("not", _subst(f[1], m), f[2])
    if tag in ("forall", "exists"):
        inner = {k: v for k, v in m.items() if k not in dict(f[1])}  # its own shadow
        return (tag, f[1], _subst(f[2], inner), f[3])
    return (tag, [_subst(g, m) for g in f[1]], f[2])


def _ground(f: Formula | None, d: Domain, types: dict[str, str], filename: str) -> Any:
    """f with every forall an ``and`` and every exists an ``or`` over the objects of
    its variables' types (the problem's world is finite, so this says the same)."""
    if f is None:
        return None
    tag = f[0]
    if tag in ("forall", "exists"):
        pools = [sorted(o for o, t in types.items() if d.is_subtype(t, qt)) for _, qt in f[1]]
        count = 1
        for pool in pools:
            count *= len(pool)
        if count > MAX_GROUND:
            raise _err(
                f[3],
                "condition",
                f"{tag} over {count:,} combinations of objects; at most {MAX_GROUND:,}",
                filename,
            )
        names = [v for v, _ in f[1]]
        parts = [
            _ground(_subst(f[2], dict(zip(names, combo))), d, types, filename)
            for combo in itertools.product(*pools)
        ]
        return ("and" if tag == "forall" else "or", parts, f[3])
    if tag == "not":
        return ("not", _ground(f[1], d, types, filename), f[2])
    if tag in ("and", "or"):
        return (tag, [_ground(g, d, types, filename) for g in f[1]], f[2])
    return f


def _grounded(d: Domain, prob: Problem, types: dict[str, str]) -> tuple[Domain, Problem]:
    """The domain and problem with their quantifiers grounded."""

    def g(f: Formula | None, filename: str = d.filename) -> Any:
        return _ground(f, d, types, filename)

    methods = [
        dataclasses.replace(
            m,
            precondition=g(m.precondition),
            network=dataclasses.replace(m.network, constraints=g(m.network.constraints)),
        )
        for m in d.methods
    ]
    actions = {
        k: dataclasses.replace(op, precondition=g(op.precondition)) for k, op in d.actions.items()
    }
    return (
        dataclasses.replace(d, methods=methods, actions=actions),
        dataclasses.replace(prob, goal=g(prob.goal, prob.filename)),
    )


# ---------------------------------------------------------------------------- the KB


def _q(x: str) -> SList:
    return SList([Symbol("quote"), Symbol(x)])


def _lst(*xs: Any) -> SList:
    return SList(list(xs))


class _Unexpressible(Exception):
    def __init__(self, pos: Pos | None, message: str) -> None:
        super().__init__(message)
        self.pos = pos
        self.message = message


def _term(t: str, env: dict[str, Any], pos: Pos | None) -> Any:
    if is_var(t):
        if t not in env:
            raise _Unexpressible(pos, f"variable '{t}' is bound by no subtask")
        return env[t]
    return _q(t)


def _truthy(e: Any) -> SList:
    return _lst(Symbol("eq"), _lst(Symbol("try"), e), _q("true"))


def _translate(f: Formula, env: dict[str, Any], enc: Encoding) -> SList:
    """A condition -> a KB constraint over the world at the intention's start."""
    tag = f[0]
    if tag == "atom":
        a: Atom = f[1]
        kind = enc.kind[a.name]
        if kind == "nullary":
            return _truthy(_lst(Symbol("prop"), _q(WORLD_OBJECT), _q(a.name)))
        first = _term(a.args[0], env, a.pos)
        if kind == "unary":
            return _truthy(_lst(Symbol("prop"), first, _q(a.name)))
        if kind == "singleton":
            held = _lst(Symbol("try"), _lst(Symbol("prop"), _q(WORLD_OBJECT), _q(a.name)))
            return _lst(Symbol("eq"), held, first)
        if kind == "inverse":
            key, val = _term(a.args[1], env, a.pos), first
            return _lst(
                Symbol("eq"), _lst(Symbol("try"), _lst(Symbol("prop"), key, _q(a.name))), val
            )
        if kind == "functional":
            tests = [
                _lst(
                    Symbol("eq"),
                    _lst(Symbol("try"), _lst(Symbol("prop"), first, _q(n))),
                    _term(t, env, a.pos),
                )
                for n, t in zip(value_props(a.name, len(a.args)), a.args[1:])
            ]
            return tests[0] if len(tests) == 1 else _lst(Symbol("and"), *tests)
        rest = a.args[1:]
        if any(is_var(t) for t in rest) and a.name in enc.static:
            return _static_test(a, env, enc)
        if any(is_var(t) for t in rest):
            return _relation_test(a, first, env, enc)
        return _truthy(_lst(Symbol("prop"), first, _q("/".join((a.name, *rest)))))
    if tag == "=":
        return _lst(Symbol("eq"), _term(f[1], env, f[3]), _term(f[2], env, f[3]))
    if tag == "not":
        return _lst(Symbol("not"), _translate(f[1], env, enc))
    return _lst(Symbol(tag), *(_translate(g, env, enc) for g in f[1]))


def _relation_test(a: Atom, first: Any, env: dict[str, Any], enc: Encoding) -> SList:
    """A changing relation read with variables beyond its first argument: its fact for
    the values they have, looked up as the property that fact is held as -- for each
    way to give them objects of their types, at most MAX_STATIC, the equalities that
    pick it and that property: (or (and (eq ?y 'b1) (prop ?x 'on/b1)) ...). The values
    are the world's at the intention's start, as every constraint reads it."""
    rest = list(a.args[1:])
    names = list(dict.fromkeys(t for t in rest if is_var(t)))
    types = enc.arg_types[a.name][1:]
    per: dict[str, list[str]] = {}
    for t, ty in zip(rest, types):
        if is_var(t):
            objs = set(enc.objects_of.get(ty, []))
            per[t] = sorted(objs & set(per[t])) if t in per else sorted(objs)
    ways = math.prod(len(per[v]) for v in names)
    if ways > MAX_STATIC:
        raise _Unexpressible(
            a.pos,
            f"predicate '{a.name}' is held as properties '{a.name}/...' (not functional: "
            f"{enc.why_not_functional[a.name]}), and {a} may be {ways:,} of its facts; a "
            f"constraint lists at most {MAX_STATIC:,}",
        )
    alts = []
    for combo in itertools.product(*(per[v] for v in names)):
        value = dict(zip(names, combo))
        prop = "/".join((a.name, *(value.get(t, t) for t in rest)))
        tests = [_lst(Symbol("eq"), _term(v, env, a.pos), _q(o)) for v, o in value.items()]
        alts.append(_lst(Symbol("and"), *tests, _truthy(_lst(Symbol("prop"), first, _q(prop)))))
    if not alts:
        return _lst(Symbol("or"))  # no object of the type: the fact never holds
    return alts[0] if len(alts) == 1 else _lst(Symbol("or"), *alts)


def _static_test(a: Atom, env: dict[str, Any], enc: Encoding) -> SList:
    """A static relation read with variables: one of its facts, by equalities (its facts
    are those of :init in every world), at most MAX_STATIC of them."""
    facts = [f for f in enc.static[a.name] if all(is_var(t) or t == v for t, v in zip(a.args, f))]
    if len(facts) > MAX_STATIC:
        raise _Unexpressible(
            a.pos,
            f"predicate '{a.name}' (held as properties '{a.name}/...', static) has "
            f"{len(facts):,} facts that {a} may be; a constraint lists at most {MAX_STATIC:,}",
        )
    alts = []
    for f in facts:
        tests = [
            _lst(Symbol("eq"), _term(t, env, a.pos), _q(v)) for t, v in zip(a.args, f) if is_var(t)
        ]
        alts.append(tests[0] if len(tests) == 1 else _lst(Symbol("and"), *tests))
    return alts[0] if len(alts) == 1 else _lst(Symbol("or"), *alts)


def _conjuncts(f: Formula | None) -> list[Formula]:
    if f is None:
        return []
    if f[0] == "and":
        return [c for g in f[1] for c in _conjuncts(g)]
    return [f]


def _formula_vars(f: Formula) -> set[str]:
    if f[0] == "atom":
        return {t for t in f[1].args if is_var(t)}
    if f[0] == "=":
        return {t for t in f[1:3] if is_var(t)}
    if f[0] == "not":
        return _formula_vars(f[1])
    return {v for g in f[1] for v in _formula_vars(g)}


def _type_check(d: Domain, e: Any, t: str) -> SList:
    below = sorted(d.subtypes(t))
    got = _lst(Symbol("try"), _lst(Symbol("prop"), e, _q(TYPE_PROPERTY)))
    tests = [_lst(Symbol("eq"), got, _q(s)) for s in below]
    return tests[0] if len(tests) == 1 else _lst(Symbol("or"), *tests)


def _declared(d: Domain, name: str) -> list[tuple[str, str]]:
    if name in d.tasks:
        return d.tasks[name].params
    return d.actions[name].params


def _schema(d: Domain, enc: Encoding, m: Method, keep: list[int]) -> Schema:
    """The schema of method m with only the subtasks `keep` (indices into its network,
    in execution order); raises _Unexpressible for what the KB cannot say."""
    subs = m.network.subtasks
    pins: list[SList] = []
    named: dict[str, str] = {}  # constant -> its variable: one for every place it occurs

    def var_of(t: str) -> str:
        if is_var(t):
            return t
        if t not in named:
            named[t] = f"?_c{len(named)}"
            pins.append(_lst(Symbol("eq"), Symbol(named[t]), _q(t)))
        return named[t]

    cparams = tuple(var_of(t) for t in m.task.args)
    effects: list[tuple[str, tuple[str, ...]]] = []
    bound: set[str] = set()
    covered: dict[str, list[str]] = {}  # variable -> declared types of its subtask places
    for k in keep:
        a = subs[k][1]
        params = tuple(var_of(t) for t in a.args)
        effects.append((a.name, params))
        bound |= set(params)
        for (_, t), v in zip(_declared(d, a.name), params):
            covered.setdefault(v, []).append(t)
    left = " left once the empty ones are dropped"
    # A variable no subtask binds is found from the world, as a planner binds it: one
    # of the objects of its type at the intention's start that satisfy the precondition
    # (a task parameter: each such object a hypothesis; kb/README.md, "Variables found
    # from the world"). A task parameter first; the others where no functional
    # precondition names them.
    found: dict[str, tuple[str, ...]] = {}

    def kinds_of(v: str) -> tuple[str, ...]:
        const = next((c for c, n in named.items() if n == v), None)
        t = d.constants.get(const, ROOT_TYPE) if const is not None else m.params.get(v, ROOT_TYPE)
        return tuple(sorted(d.subtypes(t)))

    for v in cparams:
        if v not in bound and v not in found:
            found[v] = kinds_of(v)
    env: dict[str, Any] = {v: Symbol(v) for v in [*bound, *found]}
    conds = _conjuncts(m.precondition) + _conjuncts(m.network.constraints)
    # Find unbound variables from functional preconditions, until nothing more is found.
    defining: dict[int, Any] = {}
    grew = True
    while grew:
        grew = False
        for i, c in enumerate(conds):
            if i in defining or c[0] != "atom":
                continue
            a = c[1]
            kind = enc.kind[a.name]
            if kind == "singleton" and is_var(a.args[0]) and a.args[0] not in env:
                e = _lst(Symbol("try"), _lst(Symbol("prop"), _q(WORLD_OBJECT), _q(a.name)))
                env[a.args[0]] = e
                defining[i] = ([e], False)
                covered.setdefault(a.args[0], []).append(d.predicates[a.name][0][1])
                grew = True
                continue
            if kind not in ("functional", "inverse"):
                continue
            if kind == "functional":
                key, vals = 0, list(range(1, len(a.args)))
                names = value_props(a.name, len(a.args))
            else:
                key, vals, names = 1, [0], [a.name]
            ready = not is_var(a.args[key]) or a.args[key] in env
            free = [j for j in vals if is_var(a.args[j]) and a.args[j] not in env]
            if not ready or not free:
                continue
            holder = _term(a.args[key], env, a.pos)
            got = []
            for j in free:
                if a.args[j] in env:  # a variable repeated in the atom, found just now
                    continue
                e = _lst(Symbol("try"), _lst(Symbol("prop"), holder, _q(names[vals.index(j)])))
                env[a.args[j]] = e
                got.append(e)
                covered.setdefault(a.args[j], []).append(d.predicates[a.name][j][1])
            defining[i] = (got, len(got) < len(vals))
            grew = True
    parts: list[SList] = list(pins)
    for i, c in enumerate(conds):
        if i in defining:
            # the values it names exist; and the rest of the atom holds, if it says more
            got, more = defining[i]
            for e in got:
                parts.append(
                    _lst(Symbol("and"), e, _lst(Symbol("not"), _lst(Symbol("eq"), e, _q("none"))))
                )
            if more:
                parts.append(_translate(c, env, enc))
            continue
        for v in sorted(v for v in _formula_vars(c) if v not in env):
            if v not in m.params:
                raise _Unexpressible(
                    c[-1],
                    f"variable {v} of method '{m.name}' is not a parameter of the method"
                    + (left if len(keep) < len(subs) else ""),
                )
            found[v] = kinds_of(v)
            env[v] = Symbol(v)
        parts.append(_translate(c, env, enc))
    for c in _empty_prefix(d, m, keep):
        # read where it can be; where not, the documented approximation: not checked
        if all(v in env for v in _formula_vars(c)):
            try:
                parts.append(_translate(c, env, enc))
            except _Unexpressible:
                pass
    for v, t in m.params.items():
        if v not in env or t == ROOT_TYPE or v in found:  # a found one is of its kinds
            continue
        if any(d.is_subtype(ct, t) for ct in covered.get(v, [])):
            continue  # the subtask's own declared type already implies it
        parts.append(_type_check(d, env[v], t))
    constraint: Any = None
    if len(parts) == 1:
        constraint = parts[0]
    elif parts:
        constraint = _lst(Symbol("and"), *parts)
    effs = tuple(
        Effect(name, params, constraint if i == 0 else None)
        for i, (name, params) in enumerate(effects)
    )
    groups: tuple[tuple[int, ...], ...] = ()
    if m.network.order is None and len(effs) >= 2:
        if len(effs) > MAX_UNORDERED:
            raise _Unexpressible(
                m.pos,
                f"method '{m.name}' has {len(effs)} unordered subtasks; a schema takes at "
                f"most {MAX_UNORDERED} in any order (kb.MAX_ORDERS)",
            )
        groups = (tuple(range(len(effs))),)
    return Schema(m.task.name, cparams, effs, groups, finds=tuple(found.items()))


def _empty_prefix(d: Domain, m: Method, keep: list[int]) -> list[Formula]:
    """What the subtasks left out before the first kept one required: each decomposed by
    an empty method whose precondition held where the intention starts, so the schema
    reads it there (one alternative an empty method of its task).  A subtask that could
    also be empty through non-empty methods, or whose empty method reads a variable its
    task does not pass, is left unread -- the approximation the docs name."""
    order = m.network.order
    if order is None or not keep:
        return []
    out: list[Formula] = []
    for k in order[: order.index(keep[0])]:
        atom = m.network.subtasks[k][1]
        ways = [e for e in d.methods if e.task.name == atom.name]
        empty = [e for e in ways if not e.network.subtasks]
        if len(empty) < len(ways) and _can_be_empty_otherwise(d, atom.name):
            continue
        alts: list[Formula] = []
        for e in empty:
            if e.precondition is None:
                alts = []
                break  # always possible: nothing to read
            binding = dict(zip(e.task.args, atom.args))
            free = _formula_vars(e.precondition) - {t for t in e.task.args if is_var(t)}
            if free or any(not is_var(t) for t in e.task.args):
                alts = []
                break  # an existential or a constant argument: not read, approximated
            alts.append(_subst(e.precondition, binding))
        if alts:
            out.append(alts[0] if len(alts) == 1 else ("or", alts, m.pos))
    return out


def _can_be_empty_otherwise(d: Domain, task: str) -> bool:
    """Whether task decomposes into nothing through a method that has subtasks."""
    null = _nullable(d)
    return any(
        e.task.name == task
        and e.network.subtasks
        and all(a.name in null for _, a in e.network.subtasks)
        for e in d.methods
    )


def nullable_tasks(d: Domain) -> set[str]:
    """The domain's tasks that some decomposition turns into no action at all."""
    return _nullable(d)


def _nullable(d: Domain) -> set[str]:
    null: set[str] = set()
    grew = True
    while grew:
        grew = False
        for m in d.methods:
            if m.task.name not in null and all(a.name in null for _, a in m.network.subtasks):
                null.add(m.task.name)
                grew = True
    return null


def _kb(d: Domain, enc: Encoding) -> tuple[KB, dict[int, list[str]]]:
    null = _nullable(d)
    schemas: list[Schema] = []
    comments: dict[int, list[str]] = {}
    seen: set[str] = set()
    for m in d.methods:
        subs = m.network.subtasks
        order = m.network.order if m.network.order is not None else list(range(len(subs)))
        optional = [k for k in order if subs[k][1].name in null]
        if len(subs) == 0:
            continue
        if 2 ** len(optional) > MAX_VARIANTS:
            raise _err(
                m.pos,
                f"domain.methods.{m.name}",
                f"method '{m.name}' has {len(optional)} subtasks that may decompose into "
                f"nothing: {2 ** len(optional)} schemas, more than {MAX_VARIANTS}",
                d.filename,
            )
        for r in range(len(optional) + 1):
            for dropped in itertools.combinations(optional, r):
                keep = [k for k in order if k not in dropped]
                if not keep:
                    continue
                try:
                    s = _schema(d, enc, m, keep)
                except _Unexpressible as exc:
                    raise _err(
                        exc.pos, f"domain.methods.{m.name}", exc.message, d.filename
                    ) from None
                key = str(s) + repr([e.constraint for e in s.effects])
                if key in seen:
                    continue
                seen.add(key)
                note = f"method {m.name}"
                if dropped:
                    note += (
                        " without "
                        + ", ".join(f"{subs[k][0]} {subs[k][1]}" for k in dropped)
                        + " (decomposed into nothing)"
                    )
                comments[len(schemas)] = [note]
                schemas.append(s)
    return KB(schemas), comments


# ---------------------------------------------------------------------------- the plan


def _holds(f: Formula | None, facts: set[Atom], binding: dict[str, str]) -> bool:
    if f is None:
        return True
    tag = f[0]
    if tag == "atom":
        a = f[1]
        return Atom(a.name, tuple(binding.get(t, t) for t in a.args)) in facts
    if tag == "=":
        return binding.get(f[1], f[1]) == binding.get(f[2], f[2])
    if tag == "not":
        return not _holds(f[1], facts, binding)
    if tag == "and":
        return all(_holds(g, facts, binding) for g in f[1])
    return any(_holds(g, facts, binding) for g in f[1])


def _failing(f: Formula | None, facts: set[Atom], binding: dict[str, str]) -> str:
    """The first conjunct of f that does not hold, as text."""
    for c in _conjuncts(f):
        if not _holds(c, facts, binding):
            return _show(c, binding)
    return "?"


def _show(f: Formula, b: dict[str, str]) -> str:
    tag = f[0]
    if tag == "atom":
        return str(Atom(f[1].name, tuple(b.get(t, t) for t in f[1].args)))
    if tag == "=":
        return f"(= {b.get(f[1], f[1])} {b.get(f[2], f[2])})"
    if tag == "not":
        return f"(not {_show(f[1], b)})"
    return f"({tag} {' '.join(_show(g, b) for g in f[1])})"


def _label(a: Atom) -> str:
    return f"{a.name}({', '.join(a.args)})"


@dataclass
class Imported:
    """What import_hddl makes: the KB (with a comment per schema), the demo, the truth."""

    kb: KB
    kb_comments: dict[int, list[str]]
    demo: Demo
    truth: dict[str, Any]
    encoding: Encoding


def _name_ok(name: str, pos: Pos | None, fld: str, what: str, filename: str) -> None:
    problem = symbol_problem(name) or reserved_type_problem(name)
    if problem is None and name in LITERALS:
        problem = f"'{name}' is a literal value of the demo format"
    if problem:
        raise _err(
            pos,
            fld,
            f"{what} '{name}' cannot be written in the demo/KB formats: {problem}",
            filename,
        )


def import_hddl(d: Domain, prob: Problem, plan: Plan) -> Imported:
    """Take a domain, a problem and a plan; return the KB, demo and truth (FormatError
    naming the file:line:col of what does not fit)."""
    enc = _encoding(d, prob)
    for name in d.predicates:
        if name == TYPE_PROPERTY:
            raise _err(
                d.predicate_pos.get(name),
                f"domain.:predicates.{name}",
                f"predicate '{name}' would take the property that holds an object's type",
                d.filename,
            )
        _name_ok(
            name, d.predicate_pos.get(name), f"domain.:predicates.{name}", "predicate", d.filename
        )
    for t in d.tasks.values():
        _name_ok(t.name, t.pos, f"domain.tasks.{t.name}", "task", d.filename)
    for op in d.actions.values():
        _name_ok(op.name, op.pos, f"domain.actions.{op.name}", "action", d.filename)
    types = {**d.constants, **prob.objects}
    for o in types:
        _name_ok(o, prob.object_pos.get(o), "problem.:objects", "object", prob.filename)
    d, prob = _grounded(d, prob, types)
    kb, comments = _kb(d, enc)

    # --- the demonstration: run the plan in the problem's world
    facts = set(Atom(a.name, a.args) for a in prob.init)
    # the facts before each action and after the last, for checking the decomposition
    keep_states = plan.roots is not None
    states = [facts]
    objects: dict[str, dict[str, Value]] = {o: {TYPE_PROPERTY: t} for o, t in types.items()}
    if any(k in ("nullary", "singleton") for k in enc.kind.values()):
        objects[WORLD_OBJECT] = {}
    world = _world(enc, facts)
    for (o, p), v in world.items():
        objects[o][p] = v
    actions: list[Action] = []
    step_index: dict[int, int] = {}
    for i, st in enumerate(plan.steps):
        a = st.atom
        fld = f"plan.actions[{i}]"
        if a.name not in d.actions:
            what = (
                "a compound task, not a primitive action" if a.name in d.tasks else "unknown action"
            )
            raise _err(a.pos, fld, f"'{a.name}': {what}", plan.filename)
        op = d.actions[a.name]
        if len(a.args) != len(op.params):
            raise _err(
                a.pos,
                fld,
                f"'{a.name}' takes {len(op.params)} argument(s), got {len(a.args)}",
                plan.filename,
            )
        for j, ((v, t), x) in enumerate(zip(op.params, a.args)):
            if x not in types:
                raise _err(a.pos, f"{fld}.args[{j}]", f"unknown object '{x}'", plan.filename)
            if not d.is_subtype(types[x], t):
                raise _err(
                    a.pos,
                    f"{fld}.args[{j}]",
                    f"'{x}' is a {types[x]}, not a {t} ({v} of {a.name})",
                    plan.filename,
                )
        binding = {v: x for (v, _), x in zip(op.params, a.args)}
        if not _holds(op.precondition, facts, binding):
            raise _err(
                a.pos,
                fld,
                f"precondition of {a} does not hold: {_failing(op.precondition, facts, binding)}",
                plan.filename,
            )
        after = set(facts)
        for x in op.deletes:
            after.discard(Atom(x.name, tuple(binding.get(t, t) for t in x.args)))
        added = [Atom(x.name, tuple(binding.get(t, t) for t in x.args)) for x in op.adds]
        after |= set(added)
        for x in added:
            kind = enc.kind[x.name]
            if kind == "singleton" and len({f for f in after if f.name == x.name}) > 1:
                held = " and ".join(sorted(str(f) for f in after if f.name == x.name))
                raise _err(
                    a.pos,
                    fld,
                    f"{a} makes {held} hold at once, but '{x.name}' is held as one value",
                    plan.filename,
                )
            # the domain's invariant (_not_functional) holds unless two parameters of one
            # action name the same object (two adds, one key): the run checks that
            if kind in ("functional", "inverse"):
                key = 0 if kind == "functional" else 1
                vals = {f for f in after if f.name == x.name and f.args[key] == x.args[key]}
                if len(vals) > 1:
                    raise _err(
                        a.pos,
                        fld,
                        f"{a} makes {' and '.join(sorted(map(str, vals)))} hold at once, but "
                        f"'{x.name}' is held as one value of {x.args[key]}",
                        plan.filename,
                    )
        # Only the facts that changed can change a property: a plan of N actions in a
        # world of F facts costs N times the effects, not N times F.
        new_world = dict(world)
        for f in sorted(facts - after, key=str):
            for obj, prop, _ in _props(enc, f):
                new_world.pop((obj, prop), None)
        for f in sorted(after - facts, key=str):
            for obj, prop, val in _props(enc, f):
                new_world[(obj, prop)] = val
        changes = []
        touched = {(o, p) for f in facts ^ after for o, p, _ in _props(enc, f)}
        for key in sorted(touched):
            before_v, after_v = world.get(key), new_world.get(key)
            if before_v == after_v:
                continue
            obj, prop = key
            # a fact that stops holding: false for a truth value, none for an object
            gone: Value = "false" if before_v == "true" else "none"
            changes.append(Change(obj, prop, after_v if after_v is not None else gone))
        actions.append(Action(a.name, a.args, changes, pos=a.pos))
        step_index[st.id] = i
        facts, world = after, new_world
        if keep_states:
            states.append(facts)
    if prob.goal is not None and not _holds(prob.goal, facts, {}):
        pos = prob.goal[-1]
        raise _err(
            pos,
            "problem.:goal",
            f"the plan does not reach the goal: {_failing(prob.goal, facts, {})}",
            prob.filename,
        )
    name = prob.name
    _name_ok(name, None, "problem", "problem name", prob.filename)
    demo = Demo(name, f"HDDL {d.name} / {prob.name}", objects, actions)

    truth = _truth(d, prob, plan, step_index, states)
    # Never write what our readers cannot load: read both back here.
    kb_text = format_kb(kb, comments=comments)
    kb = parse_kb(kb_text, "domain.kb")
    parse_demo(format_demo(demo), "plan.demo")
    return Imported(kb, comments, demo, truth, enc)


def _unify(pattern: tuple[str, ...], values: tuple[str, ...], binding: dict[str, str]) -> bool:
    """Extend binding so that pattern (variables and constants) matches values."""
    if len(pattern) != len(values):
        return False
    for t, v in zip(pattern, values):
        if is_var(t):
            if binding.setdefault(t, v) != v:
                return False
        elif t != v:
            return False
    return True


def _method_binding(m: Method, dec: Any, kids: list[Atom]) -> dict[str, str] | str:
    """The binding of m's variables that makes its task the line's task and its subtasks
    the line's children (listed in the written order or in the execution order), or why
    there is none."""
    subs = [a for _, a in m.network.subtasks]
    orders = [list(range(len(subs)))]
    if m.network.order is not None and m.network.order != orders[0]:
        orders.append(m.network.order)
    why = ""
    for order in orders:
        binding: dict[str, str] = {}
        if not _unify(m.task.args, dec.atom.args, binding):
            return f"method '{m.name}' decomposes {m.task}, which does not match {dec.atom}"
        for j, k in enumerate(order):
            if subs[k].name != kids[j].name or not _unify(subs[k].args, kids[j].args, binding):
                why = why or (
                    f"child {j + 1} {kids[j]} does not match subtask {subs[k]} of method "
                    f"'{m.name}' with {dec.atom}"
                )
                break
        else:
            return binding
    return why


def _satisfy(
    conds: list[Formula], facts: set[Atom], binding: dict[str, str]
) -> dict[str, str] | None:
    """A binding extending `binding` under which all of conds hold (variables that are
    still free are found from the facts, as a planner chooses them), or None."""
    for i, c in enumerate(conds):
        if c[0] == "atom" and any(is_var(t) and t not in binding for t in c[1].args):
            rest = conds[:i] + conds[i + 1 :]
            a = c[1]
            for f in facts:
                if f.name == a.name:
                    b = dict(binding)
                    if _unify(a.args, f.args, b):
                        found = _satisfy(rest, facts, b)
                        if found is not None:
                            return found
            return None
    return binding if all(_holds(c, facts, binding) for c in conds) else None


def _compiled_top(d: Domain, plan: Plan, sid: int) -> bool:
    dec = plan.decompositions.get(sid)
    return dec is not None and dec.atom.name.startswith("__top") and dec.atom.name not in d.tasks


def _children(plan: Plan, sid: int) -> list[int]:
    return plan.decompositions[sid].children


def _truth(
    d: Domain, prob: Problem, plan: Plan, step_index: dict[int, int], states: list[set[Atom]]
) -> dict[str, Any]:
    """root_tasks and the tree, checked against the domain where the plan gives one: each
    line's method decomposes its task into its children, its precondition holding before
    its first action."""
    methods = {m.name: m for m in d.methods}
    atoms = {st.id: st.atom for st in plan.steps}
    atoms.update({k: dec.atom for k, dec in plan.decompositions.items()})
    used: set[int] = set()

    def node(sid: int, fld: str) -> dict[str, Any]:
        if sid in step_index:
            if sid in used:
                raise _err(
                    plan.steps[step_index[sid]].atom.pos,
                    fld,
                    f"step {sid} is used twice",
                    plan.filename,
                )
            used.add(sid)
            k = step_index[sid]
            return {"action": _label(plan.steps[k].atom), "step": k}
        dec = plan.decompositions[sid]
        if dec.atom.name not in d.tasks:
            raise _err(dec.pos, fld, f"unknown task '{dec.atom.name}'", plan.filename)
        m = methods.get(dec.method)
        if m is None:
            raise _err(dec.pos, fld, f"unknown method '{dec.method}'", plan.filename)
        if m.task.name != dec.atom.name:
            raise _err(
                dec.pos,
                fld,
                f"method '{m.name}' decomposes '{m.task.name}', not '{dec.atom.name}'",
                plan.filename,
            )
        if len(dec.children) != len(m.network.subtasks):
            raise _err(
                dec.pos,
                fld,
                f"method '{m.name}' has {len(m.network.subtasks)} subtasks, the line gives "
                f"{len(dec.children)}",
                plan.filename,
            )
        kids = [node(k, f"plan.step[{k}]") for k in dec.children]
        binding = _method_binding(m, dec, [atoms[k] for k in dec.children])
        if isinstance(binding, str):
            raise _err(dec.pos, fld, binding, plan.filename)
        start = min((first(c) for c in kids), default=float("inf"))
        if m.precondition is not None and start != float("inf"):
            facts = states[int(start)]
            if _satisfy(_conjuncts(m.precondition), facts, binding) is None:
                raise _err(
                    dec.pos,
                    fld,
                    f"the precondition of method '{m.name}' does not hold before its first "
                    f"action (step {plan.steps[int(start)].id}): "
                    f"{_failing(m.precondition, facts, binding)}",
                    plan.filename,
                )
        return {"task": _label(dec.atom), "method": m.name, "children": kids}

    def first(n: dict[str, Any]) -> float:
        if "step" in n:
            return n["step"]
        return min((first(c) for c in n["children"]), default=float("inf"))

    if plan.roots is not None:
        # Planners that compile the initial network into one task print its root,
        # '__top' (not a task of the domain): its children are the root tasks.
        roots = list(plan.roots)
        while any(_compiled_top(d, plan, r) for r in roots):
            roots = [
                k for r in roots for k in (_children(plan, r) if _compiled_top(d, plan, r) else [r])
            ]
        tree = [node(r, f"plan.root[{r}]") for r in roots]
        unused = sorted(set(step_index) - used)
        if unused:
            st = plan.steps[step_index[unused[0]]]
            raise _err(
                st.atom.pos, "plan.root", f"step {st.id} is under no root task", plan.filename
            )
        if prob.htn is not None and prob.htn.order is None:
            tree.sort(key=first)
        roots = [n["task"] for n in tree]
        empty = [n["task"] for n in tree if first(n) == float("inf")]
        return {
            "domain": d.name,
            "problem": prob.name,
            "root_tasks": roots,
            "empty_root_tasks": empty,
            "tree": tree,
        }
    roots = []
    if prob.htn is not None:
        order = prob.htn.order if prob.htn.order is not None else range(len(prob.htn.subtasks))
        roots = [_label(prob.htn.subtasks[k][1]) for k in order]
    return {
        "domain": d.name,
        "problem": prob.name,
        "root_tasks": roots,
        "empty_root_tasks": None,
        "tree": None,
    }
