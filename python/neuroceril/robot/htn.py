"""The knowledge base as a GTPyhop domain: an independent reference planner (issue #36).

:func:`gtpyhop_plan` takes the same input as :func:`neuroceril.robot.plan.plan` -- the
explanation's top-level intentions, the :class:`~neuroceril.formats.kb.KB` and the robot's
current :class:`~neuroceril.robot.state.World` -- and plans with GTPyhop (Nau and
Jacopin's HTN planner, package ``gtpyhop``) instead of :mod:`.plan`'s hand-written
search. The KB is translated automatically, nothing in it is written by hand:

* **Actions**: one per primitive (``move_arm_and_grasp``, ``move_grasped_object``,
  ``release``, ``press_dock_toggle``). Each checks its preconditions with the primitives'
  own rules (:func:`neuroceril.robot.primitives.apply`) and returns the new state, or
  False when a precondition fails. A grasp of what the gripper already holds changes
  nothing (a plan resumed after its grasp); GTPyhop leaves an action that changes nothing
  out of the plan, so neither it nor a drawer pulled open that is already open is a step.
* **Tasks and methods**: one task per intention type (the cause of some schema), one
  method per schema and admissible order of its effects (``Schema.orders()``: unordered
  groups give several). The method binds the schema's parameters to the task's
  arguments (a repeated name must bind one value) and hands its free parameters to the
  ``<choose>`` task.
* **Free parameters**: ``<choose>`` binds one free variable at a time, with one method
  per candidate: the world's values of the variable's kind (``plan.param_kinds``:
  grippers, objects, places, true/false, switches, numbers), in the world's order. A
  constraint of the schema is evaluated, against the world at the start of the intention
  (nothing has run since its method), as soon as all its variables are bound
  (:func:`neuroceril.inference.baseline.evaluate_constraint`), and a candidate that
  fails it is no method. With every variable bound, the effects become the subtasks:
  actions, or tasks of other intention types. GTPyhop backtracks over all of these
  methods.
* **The intentions**: each top-level intention is a task ``<intention>`` that is done
  (no subtasks) when what its demonstrated actions set already holds, with none of
  those objects in a hand -- its goal, from the explanation tree's leaves
  (:func:`neuroceril.robot.primitives.effects`) -- and otherwise refines the
  intention's type with its arguments, the grippers left free (grippers are means, not
  ends), followed by ``<achieved>``, an action that changes nothing and holds only when
  the refinement reached the intention's goal: a free choice the goal rejects (the
  switch ``replace_drive`` presses) is dropped there, not after the intentions that
  follow have been planned for every such choice. ``<agenda>`` picks the next
  intention, the given order first and then the others (serial orders: each intention
  refined whole), and ``<goal>``, an action that changes nothing, holds only when the
  whole goal holds (every intention's goal, the later value winning). So a plan GTPyhop
  returns reaches the demonstration's goal by construction, where a free parameter
  could otherwise be bound to a value the refinement accepts and the goal does not.
* **From any state**, as :mod:`.plan` does: an empty plan when the goal holds; else the
  shortest suffix of the intentions, in their given order, whose plan reaches the goal
  (after an interruption the robot carries on instead of redoing what may not be
  redone); else all of them, in any serial order.

What it does not do: interleave two hands (an intention is refined whole before the next
begins), and it prefers no demonstrated choice (an independent reference takes the
world's order). Where only a two-handed plan exists it finds none, and the World
simulator judges :mod:`.plan`'s.

**Search bounds.** ``<agenda>`` remembers the worlds it left with each set of intentions
still to do: reaching one again means the first visit failed (the search is depth first
and the rest of the plan depends only on the world and those intentions), so that branch
is cut. Every method and action call counts one node; past ``max_nodes`` the search stops
with :class:`HTNBudgetError` -- "no plan found in the budget" is not "no plan exists". A
goal that names an object the world lacks has no plan without any search.

**GTPyhop's global state is contained.** Importing GTPyhop prints a banner and selects
its greedy search without backtracking; each call creates its own domain and removes it
from GTPyhop's registry afterwards (restoring the current domain), plans in a
:class:`gtpyhop.PlannerSession` with the ``iterative_dfs_backtracking`` strategy (which
sets it with ``set_recursive_planning`` and restores the previous one) at verbosity 0,
with GTPyhop's printing swallowed, and drops the log entries it made in GTPyhop's global
logger.
"""

