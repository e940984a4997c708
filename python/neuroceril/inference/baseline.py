"""Non-neural CERIL-style baseline: exhaustive parsimonious covering (Katz et al. 2017).

Given a Demo and a KB, every intention that can explain the observed actions is derived
bottom-up (schemas applied recursively to actions and to already-derived intentions, in
each of a schema's admissible orders, with unification of repeated parameter names and
constraint checks against the environment at the start of the intention).  An
explanation is a forest whose leaves are the actions, each once; its cost is the number
of top-level nodes, and the baseline gives every minimum-cost one, with exact counts.

Two orders (the contract of issue #13; ``kb/README.md``, "Explanations", states it):

* ``order="fixed"`` (the paper's): an intention's children tile a contiguous span, so a
  forest (a *cover*) tiles the demonstration; minimum covers come from a dynamic
  programme over the timepoints (:func:`build_chart`, :func:`explain`).
* ``order="interleaved"``, window W: an intention's children are sequential but may be
  separated by actions of other intentions; the next child must end at most W actions
  after the previous one ended.  Every intention record (head, set of actions, start,
  end, children) is derived bottom-up as above, then the minimum forests are found by an
  exact-cover search over sets of actions, memoised on the set of actions covered (a
  bitmask): always cover the lowest uncovered action next, so each forest is counted
  once.  This is independent of the machine's DP (it keeps every record, not pointers);
  its cost grows with the number of records and of reachable sets, which is small for
  the demos of this project (up to ~40 actions) but exponential in the worst case, so
  both are capped (:data:`MAX_RECORDS`, :data:`MAX_STATES`; :class:`BaselineLimitError`).
  Measured (``benchmarks/baseline_orders.py``, load 3-5): the battery at W = 12 takes
  0.2-10 ms a demo (at most 1,257 sets); ``um`` at W = 50 takes 12 s (658,508 sets);
  parameterless schemas on ``(A B)^16`` take 10 s (488,252 sets, ~0.25 kB each).

Derivation follows Algorithm 1's evocation/prediction scheme (hypotheses wait at the
timepoint where their last child ended) but keeps *every* plausible intention instead of
only parsimony pointers, so all explanations can be counted and enumerated.
:func:`verify` checks a given forest (e.g. the machine's) against this: valid and of
minimum cost; :func:`interleaving_degree` measures a forest's interleaving.

Constraint language semantics (see :mod:`neuroceril.formats.kb`): values are symbols (``str``)
and numbers; ``NIL`` (also spelt ``nil``) and ``false`` are false, everything else is
true; ``eq``/``not`` return ``true`` or ``NIL``. Values are compared as the machine
compares them (:func:`neuroceril.formats.demo.same_value`), in ``eq`` and in unification
alike: an integer never equals a decimal (``2`` is not ``2.0``, unlike Python's ``==``).
A lookup of a missing object/property raises
:class:`ConstraintLookupError`, which ``try`` catches; if it escapes the whole
constraint, the constraint counts as not satisfied (the hypothesis is abandoned).
"""

from __future__ import annotations

import itertools
from collections import Counter
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..formats.demo import Demo, Value, canonical_value, environment_states, same_value, value_key
from ..formats.explanation import Tree
from ..formats.kb import KB, Schema, constraint_variables
from ..formats.reader import Symbol, to_source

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
    "ORDERS",
    "DEFAULT_WINDOW",
    "MAX_RECORDS",
    "MAX_STATES",
    "BaselineLimitError",
    "interleaving_degree",
    "place_forest",
    "verify",
]

ORDERS = ("fixed", "interleaved")
DEFAULT_WINDOW = 6  # the machine's (infer.DEFAULT_WINDOW; tests check they agree)
# The exhaustive search keeps every record and every reachable set of covered actions;
# both can grow exponentially with interleaving, so they are capped with a clear error
# instead of exhausting memory (a Node is ~0.3 kB, a state ~0.2 kB).
MAX_RECORDS = 500_000
MAX_STATES = 2_000_000

Env = Mapping[str, Mapping[str, Value]]
TRUE, NIL = "true", "NIL"
_FALSE_VALUES = frozenset({"NIL", "nil", "false"})


class ConstraintLookupError(LookupError):
    """A constraint read a property of a missing object, or a missing property."""


class ConstraintError(RuntimeError):
    """A constraint is malformed at evaluation time (unbound variable, bad operator)."""


