"""The builder: compiles the machine (layout + microcode + program image) into an engine
network, neural or symbolic.

Takes the interpreter's layout and assembled microcode, a program :class:`Image`, sizes
and a seed; returns a :class:`Built` network whose initial state starts the program.
Everything learned here is "flashed" (batch learning at build time) and excluded from
the run's memory metrics.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .image import Image
from .interpreter import (
    MEM_SPACE,
    NS_SPACE,
    PARENT,
    PRIMITIVES,
    REPL_MARKER,
    TYPES,
    layout,
    microcode,
    vocabulary,
)
from .micro import Assembly, branch_connection

__all__ = ["Sizes", "Built", "build", "assembly"]

GLOBAL_NS = "G"
_ASSEMBLY: Assembly | None = None


def assembly() -> Assembly:
    """The interpreter's microcode, assembled once per process."""
    global _ASSEMBLY
    if _ASSEMBLY is None:
        _ASSEMBLY = microcode().assemble()
    return _ASSEMBLY


def _pow2(n: int) -> int:
    p = 1
    while p < n:
        p *= 2
    return p


@dataclass
class Sizes:
    """Region sizes. `mem` and `ns` are the two large memories (units); the control,
    lexicon and stack regions follow from the interpreter and the program."""

    mem: int = 4096
    ns: int = 4096
    stack_depth: int = 255
    bctx_lambda: float = 0.1

    @classmethod
    def for_program(cls, image: Image, capacity: float = 1.0) -> Sizes:
        """Sizes from the program and a capacity setting: `capacity` = 1 gives each
        memory about 16 units per program cell (the store-erase rule recalls every
        attractor exactly up to about N/32 stored patterns, and a run adds its own),
        at least 1024 units, rounded up to a multiple of 256."""
        return cls.for_run(image, {}, capacity)

    @classmethod
    def for_run(cls, image: Image, metrics: dict[str, int], capacity: float = 1.0) -> Sizes:
        """Sizes for a program and what a run of it learns (the metrics of an emulated
        rehearsal: attractors, namespaces): 16 units per program cell, which is flashed,
        and 32 per memory learned at run time, one step at a time (the store-erase
        rule's exact range), times `capacity`."""
        cells = len(image.cells) + 64

        def size(n: float) -> int:
            return max(1024, int(-(-n * capacity // 256) * 256))

        return cls(
            mem=size(16 * cells + 32 * metrics.get("attractors", 0)),
            ns=size(16 * cells + 32 * metrics.get("namespaces", 0)),
        )


@dataclass
class Built:
    """An engine network ready to run, and what the builder knows about it."""

    net: object
    symbolic: bool
    image: Image
    spaces: dict[str, tuple[str, ...]] = field(default_factory=dict)
    connection_ids: dict[str, int] = field(default_factory=dict)


def _flash_keys(net, symbolic: bool, namespace: str, names: list[str]) -> None:
    """The existence checks of bindings of `names` in `namespace`: each binding's key
    (the namespace pattern masked by the name's context) maps to itself in nschk."""
    if symbolic:
        net.flash_symbols(
            "ns_chk",
            [namespace] * len(names),
            [namespace] * len(names),
            context_region="bctx",
            contexts=names,
        )
        return
    pattern = net.region("ns").encode(namespace)
    masks = np.stack([(net.region("bctx").encode(n) != 0).astype(np.float32) for n in names])
    keys = masks * pattern[None, :]
    pad = 0.9999
    net.flash("ns_chk", keys, pad * keys)


def build(
    image: Image,
    program_cell: str,
    *,
    symbolic: bool,
    seed: int = 0,
    sizes: Sizes | None = None,
    start: str = "main/0",
    spare_symbols: int = 64,
) -> Built:
    """Build the machine for `image`, starting at controller state `start` (main: run
    the program list in mem = program_cell; repl/0: read-eval-print input), with room in
    the lexicon for `spare_symbols` symbols first seen in the input."""
    import neuroceril_cpp as nc

    sizes = sizes or Sizes.for_program(image)
    asm = assembly()
    lay = layout()
    net = nc.Network(seed, symbolic=symbolic)
    rng = np.random.default_rng(seed + 1)

    for constant in ("true", "false"):
        image.atom(constant, constant)  # primitives answer with these atoms
    image.atom(REPL_MARKER, "marker")
    for name in vocabulary():
        if name not in ("NIL", "true", "false", REPL_MARKER):
            # Every symbol the interpreter knows has its atom, so reading it at run time
            # finds the atom (and its context mask) instead of making a new one.
            image.atom(name)
    lexicon = list(dict.fromkeys([*vocabulary(), *image.symbols()]))
    n_ctrl = _pow2(len(asm.states) + 2)
    n_lex = _pow2(len(lexicon) + 2 + spare_symbols)
    n_stk = _pow2(sizes.stack_depth + 2)
    gate_names = list(asm.gates)
    region_sizes = {
        "ctrl": n_ctrl,
        "ret": n_ctrl,
        "gates": max(len(gate_names), 1),
        "lex": n_lex,
        "type": 16,
        "cmp": 4,
        "stk": n_stk,
        "estk": 64,
        "mctx": sizes.mem,
        "bctx": sizes.ns,
    }
    for r in MEM_SPACE:
        region_sizes[r] = sizes.mem
    for r in NS_SPACE:
        region_sizes[r] = sizes.ns
    region_sizes["nschk"] = sizes.ns
    for name in lay.regions:
        n = region_sizes[name]
        if name in ("ctrl", "ret", "lex", "type", "cmp", "stk", "estk"):
            net.add_region(name, n, code="hadamard")
        elif name in ("mctx", "bctx"):
            net.add_region(name, n, activation="heaviside", lam=sizes.bctx_lambda)
        elif name == "nschk":
            net.add_region(name, n, activation="tanh")
        else:
            net.add_region(name, n)

    def shared(space: tuple[str, ...], names: list[str], patterns: np.ndarray | None) -> None:
        for i, s in enumerate(names):
            for r in space:
                if patterns is None:
                    net.add_symbol(r, s)
                else:
                    net.add_symbol(r, s, patterns[i])

    def bipolar(n: int, k: int) -> np.ndarray:
        return rng.choice(np.array([-1.0, 1.0], np.float32), size=(k, n))

    # Code books. Registers of one pattern space share patterns, so copies are exact.
    if symbolic:
        shared(("ctrl", "ret"), asm.states, None)
    else:
        for s in asm.states:
            net.add_symbol("ctrl", s)
        shared(("ret",), asm.states, np.stack([net.region("ctrl").encode(s) for s in asm.states]))
    for s in lexicon:
        net.add_symbol("lex", s)
    for t in TYPES:
        net.add_symbol("type", t)
    for s in ("true", "false"):
        net.add_symbol("cmp", s)
    for i in range(n_stk - 1):
        net.add_symbol("stk", f"s{i}")
    for i in range(63):
        net.add_symbol("estk", f"e{i}")
    half = np.zeros((2, sizes.mem), np.float32)
    order = rng.permutation(sizes.mem)
    half[0, order[: sizes.mem // 2]] = 1.0
    half[1, order[sizes.mem // 2 :]] = 1.0
    net.add_symbol("mctx", "car", half[0])
    net.add_symbol("mctx", "cdr", half[1])
    for s in [*lexicon, PARENT]:
        net.add_symbol("bctx", s)
    cells = list(image.cells)
    prim_cells = [f"p:{p}" for p in PRIMITIVES]
    mem_names = cells + prim_cells
    shared(MEM_SPACE, mem_names, None if symbolic else bipolar(sizes.mem, len(mem_names)))
    shared(NS_SPACE, [GLOBAL_NS], None if symbolic else bipolar(sizes.ns, 1))
    if symbolic:
        net.add_symbol("nschk", GLOBAL_NS)  # same ids as ns: the match compares ids

    # Gates: one per distinct operation; one gate-set symbol per controller state.
    for decl in lay.connections:
        net.add_connection(
            decl.name,
            list(decl.sources),
            decl.target,
            kind=decl.kind,
            true_symbol="true",
            false_symbol="false",
        )
    for region, table in asm.branches.items():
        for state in table:
            net.add_connection(branch_connection(state), ["ctrl", region], "ctrl")
    for name, op in asm.gates.items():
        kwargs = {}
        if op.kind in ("activate", "learn", "converge"):
            kwargs["connection"] = op.target
        elif op.kind != "halt":
            kwargs["region"] = op.target
        if op.src_context:
            kwargs["src_context"] = op.src_context
        if op.src_stash:
            kwargs["src_stash"] = True
        if op.tgt_stash:
            kwargs["tgt_stash"] = True
        if op.symbol:
            kwargs["symbol"] = op.symbol
        net.add_gate(name, op.kind, **kwargs)
    gate_index = {g: i for i, g in enumerate(net.gates)}
    for state in asm.states:
        pattern = -np.ones(len(gate_names), np.float32)
        for op in asm.ops[state]:
            pattern[gate_index[op.name]] = 1.0
        net.add_symbol("gates", f"G:{state}", pattern)

    # The controller: transitions, branch tables, readout.
    nxt = [s for s in asm.states if s in asm.next]
    net.flash_symbols("ctrl_next", nxt, [asm.next[s] for s in nxt])
    for table in asm.branches.values():
        for state, (cases, default) in table.items():
            keys = [(state, sym) for sym in cases]
            targets = list(cases.values())
            if default is not None:
                keys.append((state, None))
                targets.append(default)
            net.flash_symbols(branch_connection(state), keys, targets)
    net.flash_symbols("readout", asm.states, [f"G:{s}" for s in asm.states])

    # Memory: the program image and the primitives, as attractors and transitions.
    net.flash_symbols("mem_auto", mem_names, mem_names)
    net.flash_symbols("ns_auto", [GLOBAL_NS], [GLOBAL_NS])
    net.flash_symbols("lex_auto", lexicon, lexicon)
    net.flash_symbols("type_auto", list(TYPES), list(TYPES))
    # Cons cells' links; NIL's car and cdr are NIL, as in Common LISP.
    links = [(c.name, c.car, c.cdr) for c in image.cells.values() if c.type == "cons"]
    links.append(("NIL", "NIL", "NIL"))
    net.flash_symbols(
        "mem_mem",
        [n for n, _, _ in links] * 2,
        [a for _, a, _ in links] + [d for _, _, d in links],
        context_region="mctx",
        contexts=["car"] * len(links) + ["cdr"] * len(links),
    )
    typed = [(c.name, c.type) for c in image.cells.values()] + [(p, "prim") for p in prim_cells]
    net.flash_symbols("mem_type", [n for n, _ in typed], [t for _, t in typed])
    atoms = [(c.name, c.symbol) for c in image.cells.values() if c.symbol is not None]
    atoms += [(f"p:{p}", p) for p in PRIMITIVES]
    net.flash_symbols("mem_lex", [n for n, _ in atoms], [s for _, s in atoms])
    interned = [(s, image.atoms[s]) for s in lexicon if s in image.atoms]
    net.flash_symbols("lex_mem", [s for s, _ in interned], [c for _, c in interned])
    net.flash_symbols("lex_bctx", lexicon, lexicon)
    # The global namespace binds each primitive's name to it.
    net.flash_symbols(
        "ns_val",
        [GLOBAL_NS] * len(PRIMITIVES),
        prim_cells,
        context_region="bctx",
        contexts=list(PRIMITIVES),
    )
    _flash_keys(net, symbolic, GLOBAL_NS, list(PRIMITIVES))
    stack = [f"s{i}" for i in range(n_stk - 1)]
    net.flash_symbols("stk_push", stack[:-1], stack[1:])
    net.flash_symbols("stk_pop", stack[1:], stack[:-1])
    handlers = [f"e{i}" for i in range(63)]
    net.flash_symbols("estk_push", handlers[:-1], handlers[1:])
    net.flash_symbols("estk_pop", handlers[1:], handlers[:-1])

    # Initial state: main, with the program in mem and the global namespace.
    net.set_controller("gates", ["readout"])
    net.region("ctrl").set_symbol(start)
    net.region("mem").set_symbol(program_cell)
    net.region("env").set_symbol(GLOBAL_NS)
    net.region("stk").set_symbol("s0")
    net.region("estk").set_symbol("e0")
    net.reset_counts()
    return Built(
        net,
        symbolic,
        image,
        {"mem": MEM_SPACE, "ns": NS_SPACE, "bctx": ("bctx",)},
        {c: i for i, c in enumerate(net.connections)},
    )
