"""Non-neural CERIL-style baseline: exhaustive parsimonious covering (Katz et al. 2017).

Given a Demo and a KB, every intention that can explain a contiguous span of the
observed actions is derived bottom-up (schemas applied recursively to actions and to
already-derived intentions, with unification of repeated parameter names and constraint
checks against the environment at the start of the span).  A *cover* is a sequence of
actions/intentions whose spans tile the whole demo without gaps or overlaps; the
explanation is the set of covers of minimum cardinality, each with its full tree.

Derivation follows Algorithm 1's evocation/prediction scheme (hypotheses wait at the
timepoint where they predict their next effect) but keeps *every* plausible intention
instead of only parsimony pointers, so all covers can be counted and enumerated.

Constraint language semantics (see :mod:`neuroceril.kb`): values are symbols (``str``)
and numbers; ``NIL`` and ``false`` are false, everything else is true; ``eq``/``not``
return ``true`` or ``NIL``.  A lookup of a missing object/property raises
:class:`ConstraintLookupError`, which ``try`` catches; if it escapes the whole
constraint, the constraint counts as not satisfied (the hypothesis is abandoned).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from .demo import Demo, Value, environment_states
from .explanation import Tree
from .kb import KB, Effect, Schema, constraint_variables
from .reader import Symbol, to_source

__all__ = [
    "ConstraintLookupError",
    "ConstraintError",
    "evaluate_constraint",
    "truthy",
    "Node",
    "Explanation",
    "Chart",
    "build_chart",
    "explain",
    "baseline_text",
    "node_to_tree",
]

Env = Mapping[str, Mapping[str, Value]]
TRUE, NIL = "true", "NIL"
_FALSE_VALUES = frozenset({"NIL", "nil", "false"})


class ConstraintLookupError(LookupError):
    """A constraint read a property of a missing object, or a missing property."""


class ConstraintError(RuntimeError):
    """A constraint is malformed at evaluation time (unbound variable, bad operator)."""


def truthy(v: Any) -> bool:
    """Take a constraint value; return False for NIL/nil/false, True otherwise."""
    return not (isinstance(v, str) and v in _FALSE_VALUES)


def _const(x: Any) -> Value:
    if isinstance(x, Symbol):
        return x.name
    if isinstance(x, (int, float)) and not isinstance(x, bool):
        return x
    raise ConstraintError(f"cannot quote {x!r}")


def evaluate_constraint(expr: Any, bindings: Mapping[str, Value], env: Env) -> Value:
    """Take a constraint expression, variable bindings and an environment
    (obj -> prop -> value); return the constraint's value (``true``/``NIL`` for tests).

    Raises ConstraintLookupError for an uncaught missing object/property.
    """
    if isinstance(expr, Symbol):
        if expr.name in ("NIL", "nil", "true", "false"):
            return expr.name
        if expr.name not in bindings:
            raise ConstraintError(f"unbound variable '{expr.name}'")
        return bindings[expr.name]
    if isinstance(expr, (int, float)) and not isinstance(expr, bool):
        return expr
    if not isinstance(expr, (list, tuple)) or not expr or not isinstance(expr[0], Symbol):
        raise ConstraintError(f"not a constraint expression: {expr!r}")
    op, args = expr[0].name, expr[1:]
    if op == "quote":
        return _const(args[0])
    if op == "eq":
        a = evaluate_constraint(args[0], bindings, env)
        b = evaluate_constraint(args[1], bindings, env)
        return TRUE if a == b else NIL
    if op == "not":
        return NIL if truthy(evaluate_constraint(args[0], bindings, env)) else TRUE
    if op == "and":
        value: Value = TRUE
        for a in args:
            value = evaluate_constraint(a, bindings, env)
            if not truthy(value):
                return NIL
        return value
    if op == "or":
        for a in args:
            value = evaluate_constraint(a, bindings, env)
            if truthy(value):
                return value
        return NIL
    if op == "try":
        try:
            return evaluate_constraint(args[0], bindings, env)
        except ConstraintLookupError:
            return evaluate_constraint(args[1], bindings, env) if len(args) > 1 else NIL
    if op == "prop":
        obj = evaluate_constraint(args[0], bindings, env)
        prop = evaluate_constraint(args[1], bindings, env)
        if not isinstance(obj, str) or obj not in env:
            raise ConstraintLookupError(f"no object {obj!r}")
        props = env[obj]
        if not isinstance(prop, str) or prop not in props:
            raise ConstraintLookupError(f"object {obj!r} has no property {prop!r}")
        return props[prop]
    raise ConstraintError(f"unknown operator '{op}'")


def _satisfied(expr: Any, bindings: Mapping[str, Value], env: Env) -> bool:
    if expr is None:
        return True
    try:
        return truthy(evaluate_constraint(expr, bindings, env))
    except ConstraintLookupError:
        return False


# ---------------------------------------------------------------------------- chart


@dataclass(frozen=True, eq=False)
class Node:
    """An observed action (no children) or an inferred intention over [start, end)."""

    type: str
    args: tuple[Value, ...]
    start: int
    end: int
    children: tuple[Node, ...] = ()
    schema: Schema | None = field(default=None, repr=False)

    @property
    def key(self) -> tuple[Any, ...]:
        """Return an identity key: label, span and the children's identities."""
        return (self.type, self.args, self.start, self.end, tuple(id(c) for c in self.children))

    def label(self) -> str:
        """Return ``type(arg, ...)`` with arguments printed as in demo files."""
        return f"{self.type}({', '.join(_arg_text(a) for a in self.args)})"


