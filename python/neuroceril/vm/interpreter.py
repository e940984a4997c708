"""The LISP interpreter as microcode, and the machine layout it runs on.

`layout()` names the regions and connections; `microcode()` returns the interpreter's
routines. Conventions (registers are regions):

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

Calls: ``call(r, target, save)`` pushes a frame holding the continuation and the saved
registers, jumps, and on return restores them and pops. The callee returns with
``give_back(r)``. A jump to `eval` is a tail call: it reuses the current frame.

The language is one dialect for our programs and the authors' NeuroLISP and NeuroCERIL
programs (the README's table lists where they differed and what this machine does).
Namespaces are born in ``nns`` only: noise draws a region's own new ids, so a namespace
made in another register could share an id with one made in nns.
Objects: an object's namespace sits under its class's, which sits under its parent
class's (a root class's under the namespace it is defined in); ``^self`` and ``^name``
name a class in its namespace, ``^method`` the running method in a call's, ``^class`` an
object's class once `chain` has given its namespace another parent.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .micro import Microcode, Op, Routine, act, bias, conv, learn, noise, prt, read, stash

__all__ = [
    "Layout",
    "layout",
    "microcode",
    "SPECIAL_FORMS",
    "PRIMITIVES",
    "TYPES",
    "MEM_SPACE",
    "NS_SPACE",
    "FRAME_SLOTS",
    "PARENT",
]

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
MEM_SPACE = ("mem", "ex", "val", "tmp")
NS_SPACE = ("ns", "env", "nns")
# nschk holds a binding's key -- the namespace pattern masked by the variable's context
# -- with zeros off the mask, so it is a graded (tanh) register of namespace size.
FRAME_SLOTS = ("ret", "ex", "val", "tmp", "env", "nns", "lex")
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


# -- macros ---------------------------------------------------------------------------
def cp(a: str, b: str) -> Op:
    """Copy register a into register b."""
    return act(f"{a}>{b}")


DEREF = (act("mem_mem", "mctx"), conv("mem_auto"))


class Coder:
    """Emits steps into routines; makes fresh labels for call continuations."""

    def __init__(self, m: Microcode) -> None:
        self.m = m
        self.count = 0

    def fresh(self, stem: str) -> str:
        self.count += 1
        return f"{stem}_{self.count}"

    def walk(self, r: Routine, path: str, *first: Op, last: tuple[Op, ...] = ()) -> None:
        """Dereference mem along `path` (a string of 'a' = car, 'd' = cdr). The first
        step runs `first` too (e.g. the copy that brings the list into mem); the final
        dereference step runs `last`, which must not read mem (it still holds the
        previous cell when that step begins)."""
        ctx = {"a": "car", "d": "cdr"}
        r.step(*first, bias("mctx", ctx[path[0]]))
        for i in range(len(path)):
            ops = list(DEREF)
            if i + 1 < len(path):
                ops.append(bias("mctx", ctx[path[i + 1]]))
            else:
                ops.extend(last)
            r.step(*ops)

    def call(self, r: Routine, target: str, save: tuple[str, ...] = (), *after: Op) -> None:
        """Call `target` (it returns with give_back); restore `save` and pop in the
        continuation step, which also runs `after`."""
        cont = self.fresh("k")
        if "env" not in save:
            save = (*save, "env")
        r.step(act("stk_push"), bias("ret", f"->{r.name}.{cont}"))
        r.jump(target, learn("stk_ret"), *[learn(f"stk_{s}") for s in save])
        r.label(cont)
        r.step(*[act(f"stk_{s}") for s in save], act("stk_pop"), *after)

    @staticmethod
    def give_back(r: Routine, *ops: Op) -> None:
        """Return to the continuation saved in the current frame (2 steps)."""
        r.step(*ops, act("stk_ret"))
        r.ret()

    @staticmethod
    def constant(r: Routine, symbol: str, *ops: Op, last: tuple[Op, ...] = ()) -> None:
        """mem <- the atom cell of `symbol` (2 steps)."""
        r.step(*ops, bias("lex", symbol))
        r.step(act("lex_mem"), conv("mem_auto"), *last)

    @staticmethod
    def define(
        r: Routine, space: str | None = "env", *first: Op, last: tuple[Op, ...] = ()
    ) -> None:
        """Bind lex -> mem in the namespace held by `space` (env or nns; None: the one
        already in ns): the value, and the binding's key (which lookups retrieve and
        match to know it exists). 3 steps."""
        r.step(*first, act("lex_bctx"), *([cp(space, "ns")] if space else []))
        r.step(learn("ns_val", "bctx"), act(f"{space or 'ns'}>nschk", "bctx"))
        r.step(learn("ns_chk", "bctx"), *last)

    @staticmethod
    def error(r: Routine, name: str) -> None:
        """Raise the error `name`: unwind to the innermost try (or halt, uncaught)."""
        r.jump("unwind", bias("lex", name))

    def chain_search(self, r: Routine, found: str, missing: str, retrieve: bool = True) -> None:
        """Walk the namespace chain from ns for the name whose mask is in bctx: continue
        at `found` (mem = the value, if `retrieve`; ns = where it is bound) or at
        `missing` when no namespace up the chain binds it."""
        again, up, climb = self.fresh("try"), self.fresh("up"), self.fresh("climb")
        r.label(again)
        value = (act("ns_val", "bctx"), conv("mem_auto")) if retrieve else ()
        r.step(*value, act("ns_chk", "bctx"))
        r.step(act("ns_match", "bctx"))
        r.branch("cmp", {"true": found}, up)
        r.label(up)
        r.step(bias("bctx", PARENT))
        r.step(act("ns_chk", "bctx"))
        r.step(act("ns_match", "bctx"))
        r.branch("cmp", {"true": climb}, missing)
        r.label(climb)
        r.jump(again, act("ns_up", "bctx"), act("lex_bctx"), conv("ns_auto"))

    def new_namespace(self, r: Routine, parent: str, *first: Op) -> None:
        """nns <- a fresh namespace whose parent is the namespace in `parent` (ns-space
        register, not nns). 4 steps; leaves ns = nns."""
        r.step(*first, noise("nns"), *([cp(parent, "ns")] if parent != "ns" else []))
        r.step(stash("ns"), cp("nns", "ns"), bias("bctx", PARENT))
        r.step(act("ns>nschk", "bctx"), learn("ns_auto"), learn("ns_up", "bctx", tgt_stash=True))
        r.step(learn("ns_chk", "bctx"))


# -- the interpreter --------------------------------------------------------------------
def microcode() -> Microcode:
    """The interpreter's routines: main, eval, body, lookup, special forms, primitives."""
    m = Microcode()
    k = Coder(m)
    _main(m, k)
    _eval(m, k)
    _body(m, k)
    _special_forms(m, k)
    _apply(m, k)
    _primitives(m, k)
    _printer(m, k)
    _cons(m, k)
    _exceptions(m, k)
    _loops(m, k)
    _find(m, k)
    _classes(m, k)
    _attributes(m, k)
    _hashes(m, k)
    _other_forms(m, k)
    _reader(m, k)
    return m


def _main(m: Microcode, k: Coder) -> None:
    # mem = the program: a list of top-level expressions, evaluated in turn.
    r = m.routine("main")
    r.label("loop")
    r.step(act("mem_type"), cp("mem", "ex"), bias("mctx", "car"))
    r.branch("type", {"nil": "done"}, "one")
    r.label("one")
    r.step(*DEREF)
    k.call(r, "eval", ("ex",), bias("mctx", "cdr"))
    r.step(cp("ex", "mem"))
    r.jump("loop", *DEREF)
    r.label("done")
    r.halt()


def _eval(m: Microcode, k: Coder) -> None:
    r = m.routine("eval")
    r.step(act("mem_type"), cp("mem", "ex"), bias("mctx", "car"))
    r.branch("type", {"symbol": "sym", "cons": "cons"}, "self")
    r.label("self")
    k.give_back(r)
    # A symbol: look its value up through the namespace chain.
    r.label("sym")
    r.step(act("mem_lex"), conv("lex_auto"))
    r.jump("lookup.start")
    # A list: special form, or function application.
    r.label("cons")
    r.step(*DEREF)
    r.step(act("mem_type"))
    r.branch("type", {"symbol": "head"}, "apply.start")
    r.label("head")
    r.step(act("mem_lex"), conv("lex_auto"))
    r.branch("lex", {f: f"form_{f}.start" for f in SPECIAL_FORMS}, "apply.start")

    # lookup: lex = variable, env = namespace -> mem = value (returns to eval's caller)
    lk = m.routine("lookup")
    lk.label("start")
    lk.step(act("lex_bctx"), cp("env", "ns"))
    k.chain_search(lk, "found", "unbound")
    lk.label("found")
    k.give_back(lk)
    lk.label("unbound")
    k.error(lk, "error:unbound-variable")


