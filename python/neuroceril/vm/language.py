"""The language the interpreter implements: the names it knows.

Its special forms, primitives, the types of its values, the errors it raises, the names
the class system binds and the tokens its printer writes; `vocabulary()` takes nothing
and returns all of them as the symbols the machine's lexicon must hold. No microcode
here: the routines (:mod:`neuroceril.vm.routines`), the builder's code books
(:mod:`neuroceril.vm.build`) and the static checker (:mod:`neuroceril.vm.syntax`) read
these tables.

The language is one dialect for our programs and the authors' NeuroLISP and NeuroCERIL
programs (the README's table lists where they differed and what this machine does).
"""

from __future__ import annotations

TYPES = (
    "cons",
    "symbol",
    "number",
    "string",
    "nil",
    "true",
    "false",
    "closure",
    "prim",
    "object",
    "class",
    "marker",
    "ctor",  # an init written (defun init (self ...) ...): its parameters become attributes
    "hash",  # NeuroLISP's hash tables
)
REPL_MARKER = "<repl>"  # the "try form" of the REPL's own handler
SPECIAL_FORMS = (
    "quote",
    "if",
    "progn",
    "lambda",
    "defun",
    "let",
    "var",
    "setq",
    "and",
    "or",
    "cond",
    "try",
    "raise",
    "loop",
    "dolist",
    "defclass",
    "new",
    "send",
    "super",
    "label",
    "repl",
)
PRIMITIVES = (
    "car",
    "cdr",
    "caar",
    "cdar",
    "cadr",
    "cddr",
    "caddr",
    "cdddr",
    "cadddr",
    "cons",
    "list",
    "eq",
    "atom",
    "listp",
    "not",
    "print",
    "eval",
    "longer?",
    "get_attr",
    "set_attr",
    "has_attr",
    "type",
    "instance_of",
    "read",
    "type-of",
    "chain",
    "makehash",
    "sethash",
    "gethash",
    "checkhash",
    "remhash",
    "halt",
)
# Kinds of value that can name an attribute, a hash key or a binding.
NAME_TYPES = ("symbol", "number", "string", "nil", "true", "false")
# Names the class system binds in namespaces (self and init are also written by
# programs; the ^ names cannot be read, so programs never meet them).
CLASS_NAMES = ("self", "init", "^self", "^name", "^method", "^class")
PARENT = "^parent"
# What the printer writes for values that have no text (the authors' printer's names).
OPAQUE = {
    "closure": "#FUNCTION",
    "ctor": "#FUNCTION",
    "object": "#OBJECT",
    "class": "#CLASS",
    "hash": "#HASH",
}
PUNCTUATION = ("(", ")", ".", "<nl>", "<repl>", "<begin>", *sorted(set(OPAQUE.values())))
# A program prints <begin> to start the measured part of its run (after its setup).
BEGIN = "<begin>"
ERRORS = (
    "error:unbound-variable",
    "error:not-a-function",
    "error:raise",
    "error:not-a-class",
    "error:unknown-method",
    "error:unknown-attribute",
    "error:no-super",
    "error:unexpected-close",
    "error:reserved-name",
    "error:not-an-object",
    "error:not-a-hash",
    "error:bad-defclass",
    "error:bad-name",
    "error:too-many-arguments",
)


def vocabulary() -> list[str]:
    """Symbols the interpreter itself needs in the lexicon."""
    return [
        *SPECIAL_FORMS,
        *PRIMITIVES,
        *PUNCTUATION,
        *ERRORS,
        *CLASS_NAMES,
        *TYPES,
        "NIL",
        "true",
        "false",
    ]