def _arg_text(v: Value) -> str:
    return to_source(v) if isinstance(v, float) else str(v)


def node_to_tree(node: Node) -> Tree:
    """Take a Node; return its explanation Tree (arguments as text)."""
    return Tree(
        node.type,
        tuple(_arg_text(a) for a in node.args),
        tuple(node_to_tree(c) for c in node.children),
    )


@dataclass
class _Hyp:
    schema: Schema
    k: int  # index of the next predicted effect
    bindings: dict[str, Value]
    start: int
    children: tuple[Node, ...]
    deferred: tuple[int, ...]  # effects whose constraints await later bindings


def _unify(
    params: Sequence[str], args: Sequence[Value], bindings: dict[str, Value]
) -> dict[str, Value] | None:
    if len(params) != len(args):
        return None
    out = dict(bindings)
    for p, a in zip(params, args):
        if p in out:
            if out[p] != a:
                return None
        else:
            out[p] = a
    return out


@dataclass
class Chart:
    """All derivable nodes of a demo, indexed by start timepoint."""

    n: int
    by_start: dict[int, list[Node]]

    def nodes(self) -> Iterator[Node]:
        """Yield every node (actions and intentions)."""
        for t in sorted(self.by_start):
            yield from self.by_start[t]


def build_chart(demo: Demo, kb: KB) -> Chart:
    """Take a Demo and a KB; return the Chart of every plausible action/intention."""
    states = environment_states(demo)
    index = kb.index
    waiting: dict[int, list[_Hyp]] = {}
    by_start: dict[int, list[Node]] = {}
    seen: set[tuple[Any, ...]] = set()
    cvars = {
        id(e): constraint_variables(e.constraint)
        for s in kb.schemas
        for e in s.effects
        if e.constraint is not None
    }

    def ready(b: Mapping[str, Value], eff: Effect) -> bool:
        return cvars[id(eff)] <= b.keys()

    def advance(hyp: _Hyp, node: Node) -> None:
        eff = hyp.schema.effects[hyp.k]
        b = _unify(eff.params, node.args, hyp.bindings)
        if b is None:
            return
        deferred = hyp.deferred
        env = states[hyp.start]
        # check constraints as soon as their variables are bound (prunes early)
        if eff.constraint is not None:
            if ready(b, eff):
                if not _satisfied(eff.constraint, b, env):
                    return
            else:
                deferred = deferred + (hyp.k,)
        still = []
        for k in deferred:
            e = hyp.schema.effects[k]
            if ready(b, e):
                if not _satisfied(e.constraint, b, env):
                    return
            else:
                still.append(k)
        children = hyp.children + (node,)
        if hyp.k + 1 < len(hyp.schema.effects):
            nxt = _Hyp(hyp.schema, hyp.k + 1, b, hyp.start, children, tuple(still))
            waiting.setdefault(node.end, []).append(nxt)
            return
        assert not still  # every variable is bound once all effects matched
        args = tuple(b[p] for p in hyp.schema.params)
        if len(children) == 1 and _in_unary_chain(children[0], hyp.schema.type, args):
            return  # a cycle of one-effect schemas would otherwise never terminate
        process(Node(hyp.schema.type, args, hyp.start, node.end, children, hyp.schema))

    def process(node: Node) -> None:
        if node.key in seen:
            return
        seen.add(node.key)
        by_start.setdefault(node.start, []).append(node)
        for schema in index.get(node.type, []):
            advance(_Hyp(schema, 0, {}, node.start, (), ()), node)
        for hyp in list(waiting.get(node.start, [])):
            if hyp.schema.effects[hyp.k].type == node.type:
                advance(hyp, node)

    for t, action in enumerate(demo.actions):
        process(Node(action.type, tuple(action.args), t, t + 1))
    return Chart(len(demo.actions), by_start)