def _body(m: Microcode, k: Coder) -> None:
    # mem = a list of expressions: evaluate each, give back the last value (NIL if none).
    r = m.routine("body")
    r.label("loop")
    r.step(act("mem_type"), cp("mem", "ex"), bias("mctx", "cdr"))
    r.branch("type", {"nil": "empty"}, "more")
    r.label("empty")
    k.give_back(r)
    r.label("more")
    r.step(*DEREF)
    r.step(act("mem_type"))
    r.branch("type", {"nil": "last"}, "notlast")
    r.label("last")
    k.walk(r, "a", cp("ex", "mem"))
    r.jump("eval")
    r.label("notlast")
    k.walk(r, "a", cp("ex", "mem"))
    k.call(r, "eval", ("ex",), bias("mctx", "cdr"))
    r.step(cp("ex", "mem"))
    r.jump("loop", *DEREF)


def _pairs_first(k: Coder, r: Routine, one: str, none: str) -> None:
    """Start a loop over the (name expr ...) pairs after the head of the form in ex:
    continue at `one` with mem = the first name and ex = the pairs, or at `none` if
    there are none."""
    k.walk(r, "d", cp("ex", "mem"))
    r.step(act("mem_type"), cp("mem", "ex"), bias("mctx", "car"))
    r.branch("type", {"nil": none}, one, *DEREF)


def _pair_value(k: Coder, r: Routine) -> None:
    """mem = a name, ex = the pairs from it on -> lex = the name, mem = its expression
    (NIL when the pair has none). 3 steps."""
    r.step(act("mem_lex"), cp("ex", "mem"), bias("mctx", "cdr"))
    r.step(*DEREF, conv("lex_auto"), bias("mctx", "car"))
    r.step(*DEREF)


def _pairs_next(k: Coder, r: Routine, one: str, done: str) -> None:
    """mem = the pairs from the one just done on (mctx = cdr, set by the step before):
    continue at `one` with the next pair as _pairs_first does, or at `done`."""
    r.step(*DEREF)
    r.step(*DEREF)
    r.step(act("mem_type"), cp("mem", "ex"), bias("mctx", "car"))
    r.branch("type", {"nil": done}, one, *DEREF)


def _special_forms(m: Microcode, k: Coder) -> None:
    """The special forms, in groups."""
    _quote_if_progn(m, k)
    _closures(m, k)
    _bindings(m, k)
    _logic(m, k)


def _quote_if_progn(m: Microcode, k: Coder) -> None:
    """Forms quote, if and progn: choosing what to evaluate next."""
    # Each starts with ex = the whole form, env = the environment.
    r = m.routine("form_quote")
    r.label("start")
    k.walk(r, "da", cp("ex", "mem"), last=(act("stk_ret"),))
    r.ret()

    r = m.routine("form_if")
    r.label("start")
    k.walk(r, "da", cp("ex", "mem"))
    k.call(r, "eval", ("ex",), act("mem_type"))
    r.branch("type", {"nil": "else", "false": "else"}, "then")
    r.label("then")
    k.walk(r, "dda", cp("ex", "mem"))
    r.jump("eval")
    r.label("else")
    k.walk(r, "ddd", cp("ex", "mem"))
    r.step(act("mem_type"))
    r.branch("type", {"nil": "none"}, "some")
    r.label("none")
    k.give_back(r)  # mem = NIL
    r.label("some")
    r.step(bias("mctx", "car"))
    r.step(*DEREF)
    r.jump("eval")

    r = m.routine("form_progn")
    r.label("start")
    k.walk(r, "d", cp("ex", "mem"))
    r.jump("body")


def _closures(m: Microcode, k: Coder) -> None:
    """Forms lambda and defun, and the cells that hold a function (closure or ctor)."""
    # (lambda params body...) -> a closure: car -> (params . body), ns -> env
    r = m.routine("form_lambda")
    r.label("start")
    k.walk(r, "d", cp("ex", "mem"))
    r.jump("make_closure.start")
    # make_closure / make_ctor: mem = (params . body) -> a function cell of that type.
    for name, kind in (("make_closure", "closure"), ("make_ctor", "ctor")):
        c = m.routine(name)
        c.label("start")
        c.step(stash("mem"), noise("mem"), bias("type", kind), bias("mctx", "car"), cp("env", "ns"))
        c.step(
            learn("mem_auto"),
            learn("mem_type"),
            learn("mem_mem", "mctx", tgt_stash=True),
            learn("mem_ns"),
            act("stk_ret"),
        )
        c.ret()

    # (defun name params body...) binds name to a closure in env
    r = m.routine("form_defun")
    r.label("start")
    k.walk(r, "d", cp("ex", "mem"))  # mem = (name params . body)
    r.step(cp("mem", "val"), bias("mctx", "cdr"))
    r.step(*DEREF)  # mem = (params . body)
    k.call(r, "make_closure.start", ("val",))
    k.walk(r, "a", cp("val", "mem"), cp("mem", "tmp"))
    r.step(act("mem_lex"), conv("lex_auto"), cp("tmp", "mem"))
    # A function named like a special form could never be called: refuse it.
    r.branch("lex", {f: "reserved" for f in SPECIAL_FORMS}, "named")
    r.label("reserved")
    k.error(r, "error:reserved-name")
    r.label("named")
    k.define(r)
    k.give_back(r)


def _bindings(m: Microcode, k: Coder) -> None:
    """Forms var, setq and let: binding names in namespaces."""
    # (var name expr name expr ...) defines each name in the current namespace, in
    # turn; (var name) binds NIL. The value is the last one.
    r = m.routine("form_var")
    r.label("start")
    _pairs_first(k, r, "pair", "none")
    r.label("pair")  # mem = a name, ex = the pairs from it on
    _pair_value(k, r)
    k.call(r, "eval", ("ex", "lex"))
    k.define(r, "env", last=(cp("mem", "tmp"), cp("ex", "mem"), bias("mctx", "cdr")))
    _pairs_next(k, r, "pair", "done")
    r.label("done")
    k.give_back(r, cp("tmp", "mem"))
    r.label("none")
    k.constant(r, "NIL", last=(act("stk_ret"),))
    r.ret()

    # (setq name expr ...) rebinds the nearest binding of each name; a name bound
    # nowhere is bound in the global namespace (the root of the chain), as the authors'
    # machines do. The value is the last one.
    r = m.routine("form_setq")
    r.label("start")
    _pairs_first(k, r, "pair", "none")
    r.label("pair")
    _pair_value(k, r)
    k.call(r, "eval", ("ex", "lex"))
    r.step(act("lex_bctx"), cp("env", "ns"), cp("mem", "tmp"))
    k.chain_search(r, "here", "nowhere", retrieve=False)
    r.label("here")
    r.jump("next", learn("ns_val", "bctx"), cp("ex", "mem"), bias("mctx", "cdr"))
    r.label("nowhere")  # ns = the root: the search climbed as far as it could
    k.define(r, None, last=(cp("ex", "mem"), bias("mctx", "cdr")))
    r.label("next")
    _pairs_next(k, r, "pair", "done")
    r.label("done")
    k.give_back(r, cp("tmp", "mem"))
    r.label("none")
    k.constant(r, "NIL", last=(act("stk_ret"),))
    r.ret()

    # (let ((v e) ...) body...): sequential bindings in a new namespace (like let*)
    r = m.routine("form_let")
    r.label("start")
    k.call(r, "let_inner", ("env",))
    k.give_back(r)
    r = m.routine("let_inner")
    k.new_namespace(r, "env")
    k.walk(r, "da", cp("ex", "mem"), cp("nns", "env"))
    r.label("loop")
    r.step(act("mem_type"), cp("mem", "val"), bias("mctx", "car"))
    r.branch("type", {"nil": "run_body"}, "one")
    r.label("one")
    r.step(*DEREF)  # mem = (v e)
    k.walk(r, "a", cp("mem", "tmp"))  # mem = v
    r.step(act("mem_lex"), cp("tmp", "mem"), bias("mctx", "cdr"))
    r.step(*DEREF, conv("lex_auto"), bias("mctx", "car"))
    r.step(*DEREF)  # mem = e
    k.call(r, "eval", ("val", "ex", "lex"))
    k.define(r)
    k.walk(r, "d", cp("val", "mem"))
    r.jump("loop")
    r.label("run_body")
    k.walk(r, "dd", cp("ex", "mem"))
    r.jump("body")