from __future__ import annotations

import contextlib
import io
import itertools
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..formats.demo import Value, same_value, value_key
from ..formats.explanation import Tree
from ..formats.kb import KB, constraint_variables
from ..inference.baseline import (
    ConstraintError,
    ConstraintLookupError,
    evaluate_constraint,
    truthy,
)
from .plan import Command, PlanError, param_kinds, plan
from .primitives import PRIMITIVES, Rejected, apply, effects
from .state import BOOLEANS, RELEASED, World, format_value, parse_value
from .world import simulate, unmet_goals

__all__ = [
    "OUTCOMES",
    "HTNBudgetError",
    "HTNResult",
    "Comparison",
    "compare",
    "gtpyhop_plan",
    "gtpyhop_search",
    "intention_goal",
]

#: the strategy that backtracks (GTPyhop's import selects the greedy one)
STRATEGY = "iterative_dfs_backtracking"
#: the nodes (method and action calls) one search may spend
MAX_NODES = 50_000
#: task names of the translation's own; the KB reader refuses types written <...>, so
#: none can clash with an intention type
AGENDA, INTENTION, CHOOSE = "<agenda>", "<intention>", "<choose>"
ACHIEVED, GOAL = "<achieved>", "<goal>"
#: the properties whose value names an object (a goal value naming a missing one never holds)
_REFERENCES = ("at", "housing", "drawer", "switch", "slot")

Goal = dict[tuple[str, str], Value]


class HTNBudgetError(RuntimeError):
    """The search spent ``max_nodes`` without an answer: neither a plan nor a proof that
    none exists."""


@dataclass
class HTNResult:
    """What one GTPyhop planning call found.

    ``steps``: the plan as (primitive, arguments), None when no plan exists; ``commands``
    the same as robot commands (the arm from the start world); ``nodes`` the method and
    action calls of every search made (the planning count); ``searches`` how many
    ``find_plan`` calls that took; ``start`` the first intention planned (0: all of them;
    ``len(intentions)``: the goal already held); ``reasons`` the first failed
    preconditions and constraints met (for the no-plan message); ``exhausted`` whether a
    search stopped at ``max_nodes``."""

    steps: list[tuple[str, tuple[Value, ...]]] | None
    commands: list[Command] | None
    nodes: int
    searches: int
    start: int
    reasons: list[str] = field(default_factory=list)
    exhausted: bool = False

    def labels(self) -> list[str]:
        """The steps as ``primitive(arg, ...)`` texts (empty when there is no plan)."""
        return [f"{p}({', '.join(format_value(a) for a in args)})" for p, args in self.steps or []]


def intention_goal(node: Tree, world: World, hands: dict[str, str] | None = None) -> Goal:
    """Take a top-level intention (its leaves are the demonstrated actions), a world (for
    what is a drawer) and what each gripper holds before it (updated in place); return
    what its actions set, (object, property) -> value, the hands excluded."""
    leaves = [(t.type, tuple(parse_value(a) for a in t.args)) for t in _leaves(node)]
    return effects(world, leaves, hands if hands is not None else {})


def _leaves(node: Tree) -> Iterator[Tree]:
    if not node.children:
        yield node
    for c in node.children:
        yield from _leaves(c)