class BaselineLimitError(RuntimeError):
    """The exhaustive search outgrew a cap (records, states or placement steps)."""


def _check_order(order: str, window: int | None) -> None:
    """Refuse an unknown order or a window that is not a positive integer."""
    if order not in ORDERS:
        raise ValueError(f"order must be one of {', '.join(ORDERS)}, got {order!r}")
    if order == "interleaved" and (
        not isinstance(window, int) or isinstance(window, bool) or window < 1
    ):
        raise ValueError(f"window must be a positive integer, got {window!r}")


def truthy(v: Any) -> bool:
    """Take a constraint value; return False for NIL/nil/false, True otherwise."""
    return not (isinstance(v, str) and v in _FALSE_VALUES)


def _const(x: Any) -> Value:
    if isinstance(x, Symbol):
        return canonical_value(x.name)
    if isinstance(x, (int, float)) and not isinstance(x, bool):
        return canonical_value(x)
    raise ConstraintError(f"cannot quote {x!r}")


def evaluate_constraint(expr: Any, bindings: Mapping[str, Value], env: Env) -> Value:
    """Take a constraint expression, variable bindings and an environment
    (obj -> prop -> value); return the constraint's value (``true``/``NIL`` for tests).

    Raises ConstraintLookupError for an uncaught missing object/property.
    """
    if isinstance(expr, Symbol):
        if expr.name in ("NIL", "nil", "true", "false"):
            return canonical_value(expr.name)
        if expr.name not in bindings:
            raise ConstraintError(f"unbound variable '{expr.name}'")
        return bindings[expr.name]
    if isinstance(expr, (int, float)) and not isinstance(expr, bool):
        return canonical_value(expr)
    if not isinstance(expr, (list, tuple)) or not expr or not isinstance(expr[0], Symbol):
        raise ConstraintError(f"not a constraint expression: {expr!r}")
    op, args = expr[0].name, expr[1:]
    if op == "quote":
        return _const(args[0])
    if op == "eq":
        a = evaluate_constraint(args[0], bindings, env)
        b = evaluate_constraint(args[1], bindings, env)
        return TRUE if same_value(a, b) else NIL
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
    """An observed action (no children) or an inferred intention.

    ``start`` and ``end`` are the contract's timepoints: ``start`` is the 0-based index
    of its first action (the state before it), ``end`` one past its last action's index
    (the state after it). ``mask`` has bit i set for each action i under the node; in
    the fixed order it is the contiguous span [start, end), and it defaults to that.
    """

    type: str
    args: tuple[Value, ...]
    start: int
    end: int
    children: tuple[Node, ...] = ()
    schema: Schema | None = field(default=None, repr=False)
    mask: int = field(default=0, repr=False)

    def __post_init__(self) -> None:
        if not self.mask:  # a contiguous span unless told otherwise
            object.__setattr__(self, "mask", ((1 << (self.end - self.start)) - 1) << self.start)

    @property
    def key(self) -> tuple[Any, ...]:
        """Return an identity key: label (its arguments by value_key, so that 2 and 2.0
        stay apart), span and the children's identities."""
        args = tuple(map(value_key, self.args))
        return (self.type, args, self.start, self.end, tuple(id(c) for c in self.children))

    def actions(self) -> tuple[int, ...]:
        """Return the 0-based indices of the actions under the node, ascending."""
        m, out, i = self.mask, [], 0
        while m:
            if m & 1:
                out.append(i)
            m >>= 1
            i += 1
        return tuple(out)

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
    order: tuple[int, ...]  # the admissible order of effect indices being matched
    k: int  # position in `order` of the next predicted effect
    bindings: dict[str, Value]
    start: int
    children: tuple[Node, ...]
    deferred: tuple[int, ...]  # effects whose constraints await later bindings
    mask: int = 0  # actions under the children so far


def _unify(
    params: Sequence[str], args: Sequence[Value], bindings: dict[str, Value]
) -> dict[str, Value] | None:
    if len(params) != len(args):
        return None
    out = dict(bindings)
    for p, a in zip(params, args):
        if p in out:
            if not same_value(out[p], a):
                return None
        else:
            out[p] = a
    return out


@dataclass
class Chart:
    """All derivable nodes of a demo, indexed by start timepoint (the first action)."""

    n: int
    by_start: dict[int, list[Node]]
    order: str = "fixed"
    window: int | None = None

    def nodes(self) -> Iterator[Node]:
        """Yield every node (actions and intentions)."""
        for t in sorted(self.by_start):
            yield from self.by_start[t]

    def __len__(self) -> int:
        return sum(len(v) for v in self.by_start.values())


