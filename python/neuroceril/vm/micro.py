"""Microcode: the interpreter written as timesteps of gate operations.

A *routine* is a sequence of *steps*; each step is one timestep of the machine: a set
of gate operations (activate, learn, bias, ...) and one way to choose the next
controller state -- fall through / jump, branch on a region's symbol, return through
the `ret` register, or halt. `assemble()` turns the routines into what the controller
learns: one controller symbol per step, the gate set each state opens, unconditional
transitions, and branch tables keyed on (state, symbol).

Timing rule (the engine's canonical order): a step's operations read the state as it
was when the step began; what they write is visible from the next step on, except that
`conv` (converge) acts on the state the step produced.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = [
    "Op",
    "Step",
    "Routine",
    "Microcode",
    "branch_connection",
    "act",
    "learn",
    "bias",
    "noise",
    "stash",
    "conv",
    "prt",
    "read",
    "halt_op",
]


@dataclass(frozen=True)
class Op:
    """One gate operation. `name` identifies the gate; equal ops share one gate."""

    kind: str
    target: str  # connection (activate, learn, converge) or region
    src_context: str = ""
    src_stash: bool = False
    tgt_stash: bool = False
    symbol: str = ""

    @property
    def name(self) -> str:
        parts = [self.kind, self.target]
        if self.src_context:
            parts.append(f"@{self.src_context}")
        if self.src_stash:
            parts.append("src_stash")
        if self.tgt_stash:
            parts.append("tgt_stash")
        if self.symbol:
            parts.append(f"={self.symbol}")
        return ":".join(parts)


def act(conn: str, ctx: str = "") -> Op:
    """Activate a connection (optionally with a source context region)."""
    return Op("activate", conn, ctx)


def learn(conn: str, ctx: str = "", src_stash: bool = False, tgt_stash: bool = False) -> Op:
    """Learn the current source -> target association of a connection."""
    return Op("learn", conn, ctx, src_stash, tgt_stash)


def bias(region: str, symbol: str) -> Op:
    """Drive a region to a code-book symbol."""
    return Op("bias", region, symbol=symbol)


def noise(region: str) -> Op:
    """Drive a region to a fresh random pattern (a new memory)."""
    return Op("noise", region)


def stash(region: str) -> Op:
    """Remember a region's current state in its stash."""
    return Op("stash", region)


def conv(conn: str) -> Op:
    """Converge the target of an auto-associative connection to its attractor."""
    return Op("converge", conn)


def prt(region: str) -> Op:
    """Print the symbol a region holds (after this step's cycle)."""
    return Op("print", region)


def read(region: str) -> Op:
    """Read the next input symbol into a region."""
    return Op("read", region)


def halt_op() -> Op:
    """The halt gate: the run stops after this timestep."""
    return Op("halt", "")


def branch_connection(state: str) -> str:
    """The connection that decides where the branch in `state` goes."""
    return f"br:{state}"


@dataclass
class Step:
    """One timestep: operations plus how the controller moves on.

    `flow` is ("next",) to fall through, ("jump", label), ("branch", region, cases,
    default) with cases mapping symbols to labels, ("return",) to jump to the state
    held in the `ret` register, or ("halt",).
    """

    ops: tuple[Op, ...]
    flow: tuple
    state: str = ""


@dataclass
class Routine:
    """A named sequence of steps with labels; built with the methods below."""

    name: str
    steps: list[Step] = field(default_factory=list)
    labels: dict[str, int] = field(default_factory=dict)
    pending_label: list[str] = field(default_factory=list)

    def label(self, name: str) -> Routine:
        """Name the next step (`routine.label` is reachable from other routines too)."""
        self.pending_label.append(name)
        return self

    def _add(self, ops: tuple[Op, ...], flow: tuple) -> Routine:
        index = len(self.steps)
        for name in self.pending_label:
            if name in self.labels:
                raise ValueError(f"routine {self.name}: duplicate label {name!r}")
            self.labels[name] = index
        self.pending_label.clear()
        self.steps.append(Step(tuple(ops), flow))
        return self

    def step(self, *ops: Op) -> Routine:
        """A step that falls through to the next one."""
        return self._add(ops, ("next",))

    def jump(self, target: str, *ops: Op) -> Routine:
        """A step that continues at `target` (a label here, or `routine` / `routine.label`)."""
        return self._add(ops, ("jump", target))

    def branch(
        self, region: str, cases: dict[str, str], default: str | None = None, *ops: Op
    ) -> Routine:
        """A step that continues at cases[symbol held by region] (or `default`)."""
        return self._add(ops, ("branch", region, dict(cases), default))

    def ret(self, *ops: Op) -> Routine:
        """A step that continues at the controller state held in `ret`."""
        return self._add(ops, ("return",))

    def halt(self, *ops: Op) -> Routine:
        """A last step: its ops and the halt gate; the run stops there."""
        return self._add((*ops, halt_op()), ("halt",))