def _holds(goal: Goal, objects: Mapping[str, Mapping[str, Value]]) -> bool:
    """Whether every value of a non-empty goal holds (the formats' one equality: the
    integer 1 is not the decimal 1.0) and no object of it is in a hand (an object held
    over the bin is not yet in it)."""
    if not goal:
        return False
    held = {p.get("gripping") for p in objects.values() if "arm" in p}
    return all(
        o in objects and p in objects[o] and same_value(objects[o][p], v) and o not in held
        for (o, p), v in goal.items()
    )


def _world_key(objects: Mapping[str, Mapping[str, Value]]) -> frozenset:
    """A hashable key, equal for equal worlds (values compared by kind and value)."""
    return frozenset(
        (o, frozenset((k, value_key(v)) for k, v in p.items())) for o, p in objects.items()
    )


class _Objects(dict):
    """The world's objects as GTPyhop's state variable ``objects``. GTPyhop deep-copies
    the state before each action; the actions never change one of these in place (they
    put the new world's objects in a new one), so a copy can be the object itself.
    GTPyhop leaves an action out of the plan when the state it returns equals the one
    before, so equality is the formats' (a switch pressed from 1 to 1.0 changes)."""

    def __deepcopy__(self, memo: dict) -> _Objects:
        return self

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, dict):
            return NotImplemented
        return _world_key(self) == _world_key(other)

    def __ne__(self, other: object) -> bool:
        eq = self.__eq__(other)
        return eq if eq is NotImplemented else not eq

    __hash__ = None  # type: ignore[assignment]


# ---------------------------------------------------------------------------- translation


@dataclass(frozen=True)
class _Template:
    """One way to refine a task: a schema in one order of its effects (or a top-level
    primitive with its arguments as parameters). ``variables``: every variable, the
    cause's parameters first, then the effects' in the order they appear."""

    name: str
    params: tuple[str, ...]
    kinds: Mapping[str, str]
    effects: tuple[tuple[str, tuple[str, ...]], ...]
    constraints: tuple[tuple[frozenset[str], Any, str], ...]
    variables: tuple[str, ...]


def _templates(kb: KB) -> dict[str, list[_Template]]:
    """Take a KB; return task name -> its templates, preferred first: for each cause type
    its schemas in KB order, each in its admissible orders (written order first); for
    each primitive ``<p>``, the primitive itself (a top-level primitive intention, its
    gripper chosen as a free parameter)."""
    kinds = param_kinds(kb)
    out: dict[str, list[_Template]] = {}
    for i, s in enumerate(kb.schemas):
        cons = tuple(
            (frozenset(constraint_variables(e.constraint)), e.constraint, e.type)
            for e in s.effects
            if e.constraint is not None
        )
        variables = tuple(dict.fromkeys([*s.params, *(p for e in s.effects for p in e.params)]))
        for k, order in enumerate(s.orders()):
            effs = tuple((s.effects[j].type, tuple(s.effects[j].params)) for j in order)
            out.setdefault(s.type, []).append(
                _Template(f"{s.type}#{i}.{k}", tuple(s.params), kinds[i], effs, cons, variables)
            )
    for prim, sig in PRIMITIVES.items():
        params = tuple(f"a{j}" for j in range(len(sig)))
        out[f"<{prim}>"] = [
            _Template(prim, params, dict(zip(params, sig)), ((prim, params),), (), params)
        ]
    return out


def _domains(world: World) -> dict[str | None, list[Value]]:
    """Take a world; return kind -> the candidates of a free parameter of that kind, in
    the world's order (None: a variable of unknown kind, every value)."""
    objs = list(world.objects)
    values: dict[tuple[str, Value], Value] = {}
    for o, props in world.objects.items():
        for v in (o, *props.values()):
            values.setdefault(value_key(v), v)  # an integer 1 and a decimal 1.0 are two
    numbers = [v for v in values.values() if isinstance(v, (int, float))]
    numbers += [v for v in (RELEASED, 1.0) if value_key(v) not in values]
    return {
        "gripper": world.grippers(),
        "object": objs,
        "place": objs,
        "offset": list(BOOLEANS),
        "switch": [o for o in objs if world.is_switch(o)],
        "value": numbers,
        None: [*values.values(), *[b for b in BOOLEANS if value_key(b) not in values]],
    }