def build_chart(
    demo: Demo,
    kb: KB,
    order: str = "fixed",
    window: int = DEFAULT_WINDOW,
    max_records: int = MAX_RECORDS,
) -> Chart:
    """Take a Demo, a KB, an order (``fixed`` or ``interleaved``) and, for interleaved,
    a window W; return the Chart of every plausible action/intention under that order.

    Fixed: a hypothesis whose last child ended at timepoint e takes a next child that
    starts at e. Interleaved: one that starts at or after e and ends at most W actions
    after e. Actions arrive in order and an intention is complete when its last action
    arrives, so every hypothesis exists before any record that could extend it.
    Raises BaselineLimitError past `max_records` records.
    """
    _check_order(order, window)
    builder = _ChartBuilder(demo, kb, order, window, max_records)
    for t, action in enumerate(demo.actions):
        builder.process(Node(action.type, tuple(action.args), t, t + 1))
    return Chart(len(demo.actions), builder.by_start, order, window if builder.gaps else None)


class _ChartBuilder:
    """The chart as records arrive: each record starts the hypotheses of the schemas
    whose first effect it can be, and extends the hypotheses waiting for it."""

    def __init__(self, demo: Demo, kb: KB, order: str, window: int, max_records: int) -> None:
        self.demo, self.order, self.window, self.max_records = demo, order, window, max_records
        self.gaps = order == "interleaved"
        self.states = environment_states(demo)
        self.starts: dict[str, list[tuple[Schema, tuple[int, ...]]]] = {}
        for s in kb.schemas:
            for o in s.orders():
                self.starts.setdefault(s.effects[o[0]].type, []).append((s, o))
        self.waiting: dict[int, list[_Hyp]] = {}  # by the end timepoint of the last child
        self.by_start: dict[int, list[Node]] = {}
        self.seen: set[tuple[Any, ...]] = set()
        self.cvars = {
            id(e): constraint_variables(e.constraint)
            for s in kb.schemas
            for e in s.effects
            if e.constraint is not None
        }

    def process(self, node: Node) -> None:
        """Add a record (an action or a complete intention) and all it leads to."""
        if node.key in self.seen:
            return
        self.seen.add(node.key)
        if len(self.seen) > self.max_records:
            raise BaselineLimitError(
                f"{self.demo.name}: more than {self.max_records:,} records under the "
                f"{self.order} order"
                + (f" with window {self.window}" if self.gaps else "")
                + "; the exhaustive baseline cannot enumerate this demonstration"
            )
        self.by_start.setdefault(node.start, []).append(node)
        for schema, o in self.starts.get(node.type, ()):
            self.advance(_Hyp(schema, o, 0, {}, node.start, (), (), 0), node)
        # the hypotheses this node may extend: waiting where it starts (fixed), or at
        # any earlier timepoint from which it ends within the window (interleaved)
        if self.gaps:
            ends: Iterable[int] = range(max(0, node.end - self.window), node.start + 1)
        else:
            ends = (node.start,)
        for e in ends:
            for hyp in list(self.waiting.get(e, ())):
                if hyp.schema.effects[hyp.order[hyp.k]].type == node.type:
                    self.advance(hyp, node)

    def advance(self, hyp: _Hyp, node: Node) -> None:
        """Extend a hypothesis by a record as its next effect: wait for the effect after
        it, or complete the intention and process it."""
        ki = hyp.order[hyp.k]
        b = _unify(hyp.schema.effects[ki].params, node.args, hyp.bindings)
        if b is None:
            return
        deferred = self._constraints(hyp, ki, b)
        if deferred is None:
            return
        children = hyp.children + (node,)
        mask = hyp.mask | node.mask
        if hyp.k + 1 < len(hyp.order):
            nxt = _Hyp(hyp.schema, hyp.order, hyp.k + 1, b, hyp.start, children, deferred, mask)
            self.waiting.setdefault(node.end, []).append(nxt)
            return
        if hyp.schema.finds:
            complete = self._found(hyp, b, deferred)
        else:
            assert not deferred  # every variable is bound once all effects matched
            complete = [b]
        for b in complete:
            args = tuple(b[p] for p in hyp.schema.params)
            if len(children) == 1 and _in_unary_chain(children[0], hyp.schema.type, args):
                continue  # a cycle of one-effect schemas would otherwise never terminate
            self.process(
                Node(hyp.schema.type, args, hyp.start, node.end, children, hyp.schema, mask)
            )

    def _found(
        self, hyp: _Hyp, b: dict[str, Value], deferred: tuple[int, ...]
    ) -> list[dict[str, Value]]:
        """The bindings that complete a hypothesis whose schema finds variables from the
        world: each value of the cause's found variables among the objects of their kinds
        at the intention's start, for which some value of the other found variables makes
        every constraint left hold (kb/README.md, "Variables found from the world")."""
        env = self.states[hyp.start]
        kinds = hyp.schema.found()

        def of_kind(v: str) -> list[Value]:
            want = kinds[v]
            return [
                o
                for o, props in env.items()
                if "identity" in props and any(same_value(props["identity"], k) for k in want)
            ]

        cause = [v for v in dict.fromkeys(hyp.schema.params) if v in kinds]
        other = [v for v, _ in hyp.schema.finds if v not in cause]
        rest = [hyp.schema.effects[k].constraint for k in deferred]

        def holds(x: dict[str, Value]) -> bool:
            return all(_satisfied(c, x, env) for c in rest)

        out = []
        for values in itertools.product(*(of_kind(v) for v in cause)):
            x = b | dict(zip(cause, values))
            if any(
                holds(x | dict(zip(other, more)))
                for more in itertools.product(*map(of_kind, other))
            ):
                out.append(x)
        return out

    def _constraints(self, hyp: _Hyp, ki: int, b: Mapping[str, Value]) -> tuple[int, ...] | None:
        """Test, on the bindings `b` after effect `ki`, every constraint whose variables
        are all bound (which prunes early); return the effects whose constraints must
        wait for more bindings, or None if one fails."""
        env = self.states[hyp.start]
        pending = hyp.deferred
        if hyp.schema.effects[ki].constraint is not None:
            pending = pending + (ki,)
        still = []
        for k in pending:
            e = hyp.schema.effects[k]
            if self.cvars[id(e)] <= b.keys():
                if not _satisfied(e.constraint, b, env):
                    return None
            else:
                still.append(k)
        return tuple(still)


