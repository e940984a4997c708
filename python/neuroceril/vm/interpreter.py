"""The LISP interpreter as microcode, and the machine layout it runs on.

`layout()` returns the machine's regions and connections (:mod:`neuroceril.vm.layout`);
`microcode()` returns the interpreter's routines, which the modules of
:mod:`neuroceril.vm.routines` write with the helpers of :mod:`neuroceril.vm.coder`. The
names the interpreter knows -- special forms, primitives, types, errors, the printer's
tokens, and `vocabulary()` of them all -- are :mod:`neuroceril.vm.language`'s.

This module puts the parts together and exports what the builder, the machine and the
checker take from the interpreter, so that they import it from one place.
"""

from __future__ import annotations

from .coder import DEREF, Coder, cp
from .language import (
    ARITHMETIC,
    BEGIN,
    CLASS_NAMES,
    ERRORS,
    EXTENSION_PRIMITIVES,
    GLOBAL_NS,
    NAME_TYPES,
    OPAQUE,
    PARENT,
    PRIMITIVES,
    PUNCTUATION,
    REPL_MARKER,
    SPECIAL_FORMS,
    TABLE_LINKS,
    TYPES,
    extension_vocabulary,
    vocabulary,
)
from .layout import (
    COPIES,
    EXCEPTION_SLOTS,
    FRAME_SLOTS,
    MEM_SPACE,
    NS_SPACE,
    ConnDecl,
    Layout,
    layout,
)
from .micro import Microcode
from .routines.arithmetic import arithmetic
from .routines.attributes import attributes
from .routines.classes import classes, find
from .routines.evaluator import apply, body, evaluate, main
from .routines.exceptions import exceptions
from .routines.forms import other_forms, special_forms
from .routines.loops import loops
from .routines.ordered import ordered_hashes
from .routines.primitives import cons, hashes, primitives, printer
from .routines.reader import reader

__all__ = [
    "Layout",
    "ConnDecl",
    "layout",
    "microcode",
    "vocabulary",
    "Coder",
    "cp",
    "DEREF",
    "SPECIAL_FORMS",
    "PRIMITIVES",
    "TYPES",
    "NAME_TYPES",
    "CLASS_NAMES",
    "OPAQUE",
    "PUNCTUATION",
    "ERRORS",
    "BEGIN",
    "REPL_MARKER",
    "MEM_SPACE",
    "NS_SPACE",
    "FRAME_SLOTS",
    "EXCEPTION_SLOTS",
    "COPIES",
    "PARENT",
    "ARITHMETIC",
    "TABLE_LINKS",
    "GLOBAL_NS",
    "EXTENSION_PRIMITIVES",
    "extension_vocabulary",
]


def microcode() -> Microcode:
    """The interpreter's routines: main, eval, body, lookup, special forms, primitives.

    Takes nothing; returns a fresh :class:`Microcode` (``.assemble()`` makes the
    controller's tables). The order of the groups below is part of the machine: it
    numbers the controller states and the gates, so it must not change: groups added
    later (the extensions of docs/machine-extensions.md) come after the first ones."""
    m = Microcode()
    k = Coder(m)
    main(m, k)
    evaluate(m, k)
    body(m, k)
    special_forms(m, k)
    apply(m, k)
    primitives(m, k)
    printer(m, k)
    cons(m, k)
    exceptions(m, k)
    loops(m, k)
    find(m, k)
    classes(m, k)
    attributes(m, k)
    hashes(m, k)
    other_forms(m, k)
    reader(m, k)
    arithmetic(m, k)
    ordered_hashes(m, k)
    return m