def _size(node: Node) -> int:
    return 1 + sum(_size(c) for c in node.children)


def _in_unary_chain(node: Node, type_: str, args: tuple[Value, ...]) -> bool:
    while True:
        if node.type == type_ and node.args == args:
            return True
        if len(node.children) != 1:
            return False
        node = node.children[0]


# ---------------------------------------------------------------------------- covers


@dataclass
class Explanation:
    """The baseline's result for one demo. Counts are exact (dynamic programming over
    the chart); `covers` holds at most `max_covers` of the minimum covers, the most
    elaborate first."""

    demo: str
    act: int
    min_cardinality: int
    covers: list[tuple[Node, ...]]  # minimum-cardinality covers, most elaborate first
    total_covers: int  # number of covers of any cardinality
    chart: Chart = field(repr=False)
    min_covers: int = 0  # number of minimum-cardinality covers

    @property
    def interp(self) -> int:
        """Return the number of top-level intentions (= min_cardinality)."""
        return self.min_cardinality

    @property
    def capped(self) -> bool:
        """True if `covers` holds fewer than all the minimum covers."""
        return len(self.covers) < self.min_covers

    def trees(self, i: int = 0) -> list[Tree]:
        """Take a cover index; return that cover's explanation trees."""
        return [node_to_tree(n) for n in self.covers[i]]

    def iter_all_covers(self) -> Iterator[tuple[Node, ...]]:
        """Yield every cover (any cardinality), in the chart's order; there may be very
        many (`total_covers`), which is CERIL's cost."""
        yield from _iter_covers(self.chart, None)


def _tables(chart: Chart) -> tuple[dict[int, int], dict[int, int], dict[int, int]]:
    """From each timepoint to the end: the fewest nodes that cover it (best), the number
    of covers that do (count_min), and of all covers (count)."""
    inf = float("inf")
    best: dict[int, Any] = {chart.n: 0}
    count_min: dict[int, int] = {chart.n: 1}
    count: dict[int, int] = {chart.n: 1}
    for t in range(chart.n - 1, -1, -1):
        b, c = inf, 0
        for node in chart.by_start.get(t, []):
            c += count.get(node.end, 0)
            if node.end in best:
                b = min(b, best[node.end] + 1)
        count[t] = c
        if b != inf:
            best[t] = b
            count_min[t] = sum(
                count_min[node.end]
                for node in chart.by_start.get(t, [])
                if node.end in best and best[node.end] + 1 == b
            )
    return best, count_min, count