class Microcode:
    """The whole interpreter: routines, and the tables the controller learns from them."""

    def __init__(self) -> None:
        self.routines: dict[str, Routine] = {}
        self.extra_states: list[str] = []

    def routine(self, name: str) -> Routine:
        """Take a new routine's name; return the empty Routine, registered under it.
        Raises ValueError if a routine of that name exists."""
        if name in self.routines:
            raise ValueError(f"routine {name!r} defined twice")
        r = Routine(name)
        self.routines[name] = r
        return r

    # -- assembly -------------------------------------------------------------------
    def state_of(self, routine: str, target: str) -> str:
        """The controller symbol a jump target names, seen from inside `routine`."""
        if "." in target:
            rname, label = target.split(".", 1)
        elif target in self.routines[routine].labels:
            if target in self.routines:
                raise ValueError(f"routine {routine}: label {target!r} shadows a routine")
            rname, label = routine, target
        elif target in self.routines:
            rname, label = target, None
        else:
            raise ValueError(f"routine {routine}: unknown jump target {target!r}")
        r = self.routines.get(rname)
        if r is None:
            raise ValueError(f"routine {routine}: unknown routine {rname!r}")
        if label is None:
            index = 0
        elif label in r.labels:
            index = r.labels[label]
        else:
            raise ValueError(f"routine {routine}: {rname} has no label {label!r}")
        if index >= len(r.steps):
            raise ValueError(f"routine {rname}: label {label!r} names no step")
        return self._state(rname, index)

    @staticmethod
    def _state(rname: str, index: int) -> str:
        return f"{rname}/{index}"

    def assemble(self) -> Assembly:
        """Resolve every routine into controller tables."""
        asm = Assembly()
        for rname, r in self.routines.items():
            if r.pending_label:
                raise ValueError(f"routine {rname}: label {r.pending_label} at the end")
            for i, st in enumerate(r.steps):
                st.state = self._state(rname, i)
        for rname, r in self.routines.items():
            for i, st in enumerate(r.steps):
                state = st.state
                asm.states.append(state)
                ops = list(st.ops)
                kind = st.flow[0]
                if kind == "next":
                    if i + 1 >= len(r.steps):
                        raise ValueError(f"routine {rname} falls off its end at step {i}")
                    asm.next[state] = self._state(rname, i + 1)
                    ops.append(act("ctrl_next"))
                elif kind == "jump":
                    asm.next[state] = self.state_of(rname, st.flow[1])
                    ops.append(act("ctrl_next"))
                elif kind == "branch":
                    _, region, cases, default = st.flow
                    table = {sym: self.state_of(rname, lab) for sym, lab in cases.items()}
                    dflt = self.state_of(rname, default) if default else None
                    # One small connection per branching state: a linear map of
                    # [state; symbol] is additive, so states sharing one table would
                    # constrain each other; alone, every (state, symbol) key is exact.
                    asm.branches.setdefault(region, {})[state] = (table, dflt)
                    ops.append(act(branch_connection(state)))
                elif kind == "return":
                    ops.append(act("ret_ctrl"))
                elif kind != "halt":
                    raise ValueError(f"unknown flow {kind!r}")
                # A bias of `ret` may name a jump target ("->label"): the continuation.
                ops = [
                    Op(
                        o.kind,
                        o.target,
                        o.src_context,
                        o.src_stash,
                        o.tgt_stash,
                        self.state_of(rname, o.symbol[2:]),
                    )
                    if o.symbol.startswith("->")
                    else o
                    for o in ops
                ]
                names = [o.name for o in ops]
                if len(set(names)) != len(names):
                    raise ValueError(f"{state}: an operation appears twice in one step")
                asm.ops[state] = ops
                for o in ops:
                    asm.gates.setdefault(o.name, o)
        return asm


@dataclass
class Assembly:
    """What the controller learns: states, the gates each opens, transitions, branches."""

    states: list[str] = field(default_factory=list)
    ops: dict[str, list[Op]] = field(default_factory=dict)
    next: dict[str, str] = field(default_factory=dict)
    # region -> state -> (symbol -> state, default state or None)
    branches: dict[str, dict[str, tuple[dict[str, str], str | None]]] = field(default_factory=dict)
    gates: dict[str, Op] = field(default_factory=dict)