class _Budget(Exception):
    pass


class _Domain:
    """One planning call's GTPyhop domain and what its functions share: the templates,
    the candidates, the intentions and their goals, the node count and the memory of
    explored agenda states."""

    def __init__(
        self, kb: KB, world: World, intentions: Sequence[Tree], goals: list[Goal], max_nodes: int
    ) -> None:
        self.templates = _templates(kb)
        self.flat = [t for ts in self.templates.values() for t in ts]
        self.index = {id(t): k for k, t in enumerate(self.flat)}
        self.domains = _domains(world)
        self.intentions, self.goals = list(intentions), goals
        self.goal: Goal = {}
        for g in goals:
            self.goal.update(g)
        self.kinds = param_kinds(kb)
        self.kb = kb
        self.max_nodes = max_nodes
        self.nodes = 0
        self.reasons: list[str] = []
        self.ordered = False
        self.visited: dict[tuple[frozenset, tuple[int, ...]], int] = {}
        self.tokens = itertools.count(1)
        self.types = {e.type for s in kb.schemas for e in s.effects} | {n.type for n in intentions}

    # ------------------------------------------------------------------ bookkeeping
    def tick(self) -> None:
        self.nodes += 1
        if self.nodes > self.max_nodes:
            raise _Budget

    def note(self, reason: str) -> None:
        if reason not in self.reasons and len(self.reasons) < 16:
            self.reasons.append(reason)

    # ------------------------------------------------------------------ the top level
    def top_task(self, t: int) -> tuple[Any, ...]:
        """The task of top-level intention ``t``: its type and arguments, the grippers
        free (None)."""
        node = self.intentions[t]
        args: list[Value | None] = [parse_value(a) for a in node.args]
        if node.type in PRIMITIVES:
            sig: Sequence[str | None] = PRIMITIVES[node.type]
            name = f"<{node.type}>"
        else:
            sig = next(
                (
                    [self.kinds[i].get(p) for p in s.params]
                    for i, s in enumerate(self.kb.schemas)
                    if s.type == node.type and len(s.params) == len(args)
                ),
                [],
            )
            name = node.type
        for pos, kind in enumerate(sig):
            if kind == "gripper" and pos < len(args):
                args[pos] = None
        return (name, *args)

    def agenda_method(self, j: int) -> Any:
        """``<agenda>``'s j-th method: do the j-th intention still to do next (only j = 0
        in the given order), then the rest; with none left, check the goal."""

        def m_agenda(state: Any, rest: tuple[int, ...], token: int) -> Any:
            if not rest:
                return [(GOAL,)] if j == 0 else False
            if j >= len(rest) or (self.ordered and j > 0):
                return False
            self.tick()
            # depth first, and what follows depends only on the world and `rest`: a state
            # met before by another node was explored from there, and failed
            owner = self.visited.setdefault((_world_key(state.objects), rest), token)
            if owner != token:
                return False
            t = rest[j]
            return [(INTENTION, t), (AGENDA, rest[:j] + rest[j + 1 :], next(self.tokens))]

        m_agenda.__name__ = f"m_agenda_{j}"
        return m_agenda

    def m_intention(self, state: Any, t: int) -> Any:
        """``<intention>``: nothing to do when its goal holds, else refine it."""
        self.tick()
        if _holds(self.goals[t], state.objects):
            return []
        return [self.top_task(t), (ACHIEVED, t)]

    def a_achieved(self, state: Any, t: int) -> Any:
        """``<achieved>``: holds (the state unchanged) only when the refinement of
        intention ``t`` has achieved what its demonstrated actions did (an intention
        without demonstrated actions asks nothing)."""
        self.tick()
        goal = self.goals[t]
        if not goal or _holds(goal, state.objects):
            return state
        self.note(f"intentions[{t}] {self.intentions[t].label()}: " + _unmet(goal, state.objects))
        return False

    def a_goal(self, state: Any) -> Any:
        """``<goal>``: holds (the state unchanged) only when the whole goal does (an empty
        goal -- intentions without demonstrated actions -- asks nothing)."""
        self.tick()
        if not self.goal or _holds(self.goal, state.objects):
            return state
        self.note("the goal is not reached: " + _unmet(self.goal, state.objects))
        return False

    # ------------------------------------------------------------------ schemas
    def schema_method(self, tpl: _Template) -> Any:
        """The method of one template: bind the cause's parameters to the task's
        arguments (None: free), check the constraints already bound, and go on to the
        free variables or the effects."""
        k = self.index[id(tpl)]

        def m_schema(state: Any, *args: Any) -> Any:
            self.tick()
            if len(args) != len(tpl.params):
                self.note(f"{tpl.name}: takes {len(tpl.params)} arguments, got {len(args)}")
                return False
            bs: dict[str, Value] = {}
            for p, a in zip(tpl.params, args):
                if a is None:
                    continue
                if p in bs and not same_value(bs[p], a):
                    return False
                bs[p] = a
            if not self.constraints_hold(tpl, bs, None, state.objects):
                return False
            return self.proceed(k, bs, tuple(v for v in tpl.variables if v not in bs))

        m_schema.__name__ = f"m_{tpl.name}"
        return m_schema

    def choose_method(self, j: int) -> Any:
        """``<choose>``'s j-th method: bind the next free variable to the j-th candidate
        of its kind, if the constraints it completes hold."""

        def m_choose(state: Any, k: int, bound: tuple, free: tuple[str, ...]) -> Any:
            tpl = self.flat[k]
            var = free[0]
            dom = self.domains.get(tpl.kinds.get(var), self.domains[None])
            if j >= len(dom):
                return False
            self.tick()
            bs = dict(bound)
            bs[var] = dom[j]
            if not self.constraints_hold(tpl, bs, var, state.objects):
                return False
            return self.proceed(k, bs, free[1:])

        m_choose.__name__ = f"m_choose_{j}"
        return m_choose

    def proceed(self, k: int, bs: dict[str, Value], free: tuple[str, ...]) -> list[tuple]:
        """The subtasks once ``bs`` is bound: the next choice, or the effects."""
        if free:
            return [(CHOOSE, k, tuple(bs.items()), free)]
        return [(typ, *(bs[p] for p in params)) for typ, params in self.flat[k].effects]

    def constraints_hold(
        self, tpl: _Template, bs: dict[str, Value], new: str | None, env: Any
    ) -> bool:
        """Whether the constraints of ``tpl`` that ``bs`` binds completely -- those that
        read ``new``, or all when it is None -- hold in ``env`` (the world at the start
        of the intention). One that cannot be evaluated fails."""
        for variables, expr, effect in tpl.constraints:
            if (new is not None and new not in variables) or not variables <= bs.keys():
                continue
            try:
                ok = truthy(evaluate_constraint(expr, bs, env))
            except (ConstraintLookupError, ConstraintError):
                ok = False
            if not ok:
                shown = ", ".join(f"{v}={format_value(bs[v])}" for v in sorted(variables))
                self.note(f"{tpl.name.split('#')[0]}: constraint of {effect} fails for {shown}")
                return False
        return True

    # ------------------------------------------------------------------ primitives
    def action(self, prim: str) -> Any:
        """The GTPyhop action of a primitive: the new state, or False when a precondition
        fails (the primitives' rules)."""

        def act(state: Any, *args: Any) -> Any:
            self.tick()
            world = World(state.objects)
            if prim == "move_arm_and_grasp" and len(args) == 2:
                if world.is_gripper(args[0]) and world.holding(str(args[0])) == args[1]:
                    return state  # already in this hand: nothing changes, no step
            try:
                state.objects = _Objects(apply(world, prim, args).objects)
            except Rejected as r:
                self.note(str(r))
                return False
            return state

        act.__name__ = prim
        return act


