"""Causal inference on the machine: a demonstration and a knowledge base in, the most
parsimonious explanation out.

Takes a :class:`~neuroceril.demo.Demo` and a :class:`~neuroceril.kb.KB`. The KB is
compiled into LISP and put after the inference program (``lisp/ceril.lisp``). The
machine runs that program on a backend and reads the demonstration as its input.
It prints each intention when it infers it, and on `explain` the records of the best
cover; :class:`Log` (the explainer) rebuilds the explanation trees from that output.
Returns those trees with the run's result. :class:`OnlineInference` does the same one
action at a time.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

from .data import data_dir
from .demo import LITERALS, Action, Demo
from .errors import FormatError, InputError
from .explanation import Tree
from .kb import KB, Schema
from .reader import SList, Symbol, read_all, to_source
from .vm.build import Sizes
from .vm.interpreter import BEGIN
from .vm.machine import Machine, MachineError, RunResult, load, run_source

__all__ = [
    "Inference",
    "Log",
    "OnlineInference",
    "online_sizes",
    "sizes_for",
    "expected_learning",
    "demo_facts",
    "program_source",
    "world_exprs",
    "step_exprs",
    "parse_explanation",
    "problems",
    "check_demo",
    "explain",
]


# The fewest intentions the program can name at one timepoint (COUNTER's serials: one
# more than this, or than the steps); past them the run stops with
# too-many-intentions-at-one-timepoint.
MAX_INTENTIONS_PER_STEP = 32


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
                return to_source(x)
            return "(" + " ".join(walk(y) for y in x) + ")"
        return to_source(x)

    return walk(expr)


def _effect_test(schema: Schema, i: int, bound: list[str]) -> tuple[str, list[str]]:
    """Effect i's test, compiled: unification against the values bound so far (`bound`,
    newest first, as the bindings list holds them) and the effect's constraint.

    Head unification is compiled, as a Prolog compiler compiles clause heads: each
    parameter already bound becomes an eq test against its known place in the bindings,
    each new one is taken from the arguments. Returns the test's source and the bound
    variables after it."""
    effect = schema.effects[i]
    where: dict[str, str] = {}
    tests: list[str] = []
    fresh: list[str] = []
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
    if effect.constraint is not None:
        tests.append(_substitute(effect.constraint, where))
    if i + 1 < len(schema.effects):
        value = "bs"
        for name in fresh:
            value = f"(cons {where[name]} {value})"
        after = list(reversed(fresh)) + bound
    else:  # the last effect yields the intention's head
        for p in schema.params:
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


def kb_source(kb: KB) -> str:
    """The knowledge base compiled into the program, as a trie of effect nodes whose
    roots are registered under their types with `evokes`; `expects` makes the table of
    hypotheses waiting for each type that follows another.

    Schemas that begin with the same effects share those nodes, as rules share the
    nodes of their common conditions in a Rete network: a test is the same when its
    compiled source is (it names places in the bindings, not variables). So one
    hypothesis stands for all the schemas that agree so far, and it is tested once."""
    roots: list[_Node] = []
    for s in kb.schemas:
        bound: list[str] = []
        level = roots
        for i, e in enumerate(s.effects):
            test, bound = _effect_test(s, i, bound)
            node = next((n for n in level if (n.type, n.test) == (e.type, test)), None)
            if node is None:
                node = _Node(e.type, test)
                level.append(node)
            level = node.children
    out = [f"; {s}" for s in kb.schemas]
    out += [f"(evokes '{n.type} {n.source('  ')})" for n in roots]
    waited: list[str] = []  # the types of effects that follow another
    stack = list(roots)
    while stack:
        n = stack.pop()
        waited += [c.type for c in n.children if c.type not in waited]
        stack += n.children
    out += [f"(expects '{t})" for t in waited]
    return "\n".join(out)


def world_exprs(objects: dict[str, dict[str, Any]]) -> list[SList]:
    """The initial environment as the machine reads it: one (object property value)
    fact per read, so that each fact's cells die once it is noted."""
    return [
        _data([obj, prop, val]) for obj, props in objects.items() for prop, val in props.items()
    ]


def step_exprs(a: Action) -> list[Any]:
    """One demonstration step as the machine reads it: the symbol `step`, the action
    (type arg ...), then its changes as facts (object property value)."""
    return [STEP, _data([a.type, *a.args]), *(_data([c.obj, c.prop, c.value]) for c in a.changes)]


def _data(x: Any) -> Any:
    if isinstance(x, list):
        return SList(_data(y) for y in x)
    return x if not isinstance(x, str) else Symbol(x)


def program_source(kb: KB, max_actions: int) -> str:
    """The program the machine runs: the inference program and the compiled KB, then a
    loop that serves its input (see `world_exprs` and `step_exprs`): a fact, which holds
    from the latest timepoint on; the symbol `step` and an action, which it observes; or
    the symbol `explain`, on which it prints the explanation so far.
    The demonstration is data of the run, not of the program: its memories count."""
    return "\n".join([counter_source(max_actions), _ceril(), kb_source(kb), _SERVE])


