"""Imitation on the machine: one run from the demonstration to the robot's plan, watched.

The machine that explains a demonstration (the inference program of
``lisp/ceril.lisp``, paper accounting, fixed order) also runs ``lisp/plan.lisp``: after
``explain`` Python writes the robot's world in, and the planning program reads the
explanation's top-level intentions from the machine's memory (the records the inference
left on its timeline), refines them through the KB's planning tables into the four
primitives, and prints the commands. Python serves symbol I/O only: it compiles the KB
(:func:`planning_tables`, with the inference's own constraint compiler), writes worlds
and reads commands. After each command the robot ran, Python writes what the robot
reports (ran or refused, and the world it sees); the machine compares it with the world
it predicted and, on a difference, replans from the world seen (:meth:`Imitation.watch`).

:class:`Imitation` holds one machine; :func:`imitate` runs the whole loop in the World
simulator (:func:`~neuroceril.robot.world.simulate`'s physics), with :class:`Fault` s
injected where asked. Takes a Demo, a KB and a World; returns :class:`Outcome`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..formats.data import data_dir
from ..formats.demo import Demo, Value, canonical_value, value_key
from ..formats.kb import KB, Schema, constraint_variables
from ..formats.reader import SList, Symbol, read_all, to_source
from ..inference import infer
from ..inference.infer import _may_raise, _nth, _substitute
from ..vm.build import Sizes
from ..vm.machine import Machine, MachineError, RunResult
from ..vm.profile import Profile, profile_feed
from .plan import goal_reached, param_kinds
from .primitives import PRIMITIVES, Rejected, apply
from .state import World, format_value
from .world import world_for_demo

__all__ = [
    "NODES_PER_INTENTION",
    "Step",
    "Fault",
    "Outcome",
    "Imitation",
    "imitate",
    "planning_tables",
    "program_source",
    "reason_text",
]

#: one intention's search, in agenda items visited (a world with no plan costs at most
#: this per intention tried)
NODES_PER_INTENTION = 400
#: intention refinements the search over serial orders may try, when taking each
#: intention as soon as it runs does not reach the goal
ORDER_TRIES = 64


def _plan_lisp() -> str:
    return (data_dir("lisp") / "plan.lisp").read_text()


def _was(expr: Any) -> Any:
    """A constraint with its world reads (`prop`) made reads of the world at the start
    of the intention (`was`, which the planner's trail answers)."""
    if isinstance(expr, (list, SList)):
        if expr and isinstance(expr[0], Symbol) and expr[0].name == "quote":
            return expr
        out = [_was(x) for x in expr]
        if out and isinstance(out[0], Symbol) and out[0].name == "prop":
            out[0] = Symbol("was")
        return out
    return expr


def _test(constraints: list[Any], bound: list[str]) -> str:
    """The constraints as one test over the bindings `bs` (values newest first, of the
    variables `bound`), as inference compiles them; NIL when there are none."""
    if not constraints:
        return "NIL"
    where = {name: _nth(k, "bs") for k, name in enumerate(bound)}
    parts = []
    for c in constraints:
        test = _substitute(_was(c), where)
        parts.append(f"(try {test} NIL)" if _may_raise(c) else test)
    body = parts[0] if len(parts) == 1 else f"(and {' '.join(parts)})"
    return f"(lambda (bs) {body})"


def _way(s: Schema, order: Sequence[int], kinds: dict[str, str]) -> str:
    """One way to refine an intention: a schema's effects in one admissible order."""
    bound = list(reversed(s.params))  # newest first: the last parameter on top
    waiting = [e.constraint for e in s.effects if e.constraint is not None]
    ready = [c for c in waiting if constraint_variables(c) <= set(s.params)]
    waiting = [c for c in waiting if c not in ready]
    start_test = _test(ready, bound)
    repeats = [
        f"(eq {_nth(bound.index(p), 'bs')} {_nth(len(s.params) - 1 - j, 'bs')})"
        for j, p in enumerate(s.params)
        if s.params.index(p) != j
    ]
    if repeats:  # a repeated parameter binds one value
        inner = start_test[len("(lambda (bs) ") : -1] if start_test != "NIL" else "true"
        start_test = f"(lambda (bs) (and {' '.join(repeats)} {inner}))"
    effects = []
    for i in order:
        e = s.effects[i]
        fresh = list(dict.fromkeys(p for p in e.params if p not in bound))
        prefs = " ".join(_nth(e.params.index(p) + 1, "kh") for p in fresh)
        # (an effect that binds nothing new has no preferences to read: NIL, not called)
        prefer = f"(lambda (kh) (list {prefs}))" if fresh else "NIL"
        bound = list(reversed(fresh)) + bound
        now = [c for c in waiting if constraint_variables(c) <= set(bound)]
        waiting = [c for c in waiting if c not in now]
        args = " ".join(_nth(bound.index(p), "bs") for p in e.params)
        kinds_ = " ".join(kinds.get(p, "any") for p in fresh)
        effects.append(
            f"(list '({kinds_}) {prefer} {_test(now, bound)} (lambda (bs) (list '{e.type} {args}))"
            f" {'primitive' if e.type in PRIMITIVES else 'task'})"
        )
    types = " ".join(s.effects[i].type for i in order)
    bind = _bind(len(s.params))
    pkinds = " ".join(kinds.get(p, "any") for p in s.params)
    return (
        f"(way '{s.type} '({types}) {bind} '({pkinds}) {start_test} {_match(s, order)}\n"
        f"  (list {' '.join(effects)}))"
    )


def _bind(n: int) -> str:
    """The bindings of an intention's n arguments `a` (newest first: the last on top), or
    <free> when one is to be chosen, or <arity> when they are not n: one call, where a
    walk of the arguments made a call an argument."""
    size = f"(and {_cdrs(n - 1, 'a')} (not {_cdrs(n, 'a')}))" if n else "(not a)"
    free = " ".join(f"(eq {_nth(i, 'a')} '<free>)" for i in range(n))
    bs = " ".join(_nth(i, "a") for i in reversed(range(n)))
    return (
        f"(lambda (a) (cond ((not {size}) '<arity>) ((or {free} false) '<free>)"
        f" (true (list {bs}))))"
    )


def _cdrs(n: int, x: str) -> str:
    """The expression for list x without its first n elements."""
    for _ in range(n):
        x = f"(cdr {x})"
    return x


def _match(s: Schema, order: Sequence[int]) -> str:
    """Are the demonstrated children (records, newest last) the schema's effects in
    `order` -- as many, of the same types -- and do they show the intention's arguments
    (`args`) where the effects take its parameters? The test that pairs each child of
    an unordered group with its effect, as plan.py's _matches does."""
    n = len(order)
    # each child's head once (a call of head-of costs more than any test), read by an
    # inner closure, and the tests written out (a call of `agree` costs more than its
    # test)
    heads = [f"h{k}" for k in range(n)]
    tests = [f"(eq (car h{k}) '{s.effects[i].type})" for k, i in enumerate(order)]
    for k, i in enumerate(order):
        for j, p in enumerate(s.effects[i].params):
            if p in s.params:
                given = _nth(s.params.index(p), "args")
                tests.append(f"(or (eq {given} '<free>) (eq {given} {_nth(j + 1, f'h{k}')}))")
    inner = f"(lambda ({' '.join(heads)}) (and {' '.join(tests)}))"
    kids = " ".join(f"(head-of {_nth(k, 'kids')})" for k in range(n))
    return (
        f"(lambda (args kids) (and {_cdrs(n - 1, 'kids')} (not {_cdrs(n, 'kids')})"
        f" ({inner} {kids})))"
    )


def planning_tables(kb: KB) -> str:
    """The KB as the planning program reads it: the primitives' argument kinds, and one
    `way` per schema and admissible order (the written order first), registered last to
    first so that each type's ways are in the KB's order."""
    kinds = param_kinds(kb)
    out = [f"(sethash '{p} '({' '.join(k)}) PRIMITIVE)" for p, k in PRIMITIVES.items()]
    ways = []
    for i, s in enumerate(kb.schemas):
        orders = s.orders() if hasattr(s, "orders") else [tuple(range(len(s.effects)))]
        ways += [_way(s, o, kinds[i]) for o in orders]
    return "\n".join(out + list(reversed(ways)))


_SERVE = """(loop (let ((s (read)))
        (cond ((eq s 'step) (observe (read)))
              ((listp s)
               (cond (LOADING (fact s)) (SEEING (setq SEEN (cons s SEEN))) (true (note s))))
              ((eq s 'explain) (explanation))
              ((eq s 'begin) (start))
              ((eq s 'world) (loading) (setq FACTS (read)) (facts FACTS))
              ((eq s 'plan) (planning (cover)))
              ((eq s 'did) (did (read)))
              ((eq s 'look) (look)))))"""

# The explanation's top-level records, first first (and a record's head: on the paper
# accounting ceril.lisp's head-of): on the paper accounting's timeline
# (its parsimony pointers back from the last timepoint); on the interleaved order the
# cheapest configuration's cover with its open hypotheses abandoned (as the program's
# show-best), in the order of the records' first actions.
_COVER = {
    "fixed": """(defun goal-in (rec goal)    ; (an observation is its head: no head-of)
  (if (eq (type-of (car rec)) 'cons) (goal-kids (cdr rec) goal) (sets rec goal)))
(defun cover ()
  (walk-back *now* NIL))
(defun walk-back (tp acc)
  (if (gethash '<from> tp)
      (walk-back (gethash '<from> tp) (cons (gethash '<best> tp) acc))
      acc))""",
    # (configuration: (gain open . cover), the best the one of most gain: as show-best)
    "interleaved": """(defun head-of (rec)      ; an observation is named by its timepoint
  (cond ((eq (type-of (car rec)) 'cons) (car rec))
        ((eq (type-of (car rec)) 'number) (gethash (car rec) OBS))
        (true rec)))
(defun cover ()
  (let ((b (car CONFIGS)) (recs NIL) (out NIL))
    (dolist (c CONFIGS) (if (before (car b) (car c)) (setq b c) NIL))
    (dolist (r (cddr b)) (setq recs (cons r recs)))
    (dolist (h (cadr b)) (dolist (k (kids-of h)) (setq recs (cons k recs))))
    (dolist (r recs) (setq out (by-start r out)))
    out))
(defun first-at (rec)        ; the number of a record's first action
  (if (eq (type-of (car rec)) 'cons) (first-at (last-of (cdr rec))) (car rec)))
(defun last-of (l) (if (cdr l) (last-of (cdr l)) (car l)))
(defun by-start (r out)      ; out, sorted by first action, with r in its place
  (cond ((not out) (list r))
        ((< (first-at r) (first-at (car out))) (cons r out))
        (true (cons (car out) (by-start r (cdr out))))))""",
}

# The interleaved program names an observation by its timepoint: the loop keeps the
# head read there (OBS) for the planner.
_STEP = {
    "fixed": "((eq s 'step) (observe (read)))",
    "interleaved": "((eq s 'step) (let ((h (read))) (observe h) (sethash (car *now*) h OBS)))",
}


def program_source(
    kb: KB,
    nodes: int = NODES_PER_INTENTION,
    *,
    order: str = "fixed",
    window: int = infer.DEFAULT_WINDOW,
    max_actions: int | None = None,
) -> str:
    """The program of one machine run from demonstration to plan: the inference program
    (paper accounting on the fixed `order`; the interleaved order's own, with COUNTER for
    `max_actions` steps and its `window`), its KB, the planning program, its tables, and
    the loop that serves both (see lisp/plan.lisp for the input)."""
    if order == "interleaved":
        if max_actions is None:
            raise ValueError("the interleaved program needs max_actions: its timeline is COUNTER")
        head = [
            infer.counter_source(max_actions),
            f"(var WINDOW '({' '.join(map(str, range(1, window + 1)))}))",
            infer._ceril("interleaved"),
        ]
    else:
        head = [infer._ceril("paper")]
    return "\n".join(
        [
            *head,
            infer.kb_source(kb),
            _plan_lisp(),
            _COVER[order],
            f"(setq BUDGET '({' '.join(['_'] * nodes)}))",
            f"(setq TRIES '({' '.join(['_'] * ORDER_TRIES)}))",
            planning_tables(kb),
            _SERVE.replace("((eq s 'step) (observe (read)))", _STEP[order]),
        ]
    )


# ---------------------------------------------------------------------------- the run


def _atom(v: Value) -> Any:
    v = canonical_value(v)
    return Symbol(v) if isinstance(v, str) else v


def world_facts(world: World) -> list[Any]:
    """The world as the machine reads it: `world`, then one list of its facts, object
    property value after object property value, one per property (a slot's capacity as
    an integer): one read for the whole world."""
    out: list[Any] = []
    for obj, props in world.objects.items():
        for p, v in props.items():
            if p == "capacity":
                v = world.slot_capacity(obj)
            out += [_atom(obj), _atom(p), _atom(v)]
    return [Symbol("world"), SList(out)]


@dataclass(frozen=True)
class Step:
    """A command of the machine's plan: a primitive and its arguments (gripper first)."""

    primitive: str
    args: tuple[Value, ...]

    def label(self) -> str:
        return f"{self.primitive}({', '.join(format_value(a) for a in self.args)})"


def _value(x: Any) -> Value:
    if isinstance(x, Symbol):
        return x.name
    return x


def _head(x: Any) -> tuple[str, tuple[Value, ...]]:
    items = [_value(y) for y in x]
    return str(items[0]), tuple(items[1:])


_REASONS: dict[str, Callable[..., str]] = {
    "not-a-gripper": lambda g: f"'{g}' is not a gripper",
    "arm-busy": lambda g: f"the arm of {g} is busy",
    "unknown-object": lambda o: f"unknown object '{o}'",
    "already-holds": lambda g, h: f"{g} already holds {h}",
    "is-a-gripper": lambda o: f"{o} is a gripper",
    "held-by": lambda o, g: f"{o} is held by {g}",
    "fixed": lambda o: f"{o} is fixed and cannot be grasped",
    "rests-on": lambda a, b: f"{a} rests on {b}",
    "in-closed-drawer": lambda o, d: f"{o} is inside the closed drawer {d}",
    "locked": lambda o, slot, sw, st: (
        f"{o} is locked in {slot} (switch {sw} is {st}; it releases at 2.0)"
    ),
    "holds-nothing": lambda g: f"{g} holds nothing",
    "bad-offset": lambda v: f"offset must be true or false, got '{v}'",
    "unknown-place": lambda p: f"unknown place '{p}'",
    "onto-itself": lambda o: f"cannot move {o} onto itself",
    "not-a-place": lambda p: f"{p} is not a place to put things",
    "into-closed-drawer": lambda o, d: f"cannot move {o} into the closed drawer {d}",
    "full": lambda s: f"{s} is full",
    "housing": lambda d, h: f"the drawer {d} only moves in its housing {h}",
    "holds-inside": lambda d, g, o: f"cannot close {d}: {g} holds {o} inside it",
    "press-holding": lambda g, o: f"{g} holds {o}; press with an empty gripper",
    "not-a-switch": lambda s: f"'{s}' is not a switch",
    "not-a-number": lambda v: f"the switch value must be a number, got '{v}'",
    "switch-in-closed-drawer": lambda s, d: f"{s} is inside the closed drawer {d}",
    "search-budget": lambda: "the search budget is spent",
    "no-schema": lambda t: f"'{t}' is neither a primitive nor the cause of a schema",
    "arity": lambda h: f"no schema of {h} takes its number of arguments",
    "constraint-of": lambda t: f"a constraint of a schema of {t} fails at its start",
    "constraint-at": lambda t: f"a constraint fails where the schema's effect is {t}",
    "unknown": lambda: "no refinement",
}


def reason_text(why: Any) -> str:
    """The planning program's reason (a list: a primitive's head and why it is refused,
    `misses` and the goal facts, or one of the search's own) as a sentence."""
    items = list(why) if isinstance(why, (list, SList)) else [why]
    if not items:
        return "no refinement"
    first = items[0]
    if isinstance(first, (list, SList)):  # (head reason args...): a refused primitive
        p, args = _head(first)
        shown = ", ".join(format_value(a) for a in args)
        return f"{p}({shown}): {reason_text(items[1:])}"
    name = _value(first)
    rest = [
        format_value(_value(x)) if not isinstance(x, (list, SList)) else to_source(x)
        for x in items[1:]
    ]
    if name == "misses":
        facts = [f for f in items[1:]]
        return "misses the goal: " + "; ".join(_fact_text(f) for f in facts)
    fmt = _REASONS.get(str(name))
    if fmt is None:
        return " ".join([str(name), *rest])
    try:
        return fmt(*rest)
    except TypeError:
        return " ".join([str(name), *rest])


def _fact_text(f: Any) -> str:
    """A goal fact (object property . value) as text."""
    try:
        obj, prop, *v = f
        return f"{_value(obj)}.{_value(prop)} should be {format_value(_value(v[-1]))}"
    except (TypeError, ValueError):
        return to_source(f)


@dataclass
class Planned:
    """What the machine printed for one plan: the commands, or the intention that has
    none and why (``error``)."""

    steps: list[Step]
    error: str | None = None
    diverged: str | None = None
    intentions: list[str] = field(default_factory=list)  # the top level planned, as labels


def _read_plan(res: RunResult) -> Planned:
    """Parse `<plan> head ... <end>`, `<no-plan> head why <end>`, and a `<diverged> fact`
    before either; `<ok>` alone is an empty Planned with no error."""
    forms = read_all(res.output) if res.output.strip() else []
    names = [f.name if isinstance(f, Symbol) else None for f in forms]
    intentions = []
    if "<intentions>" in names:
        k = names.index("<intentions>")
        end = names.index("<end>", k)
        intentions = [_label(*_head(f)) for f in forms[k + 1 : end]]
    diverged = None
    if "<diverged>" in names:
        k = names.index("<diverged>")
        diverged = to_source(forms[k + 1])
    if "<plan>" in names:
        k = names.index("<plan>")
        end = names.index("<end>", k)
        steps = [Step(*_head(f)) for f in forms[k + 1 : end]]
        return Planned(steps, None, diverged, intentions)
    if "<no-plan>" in names:
        k = names.index("<no-plan>")
        head, why = forms[k + 1], forms[k + 2]
        label = _label(*_head(head))
        return Planned([], f"no plan for {label}: {reason_text(why)}", diverged, intentions)
    return Planned([], None, diverged, intentions)


def _label(p: str, args: tuple[Value, ...]) -> str:
    return f"{p}({', '.join(format_value(a) for a in args)})"


_COUNTED = ("timesteps", "attractors")


class Imitation:
    """One machine that explains a demonstration and then plans for the robot and
    watches it (see the module docstring). `counts` holds the timesteps and attractors
    of the inference (``inference``) and of all planning and watching (``planning``)."""

    def __init__(
        self,
        demo: Demo,
        kb: KB,
        backend: str = "emulated",
        *,
        seed: int = 0,
        sizes: Sizes | None = None,
        nodes: int = NODES_PER_INTENTION,
        max_steps: int | None = None,
        world: World | None = None,
        layout: str = "unified",
        order: str = "fixed",
        window: int = infer.DEFAULT_WINDOW,
        profile: bool = False,
    ) -> None:
        infer.check_demo(demo, kb)
        self.demo, self.kb = demo, kb
        window = min(window, max(infer.DEFAULT_WINDOW, len(demo.actions)))
        source = program_source(
            kb, nodes, order=order, window=window, max_actions=len(demo.actions)
        )
        program = read_all(source, f"<{demo.name}>", max_depth=None)
        if sizes is None and backend != "emulated":
            w = world or world_for_demo(demo)
            inputs = infer.demo_inputs(demo) + world_facts(w)
            facts = infer.demo_facts(demo) + 2 * sum(len(p) for p in w.objects.values())
            # the inference's rule with room for the planning: about four times the
            # learning of explaining, measured on the battery
            interleaved = order == "interleaved"
            sizes = infer.sizes_for(
                program,
                4 * len(demo.actions) + 8,
                facts,
                headroom=3.0 * max(1.0, (window / infer.DEFAULT_WINDOW) ** 2),
                accounting="interleaved" if interleaved else "paper",
                inputs=inputs,
            )
        budget = max_steps or infer.step_budget(demo, order, window) * 4
        self.machine = Machine(
            program, backend, seed=seed, sizes=sizes, max_steps=budget, layout=layout
        )
        self.counts: dict[str, dict[str, int]] = {
            "inference": dict.fromkeys(_COUNTED, 0),
            "planning": dict.fromkeys(_COUNTED, 0),
            "watching": dict.fromkeys(_COUNTED, 0),
        }
        self.cpu_seconds: dict[str, float] = {}
        # With `profile` (emulated backend only), each phase's timesteps by LISP function
        self.profiles: dict[str, Profile] | None = (
            {k: Profile() for k in self.counts} if profile else None
        )
        setup = self._feed([], None)
        if setup.error or setup.reason != "input_exhausted":
            why = setup.error or setup.reason
            raise MachineError(f"{kb.filename}: the planning machine's setup stopped: {why}")
        run = self._feed(infer.demo_inputs(demo), "inference")
        if run.error or run.reason != "input_exhausted":
            raise MachineError(f"{demo.name}: the inference stopped: {run.error or run.reason}")
        self.explanation = run.output

    def _feed(self, exprs: list[Any], phase: str | None) -> RunResult:
        # Each phase counts from the <begin> it prints (`start`, `loading`, `did`).
        clock = time.process_time()
        if self.profiles is not None and phase is not None:
            res = profile_feed(self.machine, exprs, self.profiles[phase])
        else:
            res = self.machine.feed(exprs)
        if phase is not None:  # CPU seconds of this process: context, never a bound
            self.cpu_seconds[phase] = self.cpu_seconds.get(phase, 0.0) + time.process_time() - clock
        if res.mismatch is not None:
            raise MachineError(f"check backend mismatch at {res.mismatch}")
        if phase is not None:
            for k in _COUNTED:
                self.counts[phase][k] += res.metrics.get(k, 0)
        return res

    def _run(self, exprs: list[Any], phase: str) -> Planned:
        res = self._feed(exprs, phase)
        if res.error is not None or res.reason != "input_exhausted":
            raise MachineError(f"the planning program stopped: {res.error or res.reason}")
        return _read_plan(res)

    def plan(self, world: World) -> Planned:
        """Write the robot's world in; return the machine's plan for it."""
        return self._run([*world_facts(world), Symbol("plan")], "planning")

    def watch(self, ran: bool, changes: Sequence[tuple[str, str, Value]]) -> Planned:
        """Tell the machine the robot ran (or refused) the next command and what it saw
        change since the last look, (object, property, value) each; return what the
        machine says: nothing (``diverged`` None), or the divergence and a new plan from
        the world seen."""
        outcome = Symbol("ok" if ran else "refused")
        facts = [SList([_atom(o), _atom(p), _atom(v)]) for o, p, v in changes]
        return self._run([Symbol("did"), outcome, *facts, Symbol("look")], "watching")


@dataclass(frozen=True)
class Fault:
    """Something the world does that the plan did not predict, at command `at` (0-based):
    ``kind`` "move" puts object `obj` at `to` after the command ran (someone else moved
    it); "slip" makes a grasp fail (the gripper stays empty, the robot reports it ran);
    "refuse" makes the robot refuse the command."""

    at: int
    kind: str
    obj: str = ""
    to: str = ""


@dataclass
class Outcome:
    """What :func:`imitate` did: the commands run (in order), the world at the end,
    whether the demonstration's goal holds there, the named error (None: a plan was
    found), the replans and their reasons, and the counts."""

    commands: list[Step]
    world: World
    goal_reached: bool
    error: str | None
    replans: list[str] = field(default_factory=list)
    counts: dict[str, dict[str, int] | None] = field(default_factory=dict)
    first_plan: list[Step] = field(default_factory=list)
    explanation: str = ""  # what the machine printed of its explanation (TRACE)
    intentions: list[str] = field(default_factory=list)  # the top level it planned
    profiles: dict[str, Profile] | None = None  # by phase, when profiled


def changes(before: World, after: World) -> list[tuple[str, str, Value]]:
    """What a robot sees change from `before` to `after`: (object, property, value) for
    each property set to a new value (a capacity as an integer)."""
    out = []
    for obj, props in after.objects.items():
        old = before.objects.get(obj, {})
        for p, v in props.items():
            if p not in old or value_key(old[p]) != value_key(v):
                out.append((obj, p, after.slot_capacity(obj) if p == "capacity" else v))
    return out


def _execute(world: World, step: Step, fault: Fault | None) -> tuple[bool, World]:
    """The World simulator runs one command, with a fault if one is due."""
    if fault is not None and fault.kind == "refuse":
        return False, world
    try:
        after = apply(world, step.primitive, step.args)
    except Rejected:
        return False, world
    if fault is not None and fault.kind == "slip" and step.primitive == "move_arm_and_grasp":
        after = world.copy()
    if fault is not None and fault.kind == "move" and fault.obj in after.objects:
        after = after.copy()
        after.objects[fault.obj]["at"] = fault.to
        after.objects[fault.obj]["offset"] = "false"
    return True, after


def imitate(
    demo: Demo,
    kb: KB,
    world: World | None = None,
    backend: str = "emulated",
    *,
    faults: Sequence[Fault] = (),
    seed: int = 0,
    max_replans: int = 8,
    goal: dict[tuple[str, str], Value] | None = None,
    layout: str = "unified",
    order: str = "fixed",
    window: int = infer.DEFAULT_WINDOW,
    profile: bool = False,
) -> Outcome:
    """Explain `demo` on the machine, plan for `world` (default: the demonstration's own
    start), run the plan in the World simulator with `faults`, replanning on the
    machine where the world diverges; return the Outcome. `goal` (default: the
    demonstration's, :func:`~neuroceril.robot.world.goal_of`) judges the end. With
    `profile` (emulated backend) the Outcome has each phase's timesteps by LISP function
    (:mod:`neuroceril.vm.profile`)."""
    from .world import goal_of

    start = world if world is not None else world_for_demo(demo)
    imi = Imitation(
        demo,
        kb,
        backend,
        seed=seed,
        world=start,
        layout=layout,
        order=order,
        window=window,
        profile=profile,
    )
    planned = imi.plan(start)
    first = list(planned.steps)
    due = {f.at: f for f in faults}
    cur, done, replans = start, [], []
    ahead = list(planned.steps)
    error = planned.error
    k = 0
    while error is None and ahead:
        step = ahead.pop(0)
        ran, after = _execute(cur, step, due.get(k))
        if ran:
            done.append(step)
        k += 1
        said = imi.watch(ran, changes(cur, after))
        cur = after
        if said.diverged is not None:
            replans.append(said.diverged)
            if len(replans) > max_replans:
                error = f"more than {max_replans} replans"
                break
            error = said.error
            ahead = list(said.steps)
    target = goal if goal is not None else goal_of(demo, world_for_demo(demo))
    reached = not target or goal_reached(target, cur)
    return Outcome(
        done,
        cur,
        reached,
        error,
        replans,
        dict(imi.counts),
        first,
        imi.explanation,
        planned.intentions,
        imi.profiles,
    )