def _iter_covers(chart: Chart, best: dict[int, int] | None) -> Iterator[tuple[Node, ...]]:
    """Every cover from timepoint 0 (with `best`, only the minimum ones), depth first in
    the chart's order. Iterative: a cover may be as long as the demonstration."""
    if chart.n == 0:
        yield ()
        return

    def options(t: int) -> list[Node]:
        return [
            node
            for node in chart.by_start.get(t, [])
            if best is None or (node.end in best and best[node.end] + 1 == best[t])
        ]

    path: list[Node] = []
    stack: list[tuple[list[Node], int]] = [(options(0), 0)]
    while stack:
        nodes, i = stack[-1]
        if i == len(nodes):
            stack.pop()
            if path:
                path.pop()
            continue
        stack[-1] = (nodes, i + 1)
        node = nodes[i]
        if node.end == chart.n:
            yield (*path, node)
            continue
        path.append(node)
        stack.append((options(node.end), 0))


def _most_elaborate(chart: Chart, best: dict[int, int]) -> tuple[Node, ...]:
    """The minimum cover with the most nodes in its trees (the tie-break), found by
    dynamic programming rather than by enumerating the covers."""
    size: dict[int, int] = {chart.n: 0}
    choice: dict[int, Node] = {}
    for t in range(chart.n - 1, -1, -1):
        if t not in best:
            continue
        for node in chart.by_start.get(t, []):
            if node.end in best and best[node.end] + 1 == best[t]:
                total = _size(node) + size[node.end]
                if t not in size or total > size[t]:
                    size[t], choice[t] = total, node
    out: list[Node] = []
    t = 0
    while t < chart.n:
        out.append(choice[t])
        t = choice[t].end
    return tuple(out)


def explain(demo: Demo, kb: KB, max_covers: int = 10000) -> Explanation:
    """Take a Demo and a KB; return the minimum-cardinality covers (at most max_covers,
    the most elaborate first) and the exact numbers of minimum and of all covers."""
    chart = build_chart(demo, kb)
    best, count_min, count = _tables(chart)
    if 0 not in best:  # unreachable: every action covers itself
        raise RuntimeError("no cover found")
    covers: list[tuple[Node, ...]] = []
    for cover in _iter_covers(chart, best):
        covers.append(cover)
        if len(covers) >= max_covers:
            break
    # tie-break: among equally short covers, the most elaborate explanation (most
    # inferred intentions, e.g. discard_object over a bare move_object) comes first
    covers.sort(key=lambda c: -sum(_size(n) for n in c))
    top = _most_elaborate(chart, best) if chart.n else ()
    if covers and sum(map(_size, top)) > sum(map(_size, covers[0])):
        covers.insert(0, top)  # beyond the cap: the best one still comes first
        covers.pop()
    return Explanation(demo.name, len(demo.actions), best[0], covers, count[0], chart, count_min[0])


def baseline_text(result: Explanation, every: bool = False, limit: int = 10000) -> str:
    """Take a baseline Explanation; return it as text: a summary line, then each minimum
    cover (with `every`, each cover of any cardinality, up to `limit`) as indented
    explanation trees."""
    from .explanation import format_explanation

    lines = [
        f"# {result.demo}: {result.act} actions; {result.total_covers:,} covers, "
        f"{result.min_covers:,} of the minimum cardinality {result.min_cardinality}"
    ]
    if every:
        shown = 0
        for cover in result.iter_all_covers():
            if shown == limit:
                break
            shown += 1
            lines += ["", f"## cover {shown} (cardinality {len(cover)})"]
            lines.append(format_explanation([node_to_tree(n) for n in cover]).rstrip("\n"))
        total = result.total_covers
    else:
        for i, cover in enumerate(result.covers, 1):
            lines += ["", f"## minimum cover {i} of {result.min_covers:,}"]
            lines.append(format_explanation([node_to_tree(n) for n in cover]).rstrip("\n"))
        shown, total = len(result.covers), result.min_covers
    if shown < total:
        lines += ["", f"(shown: {shown:,} of {total:,}; see --max-covers)"]
    return "\n".join(lines) + "\n"
