"""Plan refinement: the explanation's top-level intentions, refined top-down through the
knowledge base into Baxter primitives for the robot's *current* world (imitation, not
replay).  Pure Python; the ROS bridge (``ros/``) sends the result to a robot.

:func:`plan` takes the top-level :class:`~neuroceril.formats.explanation.Tree` s of an
explanation, the :class:`~neuroceril.formats.kb.KB` and a
:class:`~neuroceril.robot.state.World`, and refines each intention, each starting from
the world the previous ones leave:

* A primitive (``move_arm_and_grasp``, ``move_grasped_object``, ``release``,
  ``press_dock_toggle``) is checked against the world's preconditions
  (:func:`neuroceril.robot.primitives.apply`) and becomes one :class:`Step`.
* An intention is expanded through a schema of its type (the one the demonstration used
  first, then the others in KB order): its parameters are unified with the intention's
  arguments and its effects are refined in order, depth first, backtracking over choices.
  Each constraint is checked, as in inference, against the world at the start of the
  intention, as soon as all its variables are bound.

**Where the values of free parameters come from.**  A parameter bound by the intention
(or, through unification, by an earlier effect) is fixed.  A parameter that is not -- the
gripper in ``move_object``, the place and offset the drawer moves to in
``open_dock_drawer`` -- is chosen from the current world: its candidates are the world's
values of the parameter's kind (grippers, objects, true/false, ...), filtered by the
schema's constraints and the primitives' preconditions.  Among the valid candidates the
value the demonstration bound (the corresponding node of the explanation tree's
children) is preferred, then the world's order.  So in the demonstrated world the plan
reproduces the demonstration, and where the demonstrated choice is not valid (the arm
busy, its gripper full) another one is taken.

**Interleaved explanations: serialised where possible, both hands where needed.**  The
trees of an interleaved explanation (issue #13) are in the order of their first action,
and two hands may have worked on two of them at once.  The plan runs the intentions one
after another, each whole (one arm at a time, as the bridge sends one command at a time):
in their given order when that runs, else in another (depth first: a blocked intention
gives its place to the next ones; dead ends are remembered).  A spare put into a drawer
that the other hand opened after the spare was picked up is planned as: open, then put.
When no serial order runs -- two drives swapped between two slots that hold one drive
each need both hands holding at once -- the intentions are interleaved effect by effect
(:func:`_interleave`: the intention advanced last goes on while it can, then the others
begun, then a new one), so both arms are busy exactly where the world requires it.
``Plan.order`` gives the intentions in the order their steps begin.  A schema with
unordered groups is refined in the order the demonstration used (its children's order),
then in its other admissible orders.

**Grippers are means, not ends.**  A top-level intention's gripper arguments (the hand in
``press_dock_toggle(right_gripper, dock-body_8_2, 2.0)``) are treated as free, with the
demonstrated gripper preferred.

**Already achieved.**  A top-level intention is skipped when what its demonstrated
actions set already holds, with none of those objects in a hand (the drawer is already
open, the switch already at that value, the drive already in the bin), or when its
refinement would leave the world unchanged; so is a demonstrated sub-intention inside a
refinement (the red drive of ``clear_and_close`` already discarded).  Inside a
refinement, a grasp of what the gripper already holds is no step, and neither is a
primitive that changes nothing.

**From any state** (a plan interrupted half-way, a hand still holding a drive, the goal
already reached).  The goal is what the demonstration set, intention by intention, the
later value winning (:func:`intention_goals`; hands excluded).  If the world already
satisfies it, the plan is empty.  Otherwise the plan is the shortest suffix of the
intentions, refined from the current world, that reaches it: after an interruption the
robot carries on inside the intention it was in, instead of redoing earlier ones (which
may no longer be possible: a drive already locked in its new slot cannot be taken out
again to put it back).  When no suffix reaches the goal, the whole sequence is planned.

**Every plan reaches its goal.**  A free parameter is a preference, not a promise: where
the demonstrated choice does not carry over (``replace_drive`` leaves its switch free,
and the switch it pressed is gone, or the tree does not say which), the world's first
valid candidate may do something else.  So a refinement of an intention counts only if
it reaches that intention's own goal (what it sets and no other intention does:
:func:`_own_goals`); one that misses it is dropped and the search backtracks to the next
choice, and an order of the intentions counts only if its end reaches the whole goal.
A goal that names an object the world lacks is refused at once, and :func:`plan`
replays the plan it returns with :func:`~neuroceril.robot.primitives.apply` and checks
the goal once more.

**When there is no plan** :class:`PlanError` names the intention that failed -- on the
search path that placed the most intentions, so not the first intention merely because
it was tried before the drawer it needs was opened -- and why, each reason once: the
goal properties missed (``dock-body_8_2.state should be 1.0, is missing``), the
preconditions that failed, else the constraints, each with its failing part and the
world's values it read (``(eq (prop switch 'state) 1.0) is false for
switch=dock-body_8_2: dock-body_8_2.state is 2.0``).  There is no randomness: choices are
deterministic.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field

from ..formats.demo import Value
from ..formats.explanation import Tree
from ..formats.kb import KB, Effect, Schema, constraint_variables
from ..formats.reader import is_symbol, to_source
from ..inference.baseline import ConstraintError, ConstraintLookupError, evaluate_constraint, truthy
from .primitives import PRIMITIVES, Rejected, apply, effects
from .state import RELEASED, World, format_value, parse_value
from .world import unmet_goals

__all__ = [
    "Step",
    "Command",
    "Plan",
    "PlanError",
    "param_kinds",
    "intention_goals",
    "goal_reached",
    "plan",
    "to_command",
]

# The search, bottom up: _Tally (the node budget, and what failed, for PlanError);
# _Schemas (the ways to refine a cause with the KB's schemas, the demonstrated one first,
# with _effect_orders for unordered groups); _effect_choices and _primitive_choices (the
# candidates of free parameters, from the world); _constraint_failure (the schemas'
# constraints, and _failing_part for the message); _Search and _primitive_steps (one
# intention refined whole, depth first). Above them, plan() refuses unreachable goals
# (_unreachable), tries suffixes and checks what it returns (_checked); _Serialiser runs
# whole intentions in some order, and _Interleaver, when no order runs, advances them one
# effect at a time (two hands); both keep only refinements that reach their intention's
# own goal (_own_goals) and ends that reach the whole goal (_goal_misses).


@dataclass(frozen=True)
class Step:
    """One primitive of a plan, the top-level intention it serves and the intentions
    above it (labels, top-level first)."""

    primitive: str
    args: tuple[Value, ...]
    intention: int
    path: tuple[str, ...] = ()

    def label(self) -> str:
        return f"{self.primitive}({', '.join(format_value(a) for a in self.args)})"


@dataclass(frozen=True)
class Command:
    """A robot-level command: a primitive for an arm, with the arguments after the gripper
    as text (``move_grasped_object`` on ``right``: ``("discard-bin", "true")``)."""

    primitive: str
    arm: str
    args: tuple[str, ...]

    def label(self) -> str:
        return f"{self.primitive}[{self.arm}]({', '.join(self.args)})"


def to_command(step: Step, world: World) -> Command:
    """Take a Step and the world (for the gripper's arm); return its Command."""
    gripper = step.args[0]
    return Command(
        step.primitive, world.arm_of(str(gripper)), tuple(format_value(a) for a in step.args[1:])
    )


@dataclass
class Plan:
    """The refinement of some intentions: the steps in order, the intentions skipped
    (already achieved, or before ``resumed_at``), the start world, the predicted final
    world, and the first intention planned (0: from the start; ``len(intentions)``:
    the goal was already reached)."""

    intentions: list[Tree]
    steps: list[Step]
    skipped: list[int]
    start: World
    world: World
    resumed_at: int = 0
    #: the intentions planned, in the order of their first steps (serialised: the order
    #: they run in; interleaved, see the module docstring)
    order: list[int] = field(default_factory=list)

    def commands(self) -> list[Command]:
        """Return the steps as robot commands (the arm taken from the start world)."""
        return [to_command(s, self.start) for s in self.steps]


class PlanError(ValueError):
    """No valid refinement; ``intention`` is the top-level index (None: bad input)."""

    def __init__(
        self,
        message: str,
        intention: int | None = None,
        label: str | None = None,
        reasons: Sequence[str] = (),
    ) -> None:
        super().__init__(message)
        self.intention = intention
        self.label = label
        self.reasons = list(reasons)


#: how many intention refinements one plan may try while looking for an order
MAX_ORDERS = 2_000


def param_kinds(kb: KB) -> list[dict[str, str]]:
    """Take a KB; return, per schema, variable -> kind (gripper, object, place, offset,
    switch, value), propagated from the primitives' signatures through the schemas."""
    kinds: list[dict[str, str]] = [{} for _ in kb.schemas]
    changed = True
    while changed:
        changed = False
        for i, s in enumerate(kb.schemas):
            for e in s.effects:
                sigs: list[tuple[str | None, ...]] = []
                if e.type in PRIMITIVES:
                    sigs.append(PRIMITIVES[e.type])
                for j, s2 in enumerate(kb.schemas):
                    if s2.type == e.type and len(s2.params) == len(e.params):
                        sigs.append(tuple(kinds[j].get(p) for p in s2.params))
                for sig in sigs:
                    for p, k in zip(e.params, sig):
                        if k is not None and p not in kinds[i]:
                            kinds[i][p] = k
                            changed = True
    return kinds


# ---------------------------------------------------------------------------- budget


class _Budget(Exception):
    pass


class _Tally:
    """What the refinement of one intention spends and meets: the nodes visited (``tick``
    raises _Budget past ``max_nodes``) and, each once in the order met, the failed
    preconditions and missing schemas (``reasons``) and the candidates that a constraint
    excluded (``filtered``); and the goal properties that the refinements which ran
    missed (``missed``: the first one's, narrowed to those every later one missed too)
    -- what a PlanError reports (:meth:`why`)."""

    def __init__(self, max_nodes: int) -> None:
        self.max_nodes = max_nodes
        self.nodes = 0
        self.missed: list[str] | None = None
        self.first_missed: list[str] = []
        self.reasons: list[str] = []
        self.filtered: list[str] = []

    def reset(self) -> None:
        """Begin a new refinement: nothing spent, nothing met."""
        self.nodes = 0
        self.missed, self.first_missed, self.reasons, self.filtered = None, [], [], []

    def miss(self, lines: Sequence[str]) -> None:
        """Note the goal properties (``unmet_goals`` lines) a refinement left unmet:
        what every refinement misses is what no choice reaches (the switch), not what
        one odd choice gets wrong (an offset)."""
        if self.missed is None:
            self.missed, self.first_missed = list(lines), list(lines)
        else:
            self.missed = [line for line in self.missed if line in lines]

    def why(self) -> tuple[list[str], list[str]]:
        """Return what failed: the goal properties missed (a refinement ran, and did not
        do the intention's work: those every refinement missed, else the first one's),
        and the failed preconditions, else the constraints."""
        return list(self.missed or self.first_missed), list(self.reasons or self.filtered)

    def tick(self) -> None:
        self.nodes += 1
        if self.nodes > self.max_nodes:
            raise _Budget

    def note(self, reason: str, constraint: bool = False) -> None:
        box = self.filtered if constraint else self.reasons
        if reason not in box:
            box.append(reason)

    @contextmanager
    def refining(self, t: int, node: Tree) -> Iterator[None]:
        """Reset, then run the body as the refinement of top-level intention ``t``
        (``node``): a _Budget in it becomes the PlanError that names the intention."""
        self.reset()
        try:
            yield
        except _Budget:
            raise PlanError(
                f"intentions[{t}] {node.label()}: search budget of {self.max_nodes} nodes "
                "exhausted",
                t,
                node.label(),
                self.reasons,
            ) from None


# ---------------------------------------------------------------------------- schemas


class _Schemas:
    """The KB as the planner reads it: the schemas of each cause type, the kinds of their
    parameters (:func:`param_kinds`), and the ways to refine a cause with them."""

    def __init__(self, kb: KB) -> None:
        self.kb = kb
        self.kinds = param_kinds(kb)
        self.by_type: dict[str, list[int]] = {}
        for i, s in enumerate(kb.schemas):
            self.by_type.setdefault(s.type, []).append(i)

    def is_cause(self, typ: str) -> bool:
        """Whether some schema of the KB has cause type ``typ``."""
        return typ in self.by_type

    def cause_kinds(self, typ: str) -> list[str | None]:
        """Take an action type; return the kind of each of its arguments (a primitive's
        signature, else its first schema's; empty for an unknown type)."""
        if typ in PRIMITIVES:
            return list(PRIMITIVES[typ])
        for i in self.by_type.get(typ, []):
            return [self.kinds[i].get(p) for p in self.kb.schemas[i].params]
        return []

    def ways(
        self,
        typ: str,
        args: Sequence[Value | None],
        demo: Tree | None,
        note: Callable[[str], None],
    ) -> Iterator[tuple[int, dict[str, Value], tuple[int, ...], list[Tree] | None]]:
        """Take a cause type of the KB, its arguments (None: free), the demonstrated node
        (or None) and where to note a schema of another arity; yield (schema index,
        its parameters' bindings, effect order, the demonstrated children that go with
        that order) for each way to refine it, preferred first: the schemas whose
        effects have the demonstrated children's types, then the KB's order; each in
        the orders of :func:`_effect_orders`."""
        order = list(self.by_type[typ])
        if demo is not None and demo.children:
            kids = [c.type for c in demo.children]
            order.sort(key=lambda i: [e.type for e in self.kb.schemas[i].effects] != kids)
        for i in order:
            s = self.kb.schemas[i]
            if len(s.params) != len(args):
                note(f"{_label(typ, args)}: schema {s} takes {len(s.params)} arguments")
                continue
            bs = _bind(s.params, args)
            if bs is None:
                continue
            for effect_order, kids_ in _effect_orders(s, demo, bs):
                yield i, bs, effect_order, kids_


def _label(typ: str, args: Sequence[Value | None]) -> str:
    """Name an intention in messages and step paths: ``typ(a, ?, b)`` (?: free)."""
    return f"{typ}({', '.join('?' if a is None else format_value(a) for a in args)})"


def _bind(params: Sequence[str], args: Sequence[Value | None]) -> dict[str, Value] | None:
    """A cause's parameters bound to the known arguments (None: unknown), or None when a
    repeated parameter would take two values."""
    bs: dict[str, Value] = {}
    for p, a in zip(params, args):
        if a is None:
            continue
        if p in bs and bs[p] != a:
            return None
        bs[p] = a
    return bs


def _effect_orders(
    s: Schema, demo: Tree | None, bs: dict[str, Value] | None = None
) -> list[tuple[tuple[int, ...], list[Tree] | None]]:
    """Take a schema, the demonstrated node (or None) and the bindings known so far;
    return the orders of its effects to refine, each with the demonstrated children that
    go with it (None: no preference).  The order that the demonstrated children match
    (types, and arguments that unify with the bindings: in an unordered group of two
    discards, the one of the drive that went first) comes first, so the group refines as
    it was demonstrated; then the schema's other admissible orders (``Schema.orders()``,
    written order first), so a world in which that order cannot run may take another."""
    orders = list(s.orders()) if hasattr(s, "orders") else [tuple(range(len(s.effects)))]
    kids = list(demo.children) if demo is not None and demo.children else None
    out: list[tuple[tuple[int, ...], list[Tree] | None]] = []
    if kids is not None and len(kids) == len(s.effects):
        for o in orders:
            if _matches(s, o, kids, dict(bs or {})):
                out.append((o, kids))
                break
    if not out:
        return [(o, None) for o in orders]
    # the other orders keep each effect's demonstrated child (its preferred values)
    kid_of = {e: kid for e, kid in zip(out[0][0], out[0][1] or [])}
    return out + [(o, [kid_of[e] for e in o]) for o in orders if o != out[0][0]]


def _matches(s: Schema, order: tuple[int, ...], kids: list[Tree], bs: dict[str, Value]) -> bool:
    """Whether demonstrated children match a schema's effects in ``order``: the same types,
    and arguments that unify with the bindings and with each other."""
    for k, kid in zip(order, kids):
        e = s.effects[k]
        if e.type != kid.type or len(e.params) != len(kid.args):
            return False
        for p, a in zip(e.params, kid.args):
            v = parse_value(a)
            if p in bs and bs[p] != v:
                return False
            bs[p] = v
    return True


# ---------------------------------------------------------------------------- free parameters


def _domain(kind: str | None, world: World) -> list[Value]:
    """Take a parameter kind (None: unknown) and a world; return the world's values of
    that kind, in the world's order (unknown: every value, and true/false)."""
    objs = list(world.objects)
    if kind == "gripper":
        return list(world.grippers())
    if kind in ("object", "place"):
        return objs
    if kind == "offset":
        return ["true", "false"]
    if kind == "switch":
        return [o for o in objs if world.is_switch(o)]
    numbers = [v for v in world.values() if isinstance(v, (int, float))]
    if kind == "value":
        return numbers + [v for v in (RELEASED, 1.0) if v not in numbers]
    return [*world.values(), *[b for b in ("true", "false") if b not in world.values()]]


def _candidates(kind: str | None, world: World, preferred: Value | None) -> list[Value]:
    """The values a free parameter of ``kind`` may take in ``world``, ``preferred`` (the
    demonstration's, None: none) first."""
    dom = _domain(kind, world)
    if preferred is None:
        return dom
    return [preferred, *[v for v in dom if v != preferred]]


def _effect_choices(
    e: Effect, free: Sequence[str], kinds: dict[str, str], kid: Tree | None, world: World
) -> list[list[Value]]:
    """Take an effect, its parameters not bound yet, the schema's parameter kinds, the
    demonstrated child for the effect (or None) and the world; return each free
    parameter's candidates, the child's value at its position first."""
    options = []
    for p in free:
        pref = None
        if kid is not None:
            pos = e.params.index(p)
            if pos < len(kid.args):
                pref = parse_value(kid.args[pos])
        options.append(_candidates(kinds.get(p), world, pref))
    return options


def _primitive_choices(
    kinds: Sequence[str], args: Sequence[Value | None], demo: Tree | None, world: World
) -> list[list[Value]]:
    """Take a primitive's signature, its arguments (None: free), the demonstrated action
    (or None) and the world; return each argument's candidates (a bound one: itself)."""
    options: list[list[Value]] = []
    for pos, (a, kind) in enumerate(zip(args, kinds)):
        if a is not None:
            options.append([a])
            continue
        pref = parse_value(demo.args[pos]) if demo is not None and pos < len(demo.args) else None
        options.append(_candidates(kind, world, pref))
    return options


# ---------------------------------------------------------------------------- constraints


def _constraint_failure(
    s: Schema, bs: dict[str, Value], env: dict, path: tuple[str, ...]
) -> str | None:
    """Take a schema, bindings, the environment at the intention's start and the path of
    labels; return why a constraint of the schema whose variables are all bound fails
    (None: every such constraint holds), naming its failing part and what that read
    (:func:`_failing_part`). A constraint that cannot be evaluated fails."""
    for e in s.effects:
        if e.constraint is None or not constraint_variables(e.constraint) <= set(bs):
            continue
        try:
            ok = truthy(evaluate_constraint(e.constraint, bs, env))
            broken = None
        except ConstraintLookupError:
            ok, broken = False, None
        except ConstraintError as err:
            ok, broken = False, f"cannot be evaluated: {err}"
        if not ok:
            shown = ", ".join(f"{k}={format_value(v)}" for k, v in bs.items())
            where = path[-1] if path else s.type
            detail = broken or _failing_part(e.constraint, bs, env)
            return f"{where}: constraint of {e.type} fails for {shown}: {detail}"
    return None


def _holds(expr: object, bs: dict[str, Value], env: dict) -> bool:
    """Whether a constraint (part) holds; a missing object or property fails it."""
    try:
        return truthy(evaluate_constraint(expr, bs, env))
    except ConstraintLookupError:
        return False


def _failing_part(expr: object, bs: dict[str, Value], env: dict) -> str:
    """Take a constraint that fails, the bindings and the environment; return its
    failing part, the variables that part reads and the world's values it reads:
    ``(eq (prop switch 'state) 1.0) is false for switch=s: s.state is 2.0``.  The
    failing part is the first false conjunct of an ``and`` (recursively) and the
    expression a bare ``try`` guards; any other expression is shown whole."""
    part = expr
    while isinstance(part, list) and part:
        if is_symbol(part[0], "and"):
            false = [a for a in part[1:] if not _holds(a, bs, env)]
            if not false:
                break
            part = false[0]
        elif is_symbol(part[0], "try") and len(part) == 2:
            part = part[1]
        else:
            break
    names = sorted(constraint_variables(part))
    used = ", ".join(f"{v}={format_value(bs[v])}" for v in names if v in bs)
    text = f"{to_source(part)} is false" + (f" for {used}" if used else "")
    reads = _reads(part, bs, env)
    return text + (f": {', '.join(reads)}" if reads else "")


def _reads(expr: object, bs: dict[str, Value], env: dict) -> list[str]:
    """Take a constraint (part), bindings and the environment; return, once each and
    innermost first, the world's values its ``prop`` lookups read (``c4.identity is
    Cartridge``, ``c4.identity is missing``, ``no object x``)."""
    out: list[str] = []
    todo: list[tuple[object, bool]] = [(expr, False)]
    while todo:  # iterative, post-order: a constraint may nest deeply
        x, visited = todo.pop()
        if not isinstance(x, list) or not x or is_symbol(x[0], "quote"):
            continue
        if not visited:
            todo.append((x, True))
            todo.extend((a, False) for a in reversed(x[1:]))
            continue
        if not (is_symbol(x[0], "prop") and len(x) == 3):
            continue
        try:
            obj = evaluate_constraint(x[1], bs, env)
            prop = evaluate_constraint(x[2], bs, env)
        except (ConstraintLookupError, ConstraintError):
            continue  # an inner lookup failed: already said
        if not isinstance(obj, str) or obj not in env:
            line = f"no object {format_value(obj)}"
        else:
            have = env[obj].get(prop) if isinstance(prop, str) else None
            shown = "missing" if have is None else format_value(have)
            line = f"{obj}.{format_value(prop)} is {shown}"
        if line not in out:
            out.append(line)
    return out


# ---------------------------------------------------------------------------- one intention


@dataclass(frozen=True)
class _Refining:
    """What stays fixed while a schema's effects are refined one by one: the schema
    (its index i and itself), the order of its effects, the demonstrated children (None:
    no preference), the environment its constraints are evaluated in, the path of
    labels for messages and the top-level intention it serves."""

    i: int
    s: Schema
    order: tuple[int, ...]
    kids: list[Tree] | None
    env: dict
    path: tuple[str, ...]
    top: int


class _Search:
    """The refinement of one intention, depth first, backtracking over choices,
    preferred first: through the KB's schemas (:class:`_Schemas`), with free parameters
    chosen from the world (:func:`_effect_choices`), kept while the schema's constraints
    hold (:func:`_constraint_failure`), down to primitives whose preconditions hold
    (:func:`_primitive_steps`); what it spends and meets goes to ``tally``."""

    def __init__(self, kb: KB, max_nodes: int) -> None:
        self.schemas = _Schemas(kb)
        self.tally = _Tally(max_nodes)

    def expand(
        self,
        typ: str,
        args: Sequence[Value | None],
        demo: Tree | None,
        world: World,
        path: tuple[str, ...],
        top: int,
    ) -> Iterator[tuple[list[Step], World]]:
        """Yield (steps, world after) for each refinement of typ(args), preferred first;
        a None argument is free (the demo's value at that position is preferred)."""
        self.tally.tick()
        if typ in PRIMITIVES:
            yield from _primitive_steps(self.tally, typ, args, demo, world, path, top)
            return
        if not self.schemas.is_cause(typ):
            self.tally.note(f"'{typ}' is neither a primitive nor the cause of a schema")
            return
        if (
            path
            and demo is not None
            and demo.children
            and goal_reached(_demo_goal(demo, world), world)
        ):
            # a demonstrated sub-intention whose changes already hold (a plan resumed
            # after it): no step, as for a top-level one
            yield [], world
            return
        label = _label(typ, args)
        for i, bs, effect_order, kids in self.schemas.ways(typ, args, demo, self.tally.note):
            s = self.schemas.kb.schemas[i]
            ref = _Refining(i, s, effect_order, kids, world.env(), (*path, label), top)
            yield from self.effects(ref, 0, bs, world, [])

    def effects(
        self, ref: _Refining, k: int, bs: dict[str, Value], world: World, steps: list[Step]
    ) -> Iterator[tuple[list[Step], World]]:
        """Yield (steps, world after) for each refinement of the effects of ``ref`` from
        its k-th on, after ``steps``, preferred first."""
        if k == len(ref.order):
            yield steps, world
            return
        for bs2, sub, after in self.effect(ref, k, bs, world):
            yield from self.effects(ref, k + 1, bs2, after, steps + sub)

    def effect(
        self, ref: _Refining, k: int, bs: dict[str, Value], world: World
    ) -> Iterator[tuple[dict[str, Value], list[Step], World]]:
        """Yield (bindings after, steps, world after) for each refinement of the k-th
        effect (in ``ref.order``) of schema ``ref.s`` from ``world``, preferred first."""
        e = ref.s.effects[ref.order[k]]
        kid = ref.kids[k] if ref.kids is not None else None
        free = list(dict.fromkeys(p for p in e.params if p not in bs))
        options = _effect_choices(e, free, self.schemas.kinds[ref.i], kid, world)
        for values in itertools.product(*options):
            self.tally.tick()
            bs2 = {**bs, **dict(zip(free, values))}
            why = _constraint_failure(ref.s, bs2, ref.env, ref.path)
            if why is not None:
                self.tally.note(why, constraint=True)
                continue
            args = tuple(bs2[p] for p in e.params)
            for sub, after in self.expand(e.type, args, kid, world, ref.path, ref.top):
                yield bs2, sub, after


def _primitive_steps(
    tally: _Tally,
    typ: str,
    args: Sequence[Value | None],
    demo: Tree | None,
    world: World,
    path: tuple[str, ...],
    top: int,
) -> Iterator[tuple[list[Step], World]]:
    """Take the tally, a primitive, its arguments (None: free), the demonstrated action
    (or None), the world, the path of labels and the top-level intention; yield (steps,
    world after) for each choice of the free arguments whose preconditions hold,
    preferred first (a failed precondition is noted)."""
    kinds = PRIMITIVES[typ]
    if len(args) != len(kinds):
        tally.note(f"{typ} takes {len(kinds)} arguments, got {len(args)}")
        return
    for values in itertools.product(*_primitive_choices(kinds, args, demo, world)):
        tally.tick()
        if typ == "move_arm_and_grasp" and world.holding(str(values[0])) == values[1]:
            # already in this hand (a plan interrupted after its grasp): nothing to do
            yield [], world
            continue
        try:
            after = apply(world, typ, values)
        except Rejected as r:
            tally.note(str(r))
            continue
        # a primitive that changes nothing (pulling an open drawer open) is no step
        yield (
            ([] if after.objects == world.objects else [Step(typ, tuple(values), top, path)]),
            after,
        )


# ---------------------------------------------------------------------------- goals and the plan


def intention_goals(intentions: Sequence[Tree], world: World) -> list[dict[tuple[str, str], Value]]:
    """Take top-level intentions (with the demonstration's actions as their leaves) and a
    world (for what is a drawer); return, per intention, what its demonstrated actions
    set: (object, property) -> value, hands excluded (see primitives.effects)."""
    hands: dict[str, str] = {}
    out = []
    for node in intentions:
        leaves = [(t.type, tuple(parse_value(a) for a in t.args)) for t in _leaves(node)]
        out.append(effects(world, leaves, hands))
    return out


def _leaves(node: Tree) -> Iterator[Tree]:
    if not node.children:
        yield node
    for c in node.children:
        yield from _leaves(c)


def _demo_goal(node: Tree, world: World) -> dict[tuple[str, str], Value]:
    """Take a demonstrated intention and a world; return what its leaves set (hands
    excluded; empty when that needs a hand it does not grasp itself)."""
    leaves = [(t.type, tuple(parse_value(a) for a in t.args)) for t in _leaves(node)]
    return effects(world, leaves, {})


def goal_reached(goal: dict[tuple[str, str], Value], world: World) -> bool:
    """Take a goal ((object, property) -> value) and a world; return whether every value
    holds and no object of the goal is in a hand (an object held over the bin is not yet
    in it). An empty goal is never reached: it says nothing."""
    if not goal:
        return False
    held = {world.holding(g) for g in world.grippers()}
    return all(world.get(o, p) == v and o not in held for (o, p), v in goal.items())


def _goal_misses(goal: dict[tuple[str, str], Value], world: World) -> list[tuple[str, str]]:
    """Take a goal and a world; return (object, line) for each unmet goal property
    (``unmet_goals``'s line) and each goal object still in a hand (empty: reached; an
    empty goal asks nothing and is reached)."""
    out = []
    for (o, p), v in goal.items():
        out.extend((o, line) for line in unmet_goals(world, {(o, p): v}))
    held = {world.holding(g): g for g in world.grippers() if world.holding(g) is not None}
    for o in dict.fromkeys(o for o, _ in goal):
        if o in held:
            out.append((o, f"{o} is still held by {held[o]}"))
    return out


def _own_goals(goals: list[dict[tuple[str, str], Value]]) -> list[dict[tuple[str, str], Value]]:
    """Take the intentions' goals; return, per intention, the part no other intention
    sets: what its refinement alone must achieve (a drawer one intention opens and a
    later one closes is neither's to check; the whole goal is checked at the end)."""
    count: dict[tuple[str, str], int] = {}
    for g in goals:
        for k in g:
            count[k] = count.get(k, 0) + 1
    return [{k: v for k, v in g.items() if count[k] == 1} for g in goals]


def _owner(goals: list[dict[tuple[str, str], Value]], obj: str, start: int = 0) -> int:
    """Take the intentions' goals, an object of the goal and the first intention planned;
    return the last intention from ``start`` on whose goal names the object (its value
    is the one that counts), else ``start``."""
    found = [t for t in range(start, len(goals)) if any(o == obj for o, _ in goals[t])]
    return found[-1] if found else start


def _unreachable(
    goals: list[dict[tuple[str, str], Value]], world: World
) -> tuple[int, list[str]] | None:
    """Take the intentions' goals and the world; return (the first intention whose goal
    names an object the world lacks -- as the object to set, or as the place an object
    is to be ``at`` --, one line each) or None. No plan can reach such a goal."""
    for t, g in enumerate(goals):
        lines = [
            f"{o}.{p} should be {format_value(v)}, is missing"
            for (o, p), v in g.items()
            if o not in world.objects
        ]
        lines += [
            f"{o}.{p} should be {format_value(v)}, which is not in the world"
            for (o, p), v in g.items()
            if p == "at" and o in world.objects and isinstance(v, str) and v not in world.objects
        ]
        if lines:
            return t, lines
    return None


def _checked(
    p: Plan,
    intentions: Sequence[Tree],
    goals: list[dict[tuple[str, str], Value]],
    goal: dict[tuple[str, str], Value],
) -> Plan:
    """Take a Plan, the intentions, their goals and the whole goal; return the Plan once
    its steps, run with ``primitives.apply`` from its start world, have all run and
    reached the goal; else raise PlanError naming the step or the goal missed (the
    search never returns such a plan: this is the last line of defence)."""
    cur = p.start
    for k, s in enumerate(p.steps):
        try:
            cur = apply(cur, s.primitive, s.args)
        except Rejected as r:
            node = intentions[s.intention]
            raise PlanError(
                f"intentions[{s.intention}] {node.label()}: step {k} of the plan does not run: {r}",
                s.intention,
                node.label(),
                [str(r)],
            ) from None
    misses = _goal_misses(goal, cur)
    if misses:
        t = _owner(goals, misses[0][0])
        node = intentions[t]
        lines = [line for _, line in misses]
        raise PlanError(
            f"intentions[{t}] {node.label()}: the plan misses the goal: {'; '.join(lines)}",
            t,
            node.label(),
            lines,
        )
    return p


def plan(
    intentions: Sequence[Tree],
    kb: KB,
    world: World,
    *,
    max_nodes: int = 200_000,
    max_orders: int = MAX_ORDERS,
) -> Plan:
    """Take top-level intentions (explanation Trees, with the demonstration's hierarchy
    as their children), a KB and the robot's current World, in any state; return the
    Plan (empty when the demonstration's goal already holds; after an interruption, the
    shortest suffix of the intentions that reaches it -- see the module docstring).

    ``max_nodes`` bounds the search for one intention's refinement and ``max_orders`` the
    refinements tried while looking for an order of the intentions (see the module
    docstring). A plan always reaches the goal: a refinement that misses its
    intention's goal is no refinement, and an order whose end misses the whole goal no
    order. Raises PlanError naming the intention that has no valid refinement (on the
    search path that placed the most intentions) and what failed: the goal properties
    missed, the preconditions, the constraints' failing parts.
    """
    for t, node in enumerate(intentions):
        if not isinstance(node, Tree):
            raise PlanError(f"intentions[{t}]: expected a Tree, got {type(node).__name__}", t)
    search = _Search(kb, max_nodes)
    goals = intention_goals(intentions, world)
    goal: dict[tuple[str, str], Value] = {}
    for g in goals:
        goal.update(g)
    n = len(intentions)
    if goal_reached(goal, world):
        return Plan(list(intentions), [], list(range(n)), world, world, n)
    absent = _unreachable(goals, world)
    if absent is not None:
        t, lines = absent
        raise PlanError(
            f"intentions[{t}] {intentions[t].label()}: its goal cannot be reached in the "
            f"current world: {'; '.join(lines)}",
            t,
            intentions[t].label(),
            lines,
        )
    for start in range(n - 1, 0, -1):
        try:
            # a suffix is tried in its given order only (one refinement per intention:
            # most suffixes fail, and fast); the whole plan gets the search for an order
            p = _refine(search, intentions, goals, world, start, max_orders, reorder=False)
        except PlanError:
            continue
        if p.steps and goal_reached(goal, p.world):
            return _checked(p, intentions, goals, goal)
    return _checked(
        _refine(search, intentions, goals, world, 0, max_orders), intentions, goals, goal
    )


# ---------------------------------------------------------------------------- serial orders


def _world_key(world: World) -> frozenset:
    """Take a World; return a hashable key equal for equal worlds."""
    return frozenset((o, frozenset(p.items())) for o, p in world.objects.items())


def _top_args(schemas: _Schemas, node: Tree) -> list[Value | None]:
    """Take the KB's schemas and a top-level intention; return its arguments with the
    grippers free (None): grippers are means, not ends."""
    args: list[Value | None] = [parse_value(a) for a in node.args]
    for pos, kind in enumerate(schemas.cause_kinds(node.type)):
        if kind == "gripper" and pos < len(args):
            args[pos] = None
    return args


class _Serialiser:
    """The serial orders of _refine: each intention refined whole in turn, the given
    order first, depth first over the others while `max_orders` refinements last.  A
    refinement must reach its intention's own goal (:func:`_own_goals`), and the end of
    an order the whole ``goal``."""

    def __init__(
        self,
        search: _Search,
        intentions: Sequence[Tree],
        goals: list[dict[tuple[str, str], Value]],
        max_orders: int,
        reorder: bool,
    ) -> None:
        self.search, self.intentions, self.goals = search, intentions, goals
        self.own = _own_goals(goals)
        self.goal: dict[tuple[str, str], Value] = {}
        for g in goals:
            self.goal.update(g)
        self.max_orders, self.reorder = max_orders, reorder
        self.tries = 0
        # intentions that commute reach the same world by different orders: a dead end
        # is remembered by the world and what is left, so each is explored once
        self.dead: set[tuple[object, tuple[int, ...]]] = set()
        # whom to blame: the intention that failed on the path that placed the most
        # intentions (the first met among those), the one that could not be done once
        # every other that could was -- not an earlier one tried too soon, before the
        # drawer it needs is opened: (how many placed, index)
        self.worst: tuple[int, int] | None = None
        # why, per intention: what failed the first time it did, on the path closest to
        # the given order (later failures come from odd orders: the drawer closed first):
        # (goal properties missed, other reasons)
        self.why: dict[int, tuple[list[str], list[str]]] = {}
        # the first order that ran to the end and missed the whole goal: (object,
        # line) per miss
        self.missed: list[tuple[str, str]] | None = None

    def refine_one(self, t: int, cur: World) -> tuple[list[Step], World] | None:
        """The first refinement of intentions[t] from ``cur`` that reaches its own goal:
        its steps and the world after them, or None. A refinement that misses it (a free
        switch bound to another switch) is dropped and the search backtracks."""
        search, node = self.search, self.intentions[t]
        args = _top_args(search.schemas, node)
        self.tries += 1
        with search.tally.refining(t, node):
            for steps, after in search.expand(node.type, args, node, cur, (), t):
                missed = unmet_goals(after, self.own[t])
                if not missed:
                    return steps, after
                search.tally.miss(missed)
        return None

    def place(
        self, cur: World, todo: list[int], done: int
    ) -> tuple[list[Step], list[int], World, list[int]] | None:
        """Serialise ``todo`` from ``cur``; return (steps, skipped, world, order) or None."""
        if not todo:
            misses = _goal_misses(self.goal, cur)
            if not misses:
                return [], [], cur, []
            if self.missed is None:
                self.missed = misses
            return None
        key = (_world_key(cur), tuple(todo))
        if key in self.dead:
            return None
        for j, t in enumerate(todo if self.reorder else todo[:1]):
            rest = todo[:j] + todo[j + 1 :]
            if goal_reached(self.goals[t], cur):
                found: tuple[list[Step], World] | None = ([], cur)
            elif self.tries >= self.max_orders:
                break
            else:
                found = self.refine_one(t, cur)
            if found is None:
                if self.worst is None or done > self.worst[0]:
                    self.worst = (done, t)
                self.why.setdefault(t, self.search.tally.why())
                continue
            sub, after = found
            tail = self.place(after, rest, done + 1)
            if tail is None:
                continue
            steps, skipped, end, order = tail
            if not sub or after.objects == cur.objects:
                return steps, sorted([t, *skipped]), end, order
            return sub + steps, skipped, end, [t, *order]
        self.dead.add(key)
        return None


def _refine(
    search: _Search,
    intentions: Sequence[Tree],
    goals: list[dict[tuple[str, str], Value]],
    world: World,
    start: int,
    max_orders: int = MAX_ORDERS,
    reorder: bool = True,
) -> Plan:
    """Refine intentions[start:] one after another from ``world``; return the Plan
    (PlanError for the intention that has no refinement).

    The intentions are serialised: each runs whole before the next one starts.  They go
    in their given order (the order of their first action) when that works; an
    interleaved demonstration may need another (a spare put into a drawer that the
    other hand opened after the spare was picked up), so when an intention has no
    refinement where it is, the next ones are tried in its place, depth first, at most
    ``max_orders`` refinements in all.  When no serial order runs, the intentions are
    interleaved (:func:`_interleave`) with what is left of the budget.  Without
    ``reorder``, only the given order is tried (serially).
    """
    n = len(intentions)
    serial = _Serialiser(search, intentions, goals, max_orders, reorder)
    result = serial.place(world, list(range(start, n)), 0)
    if result is None and reorder and serial.tries < max_orders:
        result = _interleave(
            search, intentions, goals, world, list(range(start, n)), max_orders - serial.tries
        )
    if result is None:
        more = (
            f" (no order of the intentions found in {max_orders} refinements)"
            if serial.tries >= max_orders
            else ""
        )
        if serial.missed is not None:
            # every intention refined, and the end missed the goal (an intention's
            # value that a later one was to keep): blame the one that sets the first
            # property missed
            t = _owner(goals, serial.missed[0][0], start)
            lines = [line for _, line in serial.missed]
            node = intentions[t]
            raise PlanError(
                f"intentions[{t}] {node.label()}: no order of the intentions reaches the "
                f"goal: {'; '.join(lines[:8])}{more}",
                t,
                node.label(),
                lines,
            )
        # worst is None only when max_orders stopped the search before any try
        _, t = serial.worst or (0, start)
        missed, others = serial.why.get(t, ([], []))
        reasons = [*missed, *others]
        node = intentions[t]
        parts = [f"no refinement reaches its goal: {'; '.join(missed)}"] if missed else []
        why = "; ".join([*parts, *others][:8]) or "no schema applies"
        raise PlanError(
            f"intentions[{t}] {node.label()}: no valid refinement in the current world: "
            f"{why}{more}",
            t,
            node.label(),
            reasons,
        )
    steps, skipped, end, order = result
    return Plan(
        list(intentions), steps, sorted(list(range(start)) + skipped), world, end, start, order
    )


# ---------------------------------------------------------------------------- two hands


@dataclass(frozen=True)
class _Unit:
    """A top-level intention being refined one effect at a time (the interleaving
    search): its index, schema (None: a primitive), effect order, effects done,
    bindings so far, demonstrated children (None: no preference), cause arguments (None:
    free) and the environment at its start (where its constraints are evaluated)."""

    t: int
    schema: int | None
    order: tuple[int, ...]
    k: int
    bs: tuple[tuple[str, Value], ...]
    kids: tuple[Tree, ...] | None
    args: tuple[Value | None, ...]
    env: dict = field(compare=False, hash=False, repr=False)

    def done(self) -> bool:
        return self.k >= (1 if self.schema is None else len(self.order))

    def key(self) -> tuple:
        return (self.t, self.schema, self.order, self.k, self.bs)


#: what an interleaving gives: (steps, skipped, world after, intentions in the order
#: they start)
_Interleaving = tuple[list[Step], list[int], World, list[int]]


class _Interleaver:
    """The search of :func:`_interleave`: intentions advanced one effect at a time (a
    :class:`_Unit` each), depth first, at most ``budget`` effect refinements; dead ends
    are remembered by world and progress."""

    def __init__(
        self,
        search: _Search,
        intentions: Sequence[Tree],
        goals: list[dict[tuple[str, str], Value]],
        budget: int,
    ) -> None:
        self.search, self.intentions, self.goals, self.budget = search, intentions, goals, budget
        self.own = _own_goals(goals)
        self.goal: dict[tuple[str, str], Value] = {}
        for g in goals:
            self.goal.update(g)
        self.tries = 0
        self.dead: set[tuple[object, ...]] = set()

    def starts(self, t: int, world: World) -> Iterator[_Unit]:
        """Yield the ways to begin refining top-level intention ``t`` from ``world``: one
        _Unit per schema and effect order, preferred first (as _Search.expand)."""
        node, schemas = self.intentions[t], self.search.schemas
        args = _top_args(schemas, node)
        if node.type in PRIMITIVES or not schemas.is_cause(node.type):
            yield _Unit(t, None, (), 0, (), None, tuple(args), world.env())
            return
        for i, bs, effect_order, kids in schemas.ways(
            node.type, args, node, self.search.tally.note
        ):
            yield _Unit(
                t,
                i,
                effect_order,
                0,
                tuple(bs.items()),
                None if kids is None else tuple(kids),
                tuple(args),
                world.env(),
            )

    def advance(self, unit: _Unit, world: World) -> Iterator[tuple[_Unit, list[Step], World]]:
        """Yield (unit after, steps, world after) for each refinement of the unit's next
        effect from ``world`` (a primitive or unknown top-level node: the whole node)."""
        search, node = self.search, self.intentions[unit.t]
        if unit.schema is None:
            for sub, after in search.expand(node.type, unit.args, node, world, (), unit.t):
                yield dataclasses.replace(unit, k=1), sub, after
            return
        sch = search.schemas.kb.schemas[unit.schema]
        kids = list(unit.kids) if unit.kids is not None else None
        path = (_label(node.type, unit.args),)
        ref = _Refining(unit.schema, sch, unit.order, kids, unit.env, path, unit.t)
        for bs2, sub, after in search.effect(ref, unit.k, dict(unit.bs), world):
            yield dataclasses.replace(unit, k=unit.k + 1, bs=tuple(bs2.items())), sub, after

    def attempts(self, unit: _Unit, cur: World) -> Iterator[tuple[_Unit, list[Step], World]]:
        """advance, counted against the budget (nothing once it is spent); a unit that
        is done only when its intention's own goal holds (:func:`_own_goals`)."""
        if self.tries >= self.budget:
            return
        self.tries += 1
        with self.search.tally.refining(unit.t, self.intentions[unit.t]):
            for u2, sub, after in self.advance(unit, cur):
                if u2.done():
                    missed = unmet_goals(after, self.own[unit.t])
                    if missed:
                        self.search.tally.miss(missed)
                        continue
                yield u2, sub, after

    def place(
        self, cur: World, active: tuple[_Unit, ...], waiting: tuple[int, ...], last: int | None
    ) -> _Interleaving | None:
        """Finish the ``active`` units and the ``waiting`` intentions from ``cur``, the one
        advanced ``last`` first, then the others begun, then a new one; return the
        interleaving or None."""
        if not active and not waiting:
            return None if _goal_misses(self.goal, cur) else ([], [], cur, [])
        key = (_world_key(cur), tuple(u.key() for u in active), waiting, last)
        if key in self.dead or self.tries >= self.budget:
            return None
        ranked = sorted(active, key=lambda u: (u.t != last, u.t))
        for u in ranked:
            others = tuple(x for x in active if x is not u)
            for u2, sub, after in self.attempts(u, cur):
                nxt = others if u2.done() else tuple(sorted((*others, u2), key=lambda x: x.t))
                res = self.place(after, nxt, waiting, u.t)
                if res is not None:
                    return sub + res[0], res[1], res[2], res[3]
        for j, t in enumerate(waiting):
            rest = waiting[:j] + waiting[j + 1 :]
            if goal_reached(self.goals[t], cur):
                res = self.place(cur, active, rest, last)
                if res is not None:
                    return res[0], sorted([t, *res[1]]), res[2], res[3]
                continue
            for unit in self.starts(t, cur):
                for u2, sub, after in self.attempts(unit, cur):
                    nxt = active if u2.done() else tuple(sorted((*active, u2), key=lambda x: x.t))
                    res = self.place(after, nxt, rest, t)
                    if res is not None:
                        return sub + res[0], res[1], res[2], [t, *res[3]]
        self.dead.add(key)
        return None


def _interleave(
    search: _Search,
    intentions: Sequence[Tree],
    goals: list[dict[tuple[str, str], Value]],
    world: World,
    todo: list[int],
    budget: int,
) -> _Interleaving | None:
    """Refine the intentions ``todo`` from ``world`` with their effects interleaved;
    return (steps, skipped, world after, intentions in the order they start) or None.

    For when no serial order runs: two drives swapped between two slots of one drive
    each need both hands holding at once.  The search advances one intention by one
    effect at a time (an effect is refined whole, as in the serial plan), depth first:
    the intention it advanced last first (so it stays serial as long as it can), then
    the others already begun, then a new one, in their given order.  Dead ends are
    remembered by world and progress; at most ``budget`` effect refinements."""
    result = _Interleaver(search, intentions, goals, budget).place(world, (), tuple(todo), None)
    if result is None:
        return None
    steps, skipped, end, order = result
    planned = {s.intention for s in steps}
    skipped = sorted(set(skipped) | {t for t in todo if t not in planned})
    return steps, skipped, end, [t for t in order if t in planned]