_SERVE = f"""(print '{BEGIN})  ; the run's metrics start here
(loop (let ((s (read)))
        (cond ((eq s 'step) (observe (read)))
              ((eq s 'explain) (explanation))
              (true (note s)))))
"""
EXPLAIN = Symbol("explain")
STEP = Symbol("step")


def counter_source(steps: int) -> str:
    """COUNTER, the program's indices, lengths and serials: the numbers 0 .. n, with n
    the number of steps or, if more, the most intentions one step may yield."""
    n = max(steps, MAX_INTENTIONS_PER_STEP)
    return f"(var COUNTER '({' '.join(map(str, range(n + 1)))}))"


def _ceril() -> str:
    return (data_dir("lisp") / "ceril.lisp").read_text()


Record = tuple[int, ...]  # (i,): the i-th observation; (i, k): the k-th intention at i


class Log:
    """What the machine printed about intentions, read as it comes: each intention's
    head and children when it was inferred, and the latest explanation's records.

    `actions` are the demonstration's actions: the record of an observation is its index.
    """

    def __init__(self, actions: list[Action]) -> None:
        self.actions = actions
        self.intentions: dict[Record, tuple[Any, list[Record]]] = {}
        self.cover: list[Record] | None = None

    def read(self, printed: list[Any]) -> None:
        """Take the expressions of one run's output; note its intentions and explanation."""
        items = iter(printed)
        for x in items:
            if x == Symbol("<in>"):
                rec = _record(next(items), items)
                head = next(items)
                self.intentions[rec] = (head, _records(items, "<out>"))
            elif x == Symbol("<explanation>"):
                self.cover = _records(items, "<end>")[::-1]

    def trees(self) -> list[Tree]:
        """The latest explanation's top-level trees, oldest first ([] if none yet)."""
        return [self.tree(r) for r in self.cover or []]

    def tree(self, rec: Record) -> Tree:
        if len(rec) == 1:
            a = self.actions[rec[0] - 1]
            return Tree(a.type, tuple(_atom(v) for v in a.args))
        head, kids = self.intentions[rec]
        return Tree(
            _atom(head[0]), tuple(_atom(a) for a in head[1:]), tuple(map(self.tree, kids[::-1]))
        )


def _record(x: Any, items: Iterator[Any]) -> Record:
    return (int(next(items)), int(next(items))) if x == Symbol("<i>") else (int(x),)


def _records(items: Iterator[Any], stop: str) -> list[Record]:
    """Records as the machine prints them, up to the symbol `stop`."""
    out: list[Record] = []
    for x in items:
        if x == Symbol(stop):
            break
        out.append(_record(x, items))
    return out


def parse_explanation(printed: list[Any], actions: list[Action]) -> list[Tree]:
    """The top-level trees of the last explanation in a run's printed output."""
    log = Log(actions)
    log.read(printed)
    return log.trees()


def problems(
    kb: KB, objects: dict[str, dict[str, Any]], action: Action
) -> Iterator[tuple[str, str]]:
    """What is wrong with an action, as (field, message) pairs: arguments or change
    records naming unknown objects, or an arity other than the knowledge base's for
    that action type. An action type no schema mentions is fine: it explains itself."""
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
    """An explanation and the run that produced it."""

    trees: list[Tree]
    run: RunResult

    @property
    def error(self) -> str | None:
        """Why the run stopped, if it failed: the inference program's own reason when it
        gave one (see STOPS), else the machine's error."""
        if self.run.error is None:
            return None
        return next((t for t in self.run.tokens if t in STOPS), self.run.error)

    @property
    def ok(self) -> bool:
        """The machine observed the whole demonstration and explained it: it waits for
        more input, with no error and (on check) no mismatch."""
        r = self.run
        return r.error is None and r.mismatch is None and r.reason == "input_exhausted"


def explain(
    demo: Demo,
    kb: KB,
    backend: str = "emulated",
    *,
    seed: int = 0,
    sizes: Sizes | None = None,
    progress: Callable[[int], object] | None = None,
) -> Inference:
    """Run the inference program on the demonstration; return its explanation.
    Raises FormatError for an action the KB cannot take (see `problems`); `progress`
    is called with each batch of timesteps done. On the neural and check backends,
    memories without given `sizes` follow the sizing rule (`sizes_for`)."""
    check_demo(demo, kb)
    inputs = [
        *world_exprs(demo.objects),
        *(x for a in demo.actions for x in step_exprs(a)),
        EXPLAIN,
    ]
    source = program_source(kb, len(demo.actions))
    if sizes is None and backend != "emulated":
        sizes = sizes_for(read_all(source), len(demo.actions), demo_facts(demo))
    res = run_source(
        source,
        f"<{demo.name}>",
        backend=backend,
        seed=seed,
        sizes=sizes,
        inputs=inputs,
        progress=progress,
    )
    inf = Inference([], res)
    if inf.ok:
        inf.trees = parse_explanation(read_all(res.output), demo.actions)
    return inf