def _unmet(goal: Goal, objects: Mapping[str, Mapping[str, Value]]) -> str:
    """The first unmet values of a goal, for messages."""
    held = {p.get("gripping") for p in objects.values() if "arm" in p}
    out = []
    for (o, p), v in goal.items():
        have = objects.get(o, {}).get(p)
        if have is None or not same_value(have, v):
            out.append(
                f"{o}.{p} is {'missing' if have is None else format_value(have)}, "
                f"not {format_value(v)}"
            )
        elif o in held:
            out.append(f"{o} is still held")
    return "; ".join(out[:3])


# ---------------------------------------------------------------------------- GTPyhop


def _gtpyhop() -> Any:
    """Import GTPyhop without its banner (it prints one on import)."""
    with contextlib.redirect_stdout(io.StringIO()):
        import gtpyhop
    return gtpyhop


@contextlib.contextmanager
def _contained(gtpyhop: Any) -> Iterator[None]:
    """While the body runs, GTPyhop prints nothing and its global structured logger is
    off (it would keep an entry of every method tried, for the life of the process);
    afterwards its current domain, its list of domains and that logger are as before."""
    main = gtpyhop.main
    saved = (main.current_domain, main._global_logger, main._STRUCTURED_LOGGING_AVAILABLE)
    n_domains = len(main._domains)
    main._global_logger, main._STRUCTURED_LOGGING_AVAILABLE = None, False
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            yield
    finally:
        main.current_domain, main._global_logger, main._STRUCTURED_LOGGING_AVAILABLE = saved
        del main._domains[n_domains:]