def _size(node: Node) -> int:
    return 1 + sum(_size(c) for c in node.children)


def _in_unary_chain(node: Node, type_: str, args: tuple[Value, ...]) -> bool:
    while True:
        if (
            node.type == type_
            and len(node.args) == len(args)
            and all(map(same_value, node.args, args))
        ):
            return True
        if len(node.children) != 1:
            return False
        node = node.children[0]


# ---------------------------------------------------------------------------- covers


@dataclass
class Explanation:
    """The baseline's result for one demo. Counts are exact (dynamic programming over
    the chart, or over sets of covered actions for the interleaved order); `covers` holds
    at most `max_covers` of the minimum covers (forests), the most elaborate first."""

    demo: str
    act: int
    min_cardinality: int
    covers: list[tuple[Node, ...]]  # minimum-cardinality covers, most elaborate first
    total_covers: int  # number of covers of any cardinality
    chart: Chart = field(repr=False)
    min_covers: int = 0  # number of minimum-cardinality covers
    order: str = "fixed"
    window: int | None = None  # the interleaved order's window (None: fixed)
    forests: _Forests | None = field(default=None, repr=False)  # interleaved tables
    # minimum covers with the most nodes (the first listed and its equals): a demo whose
    # only ambiguity is a one-child wrapper (discard_object over move_object) has 1
    elaborate_covers: int = 0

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
        if self.forests is not None:
            yield from _iter_forests(self.forests, minimum=False)
        else:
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


def _most_elaborate(chart: Chart, best: dict[int, int]) -> tuple[tuple[Node, ...], int]:
    """The minimum cover with the most nodes in its trees (the tie-break), found by
    dynamic programming rather than by enumerating the covers, and the number of
    minimum covers with that many nodes."""
    size: dict[int, int] = {chart.n: 0}
    ways: dict[int, int] = {chart.n: 1}
    choice: dict[int, Node] = {}
    for t in range(chart.n - 1, -1, -1):
        if t not in best:
            continue
        for node in chart.by_start.get(t, []):
            if node.end in best and best[node.end] + 1 == best[t]:
                total = _size(node) + size[node.end]
                if t not in size or total > size[t]:
                    size[t], choice[t], ways[t] = total, node, ways[node.end]
                elif total == size[t]:
                    ways[t] += ways[node.end]
    out: list[Node] = []
    t = 0
    while t < chart.n:
        out.append(choice[t])
        t = choice[t].end
    return tuple(out), ways[0]