def _logic(m: Microcode, k: Coder) -> None:
    """Forms and, or and cond: short-circuit tests."""
    # (and a b ...) / (or a b ...): short-circuit, and the value is true or false, as
    # in the authors' machines (and of nothing is true, or of nothing false).
    for name, stop_on_false in (("and", True), ("or", False)):
        r = m.routine(f"form_{name}")
        r.label("start")
        k.walk(r, "d", cp("ex", "mem"))
        r.label("test")  # mem = the forms left
        r.step(act("mem_type"), cp("mem", "ex"), bias("mctx", "car"))
        r.branch("type", {"nil": "done"}, "one", *DEREF)
        r.label("one")  # mem = a form, ex = the forms from it on
        k.call(r, "eval", ("ex",), act("mem_type"))
        on_false, on_true = ("stop", "next") if stop_on_false else ("next", "stop")
        falsy = {"nil": on_false, "false": on_false}
        r.branch("type", falsy, on_true, cp("ex", "mem"), bias("mctx", "cdr"))
        r.label("next")
        r.jump("test", *DEREF)
        r.label("stop")
        k.constant(r, "false" if stop_on_false else "true", last=(act("stk_ret"),))
        r.ret()
        r.label("done")
        k.constant(r, "true" if stop_on_false else "false", last=(act("stk_ret"),))
        r.ret()

    # (cond (test form...) ...): the first clause whose test is true
    r = m.routine("form_cond")
    r.label("start")
    k.walk(r, "d", cp("ex", "mem"))
    r.label("loop")
    r.step(act("mem_type"), cp("mem", "ex"), bias("mctx", "car"))
    r.branch("type", {"nil": "none"}, "clause")
    r.label("none")
    k.give_back(r)
    r.label("clause")
    r.step(*DEREF, bias("mctx", "car"))  # mem = (test form...)
    r.step(*DEREF)  # mem = test
    k.call(r, "eval", ("ex",), act("mem_type"))
    r.branch("type", {"nil": "next", "false": "next"}, "chosen")
    r.label("next")
    k.walk(r, "d", cp("ex", "mem"))
    r.jump("loop")
    r.label("chosen")
    k.walk(r, "ad", cp("ex", "mem"))
    r.jump("body")


def _apply(m: Microcode, k: Coder) -> None:
    """Applying a function: closures, methods and inits."""
    _apply_head(m, k)
    _calls(m, k)
    _inits(m, k)


def _apply_head(m: Microcode, k: Coder) -> None:
    """Routine apply: evaluate a form's head and dispatch on what it is."""
    # mem = head expression, ex = the whole form.
    r = m.routine("apply")
    r.label("start")
    k.call(r, "eval", ("ex",), act("mem_type"))
    r.branch(
        "type",
        {"closure": "closure", "ctor": "closure", "prim": "prim", "object": "object"},
        "bad",
    )
    r.label("bad")
    k.error(r, "error:not-a-function")
    r.label("prim")
    r.step(act("mem_lex"), conv("lex_auto"))
    r.branch("lex", {p: f"prim_{p}.start" for p in PRIMITIVES}, "bad")
    r.label("object")  # (obj 'name) reads an attribute; (obj expr) evaluates expr in it
    k.walk(r, "da", cp("mem", "val"), cp("ex", "mem"))
    k.call(r, "eval", ("val",), act("mem_type"))
    r.jump("prim_get_attr.have")
    r.label("closure")
    k.walk(r, "d", cp("mem", "tmp"), cp("ex", "mem"))
    # Tail call: no frame. Whoever called eval restores its own environment.
    r.jump("apply_closure", cp("mem", "ex"), cp("tmp", "mem"))


def _calls(m: Microcode, k: Coder) -> None:
    """Calls of closures and methods, and the binding of their arguments."""
    # mem = closure, ex = argument list, env = caller's environment (the caller saved
    # it). The callee's namespace sits under the closure's defining one.
    r = m.routine("apply_closure")
    r.step(act("mem_ns"), conv("ns_auto"), noise("nns"), cp("mem", "tmp"), bias("mctx", "car"))
    r.step(stash("ns"), cp("nns", "ns"), bias("bctx", PARENT), *DEREF)  # mem = (params . body)
    r.step(
        act("ns>nschk", "bctx"),
        learn("ns_auto"),
        learn("ns_up", "bctx", tgt_stash=True),
        cp("mem", "tmp"),
        bias("mctx", "car"),
    )
    r.step(learn("ns_chk", "bctx"), *DEREF)  # mem = params
    r.jump("bind_args.start", cp("mem", "val"))

    # invoke: a method call. mem = closure, val = self, ex = argument list. The method's
    # namespace sits under the object's (so attributes read as variables) and binds
    # ^method (for super).
    r = m.routine("invoke")
    r.step(cp("mem", "tmp"), cp("val", "mem"))
    r.step(act("mem_ns"), conv("ns_auto"), noise("nns"), cp("tmp", "mem"))
    r.step(stash("ns"), cp("nns", "ns"), bias("bctx", PARENT))
    r.step(act("ns>nschk", "bctx"), learn("ns_auto"), learn("ns_up", "bctx", tgt_stash=True))
    r.step(learn("ns_chk", "bctx"), bias("lex", "^method"))
    k.define(r, "nns", last=(bias("mctx", "car"),))
    r.step(*DEREF)  # mem = (params . body)
    r.step(cp("mem", "tmp"), bias("mctx", "car"))
    r.step(*DEREF)  # mem = params
    r.jump("bind_args.start", cp("mem", "val"))

    # bind_args: val = parameters, ex = argument expressions, tmp = (params . body),
    # nns = the callee's namespace: bind each evaluated argument, then run the body.
    # A parameter left without an argument is NIL; an argument left without a parameter
    # is an error (it would otherwise be dropped unevaluated).
    r = m.routine("bind_args")
    r.label("start")
    _bind_params(k, r, "run")
    r.label("run")  # ex = the arguments left over
    r.step(cp("ex", "mem"), cp("nns", "env"))
    r.step(act("mem_type"), cp("tmp", "mem"), bias("mctx", "cdr"))
    r.branch("type", {"nil": "body"}, "extra", *DEREF)
    r.label("extra")
    k.error(r, "error:too-many-arguments")


def _inits(m: Microcode, k: Coder) -> None:
    """Calls of an init written the authors' way, whose parameters become attributes."""
    # invoke_ctor: an init written (defun init (self p ...) body...), called by new or
    # super. mem = the init, val = the object, ex = argument list, env = the caller's.
    # Its first parameter is the object and every parameter becomes an attribute (is
    # bound in the object's namespace), as in the authors' machines; the body runs in a
    # namespace of its own under the object's that binds ^method, so that super finds
    # the parent of the right class at any depth.
    r = m.routine("invoke_ctor")
    r.step(cp("mem", "tmp"))
    k.call(r, "ctor_bind", ("tmp",))  # leaves nns = the object's namespace
    k.new_namespace(r, "nns", bias("lex", "^method"))
    k.define(r, "nns", cp("tmp", "mem"), last=(bias("mctx", "car"),))
    r.step(*DEREF, bias("mctx", "cdr"))  # mem = (params . body)
    r.step(*DEREF, cp("nns", "env"))  # mem = body
    r.jump("body")

    r = m.routine("ctor_bind")  # tmp = the init, val = the object, ex = the arguments
    r.step(cp("val", "mem"))
    r.step(act("mem_ns"), conv("ns_auto"), cp("tmp", "mem"), bias("mctx", "car"))
    r.step(cp("ns", "nns"), *DEREF)  # nns = the object's namespace; mem = (params . body)
    r.step(*DEREF)  # mem = params
    r.step(act("mem_type"), cp("mem", "tmp"), bias("mctx", "car"))
    r.branch("type", {"cons": "self"}, "params", *DEREF)
    r.label("self")  # mem = the first parameter: it names the object
    r.step(act("mem_lex"), conv("lex_auto"), cp("val", "mem"))
    k.define(r, "nns", last=(cp("tmp", "mem"), bias("mctx", "cdr")))
    r.step(*DEREF)
    r.label("params")  # mem = the parameters left
    r.step(cp("mem", "val"))
    _bind_params(k, r, "bound")
    r.label("bound")
    r.step(cp("ex", "mem"))
    r.step(act("mem_type"))
    r.branch("type", {"nil": "done"}, "extra")
    r.label("done")
    k.give_back(r)
    r.label("extra")
    k.error(r, "error:too-many-arguments")


def _bind_params(k: Coder, r: Routine, done: str) -> None:
    """The parameter loop: val = the parameters left, ex = the argument expressions
    left, nns = the callee's namespace, env = the caller's. Binds each evaluated argument
    (NIL when the arguments run out) and continues at `done` when the parameters run
    out, with ex = the arguments left over."""
    loop, one = k.fresh("params"), k.fresh("param")
    r.label(loop)
    r.step(cp("val", "mem"))
    r.step(act("mem_type"), bias("mctx", "car"))
    r.branch("type", {"nil": done}, one)
    r.label(one)
    r.step(*DEREF)  # mem = parameter
    r.step(act("mem_lex"), cp("ex", "mem"))
    r.step(*DEREF, conv("lex_auto"))  # mem = argument expression
    k.call(r, "eval", ("val", "ex", "nns", "tmp", "lex"))
    k.define(r, "nns")
    r.step(cp("val", "mem"), bias("mctx", "cdr"))
    r.step(*DEREF)
    r.step(cp("mem", "val"), cp("ex", "mem"))
    r.step(*DEREF)
    r.jump(loop, cp("mem", "ex"))