def _build(gtpyhop: Any, dom: _Domain) -> Any:
    """Declare ``dom``'s actions and methods in a new GTPyhop domain; return it."""
    domain = gtpyhop.Domain("neuroceril_kb")
    gtpyhop.declare_actions(*(dom.action(p) for p in PRIMITIVES))
    gtpyhop.declare_actions(_named(dom.a_goal, GOAL), _named(dom.a_achieved, ACHIEVED))
    for name, tpls in dom.templates.items():
        gtpyhop.declare_task_methods(name, *(dom.schema_method(t) for t in tpls))
    for typ in sorted(dom.types - set(PRIMITIVES) - set(dom.templates)):
        # neither a primitive nor the cause of a schema: a task no method refines
        dom.note(f"'{typ}' is neither a primitive nor the cause of a schema")
        gtpyhop.declare_task_methods(typ)
    width = max(len(v) for v in dom.domains.values())
    gtpyhop.declare_task_methods(CHOOSE, *(dom.choose_method(j) for j in range(width)))
    gtpyhop.declare_task_methods(INTENTION, dom.m_intention)
    n = max(1, len(dom.intentions))
    gtpyhop.declare_task_methods(AGENDA, *(dom.agenda_method(j) for j in range(n)))
    return domain


def _named(fn: Any, name: str) -> Any:
    """A plain function calling ``fn``, named ``name`` (GTPyhop names actions by
    ``__name__``)."""

    def wrapper(*args: Any) -> Any:
        return fn(*args)

    wrapper.__name__ = name
    return wrapper


def _missing(goal: Goal, world: World) -> str | None:
    """Why a goal can never hold in ``world`` (it names an object the world lacks, and
    objects are never made), or None."""
    for (o, p), v in goal.items():
        if o not in world.objects:
            return f"the goal needs {o}, which is not in the world"
        if p in _REFERENCES and isinstance(v, str) and v not in world.objects:
            return f"the goal puts {o} {p} {v}, which is not in the world"
    return None


