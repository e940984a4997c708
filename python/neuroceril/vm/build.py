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

import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .image import Image, load
from .interpreter import (
    ARITHMETIC,
    BEGIN,
    EXTENSION_PRIMITIVES,
    GLOBAL_NS,
    MEM_SPACE,
    NS_SPACE,
    PARENT,
    PRIMITIVES,
    REPL_MARKER,
    TABLE_LINKS,
    TYPES,
    extension_vocabulary,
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
    "IntegerTable",
    "integer_table",
    "extensions_used",
    "program_cells",
    "total_units",
    "CODES",
    "LAYOUTS",
    "REPRESENTATIONS",
]

CODES = ("orthogonal", "random", "mixed")
LAYOUTS = ("unified", "separated")
# The engine's weight representations on the same codes (build's `representation`).
REPRESENTATIONS = ("spectral", "lowrank", "dense")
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


def lexicon_of(image: Image, integers: int | None = None) -> list[str]:
    """The symbols the machine's lexicon holds for a program: the interpreter's
    vocabulary (and the extensions', if it has them: `extensions_used` with `integers`,
    Sizes.integers), then the program's symbols, in order, then the integers of its
    table (`integer_table`) that the program does not write."""
    extended = extension_vocabulary() if extensions_used(image, integers) else []
    table = integer_table(image, integers)
    names = table.names if table else ()
    return list(dict.fromkeys([*vocabulary(), *extended, *image.symbols(), *names]))


# The symbols first seen in the input that a sizing rule leaves names for, unless it
# knows the input: the lexicon's room for them (build's spare_symbols).
INPUT_NAMES = 64


def name_blocks(image: Image, input_names: int = 0, integers: int | None = None) -> int:
    """Blocks of the namespace registers under orthogonal codes: one per symbol a
    binding can be made under (the lexicon with the integer table for `integers`, the
    parent link and `input_names` symbols first seen in the input), a power of two."""
    return _pow2(len(lexicon_of(image, integers)) + 1 + input_names)


def _memory_cells(image: Image, integers: int | None = None) -> int:
    """Cells the builder stores for a program: its image, the atoms of the interpreter's
    vocabulary and constants it adds, the primitives and its integer table's atoms."""
    extra = {n for n in lexicon_of(image, integers) if n not in image.atoms}
    return len(image.cells) + len(extra) + 3 + len(_primitives(image, integers))


# -- the extensions -------------------------------------------------------------------
def _listed(image: Image) -> set[str]:
    """The cells a list of the image holds: what the program writes. The atoms the
    builder adds (the vocabulary's, the integer table's) are in no list, so a built image
    gives what the program's gave."""
    return {c.car for c in image.cells.values() if c.type == "cons"}


def extensions_used(image: Image, integers: int | None = None) -> bool:
    """Does the machine for a program have the extensions (docs/machine-extensions.md):
    does a list of the program hold one of EXTENSION_PRIMITIVES' names, or are
    `integers` (Sizes.integers) given? A machine without them has the lexicon, memories
    and namespaces it had before there were extensions: reading their names at run
    time gives symbols that nothing binds."""
    if integers is not None:
        return True
    listed = _listed(image)
    return any(image.atoms.get(p) in listed for p in EXTENSION_PRIMITIVES)


def _primitives(image: Image, integers: int | None = None) -> list[str]:
    """The primitives the machine for a program has (and binds in its global namespace)."""
    if extensions_used(image, integers):
        return list(PRIMITIVES)
    return [p for p in PRIMITIVES if p not in EXTENSION_PRIMITIVES]


# -- the integer table ---------------------------------------------------------------
# Arithmetic walks associations between the names of integers that the builder learns
# (routines/arithmetic.py): four namespaces, reached from the global one by the links
# TABLE_LINKS, each binding every integer of the table's range under its name's mask.
INTEGER_MARGIN = 16
TABLES = ("#sign", "#succ", "#pred", "#down")  # the namespaces, in TABLE_LINKS' order
_INTEGER_TEXT = re.compile(r"[+-]?[0-9]+\Z")


@dataclass(frozen=True)
class IntegerTable:
    """The integers the machine can compute with: `low` .. `high` (written as Python
    writes them, `names`), and `aliases`, the program's other spellings of integers in
    that range (``007``, ``+5``, ``-0``: each is its own atom, printed as written, and
    arithmetic takes it as the integer it spells)."""

    low: int
    high: int
    aliases: tuple[tuple[str, int], ...] = ()

    @property
    def names(self) -> list[str]:
        return [str(n) for n in range(self.low, self.high + 1)]

    def entries(self) -> list[tuple[str, int]]:
        """Every name the table binds and the integer it stands for."""
        return [(str(n), n) for n in range(self.low, self.high + 1)] + list(self.aliases)