def _eval_args(k: Coder, r: Routine, n: int) -> None:
    """Evaluate the first n arguments of the form in ex: with n = 1 the value is in mem;
    with n = 2 the first value ends in val and the second in mem; with n = 3 they end in
    val, tmp and mem."""
    k.walk(r, "da", cp("ex", "mem"))
    if n == 1:
        k.call(r, "eval")
        return
    k.call(r, "eval", ("ex",))
    k.walk(r, "dda", cp("ex", "mem"), cp("mem", "val"))
    if n == 2:
        k.call(r, "eval", ("val", "ex"))
        return
    k.call(r, "eval", ("val", "ex"))
    k.walk(r, "ddda", cp("ex", "mem"), cp("mem", "tmp"))
    k.call(r, "eval", ("val", "tmp", "ex"))


def _truth(k: Coder, r: Routine, true_label: str, false_label: str) -> None:
    r.label(true_label)
    k.constant(r, "true", last=(act("stk_ret"),))
    r.ret()
    r.label(false_label)
    k.constant(r, "false", last=(act("stk_ret"),))
    r.ret()


def _primitives(m: Microcode, k: Coder) -> None:
    """The primitives on lists and atoms, print, halt, eval, and evlis."""
    _list_prims(m, k)
    _io_prims(m, k)
    _longer(m, k)


def _list_prims(m: Microcode, k: Coder) -> None:
    """Primitives c[ad]+r, cons, list, eq and the type predicates."""
    # Each starts with ex = the whole form.
    # c[ad]+r: the path read right to left, as in Common LISP.
    for name, path in (
        ("car", "a"),
        ("cdr", "d"),
        ("caar", "aa"),
        ("cdar", "ad"),
        ("cadr", "da"),
        ("cddr", "dd"),
        ("caddr", "dda"),
        ("cdddr", "ddd"),
        ("cadddr", "ddda"),
    ):
        r = m.routine(f"prim_{name}")
        r.label("start")
        _eval_args(k, r, 1)
        k.walk(r, path, last=(act("stk_ret"),))
        r.ret()

    r = m.routine("prim_cons")
    r.label("start")
    _eval_args(k, r, 2)
    r.jump("make_cons.start")

    r = m.routine("prim_list")
    r.label("start")
    k.walk(r, "d", cp("ex", "mem"))
    r.jump("evlis.start")

    r = m.routine("prim_eq")
    r.label("start")
    _eval_args(k, r, 2)
    r.step(act("mem_match"))
    r.branch("cmp", {"true": "yes"}, "no")
    _truth(k, r, "yes", "no")

    for name, true_types in (
        ("atom", ("symbol", "number", "string", "nil", "true", "false")),
        ("listp", ("cons", "nil")),
        ("not", ("nil", "false")),
    ):
        r = m.routine(f"prim_{name}")
        r.label("start")
        _eval_args(k, r, 1)
        r.step(act("mem_type"))
        r.branch("type", {t: "yes" for t in true_types}, "no")
        _truth(k, r, "yes", "no")


def _io_prims(m: Microcode, k: Coder) -> None:
    """Primitives print, halt and eval."""
    # (print a b ...): each value in turn on one line; the value is the last one.
    r = m.routine("prim_print")
    r.label("start")
    r.step(cp("ex", "mem"), bias("mctx", "cdr"))
    r.step(*DEREF)  # mem = the arguments
    r.step(*DEREF, cp("mem", "ex"))  # mem = the arguments after the first
    r.step(act("mem_type"), cp("ex", "mem"), bias("mctx", "car"))
    r.branch("type", {"nil": "single"}, "one", *DEREF)
    r.label("single")  # (print a), as often as not: one value
    k.call(r, "eval", (), cp("mem", "tmp"))
    k.call(r, "print_value", ("tmp",))
    k.give_back(r, cp("tmp", "mem"), bias("lex", "<nl>"), prt("lex"))
    r.label("one")  # mem = an argument, ex = the arguments from it on
    k.call(r, "eval", ("ex",), cp("mem", "tmp"))
    k.call(r, "print_value", ("ex", "tmp"), bias("mctx", "cdr"))
    r.step(cp("ex", "mem"))
    r.step(*DEREF)
    r.step(act("mem_type"), cp("mem", "ex"), bias("mctx", "car"))
    r.branch("type", {"nil": "end"}, "one", *DEREF)
    r.label("end")
    k.give_back(r, cp("tmp", "mem"), bias("lex", "<nl>"), prt("lex"))

    r = m.routine("prim_halt")
    r.label("start")
    r.halt()

    r = m.routine("prim_eval")
    r.label("start")
    _eval_args(k, r, 1)
    r.jump("eval")


def _longer(m: Microcode, k: Coder) -> None:
    """Primitive longer?, and evlis (a list of values)."""
    # (longer? a b): is list a longer than list b? False if a is not a list, or b is
    # neither a list nor NIL (the authors' meaning; walking an atom's cdr is junk).
    r = m.routine("prim_longer?")
    r.label("start")
    _eval_args(k, r, 2)
    r.step(cp("mem", "tmp"))
    r.label("loop")
    r.step(cp("val", "mem"))
    r.step(act("mem_type"), cp("tmp", "mem"))
    r.branch("type", {"cons": "a_left"}, "no")
    r.label("a_left")
    r.step(act("mem_type"))
    r.branch("type", {"nil": "yes", "cons": "both"}, "no")
    r.label("both")
    k.walk(r, "d", cp("val", "mem"))
    r.step(cp("mem", "val"), cp("tmp", "mem"))
    r.step(*DEREF)
    r.jump("loop", cp("mem", "tmp"))
    _truth(k, r, "yes", "no")

    # evlis: mem = list of expressions -> a fresh list of their values
    r = m.routine("evlis")
    r.label("start")
    r.step(act("mem_type"), cp("mem", "ex"), bias("mctx", "car"))
    r.branch("type", {"nil": "empty"}, "one")
    r.label("empty")
    k.give_back(r)
    r.label("one")
    r.step(*DEREF)
    k.call(r, "eval", ("ex",), bias("mctx", "cdr"))
    r.step(cp("ex", "mem"), cp("mem", "val"))
    r.step(*DEREF)
    k.call(r, "evlis.start", ("val",))
    r.jump("make_cons.start")


def _cons(m: Microcode, k: Coder) -> None:
    # val = car, mem = cdr -> mem = a new cons cell (gives back to the caller).
    r = m.routine("make_cons")
    r.label("start")
    r.step(stash("mem"), noise("mem"), bias("mctx", "cdr"), bias("type", "cons"))
    r.step(
        learn("mem_mem", "mctx", tgt_stash=True),
        learn("mem_auto"),
        learn("mem_type"),
        cp("mem", "tmp"),
        cp("val", "mem"),
        bias("mctx", "car"),
    )
    r.step(stash("mem"), cp("tmp", "mem"))
    k.give_back(r, learn("mem_mem", "mctx", tgt_stash=True))


def _printer(m: Microcode, k: Coder) -> None:
    # print_value: mem = value; prints it as tokens on lex. A primitive prints as its
    # name; functions, objects, classes and hash tables as the authors' printer names
    # them (#FUNCTION ...). A dotted pair keeps its dot: the authors' printer drops it,
    # which prints (a . b) and (a b) alike.
    r = m.routine("print_value")
    r.step(act("mem_type"))
    r.branch("type", {"cons": "list", **{t: f"opaque_{t}" for t in OPAQUE}}, "atom")
    r.label("atom")
    r.step(act("mem_lex"), conv("lex_auto"))
    k.give_back(r, prt("lex"))
    for t, token in OPAQUE.items():
        r.label(f"opaque_{t}")
        k.give_back(r, bias("lex", token), prt("lex"))
    r.label("list")
    r.step(bias("lex", "("), prt("lex"), cp("mem", "val"))
    r.label("item")
    k.walk(r, "a", cp("val", "mem"))
    k.call(r, "print_value", ("val",))
    k.walk(r, "d", cp("val", "mem"))
    r.step(act("mem_type"))
    r.branch("type", {"nil": "close", "cons": "more"}, "dotted")
    r.label("more")
    r.jump("item", cp("mem", "val"))
    r.label("dotted")
    r.step(bias("lex", "."), prt("lex"), cp("mem", "val"))
    k.call(r, "print_value")
    r.label("close")
    k.give_back(r, bias("lex", ")"), prt("lex"))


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