def gtpyhop_search(
    intentions: Sequence[Tree],
    kb: KB,
    world: World,
    *,
    max_nodes: int = MAX_NODES,
) -> HTNResult:
    """Take top-level intentions (explanation Trees, their leaves the demonstrated
    actions), a KB and the robot's current World; return the :class:`HTNResult` of
    planning them with GTPyhop (see the module docstring). ``max_nodes`` bounds each
    search; a search that spends it sets ``exhausted`` (and, if it was the last resort,
    leaves ``steps`` None although a plan may exist)."""
    for t, node in enumerate(intentions):
        if not isinstance(node, Tree):
            raise TypeError(f"intentions[{t}]: expected a Tree, got {type(node).__name__}")
    gtpyhop = _gtpyhop()
    hands: dict[str, str] = {}
    goals = [intention_goal(node, world, hands) for node in intentions]
    n = len(intentions)
    dom = _Domain(kb, world, intentions, goals, max_nodes)
    if dom.goal and _holds(dom.goal, world.objects):
        return HTNResult([], [], 0, 0, n)
    why = _missing(dom.goal, world)
    if why is not None:
        return HTNResult(None, None, 0, 0, 0, [why])
    nodes = searches = 0
    exhausted = False
    with _contained(gtpyhop):
        domain = _build(gtpyhop, dom)
        with gtpyhop.PlannerSession(
            domain=domain, strategy=STRATEGY, verbose=0, structured_logging=False
        ) as session:
            # the suffixes only make sense against a goal: without one any suffix would do
            for start in [*range(n - 1, 0, -1), 0] if dom.goal else [0]:
                found, spent = _search(gtpyhop, session, dom, world, start)
                searches += 1
                nodes += spent
                exhausted = exhausted or spent > max_nodes
                if found is None or (start > 0 and not found):
                    continue
                commands = [
                    Command(p, world.arm_of(str(a[0])), tuple(format_value(x) for x in a[1:]))
                    for p, a in found
                ]
                return HTNResult(found, commands, nodes, searches, start, dom.reasons, exhausted)
    return HTNResult(None, None, nodes, searches, 0, dom.reasons, exhausted)


def _search(
    gtpyhop: Any, session: Any, dom: _Domain, world: World, start: int
) -> tuple[list[tuple[str, tuple[Value, ...]]] | None, int]:
    """One ``find_plan``: intentions[start:] from ``world`` (in their given order when
    ``start`` > 0, else in any order); return (the steps or None, the nodes spent)."""
    n = len(dom.intentions)
    dom.ordered = start > 0
    dom.visited.clear()
    dom.nodes = 0
    objects = _Objects({o: dict(p) for o, p in world.objects.items()})
    result = session.find_plan(
        gtpyhop.State("world", objects=objects), [(AGENDA, tuple(range(start, n)), 0)]
    )
    if dom.nodes > dom.max_nodes:
        return None, dom.nodes  # the session turned _Budget into an error
    if not result.success:
        if result.error and result.error != "No plan found":
            raise RuntimeError(f"GTPyhop failed: {result.error}")
        return None, dom.nodes
    return [(str(a[0]), tuple(a[1:])) for a in result.plan], dom.nodes


def gtpyhop_plan(
    intentions: Sequence[Tree], kb: KB, world: World, *, max_nodes: int = MAX_NODES
) -> list[Command] | None:
    """Take top-level intentions, a KB and the robot's current World; return GTPyhop's
    plan as robot commands ([]: the goal already holds), or None when no serial plan
    exists. Raises HTNBudgetError when the search spent ``max_nodes`` without deciding."""
    r = gtpyhop_search(intentions, kb, world, max_nodes=max_nodes)
    if r.commands is None and r.exhausted:
        raise HTNBudgetError(
            f"GTPyhop found no plan in {max_nodes:,} nodes a search "
            f"({r.nodes:,} in {r.searches} searches); one may exist"
        )
    return r.commands


# ---------------------------------------------------------------------------- the judge

#: how a world came out: both planners planned, only plan.py (two-handed: interleaved
#: intentions; serial), only GTPyhop, neither, or GTPyhop stopped at its budget; a plan
#: of plan.py that misses the goal in the simulator is no plan here
OUTCOMES = (
    "both",
    "only ours, two-handed",
    "only ours, serial",
    "only GTPyhop",
    "neither",
    "GTPyhop undecided",
)