def explain(
    demo: Demo,
    kb: KB,
    max_covers: int = 10000,
    order: str = "fixed",
    window: int = DEFAULT_WINDOW,
    max_records: int = MAX_RECORDS,
    max_states: int = MAX_STATES,
) -> Explanation:
    """Take a Demo, a KB, the most covers to list, the order (``fixed`` or
    ``interleaved``) and the interleaved order's window; return the minimum-cardinality
    covers (at most max_covers, the most elaborate first) and the exact numbers of
    minimum and of all covers. The window is ignored by the fixed order. Raises
    ValueError for a bad order or window and BaselineLimitError past the caps."""
    _check_order(order, window)
    chart = build_chart(demo, kb, order, window, max_records)
    if order == "interleaved":
        return _explain_interleaved(demo, chart, max_covers, max_states)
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
    top, elaborate = _most_elaborate(chart, best) if chart.n else ((), 1)
    if covers and sum(map(_size, top)) > sum(map(_size, covers[0])):
        covers.insert(0, top)  # beyond the cap: the best one still comes first
        covers.pop()
    return Explanation(
        demo.name,
        len(demo.actions),
        best[0],
        covers,
        count[0],
        chart,
        count_min[0],
        elaborate_covers=elaborate,
    )


# ---------------------------------------------------------------------------- forests


@dataclass
class _Forests:
    """Exact-cover tables over sets of covered actions (bitmasks), for every set the
    search reaches from the empty one by always covering the lowest uncovered action:
    the fewest further top-level nodes (best), the number of forests that reach it
    (count_min) and of all forests (count), and the most nodes in the trees of a minimum
    one (elaborate)."""

    n: int
    by_first: list[list[Node]]
    sizes: dict[int, int]  # id(node) -> nodes in its tree
    best: dict[int, int]
    count_min: dict[int, int]
    count: dict[int, int]
    elaborate: dict[int, int]
    count_elaborate: dict[int, int]

    def options(self, mask: int) -> list[Node]:
        """Return the nodes that may cover the lowest action not in `mask`."""
        i = (~mask & (mask + 1)).bit_length() - 1
        return [r for r in self.by_first[i] if not r.mask & mask]


def _forest_tables(chart: Chart, max_states: int = MAX_STATES) -> _Forests:
    """Take a Chart (of either order); return its exact-cover tables. Iterative (a
    forest may have as many trees as there are actions). Raises BaselineLimitError past
    `max_states` sets of covered actions."""
    n = chart.n
    full = (1 << n) - 1
    by_first = [chart.by_start.get(i, []) for i in range(n)]
    sizes: dict[int, int] = {}

    def size(node: Node) -> int:  # recursion as deep as a tree is high, not as it is long
        if id(node) not in sizes:
            sizes[id(node)] = 1 + sum(size(c) for c in node.children)
        return sizes[id(node)]

    for node in chart.nodes():
        size(node)
    f = _Forests(n, by_first, sizes, {full: 0}, {full: 1}, {full: 1}, {full: 0}, {full: 1})
    stack = [0]
    while stack:
        mask = stack[-1]
        if mask in f.best:
            stack.pop()
            continue
        opts = f.options(mask)
        nexts = [mask | r.mask for r in opts]
        todo = [m for m in nexts if m not in f.best]
        if todo:
            stack.extend(todo)
            continue
        stack.pop()
        b = 1 + min(f.best[m] for m in nexts)  # the action itself is always an option
        cmin = count = ways = 0
        elab = -1
        for r, m in zip(opts, nexts):
            count += f.count[m]
            if f.best[m] + 1 == b:
                cmin += f.count_min[m]
                total = sizes[id(r)] + f.elaborate[m]
                if total > elab:
                    elab, ways = total, f.count_elaborate[m]
                elif total == elab:
                    ways += f.count_elaborate[m]
        f.best[mask], f.count_min[mask], f.count[mask] = b, cmin, count
        f.elaborate[mask], f.count_elaborate[mask] = elab, ways
        if len(f.best) > max_states:
            raise BaselineLimitError(
                f"more than {max_states:,} sets of covered actions; the exhaustive "
                "baseline cannot search this demonstration's forests"
            )
    return f