def integer_table(image: Image, integers: int | None = None) -> IntegerTable | None:
    """The machine's integer table for a program image, or None if it has none.

    `integers` is Sizes.integers. With None the program has a table if it uses
    arithmetic (a list holds one of ARITHMETIC's names), holding -N .. N with N twice
    the largest magnitude among the integers the program writes, at least
    INTEGER_MARGIN; with a number N >= 0 it has the table -N .. N whatever it uses.
    Either way the range grows to take in every integer the program writes. Floats are
    numbers but not integers: the table has none (``2.0`` is not ``2``)."""
    if integers is not None and integers < 0:
        raise ValueError(f"Sizes.integers must be at least 0, not {integers}")
    used = _listed(image)
    written = {
        text: int(text)
        for text, name in image.atoms.items()
        if name in used and image.cells[name].type == "number" and _INTEGER_TEXT.match(text)
    }
    if integers is None:
        if not any(image.atoms.get(p) in used for p in ARITHMETIC):
            return None
        integers = max(INTEGER_MARGIN, 2 * max(map(abs, written.values()), default=0))
    low = min(-integers, *written.values()) if written else -integers
    high = max(integers, *written.values()) if written else integers
    aliases = tuple(sorted((t, n) for t, n in written.items() if t != str(n)))
    return IntegerTable(low, high, aliases)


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
    # The machine's integers, for arithmetic (+ - < <=): None, a table only if the program
    # uses arithmetic, of -N .. N with N twice the largest magnitude it writes (at least
    # INTEGER_MARGIN); a number N, the table -N .. N. Each integer costs a lexicon symbol,
    # an atom in mem and a block of the namespace registers; the table takes 4 of the
    # namespaces (`integer_table`).
    integers: int | None = None

    @classmethod
    def for_program(
        cls,
        image: Image,
        capacity: float = 1.0,
        codes: str = "orthogonal",
        integers: int | None = None,
    ) -> Sizes:
        """Sizes for a program with room for what a short run learns: `capacity` scales
        the room for run-time memories (orthogonal: 64 patterns and 32 namespaces, at
        least; random: 16 units per program cell, at least 1024 units), and for the
        integer table of `integers` (Sizes.integers)."""
        return cls.for_counts(
            image, 64 * capacity, 32 * capacity, codes=codes, headroom=1.0, integers=integers
        )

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
        integers: int | None = None,
    ) -> Sizes:
        """Sizes for a program whose run learns about `attractors` memories and
        `namespaces` namespaces, times `headroom`, with names for `input_names` symbols
        first seen in the input (INPUT_NAMES if None), and the integer table for
        `integers` (Sizes.integers): its atoms and its 4 namespaces.

        Orthogonal codes: mem = 2 x the power of two above (program cells + headroom x
        attractors + 1), ns = names x the power of two above (headroom x namespaces + 2,
        + 4 with an integer table).
        Random codes: 16 units per program cell (flashed) and 32 per run-time memory
        (the store-erase rule's exact range), times `headroom`, in multiples of 256."""
        if codes not in CODES:
            raise ValueError(f"unknown codes {codes!r}; expected one of {', '.join(CODES)}")
        if input_names is None:
            input_names = INPUT_NAMES
        cells = _memory_cells(image, integers)
        names = name_blocks(image, input_names, integers)
        tables = len(TABLES) if integer_table(image, integers) else 0
        ortho_ns = names * _pow2(headroom * namespaces + 2 + tables)
        if codes == "orthogonal":
            mem = 2 * _pow2(cells + headroom * attractors + 1)
            return cls(
                mem=mem, ns=ortho_ns, codes=codes, input_names=input_names, integers=integers
            )
        table = integer_table(image, integers)
        cells = len(image.cells) + 64 + (len(table.names) if table else 0)

        def size(n: float) -> int:
            return max(1024, int(-(-n * headroom // 256) * 256))

        mem = size(16 * cells + 32 * attractors)
        if codes == "mixed":
            return cls(
                mem=mem, ns=ortho_ns, codes=codes, input_names=input_names, integers=integers
            )
        return cls(mem=mem, ns=size(16 * cells + 32 * namespaces), codes=codes, integers=integers)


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
    primitives (after `build`, which adds the interpreter's atoms to the image, and the
    extensions' if the machine has them)."""
    extended = all(p in image.atoms for p in EXTENSION_PRIMITIVES)
    prims = [p for p in PRIMITIVES if extended or p not in EXTENSION_PRIMITIVES]
    return [*image.cells, *[f"p:{p}" for p in prims]]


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
    integers: IntegerTable | None = None
    named: list[str] = field(default_factory=list)  # the lexicon's symbols with a block


def _plan(image: Image, sizes: Sizes, spare_symbols: int) -> _Plan:
    """Add the atoms the interpreter needs to the image; choose every region's size."""
    for constant in ("true", "false"):
        image.atom(constant, constant)  # primitives answer with these atoms
    image.atom(REPL_MARKER, "marker")
    prims = _primitives(image, sizes.integers)
    extended = extension_vocabulary() if extensions_used(image, sizes.integers) else []
    for name in [*vocabulary(), *extended]:
        if name not in ("NIL", "true", "false", REPL_MARKER):
            # Every symbol the interpreter knows has its atom, so reading it at run time
            # finds the atom (and its context mask) instead of making a new one.
            image.atom(name)
    table = integer_table(image, sizes.integers)
    for name in table.names if table else ():
        image.atom(name, "number")  # every integer of the table has its atom
    asm = assembly()
    # The symbols a binding can be made under (each has a block of the namespace
    # registers), and the lexicon's code book: those and the extensions' names, which the
    # interpreter's tables name whether the machine has the extensions or not.
    named = lexicon_of(image)
    lexicon = [*named, *(s for s in extension_vocabulary() if s not in named)]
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
        sizes,
        lexicon,
        region_sizes,
        names,
        list(image.cells),
        [f"p:{p}" for p in prims],
        table,
        named,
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
    for s in [*plan.named, PARENT]:
        net.add_symbol("bctx", s)
    for s in [*plan.cells, *plan.prim_cells]:
        net.add_symbol("mem", s)
    net.add_symbol("ns", GLOBAL_NS)
    for s in TABLES if plan.integers else ():
        net.add_symbol("ns", s)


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
    atoms += [(p, p[2:]) for p in plan.prim_cells]
    net.flash_symbols("mem_lex", [n for n, _ in atoms], [s for _, s in atoms])
    interned = [(s, image.atoms[s]) for s in plan.lexicon if s in image.atoms]
    net.flash_symbols("lex_mem", [s for s, _ in interned], [c for _, c in interned])
    net.flash_symbols("lex_bctx", plan.named, plan.named)
    # The global namespace binds each primitive's name to it, and knows that it does:
    # each binding's key (the namespace under the name's mask) maps to itself in nschk.
    names = [p[2:] for p in plan.prim_cells]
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
    if plan.integers is not None:
        _flash_integers(net, plan.integers, image)


def _bind(net: Any, namespace: str, pairs: list[tuple[str, str]]) -> None:
    """Flash bindings name -> value cell in `namespace`, and their keys (as lookups
    that check a binding exists expect: the key maps to itself, masked)."""
    names = [n for n, _ in pairs]
    net.flash_symbols(
        "ns_val",
        [namespace] * len(pairs),
        [v for _, v in pairs],
        context_region="bctx",
        contexts=names,
    )
    net.flash_symbols(
        "ns_chk",
        [namespace] * len(pairs),
        [namespace] * len(pairs),
        context_region="bctx",
        contexts=names,
        mask_targets=True,
        target_scale=0.9999,
    )


def _flash_integers(net: Any, table: IntegerTable, image: Image) -> None:
    """The integer table: the global namespace links to each of TABLES under its name in
    TABLE_LINKS (and binds TABLE_LINKS[0], so arithmetic can tell there is a table);
    #sign binds each integer to true, NIL or false (positive, zero, negative), #succ to
    the next integer, #pred to the one before, #down to the next one towards zero."""
    net.flash_symbols("ns_auto", list(TABLES), list(TABLES))
    net.flash_symbols(
        "ns_up",
        [GLOBAL_NS] * len(TABLES),
        list(TABLES),
        context_region="bctx",
        contexts=list(TABLE_LINKS),
    )
    net.flash_symbols(
        "ns_chk",
        [GLOBAL_NS],
        [GLOBAL_NS],
        context_region="bctx",
        contexts=[TABLE_LINKS[0]],
        mask_targets=True,
        target_scale=0.9999,
    )
    cell = {n: image.atoms[str(n)] for n in range(table.low, table.high + 1)}
    signs = {1: image.atoms["true"], 0: "NIL", -1: image.atoms["false"]}
    entries = table.entries()
    sign, succ, pred, down = (
        [(name, signs[(n > 0) - (n < 0)]) for name, n in entries],
        [(name, cell[n + 1]) for name, n in entries if n < table.high],
        [(name, cell[n - 1]) for name, n in entries if n > table.low],
        [(name, cell[n - 1 if n > 0 else n + 1]) for name, n in entries if n != 0],
    )
    for namespace, pairs in zip(TABLES, (sign, succ, pred, down)):
        _bind(net, namespace, pairs)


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
    representation: str = "spectral",
) -> Built:
    """Build the machine for `image`, starting at controller state `start` (main: run
    the program list in mem = program_cell; repl/0: read-eval-print input), with room in
    the lexicon for `spare_symbols` symbols first seen in the input, in `layout`
    (unified or separated, see the module's docstring). A program with more cells than
    orthogonal `sizes` hold raises neuroceril_cpp.CapacityError.

    The network summarises its events as they happen, from each clear and from the
    program's print of BEGIN (the window the metrics count), with the lifespans of
    mem's attractors; `record_events` also keeps every event in a log (Network.events,
    and summaries from any timestep), which a long run fills with millions.

    `representation` is the engine's weights on the same codes (neuroceril_cpp.Network):
    spectral (the default: spectral between orthogonal- and Hadamard-code regions),
    lowrank or dense; the emulated backend has no weights and ignores it. Dense weights
    cost rows x columns floats a connection: gigabytes at the default sizes."""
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
    if representation not in REPRESENTATIONS:
        valid = ", ".join(REPRESENTATIONS)
        raise ValueError(f"unknown representation {representation!r}; expected one of {valid}")
    net = nc.Network(seed, symbolic=symbolic, representation=representation)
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