def _exceptions(m: Microcode, k: Coder) -> None:
    # (try expr [handler]): the exception stack remembers where to resume -- the runtime
    # stack pointer, the environment and the try form -- and a raise restores them.
    r = m.routine("form_try")
    r.label("start")
    r.step(act("estk_push"))
    r.step(*[learn(f"estk_{s}") for s in EXCEPTION_SLOTS], cp("ex", "mem"), bias("mctx", "cdr"))
    r.step(*DEREF, bias("mctx", "car"))
    r.step(*DEREF)  # mem = expr
    k.call(r, "eval", (), act("estk_pop"))
    k.give_back(r)

    r = m.routine("form_raise")
    r.label("start")
    k.error(r, "error:raise")

    # unwind: lex = the error. Resume at the innermost try's handler, in its environment,
    # giving back to whoever evaluated the try; with no try left, report and halt.
    r = m.routine("unwind")
    r.branch("estk", {"e0": "uncaught"}, "handle")
    r.label("handle")
    r.step(*[act(f"estk_{s}") for s in EXCEPTION_SLOTS], act("estk_pop"))
    r.step(cp("ex", "mem"))
    r.step(act("mem_type"))
    r.branch("type", {"marker": "at_repl"}, "try_form")
    r.label("at_repl")  # the REPL catches it: report, and read the next input
    r.jump("repl.loop", prt("lex"))
    r.label("try_form")
    k.walk(r, "dd", cp("ex", "mem"))
    r.step(act("mem_type"), bias("mctx", "car"))
    r.branch("type", {"nil": "no_handler"}, "handler")
    r.label("no_handler")
    k.give_back(r)  # mem = NIL
    r.label("handler")
    r.step(*DEREF)
    r.jump("eval")
    r.label("uncaught")
    r.halt(prt("lex"))


def _loops(m: Microcode, k: Coder) -> None:
    # (loop body...): evaluate the body forever; leave it with raise inside a try.
    r = m.routine("form_loop")
    r.label("start")
    k.walk(r, "d", cp("ex", "mem"))
    k.call(r, "body", ("ex",))
    r.jump("start")

    # (dolist (x list [result]) body...): x bound to each element in turn in a new
    # namespace; then the value of result (NIL without one), evaluated with x still
    # bound to the last element, as in the authors' machines.
    r = m.routine("form_dolist")
    r.label("start")
    k.call(r, "dolist_inner", ("env",))
    k.give_back(r)
    r = m.routine("dolist_inner")
    # The walk to the list passes (list [result]): tmp keeps it for the end.
    r.step(cp("ex", "mem"), bias("mctx", "cdr"))
    r.step(*DEREF, bias("mctx", "car"))
    r.step(*DEREF, bias("mctx", "cdr"))  # mem = (x list [result])
    r.step(*DEREF, bias("mctx", "car"))
    r.step(*DEREF, cp("mem", "tmp"))  # mem = the list's expression
    k.call(r, "eval", ("ex", "tmp"))
    k.new_namespace(r, "env", cp("mem", "val"))
    r.step(cp("nns", "env"))
    r.label("loop")  # val = elements left
    r.step(cp("val", "mem"))
    r.step(act("mem_type"))
    r.branch("type", {"nil": "done"}, "one", cp("tmp", "mem"), bias("mctx", "cdr"))
    r.label("done")
    r.step(*DEREF)  # mem = (result) or NIL
    r.step(act("mem_type"), bias("mctx", "car"))
    r.branch("type", {"nil": "no_result"}, "eval", *DEREF)
    r.label("no_result")
    k.give_back(r)  # mem = NIL
    r.label("one")
    k.walk(r, "daa", cp("ex", "mem"))  # (dolist (x ...) ...) -> x
    r.step(act("mem_lex"), conv("lex_auto"), cp("val", "mem"), bias("mctx", "car"))
    r.step(*DEREF)  # mem = element
    k.define(r, "env")
    k.walk(r, "dd", cp("ex", "mem"))
    k.call(r, "body", ("ex", "val", "tmp"))
    k.walk(r, "d", cp("val", "mem"))
    r.jump("loop", cp("mem", "val"))


def _find(m: Microcode, k: Coder) -> None:
    # find: lex = name, ns = first namespace -> cmp = true and mem = value, or cmp = false.
    r = m.routine("find")
    r.label("start")
    r.step(act("lex_bctx"))
    k.chain_search(r, "found", "missing")
    r.label("found")
    k.give_back(r)
    r.label("missing")
    k.give_back(r)


def _object_ns(r: Routine, *first: Op) -> None:
    """ns <- the namespace of the object or class cell in mem (1 step)."""
    r.step(*first, act("mem_ns"), conv("ns_auto"))


def _class_ns(k: Coder, r: Routine, *first: Op) -> None:
    """ns <- the namespace of the class of the object in mem: the one above the object's,
    or, once `chain` has put another namespace there, the one it kept under ^class.
    3 or 5 steps; the caller's next step follows."""
    via, parent, have = k.fresh("via_class"), k.fresh("via_parent"), k.fresh("have_class")
    r.step(*first, act("mem_ns"), conv("ns_auto"), bias("bctx", "^class"))
    r.step(act("ns_chk", "bctx"))
    r.step(act("ns_match", "bctx"))
    r.branch("cmp", {"true": via}, parent)
    r.label(via)
    r.jump(have, act("ns_up", "bctx"), conv("ns_auto"))
    r.label(parent)
    r.step(bias("bctx", PARENT))
    r.step(act("ns_up", "bctx"), conv("ns_auto"))
    r.label(have)


def _make_object(k: Coder, r: Routine, *last: Op) -> None:
    """val = a class -> a new object: mem = val = its cell, nns = ns = its namespace,
    under the class's. 8 steps; the last also runs `last`."""
    r.step(cp("val", "mem"))
    _object_ns(r)
    k.new_namespace(r, "ns")
    r.step(noise("mem"), bias("type", "object"))
    r.step(learn("mem_auto"), learn("mem_type"), learn("mem_ns"), cp("mem", "val"), *last)


def _check_kind(k: Coder, r: Routine, kinds: tuple[str, ...], error: str, *ops: Op) -> None:
    """Branch on the type (set by the step before): go on if it is one of `kinds`, else
    raise `error`. 1 step, which also runs `ops`."""
    ok, bad = k.fresh("kind_ok"), k.fresh("kind_bad")
    r.branch("type", {t: ok for t in kinds}, bad, *ops)
    r.label(bad)
    k.error(r, error)
    r.label(ok)


def _parent_class(r: Routine, found: str, missing: str) -> None:
    """ns = a class's namespace, bctx = ^parent: climb to the namespace it links to and
    continue at `found` (bctx = ^self) if that is a class's, else at `missing`. 3 or 7 steps."""
    r.step(act("ns_chk", "bctx"))
    r.step(act("ns_match", "bctx"))
    r.branch("cmp", {"true": "climb"}, missing)
    r.label("climb")
    r.step(act("ns_up", "bctx"), conv("ns_auto"), bias("bctx", "^self"))
    r.step(act("ns_chk", "bctx"))
    r.step(act("ns_match", "bctx"))
    r.branch("cmp", {"true": found}, missing)


def _classes(m: Microcode, k: Coder) -> None:
    """The class system, in groups."""
    _defclass(m, k)
    _new(m, k)
    _send(m, k)
    _super(m, k)