def _iter_forests(f: _Forests, minimum: bool) -> Iterator[tuple[Node, ...]]:
    """Every forest (with `minimum`, every minimum one, the most elaborate first), each
    as its top-level nodes in the order of their first action. Depth first, iterative."""
    full = (1 << f.n) - 1
    if f.n == 0:
        yield ()
        return

    def options(mask: int) -> list[Node]:
        opts = f.options(mask)
        if not minimum:
            return opts
        opts = [r for r in opts if f.best[mask | r.mask] + 1 == f.best[mask]]
        # the branch that leads to the most elaborate forest first (a stable sort keeps
        # the chart's order among equals), so the first forest listed is the best one
        opts.sort(key=lambda r: -(f.sizes[id(r)] + f.elaborate[mask | r.mask]))
        return opts

    path: list[Node] = []
    masks = [0]
    stack: list[tuple[list[Node], int]] = [(options(0), 0)]
    while stack:
        nodes, i = stack[-1]
        if i == len(nodes):
            stack.pop()
            masks.pop()
            if path:
                path.pop()
            continue
        stack[-1] = (nodes, i + 1)
        node = nodes[i]
        mask = masks[-1] | node.mask
        if mask == full:
            yield (*path, node)
            continue
        path.append(node)
        masks.append(mask)
        stack.append((options(mask), 0))


def _explain_interleaved(demo: Demo, chart: Chart, max_covers: int, max_states: int) -> Explanation:
    f = _forest_tables(chart, max_states)
    covers: list[tuple[Node, ...]] = []
    for forest in _iter_forests(f, minimum=True):
        covers.append(forest)
        if len(covers) >= max_covers:
            break
    covers.sort(key=lambda c: -sum(f.sizes[id(n)] for n in c))  # the first stays first
    return Explanation(
        demo.name,
        len(demo.actions),
        f.best[0],
        covers,
        f.count[0],
        chart,
        f.count_min[0],
        order="interleaved",
        window=chart.window,
        forests=f,
        elaborate_covers=f.count_elaborate[0],
    )


def interleaving_degree(forest: Sequence[Node]) -> int:
    """Take a forest's top-level nodes; return its interleaving degree: the most of them
    open at once, i.e. the maximum over timepoints t of the number of nodes n with
    start(n) < t < end(n). A forest of the fixed order has degree at most 1."""
    events: Counter[int] = Counter()
    for node in forest:
        if node.end - node.start > 1:  # open at timepoints start+1 .. end-1
            events[node.start + 1] += 1
            events[node.end] -= 1
    degree = now = 0
    for t in sorted(events):
        now += events[t]
        degree = max(degree, now)
    return degree


# ---------------------------------------------------------------------------- verify


def _tree_index(chart: Chart) -> dict[Tree, list[Node]]:
    """Every node of a chart by its explanation tree (several nodes may share a tree:
    the same labels over different actions)."""
    memo: dict[int, Tree] = {}

    def tree(node: Node) -> Tree:
        if id(node) not in memo:
            kids = tuple(tree(c) for c in node.children)
            memo[id(node)] = Tree(node.type, tuple(_arg_text(a) for a in node.args), kids)
        return memo[id(node)]

    index: dict[Tree, list[Node]] = {}
    for node in chart.nodes():
        index.setdefault(tree(node), []).append(node)
    return index


