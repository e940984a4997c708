"""The machine layout: its regions (registers) and the connections between them.

`layout()` takes nothing and returns a :class:`Layout`: region name -> role, and the
connections as :class:`ConnDecl` (name, source regions, target, kind). Region sizes are
the builder's (:mod:`neuroceril.vm.build`). Conventions (registers are regions):

* ``mem`` -- the working pointer: the expression being evaluated on entry to `eval`,
  its value on return. Only ``mem`` can be dereferenced (car/cdr, type, symbol).
  ``ex``, ``val``, ``tmp`` are registers of the same pattern space (copies are fixed
  one-to-one fibres).
* ``env`` -- the current namespace; ``ns`` the namespace cursor of lookups and
  definitions, ``nschk`` its check register, ``nns`` a namespace being built.
* ``lex`` -- a symbol; ``type``, ``cmp`` -- what branches read; ``mctx`` / ``bctx`` --
  context masks (car/cdr in mem, one mask per variable name in namespace space).
* ``stk`` -- the runtime stack pointer; frames associate its position with a saved
  register (connections ``stk_<reg>``); ``ret`` holds a continuation (a controller state).
* ``estk`` -- the exception stack pointer; a try's frame saves ``EXCEPTION_SLOTS``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

MEM_SPACE = ("mem", "ex", "val", "tmp")
NS_SPACE = ("ns", "env", "nns")
# nschk holds a binding's key -- the namespace pattern masked by the variable's context
# -- with zeros off the mask, so it is a graded (tanh) register of namespace size.
FRAME_SLOTS = ("ret", "ex", "val", "tmp", "env", "nns", "lex")
EXCEPTION_SLOTS = ("stk", "env", "ex")


COPIES = (
    ("mem", "ex"),
    ("ex", "mem"),
    ("mem", "val"),
    ("val", "mem"),
    ("mem", "tmp"),
    ("tmp", "mem"),
    ("tmp", "val"),
    ("env", "ns"),
    ("env", "nschk"),
    ("ns", "env"),
    ("ns", "nschk"),
    ("nns", "ns"),
    ("nns", "nschk"),
    ("nns", "env"),
    ("ns", "nns"),
)


@dataclass(frozen=True)
class ConnDecl:
    """A connection: its name, the regions it reads, the one it writes, and its kind
    (hetero, auto, copy or compare)."""

    name: str
    sources: tuple[str, ...]
    target: str
    kind: str = "hetero"


@dataclass
class Layout:
    """Regions (name -> role) and connections of the machine."""

    regions: dict[str, str] = field(default_factory=dict)
    connections: list[ConnDecl] = field(default_factory=list)


def layout() -> Layout:
    """The machine's regions and connections (sizes are chosen by the builder)."""
    lay = Layout()
    for name, role in [
        ("ctrl", "control"),
        ("ret", "control"),
        ("gates", "gates"),
        ("lex", "lexicon"),
        ("type", "tag"),
        ("cmp", "tag"),
        ("stk", "stack"),
        ("estk", "stack"),
        ("mctx", "mem_context"),
        ("bctx", "ns_context"),
    ]:
        lay.regions[name] = role
    for name in MEM_SPACE:
        lay.regions[name] = "mem"
    for name in NS_SPACE:
        lay.regions[name] = "ns"
    lay.regions["nschk"] = "key"
    c = lay.connections.append
    c(ConnDecl("ctrl_next", ("ctrl",), "ctrl"))
    c(ConnDecl("ret_ctrl", ("ret",), "ctrl", "copy"))
    c(ConnDecl("readout", ("ctrl",), "gates"))
    c(ConnDecl("mem_auto", ("mem",), "mem", "auto"))
    c(ConnDecl("ns_auto", ("ns",), "ns", "auto"))
    c(ConnDecl("lex_auto", ("lex",), "lex", "auto"))
    c(ConnDecl("type_auto", ("type",), "type", "auto"))
    c(ConnDecl("mem_mem", ("mem",), "mem"))
    c(ConnDecl("mem_type", ("mem",), "type"))
    c(ConnDecl("mem_lex", ("mem",), "lex"))
    c(ConnDecl("lex_mem", ("lex",), "mem"))
    c(ConnDecl("mem_ns", ("mem",), "ns"))
    c(ConnDecl("lex_bctx", ("lex",), "bctx"))
    for a, b in COPIES:
        c(ConnDecl(f"{a}>{b}", (a,), b, "copy"))
    c(ConnDecl("ns_val", ("ns",), "mem"))
    c(ConnDecl("ns_chk", ("ns",), "nschk"))
    c(ConnDecl("ns_up", ("ns",), "ns"))
    c(ConnDecl("ns_match", ("ns", "nschk"), "cmp", "compare"))
    c(ConnDecl("mem_match", ("mem", "val"), "cmp", "compare"))
    c(ConnDecl("lex_same", ("lex",), "cmp", "compare"))
    c(ConnDecl("stk_push", ("stk",), "stk"))
    c(ConnDecl("stk_pop", ("stk",), "stk"))
    for slot in FRAME_SLOTS:
        c(ConnDecl(f"stk_{slot}", ("stk",), slot))
    c(ConnDecl("estk_push", ("estk",), "estk"))
    c(ConnDecl("estk_pop", ("estk",), "estk"))
    for slot in EXCEPTION_SLOTS:
        c(ConnDecl(f"estk_{slot}", ("estk",), slot))
    return lay