def _defclass(m: Microcode, k: Coder) -> None:
    """Form defclass: a class cell and its namespace of methods."""
    # (defclass Name Parent item...): a class is a cell whose namespace holds its
    # methods, ^self (the cell) and ^name, under its parent's (or, for a root class, the
    # namespace it is defined in). An item is a method, in either dialect:
    #   (name (params) body...)         ours: self is implicit
    #   (defun name (params) body...)   the authors': (defun init (self p ...) ...) is an
    #                                   init whose parameters become attributes (ctor)
    # The value is the class.
    r = m.routine("form_defclass")
    r.label("start")
    k.call(r, "defclass_inner", ("env",))
    k.give_back(r)
    r = m.routine("defclass_inner")
    k.walk(r, "dda", cp("ex", "mem"))
    k.call(r, "eval", ("ex",), act("mem_type"))
    r.branch("type", {"nil": "root", "class": "sub"}, "bad_parent")
    r.label("bad_parent")
    k.error(r, "error:not-a-class")
    r.label("root")
    r.jump("made", cp("env", "ns"))
    r.label("sub")
    _object_ns(r)
    r.label("made")
    k.new_namespace(r, "ns")
    r.step(noise("mem"), bias("type", "class"))
    r.step(
        learn("mem_auto"),
        learn("mem_type"),
        learn("mem_ns"),
        cp("mem", "val"),
        bias("lex", "^self"),
    )
    k.define(r, "nns")  # C.^self = the class cell
    k.walk(r, "da", cp("ex", "mem"))  # mem = the name
    r.step(act("mem_lex"), cp("mem", "tmp"))
    k.define(r, "env", cp("val", "mem"), conv("lex_auto"))  # Name = the class cell
    r.step(cp("tmp", "mem"), bias("lex", "^name"))
    k.define(r, "nns")  # C.^name = the name
    k.walk(r, "ddd", cp("ex", "mem"), cp("nns", "env"))  # methods close over C
    r.label("method")  # mem = the items left
    r.step(act("mem_type"), cp("mem", "val"), bias("mctx", "car"))
    r.branch("type", {"nil": "done"}, "one", *DEREF)
    r.label("one")  # mem = an item
    r.step(act("mem_type"), cp("mem", "tmp"), bias("mctx", "car"))
    r.branch("type", {"cons": "item"}, "bad", *DEREF)
    r.label("bad")
    k.error(r, "error:bad-defclass")
    r.label("item")  # mem = the item's head, tmp = the item
    r.step(act("mem_lex"), conv("lex_auto"))
    reserved = {f: "reserved" for f in SPECIAL_FORMS if f != "defun"}
    r.branch("lex", {"defun": "defun", **reserved}, "ours")
    r.label("reserved")  # (var x 1) in a class body would be a method named var
    k.error(r, "error:reserved-name")
    r.label("defun")
    k.walk(r, "d", cp("tmp", "mem"))
    r.step(cp("mem", "tmp"), bias("mctx", "car"))  # tmp = (name params . body)
    r.step(*DEREF)
    r.step(act("mem_lex"), conv("lex_auto"))
    r.branch("lex", {"init": "ctor", **reserved}, "ours")
    r.label("ours")  # tmp = (name params . body)
    k.walk(r, "d", cp("tmp", "mem"))
    k.call(r, "make_closure.start", ("val", "tmp", "nns"))
    r.jump("bind")
    r.label("ctor")
    k.walk(r, "d", cp("tmp", "mem"))
    k.call(r, "make_ctor.start", ("val", "tmp", "nns"))
    r.label("bind")  # mem = the method, tmp = (name params . body)
    k.walk(r, "a", cp("mem", "ex"), cp("tmp", "mem"))  # ex = the method; mem = its name
    r.step(act("mem_lex"), cp("ex", "mem"))
    k.define(r, "nns", conv("lex_auto"))
    k.walk(r, "d", cp("val", "mem"))
    r.jump("method")
    r.label("done")
    r.step(cp("nns", "ns"), bias("bctx", "^self"))
    r.step(act("ns_val", "bctx"), conv("mem_auto"))
    k.give_back(r)


def _new(m: Microcode, k: Coder) -> None:
    """Form new: an object under its class, initialised by init."""
    # (new Class args...): an object cell whose namespace (self, attributes) sits under
    # the class's; init, if the class chain has one, runs on it. An init written
    # (defun init (self ...)) binds the object to its first parameter itself, so new
    # binds self only for the others.
    r = m.routine("form_new")
    r.label("start")
    k.walk(r, "da", cp("ex", "mem"))
    k.call(r, "eval", ("ex",), act("mem_type"))
    r.branch("type", {"class": "ok"}, "bad", cp("mem", "val"))
    r.label("bad")
    k.error(r, "error:not-a-class")
    r.label("ok")  # val = the class
    _object_ns(r, bias("lex", "init"))
    k.call(r, "method_search.start", ("val", "ex"))  # a global init is not the class's
    r.branch("cmp", {"true": "init"}, "plain", cp("mem", "tmp"))
    r.label("plain")
    _make_object(k, r, bias("lex", "self"))
    k.define(r, "nns")  # O.self = the object
    k.give_back(r)
    r.label("init")  # tmp = the init
    r.step(act("mem_type"))
    r.branch("type", {"ctor": "ctor", "closure": "method"}, "not_fn")
    r.label("not_fn")
    k.error(r, "error:not-a-function")
    r.label("method")
    _make_object(k, r, bias("lex", "self"))
    k.define(r, "nns")
    k.walk(r, "dd", cp("ex", "mem"))
    r.step(cp("mem", "ex"), cp("tmp", "mem"))
    k.call(r, "invoke", ("val", "env"))
    k.give_back(r, cp("val", "mem"))
    r.label("ctor")
    _make_object(k, r)
    k.walk(r, "dd", cp("ex", "mem"))
    r.step(cp("mem", "ex"), cp("tmp", "mem"))
    k.call(r, "invoke_ctor", ("val", "env"))
    k.give_back(r, cp("val", "mem"))


def _send(m: Microcode, k: Coder) -> None:
    """Method search and the form send: calling a method through the class chain."""
    # method_search: lex = a method's name, ns = a class's namespace -> cmp = true and
    # mem = the method, from the class or the nearest ancestor that defines it; cmp =
    # false if none does. Only class namespaces are searched: an attribute, or a
    # function defined outside the classes, is not a method.
    r = m.routine("method_search")
    r.label("start")
    r.step(act("lex_bctx"))
    r.label("again")
    r.step(act("ns_val", "bctx"), conv("mem_auto"), act("ns_chk", "bctx"))
    r.step(act("ns_match", "bctx"))
    r.branch("cmp", {"true": "found"}, "up")
    r.label("up")
    r.step(bias("bctx", PARENT))
    _parent_class(r, "class", "missing")
    r.label("class")
    r.jump("again", act("lex_bctx"))
    r.label("found")
    k.give_back(r)
    r.label("missing")
    k.give_back(r)

    # (send obj method args...): method is a name, as the authors write it, or any
    # other expression (ours: 'name), whose value is the name.
    r = m.routine("form_send")
    r.label("start")
    k.walk(r, "da", cp("ex", "mem"))
    k.call(r, "eval", ("ex",), act("mem_type"), cp("mem", "val"))
    _check_kind(k, r, ("object",), "error:not-an-object", cp("ex", "mem"), bias("mctx", "cdr"))
    r.step(*DEREF)
    r.step(*DEREF, bias("mctx", "car"))
    r.step(*DEREF)  # mem = the method expression
    r.step(act("mem_type"))
    r.branch("type", {"symbol": "named", "cons": "computed"}, "bad_name", act("mem_lex"))
    r.label("computed")
    k.call(r, "eval", ("ex", "val"), act("mem_type"))
    r.branch("type", {"symbol": "named"}, "bad_name", act("mem_lex"))
    r.label("bad_name")
    k.error(r, "error:bad-name")
    r.label("named")  # lex = the name (converging), val = the object
    r.step(cp("val", "mem"), conv("lex_auto"))
    _class_ns(k, r)
    k.call(r, "method_search.start", ("val", "ex"))
    r.branch("cmp", {"true": "found"}, "missing")
    r.label("missing")
    k.error(r, "error:unknown-method")
    r.label("found")
    k.walk(r, "ddd", cp("mem", "tmp"), cp("ex", "mem"))
    r.step(cp("mem", "ex"), cp("tmp", "mem"))
    k.call(r, "invoke", ("env",))
    k.give_back(r)


def _super(m: Microcode, k: Coder) -> None:
    """Form super: a parent class's method or init on the same object."""
    # (super 'method args...): the method as the parent of the running method's class
    # defines it, on the same self (ours). (super obj args...): that parent's init, on
    # obj (the authors'; theirs takes the parent of obj's class, which recurses forever
    # from the third level of a class chain).
    r = m.routine("form_super")
    r.label("start")
    k.walk(r, "da", cp("ex", "mem"))
    k.call(r, "eval", ("ex",), act("mem_type"))
    r.branch("type", {"symbol": "named", "object": "theirs"}, "bad", cp("mem", "tmp"))
    r.label("bad")
    k.error(r, "error:bad-name")
    r.label("theirs")  # tmp = the object
    r.step(cp("tmp", "val"))
    k.constant(r, "init")
    r.jump("method", cp("mem", "tmp"), bias("lex", "^method"), cp("env", "ns"))
    r.label("named")  # tmp = the method's name
    r.step(bias("lex", "self"), cp("env", "ns"))
    k.call(r, "find.start", ("ex", "tmp"))  # mem = self
    r.step(cp("mem", "val"), bias("lex", "^method"), cp("env", "ns"))
    r.label("method")  # val = the object, tmp = the name, lex = ^method, ns = env
    k.call(r, "find.start", ("ex", "tmp", "val"))  # mem = the running method
    r.branch("cmp", {"true": "have"}, "none")
    r.label("none")
    k.error(r, "error:no-super")
    r.label("have")
    _object_ns(r, bias("bctx", PARENT))  # ns = the class that defines it
    r.step(act("ns_chk", "bctx"))
    r.step(act("ns_match", "bctx"))
    r.branch("cmp", {"true": "up"}, "none")
    r.label("up")
    r.step(act("ns_up", "bctx"), conv("ns_auto"), bias("bctx", "^self"))
    r.step(act("ns_chk", "bctx"))
    r.step(act("ns_match", "bctx"))
    r.branch("cmp", {"true": "parent"}, "none", cp("tmp", "mem"))
    r.label("parent")  # ns = the parent class, mem = the name
    r.step(act("mem_lex"), conv("lex_auto"))
    k.call(r, "method_search.start", ("ex", "val"))
    r.branch("cmp", {"true": "call"}, "none")
    r.label("call")
    r.step(act("mem_type"))
    r.branch("type", {"ctor": "ctor", "closure": "plain"}, "not_fn")
    r.label("not_fn")
    k.error(r, "error:not-a-function")
    r.label("plain")
    k.walk(r, "dd", cp("mem", "tmp"), cp("ex", "mem"))
    r.step(cp("mem", "ex"), cp("tmp", "mem"))
    k.call(r, "invoke", ("env",))
    k.give_back(r)
    r.label("ctor")
    k.walk(r, "dd", cp("mem", "tmp"), cp("ex", "mem"))
    r.step(cp("mem", "ex"), cp("tmp", "mem"))
    k.call(r, "invoke_ctor", ("env",))
    k.give_back(r)