def _place(
    trees: Sequence[Tree], index: dict[Tree, list[Node]], n: int, ordered: bool, budget: int
) -> tuple[Node, ...] | None:
    """Find nodes, one per tree, whose action sets partition the n actions; with
    `ordered`, the trees' first actions must ascend in the given order. Returns the
    nodes in the trees' order, or None. Depth first and iterative; raises
    BaselineLimitError after `budget` steps. The next tree placed must hold the lowest
    uncovered action: with the order of first actions, that is the next tree."""
    full = (1 << n) - 1
    k = len(trees)
    cands = [index.get(t, []) for t in trees]
    chosen: list[tuple[int, Node]] = []
    used = [False] * k

    def options(mask: int) -> list[tuple[int, Node]]:
        if mask == full:
            return []
        low = (~mask & (mask + 1)).bit_length() - 1
        if ordered:
            js = [len(chosen)] if len(chosen) < k else []
        else:  # any unused tree; of equal trees only the first unused one
            firsts: dict[Tree, int] = {}
            for j in range(k):
                if not used[j]:
                    firsts.setdefault(trees[j], j)
            js = list(firsts.values())
        return [(j, r) for j in js for r in cands[j] if r.start == low and not r.mask & mask]

    if k == 0:
        return () if n == 0 else None
    masks = [0]
    stack = [(options(0), 0)]
    steps = 0
    while stack:
        steps += 1
        if steps > budget:
            raise BaselineLimitError(f"placing the trees took more than {budget:,} steps")
        opts, i = stack[-1]
        if i == len(opts):
            stack.pop()
            masks.pop()
            if chosen:
                j, _ = chosen.pop()
                used[j] = False
            continue
        stack[-1] = (opts, i + 1)
        j, r = opts[i]
        mask = masks[-1] | r.mask
        chosen.append((j, r))
        used[j] = True
        if len(chosen) == k:
            if mask == full:
                placed = dict(chosen)
                return tuple(placed[j] for j in range(k))
            chosen.pop()
            used[j] = False
            continue
        masks.append(mask)
        stack.append((options(mask), 0))
    return None


def place_forest(
    demo: Demo,
    kb: KB,
    trees: Sequence[Tree],
    order: str = "fixed",
    window: int = DEFAULT_WINDOW,
    result: Explanation | None = None,
    budget: int = 1_000_000,
) -> tuple[Node, ...] | None:
    """Take a demo, a KB, explanation trees (e.g. the machine's), the order and window
    (and optionally the baseline's Explanation for them, to reuse its chart); return
    nodes of the chart, one per tree and in the trees' order, that explain every action
    once, with the trees listed in the order of their first action; or None if there
    are none. When equal labels allow several placements, the first found is returned
    (e.g. for :func:`interleaving_degree`)."""
    _check_order(order, window)
    chart = result.chart if result is not None else build_chart(demo, kb, order, window)
    return _place(trees, _tree_index(chart), chart.n, True, budget)


def _why_not(tree: Tree, kb: KB, order: str, window: int | None) -> str:
    """Say why a tree with no node in the chart is no intention (its first subtree, in
    post-order, that has none)."""
    return f"{tree.label()} {_why(tree, kb, order)} under the {order} order" + (
        f" with window {window}" if order == "interleaved" else ""
    )


def _why(tree: Tree, kb: KB, order: str) -> str:
    if not tree.children:
        return "is not an action of the demonstration"
    types = tuple(c.type for c in tree.children)
    kids = ", ".join(c.label() for c in tree.children)
    fits = [
        s
        for s in kb.schemas
        if s.type == tree.type
        and any(tuple(s.effects[k].type for k in o) == types for o in s.orders())
    ]
    if not fits:
        return (
            f"over ({kids}): no schema of '{tree.type}' has effects of types "
            f"({', '.join(types)}) in an admissible order"
        )
    rule = "the window" if order == "interleaved" else "no gap between them"
    return (
        f"over ({kids}): a schema of '{tree.type}' has those effect types, but no "
        "placement of the children on the actions fits its arguments, the constraints at "
        f"its start, the sequence of its children or {rule}"
    )


