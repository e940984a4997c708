"""The builder: compiles the machine (layout + microcode + program image) into an engine
network, neural or symbolic.

Takes the interpreter's layout and assembled microcode, a program :class:`Image`, sizes
and a seed; returns a :class:`Built` network whose initial state starts the program.
Everything learned here is "flashed" (batch learning at build time) and excluded from
the run's memory metrics.

Codes. With ``codes="orthogonal"`` (the default) every pattern of the machine is
orthogonal to every other of its space: the memory registers use Walsh-Hadamard rows
inside two blocks (one per car/cdr context, so a cell masked by car is orthogonal to
every other masked cell), and the namespace registers use one block per name that a
binding can be made under (so every binding key -- a namespace under a name's mask --
is orthogonal to every other key). The engine then runs every connection on code
coefficients, exactly (``neuroceril_cpp`` docs). ``codes="random"`` is the machine of
the first releases: independent random patterns, dense or low-rank weights.
``codes="mixed"`` keeps random patterns for the cells (the memory registers, where the
program lives) and orthogonal ones for the namespaces: random binding masks overlap, so
a namespace with more than a few bindings confuses them (the random machine stops at
timestep 997 of the inference program, in a binding check), whatever its size.

Layouts. ``layout="unified"`` (the default) is the paper's machine: one memory, in which
what the builder flashes (the program, its knowledge base, the interpreter's tables)
and what the run learns share every weight. ``layout="separated"`` freezes what the
builder flashed as long-term memory; every learning event of the run then writes a
short-term store of the same connection, and activation reads both (neuroceril_cpp's
``Network.freeze_long_term``). A short-term update is taken relative to long-term
memory, so that it moves no long-term association, and ``clear_short_term`` forgets the
run and leaves the program.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .image import Image, load
from .interpreter import (
    BEGIN,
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

__all__ = [
    "Sizes",
    "Built",
    "build",
    "assembly",
    "lexicon_of",
    "name_blocks",
    "program_cells",
    "total_units",
    "CODES",
    "LAYOUTS",
]

GLOBAL_NS = "G"
CODES = ("orthogonal", "random", "mixed")
LAYOUTS = ("unified", "separated")
_ASSEMBLY: Assembly | None = None

# Regions with Hadamard (control) codes; the rest are the machine's memories.
_CONTROL = ("ctrl", "ret", "lex", "type", "cmp", "stk", "estk")
# The pattern space of each region (regions of one space share their code book).
_SPACE = {
    **{r: "mem" for r in MEM_SPACE},
    **{r: "ns" for r in NS_SPACE},
    "nschk": "ns",
    "ctrl": "control",
    "ret": "control",
    "mctx": "mctx",
    "bctx": "bctx",
}


def assembly() -> Assembly:
    """The interpreter's microcode, assembled once per process."""
    global _ASSEMBLY
    if _ASSEMBLY is None:
        _ASSEMBLY = microcode().assemble()
    return _ASSEMBLY


def _pow2(n: float) -> int:
    p = 1
    while p < n:
        p *= 2
    return p


def lexicon_of(image: Image) -> list[str]:
    """The symbols the machine's lexicon holds for a program: the interpreter's
    vocabulary, then the program's symbols, in order."""
    return list(dict.fromkeys([*vocabulary(), *image.symbols()]))


# The symbols first seen in the input that a sizing rule leaves names for, unless it
# knows the input: the lexicon's room for them (build's spare_symbols).
INPUT_NAMES = 64


def name_blocks(image: Image, input_names: int = 0) -> int:
    """Blocks of the namespace registers under orthogonal codes: one per symbol a
    binding can be made under (the lexicon, the parent link and `input_names` symbols
    first seen in the input), a power of two."""
    return _pow2(len(lexicon_of(image)) + 1 + input_names)


def _memory_cells(image: Image) -> int:
    """Cells the builder stores for a program: its image, the atoms of the interpreter's
    vocabulary and constants it adds, and the primitives."""
    extra = {n for n in vocabulary() if n not in image.atoms}
    return len(image.cells) + len(extra) + 3 + len(PRIMITIVES)