@dataclass
class Comparison:
    """The two planners on one world, executed in the World simulator.

    ``reference``: GTPyhop's :class:`HTNResult`; ``ours``: plan.py's steps (None: it
    raised ``error``, a PlanError); ``*_unmet``: what the simulator says of a plan
    against the goal ([] reached; a refused step is one line; None: no plan);
    ``interleaved``: whether plan.py's plan splits an intention's steps by another's
    (two hands); ``outcome`` one of :data:`OUTCOMES`; ``disagreement`` what is wrong,
    None when nothing is: plan.py's plan misses the goal, plan.py finds no plan where
    GTPyhop finds one, or finds a serial plan GTPyhop does not."""

    reference: HTNResult
    ours: list[tuple[str, tuple[Value, ...]]] | None
    error: PlanError | None
    ours_unmet: list[str] | None
    reference_unmet: list[str] | None
    interleaved: bool
    outcome: str
    disagreement: str | None


def _unmet_in_simulator(
    world: World, steps: Sequence[tuple[str, tuple[Value, ...]]], goal: Goal
) -> list[str]:
    """Run ``steps`` from ``world`` in the World simulator; return the unmet goals
    (:func:`neuroceril.robot.world.unmet_goals`; a refused step is the only line)."""
    try:
        end = simulate(world, steps)
    except Rejected as r:
        return [f"refused: {r}"]
    return unmet_goals(end, goal)


def compare(
    intentions: Sequence[Tree],
    kb: KB,
    world: World,
    goal: Mapping[tuple[str, str], Value],
    *,
    max_nodes: int = MAX_NODES,
) -> Comparison:
    """Take the intentions, the KB, a world and the demonstration's goal
    (:func:`neuroceril.robot.world.goal_of`); plan with GTPyhop and with
    :func:`neuroceril.robot.plan.plan`, run both plans in the World simulator and return
    the :class:`Comparison`. Where GTPyhop finds no plan and plan.py's plan reaches the
    goal with two hands, the simulator is the judge: no disagreement. An exception of
    plan.py other than PlanError propagates."""
    goal = dict(goal)
    ref = gtpyhop_search(intentions, kb, world, max_nodes=max_nodes)
    ref_unmet = None if ref.steps is None else _unmet_in_simulator(world, ref.steps, goal)
    ours: list[tuple[str, tuple[Value, ...]]] | None
    error: PlanError | None = None
    interleaved = False
    try:
        p = plan(intentions, kb, world)
        ours = [(s.primitive, tuple(s.args)) for s in p.steps]
        starts = [
            s.intention
            for k, s in enumerate(p.steps)
            if k == 0 or s.intention != p.steps[k - 1].intention
        ]
        interleaved = len(starts) > len(set(starts))
    except PlanError as e:
        ours, error = None, e
    ours_unmet = None if ours is None else _unmet_in_simulator(world, ours, goal)
    # a plan of plan.py counts as one when the simulator says it reaches the goal
    reached = ours is not None and not ours_unmet
    if ref.steps is None and ref.exhausted:
        outcome = "GTPyhop undecided"
    elif ref.steps is not None:
        outcome = "both" if reached else "only GTPyhop"
    elif reached:
        outcome = "only ours, two-handed" if interleaved else "only ours, serial"
    else:
        outcome = "neither"
    why = None
    if ours_unmet:
        why = f"plan.py's plan misses the goal: {'; '.join(ours_unmet[:3])}"
    elif outcome == "only GTPyhop":
        why = f"plan.py finds no plan where GTPyhop finds one: {error}"
    elif outcome == "only ours, serial":
        why = "plan.py finds a serial plan that GTPyhop does not"
    return Comparison(ref, ours, error, ours_unmet, ref_unmet, interleaved, outcome, why)