# Moves ex to mem and mem to its cdr: from a form to its arguments, in the error path too.
_FOLD = (cp("ex", "mem"), bias("mctx", "cdr"))


def _attributes(m: Microcode, k: Coder) -> None:
    """Objects: attributes and types, in groups."""
    _get_attr(m, k)
    _set_attr(m, k)
    _types(m, k)
    _chain(m, k)


def _get_attr(m: Microcode, k: Coder) -> None:
    """Primitives get_attr and has_attr: reading an object's attributes."""
    # (get_attr obj key), (obj key): key's value names the attribute, found through the
    # object's chain; a list is an expression, evaluated inside the object (the authors'
    # (subs (cons 'list args)) and (env '(list a b))).
    r = m.routine("prim_get_attr")
    r.label("start")
    k.walk(r, "da", cp("ex", "mem"))
    k.call(r, "eval", ("ex",), act("mem_type"), cp("mem", "val"))
    _check_kind(k, r, ("object", "class"), "error:not-an-object", *_FOLD)
    r.step(*DEREF)
    r.step(*DEREF, bias("mctx", "car"))
    r.step(*DEREF)
    k.call(r, "eval", ("val",), act("mem_type"))
    r.label("have")  # val = object, mem = the key, type = its type
    names = {t: "name" for t in NAME_TYPES}
    key = (act("mem_lex"), cp("mem", "tmp"), cp("val", "mem"))
    r.branch("type", {"cons": "expr", **names}, "bad_key", *key)
    r.label("bad_key")
    k.error(r, "error:bad-name")
    r.label("name")  # mem = the object, lex = the name (converging)
    _object_ns(r, conv("lex_auto"))
    k.call(r, "find.start")
    r.branch("cmp", {"true": "found"}, "missing")
    r.label("found")
    k.give_back(r)
    r.label("missing")
    k.error(r, "error:unknown-attribute")
    r.label("expr")  # tmp = the expression, mem = the object
    _object_ns(r, cp("tmp", "mem"))
    k.call(r, "eval_in_ns", ("env",))
    k.give_back(r)
    r = m.routine("eval_in_ns")  # mem = an expression, ns = where to evaluate it
    r.jump("eval", cp("ns", "env"))

    # (has_attr obj key): does the object's own namespace bind key? (Not its class's:
    # a method or a global of that name is not an attribute.)
    r = m.routine("prim_has_attr")
    r.label("start")
    k.walk(r, "da", cp("ex", "mem"))
    k.call(r, "eval", ("ex",), act("mem_type"), cp("mem", "val"))
    _check_kind(k, r, ("object", "class"), "error:not-an-object", *_FOLD)
    r.step(*DEREF)
    r.step(*DEREF, bias("mctx", "car"))
    r.step(*DEREF)
    k.call(r, "eval", ("val",), act("mem_type"))
    _check_kind(k, r, NAME_TYPES, "error:bad-name", act("mem_lex"), cp("val", "mem"))
    _object_ns(r, conv("lex_auto"))
    _own(k, r, "yes", "no")
    _truth(k, r, "yes", "no")


def _set_attr(m: Microcode, k: Coder) -> None:
    """Primitive set_attr: binding attributes in the object's own namespace."""
    # (set_attr obj key value key value ...): binds each attribute in the object's own
    # namespace; the value is the last one.
    r = m.routine("prim_set_attr")
    r.label("start")
    k.walk(r, "da", cp("ex", "mem"))
    k.call(r, "eval", ("ex",), act("mem_type"), cp("mem", "val"))
    _check_kind(k, r, ("object", "class"), "error:not-an-object", *_FOLD)
    r.step(*DEREF)
    r.step(*DEREF)  # mem = the pairs
    r.step(act("mem_type"), cp("mem", "ex"), bias("mctx", "car"))
    r.branch("type", {"nil": "none"}, "pair", *DEREF)
    r.label("pair")  # mem = a key expression, ex = the pairs from it on, val = the object
    k.call(r, "eval", ("ex", "val"), act("mem_type"))
    _check_kind(k, r, NAME_TYPES, "error:bad-name", act("mem_lex"))
    r.step(conv("lex_auto"), cp("ex", "mem"), bias("mctx", "cdr"))
    r.step(*DEREF, bias("mctx", "car"))
    r.step(*DEREF)  # mem = the value expression
    k.call(r, "eval", ("ex", "val", "lex"), cp("mem", "tmp"))
    r.step(cp("val", "mem"))
    _object_ns(r, cp("tmp", "mem"))
    k.define(r, None, last=(cp("ex", "mem"), bias("mctx", "cdr")))
    _pairs_next(k, r, "pair", "done")
    r.label("done")
    k.give_back(r, cp("tmp", "mem"))
    r.label("none")
    k.constant(r, "NIL", last=(act("stk_ret"),))
    r.ret()


def _types(m: Microcode, k: Coder) -> None:
    """Primitives type, type-of and instance_of: what a value is."""
    # (type x): an object's class, as the authors' machines answer; NIL for anything
    # else. (type-of x): our reading: an object's or class's class name, else the
    # machine type as a symbol.
    r = m.routine("prim_type")
    r.label("start")
    k.walk(r, "da", cp("ex", "mem"))
    k.call(r, "eval", (), act("mem_type"))
    r.branch("type", {"object": "object"}, "other")
    r.label("object")
    _class_ns(k, r)
    r.step(bias("bctx", "^self"))
    r.step(act("ns_val", "bctx"), conv("mem_auto"))
    k.give_back(r)
    r.label("other")
    k.constant(r, "NIL", last=(act("stk_ret"),))
    r.ret()

    r = m.routine("prim_type-of")
    r.label("start")
    _eval_args(k, r, 1)
    r.step(act("mem_type"))
    plain = {t: t for t in TYPES if t not in ("object", "class")}
    plain["ctor"] = "closure"  # an init is a function like any other
    cases = {"object": "object", "class": "class", **{t: f"is_{t}" for t in plain}}
    r.branch("type", cases, None)
    r.label("object")
    _class_ns(k, r)
    r.jump("named", bias("bctx", "^name"))
    r.label("class")
    _object_ns(r, bias("bctx", "^name"))
    r.label("named")  # ns = the class's namespace, bctx = ^name
    r.step(act("ns_val", "bctx"), conv("mem_auto"))
    k.give_back(r)
    for t, shown in plain.items():
        r.label(f"is_{t}")
        k.constant(r, shown, last=(act("stk_ret"),))
        r.ret()

    # (instance_of obj Class) (ours) or (instance_of Class obj) (the authors'): is the
    # class on the object's class chain? The order is told by which one is a class; a
    # value that is not an object is an instance of nothing.
    r = m.routine("prim_instance_of")
    r.label("start")
    _eval_args(k, r, 2)  # val = the first, mem = the second
    r.step(act("mem_type"), cp("mem", "tmp"))
    r.branch("type", {"class": "second_class"}, "second_other", cp("val", "mem"))
    r.label("second_class")  # mem = the first = the candidate, tmp = the class
    r.step(act("mem_type"), cp("tmp", "val"))
    r.branch("type", {"object": "climb_from"}, "no")
    r.label("second_other")  # the authors' order: mem = val = the first, tmp = the second
    r.step(act("mem_type"))
    r.branch("type", {"class": "first_class"}, "not_class", cp("tmp", "mem"))
    r.label("not_class")
    k.error(r, "error:not-a-class")
    r.label("first_class")  # val = the class, mem = the candidate
    r.step(act("mem_type"))
    r.branch("type", {"object": "climb_from"}, "no")
    r.label("climb_from")  # mem = the object, val = the class
    _class_ns(k, r)
    r.step(bias("bctx", "^self"))
    r.label("compare")  # ns = a class's namespace, bctx = ^self
    r.step(act("ns_val", "bctx"), conv("mem_auto"))
    r.step(act("mem_match"), bias("bctx", PARENT))
    r.branch("cmp", {"true": "yes"}, "up")
    r.label("up")
    _parent_class(r, "compare", "no")
    _truth(k, r, "yes", "no")


