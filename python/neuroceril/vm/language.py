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
# Types the extensions added (docs/machine-extensions.md): a hash table that keeps its
# keys in insertion order (hashkeys). A routine with a step per type (the printer,
# type-of) sends these to steps added after the first groups, so that the controller's
# states keep their numbers.
LATER_TYPES = ("ordered-hash",)
TYPES = (*TYPES, *LATER_TYPES)
REPL_MARKER = "<repl>"  # the "try form" of the REPL's own handler
GLOBAL_NS = "G"  # the global namespace's symbol in the namespace registers' code book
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
# The extensions for programs that plan (docs/machine-extensions.md): arithmetic on the
# machine's table of integers, and hash tables whose keys can be listed. A machine has
# them when its program writes one of their names (or its Sizes give integers):
# `extension_vocabulary` joins its lexicon then, so other programs' machines stay as they
# were (neuroceril.vm.build.extensions_used).
ARITHMETIC = ("+", "-", "<", "<=")
EXTENSION_PRIMITIVES = (*ARITHMETIC, "makeorderedhash", "hashkeys")
PRIMITIVES = (*PRIMITIVES, *EXTENSION_PRIMITIVES)
# The builder's integer table (neuroceril.vm.build.integer_table) is four namespaces that
# bind each integer's name: #sign (n -> true, NIL or false as n > 0, = 0, < 0; which
# names are integers), #succ (n -> n + 1), #pred (n -> n - 1) and #down (n -> the next
# integer towards 0; 0 binds nothing there). The global namespace links to each, and an
# ordered hash's namespace to the two rings of its keys (key -> the next key, the one
# before). The links are labelled with the class system's hidden names, which it never
# links under from these namespaces nor looks up in them (new names would cost every
# machine a block of its namespace registers); the global namespace binds SIGN_LINK, so
# arithmetic can tell that the machine has a table.
SIGN_LINK = "^name"
SUCC_LINK = "^class"
PRED_LINK = "^method"
DOWN_LINK = "^self"
TABLE_LINKS = (SIGN_LINK, SUCC_LINK, PRED_LINK, DOWN_LINK)
NEXT_LINK, PREV_LINK = SUCC_LINK, PRED_LINK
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
    "ordered-hash": "#HASH",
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
    "error:not-a-list",  # c[ad]+r of an argument that is neither a list nor NIL
)
EXTENSION_ERRORS = (
    "error:not-an-integer",  # an argument of arithmetic that is no integer of the table
    "error:out-of-range",  # a result of arithmetic past the table's integers
    "error:not-an-ordered-hash",  # hashkeys of a table made by makehash
)
ERRORS = (*ERRORS, *EXTENSION_ERRORS)


def vocabulary() -> list[str]:
    """Symbols the interpreter itself needs in the lexicon (without the extensions')."""
    return [
        *SPECIAL_FORMS,
        *(p for p in PRIMITIVES if p not in EXTENSION_PRIMITIVES),
        *PUNCTUATION,
        *(e for e in ERRORS if e not in EXTENSION_ERRORS),
        *CLASS_NAMES,
        *(t for t in TYPES if t not in LATER_TYPES),
        "NIL",
        "true",
        "false",
    ]


def extension_vocabulary() -> list[str]:
    """Symbols the extensions need in the lexicon of a machine that has them (the
    lexicon's code book holds them always: the interpreter's tables name them)."""
    return [*EXTENSION_PRIMITIVES, *EXTENSION_ERRORS, *LATER_TYPES]