def verify(
    demo: Demo,
    kb: KB,
    trees: Sequence[Tree | Node],
    order: str = "fixed",
    window: int = DEFAULT_WINDOW,
    result: Explanation | None = None,
) -> list[str]:
    """Take a demo, a KB, explanation trees (the top-level trees, e.g. ``Inference.trees``,
    or the baseline's Nodes),
    the order and window (and optionally the baseline's Explanation of the same demo,
    KB, order and window, to save deriving it again); return the problems, empty if the
    trees are a valid minimum-cost forest of the contract: every leaf an action and
    every action a leaf once, every node an intention of the KB under the order and
    window, the trees in the order of their first action, and as few as the minimum."""
    _check_order(order, window)
    trees = [node_to_tree(t) if isinstance(t, Node) else t for t in trees]
    if result is None:
        result = explain(demo, kb, max_covers=1, order=order, window=window)
    elif (result.order, result.act) != (order, len(demo.actions)) or (
        order == "interleaved" and result.window != window
    ):
        raise ValueError("result is not the baseline's explanation of this demo, order, window")
    problems: list[str] = []
    actions = Counter(str(a) for a in demo.actions)
    leaves = Counter(leaf.label() for t in trees for leaf in t.leaves())
    if leaves != actions:
        missing = ", ".join(f"{a} x{c}" for a, c in (actions - leaves).items())
        extra = ", ".join(f"{a} x{c}" for a, c in (leaves - actions).items())
        problems.append(
            f"the leaves are not the demonstration's {len(demo.actions)} actions, each once"
            + (f"; missing: {missing}" if missing else "")
            + (f"; not in the demonstration: {extra}" if extra else "")
        )
    index = _tree_index(result.chart)
    for k, tree in enumerate(trees, 1):
        todo, post = [tree], []
        while todo:  # the first subtree in post-order that no node of the chart has
            t = todo.pop()
            post.append(t)
            todo.extend(t.children)
        bad = next((t for t in reversed(post) if t not in index), None)
        if bad is not None:
            where = "" if bad is tree else f" (in {tree.label()})"
            problems.append(f"tree {k}: {_why_not(bad, kb, order, result.window)}{where}")
    if not problems:
        try:
            if _place(trees, index, result.chart.n, True, 1_000_000) is None:
                if _place(trees, index, result.chart.n, False, 1_000_000) is not None:
                    problems.append("the trees are not listed in the order of their first action")
                else:
                    problems.append(
                        "no placement of the trees on the actions explains each action once"
                    )
        except BaselineLimitError as exc:
            problems.append(f"undecided: {exc}")
    if len(trees) > result.min_cardinality:
        problems.append(
            f"cost {len(trees)} (top-level trees): the minimum is {result.min_cardinality}"
        )
    return problems


# ---------------------------------------------------------------------------- text


def _actions_text(node: Node) -> str:
    """The 1-based action numbers under a node, runs shortened: ``1-3,5``."""
    runs: list[list[int]] = []
    for i in node.actions():
        if runs and runs[-1][1] == i:
            runs[-1][1] = i + 1
        else:
            runs.append([i + 1, i + 1])
    return ",".join(f"{a}" if a == b else f"{a}-{b}" for a, b in runs)


def baseline_text(result: Explanation, every: bool = False, limit: int = 10000) -> str:
    """Take a baseline Explanation; return it as text: a summary line, then each minimum
    cover (with `every`, each cover of any cardinality, up to `limit`) as indented
    explanation trees. An interleaved explanation calls covers forests and gives each
    one's interleaving degree and the actions (1-based) under each of its trees."""
    from ..formats.explanation import format_explanation

    inter = result.order == "interleaved"
    if inter:
        lines = [
            f"# {result.demo}: {result.act} actions; interleaved order, window "
            f"{result.window}; {result.total_covers:,} forests, {result.min_covers:,} of "
            f"the minimum cost {result.min_cardinality} ({result.elaborate_covers:,} with "
            "the most nodes)"
        ]
    else:
        lines = [
            f"# {result.demo}: {result.act} actions; {result.total_covers:,} covers, "
            f"{result.min_covers:,} of the minimum cardinality {result.min_cardinality} "
            f"({result.elaborate_covers:,} with the most nodes)"
        ]

    def body(cover: tuple[Node, ...]) -> list[str]:
        out = [format_explanation([node_to_tree(n) for n in cover]).rstrip("\n")]
        if inter:
            out.append("actions: " + " | ".join(_actions_text(n) for n in cover))
        return out

    def degree(cover: tuple[Node, ...]) -> str:
        return f", interleaving degree {interleaving_degree(cover)}" if inter else ""

    what = "forest" if inter else "cover"
    if every:
        shown = 0
        for cover in result.iter_all_covers():
            if shown == limit:
                break
            shown += 1
            size = "cost" if inter else "cardinality"
            lines += ["", f"## {what} {shown} ({size} {len(cover)}{degree(cover)})"]
            lines += body(cover)
        total = result.total_covers
    else:
        for i, cover in enumerate(result.covers, 1):
            head = f"## minimum {what} {i} of {result.min_covers:,}"
            lines += ["", head + (f" ({degree(cover)[2:]})" if inter else "")]
            lines += body(cover)
        shown, total = len(result.covers), result.min_covers
    if shown < total:
        more = total - shown
        lines += [
            "",
            f"(shown: {shown:,} of {total:,}; {more:,} more {what}{'s' if more > 1 else ''}: "
            "--max-covers N to see more)",
        ]
    return "\n".join(lines) + "\n"