# What the inference program prints before it raises on a limit of its counters.
STOPS = ("too-many-intentions-at-one-timepoint", "more-steps-than-the-program-counts")

# The sizing rule: what the inference program learns, at most, measured over the
# battery from its first timestep (setup included), with a margin. Per observed action
# 17-18 attractors and 29-34 namespaces; per fact of the world or of its changes a few
# more; and the program's own setup, 71 attractors and 33 namespaces for ceril.lisp with
# the il KB (6% and 3% of its 1130 cells). `sizes_for` multiplies the sum by HEADROOM.
PER_ACTION = {"attractors": 20, "namespaces": 32}
PER_FACT = {"attractors": 6, "namespaces": 6}
SETUP_PER_CELL = {"attractors": 0.1, "namespaces": 0.05}
HEADROOM = 1.5


def expected_learning(program: list[Any], actions: int, facts: int) -> dict[str, int]:
    """What a run of the inference program over `actions` actions and `facts` facts (the
    world's initial properties and the actions' changes) learns at most, by the rule
    above: {"attractors": ..., "namespaces": ...}."""
    image, _ = load(program)
    cells = len(image.cells)
    return {
        k: int(SETUP_PER_CELL[k] * cells + PER_ACTION[k] * actions + PER_FACT[k] * facts)
        for k in PER_ACTION
    }


def sizes_for(
    program: list[Any],
    actions: int,
    facts: int,
    headroom: float = HEADROOM,
    codes: str = "orthogonal",
) -> Sizes:
    """Memory sizes for the inference program over `actions` actions and `facts` facts,
    with no rehearsal: the rule's counts (`expected_learning`) times `headroom`."""
    image, _ = load(program)
    need = expected_learning(program, actions, facts)
    return Sizes.for_counts(
        image, need["attractors"], need["namespaces"], codes=codes, headroom=headroom
    )


def demo_facts(demo: Demo) -> int:
    """The facts a demonstration gives the machine: its world's properties and changes."""
    return sum(len(p) for p in demo.objects.values()) + sum(len(a.changes) for a in demo.actions)


def online_sizes(program: list[Any], objects: dict[str, dict[str, Any]], actions: int) -> Sizes:
    """Memory sizes for a machine that will observe about `actions` actions in a world of
    `objects` (the sizing rule, with two changes per action)."""
    facts = sum(len(p) for p in objects.values()) + 2 * actions
    return sizes_for(program, actions, facts)


class OnlineInference:
    """Explanation as the demonstration happens: one machine runs the inference program,
    which reads each step when it is given and prints the current best explanation.

    The initial environment and the longest demonstration (`max_actions`) are fixed when
    the machine is built. On the neural and check backends, memories without given
    `sizes` are sized for `expected_actions` (see `online_sizes`). `observe` takes one
    action, checks it (InputError naming the field), and returns the explanation of the
    demonstration so far. `run` is the latest RunResult (metrics count from the first
    action on)."""

    def __init__(
        self,
        kb: KB,
        objects: dict[str, dict[str, Any]],
        backend: str = "emulated",
        *,
        seed: int = 0,
        sizes: Sizes | None = None,
        max_actions: int = 256,
        expected_actions: int = 16,
    ) -> None:
        self.kb = kb
        self.objects = {o: dict(p) for o, p in objects.items()}
        self.max_actions = max_actions
        program = read_all(program_source(kb, max_actions), "<online>")
        if sizes is None and backend != "emulated":
            sizes = online_sizes(program, self.objects, expected_actions)
        self.machine = Machine(program, backend, seed=seed, sizes=sizes)
        self.actions: list[Action] = []
        self.log = Log(self.actions)
        self.trees: list[Tree] = []
        self.run: RunResult = self._feed(world_exprs(self.objects))

    def _feed(self, exprs: list[Any]) -> RunResult:
        res = self.machine.feed(exprs)
        if res.error or res.mismatch or res.reason != "input_exhausted":
            stop = next((t for t in res.tokens if t in STOPS), None)
            what = stop or res.error or (res.mismatch and f"check mismatch: {res.mismatch}")
            what = what or res.reason
            hint = ""
            if self.machine.backend == "neural" and res.error:
                hint = " (on the neural backend: likely memories too small for the run; check)"
            raise MachineError(f"the inference machine stopped: {what}{hint}")
        return res

    def observe(self, action: Action) -> list[Tree]:
        """Take the next action; return the best explanation of all actions so far."""
        n = len(self.actions)
        if n == self.max_actions:
            raise InputError(f"this machine was built for {n} actions", f"action {n}")
        for fld, msg in problems(self.kb, self.objects, action):
            raise InputError(msg, f"action {n}: {fld}")
        self.run = self._feed([*step_exprs(action), EXPLAIN])
        self.actions.append(action)
        self.log.read(read_all(self.run.output))
        self.trees = self.log.trees()
        return self.trees