def _chain(m: Microcode, k: Coder) -> None:
    """Primitive chain: the authors' namespace link from one object to another."""
    # (chain obj other): the authors' namespace link. Names that obj's own namespace
    # does not bind are looked up in other's from then on; obj's class is kept under
    # ^class, so its methods and type do not change. The value is obj.
    r = m.routine("prim_chain")
    r.label("start")
    k.walk(r, "da", cp("ex", "mem"))
    k.call(r, "eval", ("ex",), act("mem_type"), cp("mem", "val"))
    _check_kind(k, r, ("object",), "error:not-an-object")
    k.walk(r, "dda", cp("ex", "mem"))
    k.call(r, "eval", ("val",), act("mem_type"))
    _check_kind(k, r, ("object", "class"), "error:not-an-object")
    r.step(act("mem_ns"), conv("ns_auto"), cp("val", "mem"))  # ns = other's, mem = obj
    r.step(cp("ns", "nns"))
    _class_ns(k, r)
    r.step(stash("ns"), act("mem_ns"), conv("ns_auto"), bias("bctx", "^class"))
    r.step(act("ns>nschk", "bctx"), learn("ns_up", "bctx", tgt_stash=True))
    r.step(learn("ns_chk", "bctx"), cp("nns", "ns"))  # obj.^class = its class
    r.step(stash("ns"), act("mem_ns"), conv("ns_auto"), bias("bctx", PARENT))
    k.give_back(r, learn("ns_up", "bctx", tgt_stash=True))  # obj.^parent = other's


def _own(k: Coder, r: Routine, yes: str, no: str) -> None:
    """Does the namespace in ns itself bind the name in lex? Continue at `yes` (mem =
    the value) or `no`. 4 steps."""
    r.step(act("lex_bctx"))
    r.step(act("ns_val", "bctx"), conv("mem_auto"), act("ns_chk", "bctx"))
    r.step(act("ns_match", "bctx"))
    r.branch("cmp", {"true": yes}, no)


def _hashes(m: Microcode, k: Coder) -> None:
    # NeuroLISP's hash tables: a hash is a cell with a namespace of its own (no parent),
    # whose bindings are its entries. (makehash); (sethash key value hash) -> hash;
    # (gethash key hash) -> value or NIL; (checkhash key hash) -> true/false;
    # (remhash key hash) -> hash.
    r = m.routine("prim_makehash")
    r.label("start")
    # A fresh namespace is made in nns, as everywhere: noise draws a region's own new
    # ids, and nns is where namespaces are born, so two never share one.
    r.step(noise("mem"), bias("type", "hash"), noise("nns"))
    r.step(learn("mem_auto"), learn("mem_type"), cp("nns", "ns"))
    k.give_back(r, learn("ns_auto"), learn("mem_ns"))

    r = m.routine("prim_sethash")
    r.label("start")
    _eval_args(k, r, 3)  # val = key, tmp = value, mem = hash
    r.step(act("mem_type"), cp("mem", "ex"))
    _check_kind(k, r, ("hash",), "error:not-a-hash", act("mem_ns"), cp("val", "mem"))
    r.step(conv("ns_auto"), act("mem_type"))
    _check_kind(k, r, NAME_TYPES, "error:bad-name", act("mem_lex"), cp("tmp", "mem"))
    k.define(r, None, conv("lex_auto"))
    k.give_back(r, cp("ex", "mem"))

    for name in ("gethash", "checkhash", "remhash"):
        r = m.routine(f"prim_{name}")
        r.label("start")
        _eval_args(k, r, 2)  # val = key, mem = hash
        r.step(act("mem_type"), cp("mem", "ex"))
        _check_kind(k, r, ("hash",), "error:not-a-hash", act("mem_ns"), cp("val", "mem"))
        r.step(conv("ns_auto"), act("mem_type"))
        _check_kind(k, r, NAME_TYPES, "error:bad-name", act("mem_lex"))
        r.step(conv("lex_auto"))
        if name == "remhash":
            # The entry's key no longer maps to itself but to the same key in env, a
            # namespace that is never a hash's: the existence match fails. (A fresh
            # pattern would do as well but would use up one of the namespace space's.)
            r.step(act("lex_bctx"))
            r.step(act("env>nschk", "bctx"))
            k.give_back(r, learn("ns_chk", "bctx"), cp("ex", "mem"))
            continue
        _own(k, r, "yes", "no")
        if name == "gethash":
            r.label("yes")
            k.give_back(r)
            r.label("no")
            k.constant(r, "NIL", last=(act("stk_ret"),))
            r.ret()
        else:
            _truth(k, r, "yes", "no")


def _other_forms(m: Microcode, k: Coder) -> None:
    # (label f (lambda ...)): the function, closed over a new namespace that binds f to
    # it, so that it can call itself (NeuroLISP).
    r = m.routine("form_label")
    r.label("start")
    k.walk(r, "dda", cp("ex", "mem"))
    k.call(r, "eval", ("ex",), act("mem_type"))
    _check_kind(k, r, ("closure",), "error:not-a-function")
    r.step(act("mem_ns"), conv("ns_auto"), cp("mem", "val"))
    k.new_namespace(r, "ns")
    r.step(learn("mem_ns"))  # the function now closes over the new namespace
    k.walk(r, "da", cp("ex", "mem"))
    r.step(act("mem_lex"), conv("lex_auto"), cp("val", "mem"))
    k.define(r, "nns")
    k.give_back(r)

    # (repl): the machine's read-eval-print loop, on the rest of the input.
    r = m.routine("form_repl")
    r.label("start")
    r.jump("repl.loop")


def _reader(m: Microcode, k: Coder) -> None:
    # read_expr: the next expression from the input tokens (via the read gate) -> mem.
    r = m.routine("read_expr")
    r.label("start")
    r.step(read("lex"))
    r.branch("lex", {"(": "list", ")": "stray"}, "atom")
    r.label("stray")
    k.error(r, "error:unexpected-close")
    r.label("atom")
    r.jump("intern.start")
    r.label("list")
    r.jump("read_list.start")

    # read_list: elements up to the closing parenthesis -> a fresh list.
    r = m.routine("read_list")
    r.label("start")
    r.step(read("lex"))
    r.branch("lex", {")": "end", "(": "sub"}, "atom")
    r.label("end")
    k.constant(r, "NIL")
    k.give_back(r)
    r.label("atom")
    k.call(r, "intern.start")
    r.jump("element")
    r.label("sub")
    k.call(r, "read_list.start")
    r.label("element")
    r.step(cp("mem", "val"))
    k.call(r, "read_list.start", ("val",))
    r.jump("make_cons.start")

    # intern: lex = a symbol -> mem = its atom, made (and learned) if the symbol is new.
    # The symbol waits in lex's stash; the one-shot match tells whether the atom that
    # lex_mem retrieves names it.
    r = m.routine("intern")
    r.label("start")
    r.step(stash("lex"), learn("lex_same"), act("lex_mem"), conv("mem_auto"))
    r.step(act("mem_lex"))
    r.step(act("lex_same"))
    r.branch("cmp", {"true": "known"}, "new")
    r.label("known")
    k.give_back(r)
    r.label("new")
    r.step(noise("mem"), bias("type", "symbol"), noise("bctx"))
    k.give_back(
        r,
        learn("mem_auto"),
        learn("mem_type"),
        learn("mem_lex", tgt_stash=True),
        learn("lex_mem", src_stash=True),
        learn("lex_bctx", src_stash=True),
        learn("lex_auto", src_stash=True, tgt_stash=True),
    )

    r = m.routine("prim_read")
    r.label("start")
    r.jump("read_expr.start")

    # The machine's own read-eval-print loop.
    # Each input runs under the REPL's own handler: an uncaught error is reported and the
    # loop goes on in the global namespace.
    r = m.routine("repl")
    r.label("loop")
    k.constant(r, REPL_MARKER)
    r.step(cp("mem", "ex"), act("estk_push"))
    r.step(*[learn(f"estk_{s}") for s in EXCEPTION_SLOTS])
    k.call(r, "read_expr.start")
    k.call(r, "eval")
    k.call(r, "print_value")
    r.step(act("estk_pop"), bias("lex", "<nl>"))
    r.jump("loop", prt("lex"))