@dataclass
class Sizes:
    """Region sizes. `mem` and `ns` are the two large memories (units); the control,
    lexicon and stack regions follow from the interpreter and the program.

    With orthogonal codes a memory's size is its capacity, exactly: the mem registers
    hold ``mem / 2 - 1`` patterns (cells, program and run-time) and the namespace
    registers ``ns / names - 1`` namespaces, where ``names`` is the number of blocks,
    one per symbol a binding can be made under (a power of two fixed by the lexicon and
    `input_names`).
    The builder rounds both up to those layouts. With random codes, recall degrades
    gradually with load instead (about 32 units per stored pattern keep it exact)."""

    mem: int = 4096
    ns: int = 4096
    codes: str = "orthogonal"
    # Frames the call stack holds. A closure call keeps one for as long as it runs (tail
    # calls too), and each pending evaluation of a subexpression one more. The stack
    # region has the power of two above depth + 1 patterns (row 0 is never handed out):
    # 510 fills 512 units. A push past the top stops the run with a CapacityError.
    stack_depth: int = 510
    # try handlers the exception stack holds, nested; 62 fills its 64 units.
    handler_depth: int = 62
    bctx_lambda: float = 0.1
    # Symbols first seen in the input that bindings may be made under (a world's objects
    # as keys of tables, a REPL's new variables): each needs a block of the namespace
    # registers besides the program's own names, so that `ns` holds its namespaces for
    # them too. Sizes given by hand leave none (`ns` as given holds the most namespaces);
    # the sizing rules (for_counts and what calls it) leave the lexicon's room for new
    # symbols, INPUT_NAMES, or what the input is known to bring.
    input_names: int = 0

    @classmethod
    def for_program(cls, image: Image, capacity: float = 1.0, codes: str = "orthogonal") -> Sizes:
        """Sizes for a program with room for what a short run learns: `capacity` scales
        the room for run-time memories (orthogonal: 64 patterns and 32 namespaces, at
        least; random: 16 units per program cell, at least 1024 units)."""
        return cls.for_counts(image, 64 * capacity, 32 * capacity, codes=codes, headroom=1.0)

    @classmethod
    def for_run(
        cls, image: Image, metrics: dict[str, int], capacity: float = 1.0, codes: str = "orthogonal"
    ) -> Sizes:
        """Sizes for a program and what a run of it learns (the metrics of an emulated
        rehearsal: attractors, namespaces), with `capacity` as the headroom factor."""
        return cls.for_counts(
            image,
            metrics.get("attractors", 0),
            metrics.get("namespaces", 0),
            codes=codes,
            headroom=capacity,
        )

    @classmethod
    def for_counts(
        cls,
        image: Image,
        attractors: float,
        namespaces: float,
        *,
        codes: str = "orthogonal",
        headroom: float = 1.5,
        input_names: int | None = None,
    ) -> Sizes:
        """Sizes for a program whose run learns about `attractors` memories and
        `namespaces` namespaces, times `headroom`, with names for `input_names` symbols
        first seen in the input (INPUT_NAMES if None).

        Orthogonal codes: mem = 2 x the power of two above (program cells + headroom x
        attractors + 1), ns = names x the power of two above (headroom x namespaces + 2).
        Random codes: 16 units per program cell (flashed) and 32 per run-time memory
        (the store-erase rule's exact range), times `headroom`, in multiples of 256."""
        if codes not in CODES:
            raise ValueError(f"unknown codes {codes!r}; expected one of {', '.join(CODES)}")
        if input_names is None:
            input_names = INPUT_NAMES
        cells = _memory_cells(image)
        names = name_blocks(image, input_names)
        ortho_ns = names * _pow2(headroom * namespaces + 2)
        if codes == "orthogonal":
            mem = 2 * _pow2(cells + headroom * attractors + 1)
            return cls(mem=mem, ns=ortho_ns, codes=codes, input_names=input_names)
        cells = len(image.cells) + 64

        def size(n: float) -> int:
            return max(1024, int(-(-n * headroom // 256) * 256))

        mem = size(16 * cells + 32 * attractors)
        if codes == "mixed":
            return cls(mem=mem, ns=ortho_ns, codes=codes, input_names=input_names)
        return cls(mem=mem, ns=size(16 * cells + 32 * namespaces), codes=codes)


@dataclass
class Built:
    """An engine network ready to run, and what the builder knows about it."""

    net: object
    symbolic: bool
    image: Image
    spaces: dict[str, tuple[str, ...]] = field(default_factory=dict)
    connection_ids: dict[str, int] = field(default_factory=dict)
    layout: str = "unified"
    program: str = "NIL"
    start: str = "main/0"

    def restart(self) -> None:
        """Put the machine back at its start (controller, program, global namespace and
        both stacks, as the builder left them); what it learned stays."""
        _initial_state(self.net, self.program, self.start)


def program_cells(image: Image) -> list[str]:
    """The mem symbols the builder flashes for a program: its image's cells and the
    primitives (after `build`, which adds the interpreter's atoms to the image)."""
    return [*image.cells, *[f"p:{p}" for p in PRIMITIVES]]


def total_units(program: list[Any], sizes: Sizes, spare_symbols: int = 64) -> int:
    """The number of units (all regions) of the machine `build` makes for the program
    expressions `program` at `sizes`, without building it."""
    image, _ = load(program)
    return sum(_plan(image, sizes, spare_symbols).region_sizes.values())


def _initial_state(net: Any, program: str, start: str) -> None:
    net.region("ctrl").set_symbol(start)
    net.region("mem").set_symbol(program)
    net.region("env").set_symbol(GLOBAL_NS)
    net.region("stk").set_symbol("s0")
    net.region("estk").set_symbol("e0")


@dataclass
class _Plan:
    """What the builder decided before making the network: sizes and symbol lists."""

    sizes: Sizes
    lexicon: list[str]
    region_sizes: dict[str, int]
    names_blocks: int
    cells: list[str]
    prim_cells: list[str]


def _plan(image: Image, sizes: Sizes, spare_symbols: int) -> _Plan:
    """Add the atoms the interpreter needs to the image; choose every region's size."""
    for constant in ("true", "false"):
        image.atom(constant, constant)  # primitives answer with these atoms
    image.atom(REPL_MARKER, "marker")
    for name in vocabulary():
        if name not in ("NIL", "true", "false", REPL_MARKER):
            # Every symbol the interpreter knows has its atom, so reading it at run time
            # finds the atom (and its context mask) instead of making a new one.
            image.atom(name)
    asm = assembly()
    lexicon = lexicon_of(image)
    n_ctrl = _pow2(len(asm.states) + 2)
    mem, ns, names = sizes.mem, sizes.ns, 1
    # The lexicon's room for symbols first seen in the input: spare_symbols, or as many
    # as the sizing rule counted in the input (an object of 50 properties brings 100).
    room = max(spare_symbols, sizes.input_names)
    if sizes.codes in ("orthogonal", "mixed"):
        # One block per binding name for ns (the program's, and the input's new ones).
        names = name_blocks(image, min(sizes.input_names, room))
        ns = names * _pow2(max(ns, names) / names)
    if sizes.codes == "orthogonal":
        # Two blocks of rows for mem (car, cdr).
        mem = 2 * _pow2(max(mem, 2) / 2)
    # Loaded to 224 symbols of 256 units, or 388 of 512, the lexicon loses attractors (the
    # self-check stops a converge through lex_auto); at half its units it keeps them. So a
    # lexicon whose input the sizing rule counted gets twice the units it will hold.
    lex_known = 2 * (len(lexicon) + 2 + sizes.input_names) if sizes.input_names else 0
    region_sizes = {
        "ctrl": n_ctrl,
        "ret": n_ctrl,
        "gates": max(len(asm.gates), 1),
        "lex": _pow2(max(len(lexicon) + 2 + room, lex_known)),
        "type": 16,
        "cmp": 4,
        "stk": _pow2(sizes.stack_depth + 2),
        "estk": _pow2(sizes.handler_depth + 2),
        "mctx": mem,
        "bctx": ns,
        "nschk": ns,
        **{r: mem for r in MEM_SPACE},
        **{r: ns for r in NS_SPACE},
    }
    return _Plan(
        sizes, lexicon, region_sizes, names, list(image.cells), [f"p:{p}" for p in PRIMITIVES]
    )


def _orthogonal(codes: str, space: str) -> bool:
    """Does pattern space `space` use orthogonal codes? Mixed codes: only the namespaces."""
    return codes == "orthogonal" or (codes == "mixed" and space in ("ns", "bctx"))


def _add_regions(net: Any, plan: _Plan) -> None:
    for name in layout().regions:
        n = plan.region_sizes[name]
        space = _SPACE.get(name, "")
        if name in _CONTROL:
            net.add_region(name, n, code="hadamard", space=space)
        elif name in ("mctx", "bctx"):
            orthogonal = _orthogonal(plan.sizes.codes, space)
            blocks = 2 if name == "mctx" else plan.names_blocks
            if orthogonal:
                net.add_region(
                    name, n, activation="heaviside", code="orthogonal", space=space, blocks=blocks
                )
            else:
                net.add_region(
                    name, n, activation="heaviside", lam=plan.sizes.bctx_lambda, space=space
                )
        elif name == "gates":
            net.add_region(name, n)
        else:
            activation = "tanh" if name == "nschk" else "sign"
            if _orthogonal(plan.sizes.codes, space):
                blocks = 2 if space == "mem" else plan.names_blocks
                net.add_region(
                    name, n, activation=activation, code="orthogonal", space=space, blocks=blocks
                )
            else:
                net.add_region(name, n, activation=activation, space=space)


def _add_code_books(net: Any, plan: _Plan, symbolic: bool, rng: np.random.Generator) -> None:
    asm = assembly()
    for s in asm.states:
        net.add_symbol("ctrl", s)
    for s in plan.lexicon:
        net.add_symbol("lex", s)
    for t in TYPES:
        net.add_symbol("type", t)
    for s in ("true", "false"):
        net.add_symbol("cmp", s)
    for i in range(plan.sizes.stack_depth + 1):  # s0 is the empty stack
        net.add_symbol("stk", f"s{i}")
    for i in range(plan.sizes.handler_depth + 1):  # e0: no handler
        net.add_symbol("estk", f"e{i}")
    n_mem = plan.region_sizes["mem"]
    if plan.sizes.codes == "orthogonal" or symbolic:
        net.add_symbol("mctx", "car")  # block 0 (orthogonal codes)
        net.add_symbol("mctx", "cdr")  # block 1
    else:
        half = np.zeros((2, n_mem), np.float32)
        order = rng.permutation(n_mem)
        half[0, order[: n_mem // 2]] = 1.0
        half[1, order[n_mem // 2 :]] = 1.0
        net.add_symbol("mctx", "car", half[0])
        net.add_symbol("mctx", "cdr", half[1])
    for s in [*plan.lexicon, PARENT]:
        net.add_symbol("bctx", s)
    for s in [*plan.cells, *plan.prim_cells]:
        net.add_symbol("mem", s)
    net.add_symbol("ns", GLOBAL_NS)


def _add_connections_and_gates(net: Any) -> None:
    asm = assembly()
    for decl in layout().connections:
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
            # A branch is a decision: the self-check wants the region it reads to hold a
            # symbol (or plain junk, which takes the default), never something between.
            net.add_connection(branch_connection(state), ["ctrl", region], "ctrl", decision=True)
    for name, op in asm.gates.items():
        kwargs: dict[str, Any] = {}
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
        pattern = -np.ones(len(asm.gates), np.float32)
        for op in asm.ops[state]:
            pattern[gate_index[op.name]] = 1.0
        net.add_symbol("gates", f"G:{state}", pattern)


def _flash_controller(net: Any) -> None:
    """The controller: transitions, branch tables, readout."""
    asm = assembly()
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


def _flash_memory(net: Any, plan: _Plan, image: Image) -> None:
    """The program image and the primitives, as attractors and transitions."""
    mem_names = [*plan.cells, *plan.prim_cells]
    net.flash_symbols("mem_auto", mem_names, mem_names)
    net.flash_symbols("ns_auto", [GLOBAL_NS], [GLOBAL_NS])
    net.flash_symbols("lex_auto", plan.lexicon, plan.lexicon)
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
    typed = [(c.name, c.type) for c in image.cells.values()]
    typed += [(p, "prim") for p in plan.prim_cells]
    net.flash_symbols("mem_type", [n for n, _ in typed], [t for _, t in typed])
    atoms = [(c.name, c.symbol) for c in image.cells.values() if c.symbol is not None]
    atoms += [(f"p:{p}", p) for p in PRIMITIVES]
    net.flash_symbols("mem_lex", [n for n, _ in atoms], [s for _, s in atoms])
    interned = [(s, image.atoms[s]) for s in plan.lexicon if s in image.atoms]
    net.flash_symbols("lex_mem", [s for s, _ in interned], [c for _, c in interned])
    net.flash_symbols("lex_bctx", plan.lexicon, plan.lexicon)
    # The global namespace binds each primitive's name to it, and knows that it does:
    # each binding's key (the namespace under the name's mask) maps to itself in nschk.
    names = list(PRIMITIVES)
    net.flash_symbols(
        "ns_val", [GLOBAL_NS] * len(names), plan.prim_cells, context_region="bctx", contexts=names
    )
    net.flash_symbols(
        "ns_chk",
        [GLOBAL_NS] * len(names),
        [GLOBAL_NS] * len(names),
        context_region="bctx",
        contexts=names,
        mask_targets=True,
        target_scale=0.9999,
    )
    stack = [f"s{i}" for i in range(plan.sizes.stack_depth + 1)]
    net.flash_symbols("stk_push", stack[:-1], stack[1:])
    net.flash_symbols("stk_pop", stack[1:], stack[:-1])
    handlers = [f"e{i}" for i in range(plan.sizes.handler_depth + 1)]
    net.flash_symbols("estk_push", handlers[:-1], handlers[1:])
    net.flash_symbols("estk_pop", handlers[1:], handlers[:-1])


def _guard_stacks(net: Any, sizes: Sizes) -> None:
    """Make a push past the top of either stack stop the run. The top pattern has no
    learned successor, so such a push leaves the stack region holding no symbol, which
    the engine's guard reports (CapacityError naming the timestep and region) instead
    of the run going on with no frame to return to."""
    if not hasattr(net, "guard"):
        raise RuntimeError(
            "neuroceril_cpp is older than this package (no Network.guard): rebuild and "
            "reinstall the C++ module (scripts/install.sh, or pip install . from the repo)"
        )
    net.guard(
        "stk",
        f"stack overflow: the machine's call stack holds {sizes.stack_depth} frames "
        "(Sizes.stack_depth); every call that is not in tail position keeps one until it returns",
    )
    net.guard(
        "estk",
        f"exception stack overflow: the machine holds {sizes.handler_depth} nested try "
        "handlers (Sizes.handler_depth)",
    )


def build(
    image: Image,
    program_cell: str,
    *,
    symbolic: bool,
    seed: int = 0,
    sizes: Sizes | None = None,
    start: str = "main/0",
    spare_symbols: int = 64,
    layout: str = "unified",
    record_events: bool = False,
) -> Built:
    """Build the machine for `image`, starting at controller state `start` (main: run
    the program list in mem = program_cell; repl/0: read-eval-print input), with room in
    the lexicon for `spare_symbols` symbols first seen in the input, in `layout`
    (unified or separated, see the module's docstring). A program with more cells than
    orthogonal `sizes` hold raises neuroceril_cpp.CapacityError.

    The network summarises its events as they happen, from each clear and from the
    program's print of BEGIN (the window the metrics count), with the lifespans of
    mem's attractors; `record_events` also keeps every event in a log (Network.events,
    and summaries from any timestep), which a long run fills with millions."""
    import neuroceril_cpp as nc

    sizes = sizes or Sizes.for_program(image)
    if sizes.codes not in CODES:
        raise ValueError(f"unknown codes {sizes.codes!r}; expected one of {', '.join(CODES)}")
    if layout not in LAYOUTS:
        raise ValueError(f"unknown layout {layout!r}; expected one of {', '.join(LAYOUTS)}")
    for name in ("stack_depth", "handler_depth"):
        if getattr(sizes, name) < 1:
            raise ValueError(f"Sizes.{name} must be at least 1, not {getattr(sizes, name)}")
    plan = _plan(image, sizes, spare_symbols)
    net = nc.Network(seed, symbolic=symbolic)
    _add_regions(net, plan)
    _add_code_books(net, plan, symbolic, np.random.default_rng(seed + 1))
    _add_connections_and_gates(net)
    _flash_controller(net)
    _flash_memory(net, plan, image)
    _guard_stacks(net, plan.sizes)

    # Initial state: main, with the program in mem and the global namespace.
    net.set_controller("gates", ["readout"])
    _initial_state(net, program_cell, start)
    if layout == "separated":
        # Everything flashed so far is long-term memory; the run learns short-term.
        net.freeze_long_term()
    net.track_lifespans("mem_auto")
    net.set_window_marker(BEGIN)
    net.record_events = record_events
    net.reset_counts()
    return Built(
        net,
        symbolic,
        image,
        {"mem": MEM_SPACE, "ns": NS_SPACE, "bctx": ("bctx",)},
        {c: i for i, c in enumerate(net.connections)},
        layout,
        program_cell,
        start,
    )
