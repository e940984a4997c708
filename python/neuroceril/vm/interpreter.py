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
)
# Names the class system binds in namespaces (never written by programs).
CLASS_NAMES = ("self", "init", "^self", "^name", "^method")
MEM_SPACE = ("mem", "ex", "val", "tmp")
NS_SPACE = ("ns", "env", "nns")
# nschk holds a binding's key -- the namespace pattern masked by the variable's context
# -- with zeros off the mask, so it is a graded (tanh) register of namespace size.
FRAME_SLOTS = ("ret", "ex", "val", "tmp", "env", "nns", "lex")
PARENT = "^parent"
PUNCTUATION = ("(", ")", ".", "<closure>", "<prim>", "<nl>", "<repl>", "<begin>")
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


def _special_forms(m: Microcode, k: Coder) -> None:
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

    # (lambda params body...) -> a closure: car -> (params . body), ns -> env
    r = m.routine("form_lambda")
    r.label("start")
    k.walk(r, "d", cp("ex", "mem"))
    r.jump("make_closure.start")
    c = m.routine("make_closure")
    c.label("start")  # mem = (params . body)
    c.step(
        stash("mem"), noise("mem"), bias("type", "closure"), bias("mctx", "car"), cp("env", "ns")
    )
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

    # (var name expr) defines name in the current namespace
    r = m.routine("form_var")
    r.label("start")
    k.walk(r, "dda", cp("ex", "mem"))
    k.call(r, "eval", ("ex",))
    k.walk(r, "da", cp("ex", "mem"), cp("mem", "tmp"))
    r.step(act("mem_lex"), conv("lex_auto"), cp("tmp", "mem"))
    k.define(r)
    k.give_back(r)

    # (setq name expr) rebinds the nearest binding of name (defines it here if none)
    r = m.routine("form_setq")
    r.label("start")
    k.walk(r, "dda", cp("ex", "mem"))
    k.call(r, "eval", ("ex",))
    k.walk(r, "da", cp("ex", "mem"), cp("mem", "tmp"))
    r.step(act("mem_lex"), conv("lex_auto"))
    r.step(act("lex_bctx"), cp("env", "ns"))
    k.chain_search(r, "here", "nowhere", retrieve=False)
    r.label("here")
    r.step(cp("tmp", "mem"))
    k.give_back(r, learn("ns_val", "bctx"))
    r.label("nowhere")
    r.step(cp("tmp", "mem"))
    k.define(r)
    k.give_back(r)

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

    # (and a b ...) / (or a b ...): short-circuit; value of the last evaluated form
    for name, stop_on_false in (("and", True), ("or", False)):
        r = m.routine(f"form_{name}")
        r.label("start")
        k.walk(r, "d", cp("ex", "mem"))
        r.step(act("mem_type"))
        r.branch("type", {"nil": "empty"}, "loop")
        r.label("empty")
        if stop_on_false:
            k.constant(r, "true", last=(act("stk_ret"),))
        else:
            r.step(act("stk_ret"))  # mem = NIL
        r.ret()
        r.label("loop")  # mem = remaining forms (non-empty)
        r.step(cp("mem", "ex"), bias("mctx", "cdr"))
        r.step(*DEREF)
        r.step(act("mem_type"))
        r.branch("type", {"nil": "last"}, "notlast")
        r.label("last")
        k.walk(r, "a", cp("ex", "mem"))
        r.jump("eval")
        r.label("notlast")
        k.walk(r, "a", cp("ex", "mem"))
        k.call(r, "eval", ("ex",), act("mem_type"))
        falsy = (
            {"nil": "stop", "false": "stop"} if stop_on_false else {"nil": "next", "false": "next"}
        )
        r.branch("type", falsy, "next" if stop_on_false else "stop")
        r.label("stop")
        k.give_back(r)
        r.label("next")
        k.walk(r, "d", cp("ex", "mem"))
        r.jump("loop")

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
    # mem = head expression, ex = the whole form.
    r = m.routine("apply")
    r.label("start")
    k.call(r, "eval", ("ex",), act("mem_type"))
    r.branch("type", {"closure": "closure", "prim": "prim", "object": "object"}, "bad")
    r.label("bad")
    k.error(r, "error:not-a-function")
    r.label("prim")
    r.step(act("mem_lex"), conv("lex_auto"))
    r.branch("lex", {p: f"prim_{p}.start" for p in PRIMITIVES}, "bad")
    r.label("object")  # (obj 'name) reads an attribute
    k.walk(r, "da", cp("mem", "val"), cp("ex", "mem"))
    k.call(r, "eval", ("val",))
    r.jump("prim_get_attr.have")
    r.label("closure")
    k.walk(r, "d", cp("mem", "tmp"), cp("ex", "mem"))
    r.step(cp("mem", "ex"), cp("tmp", "mem"))
    k.call(r, "apply_closure", ("env",))
    k.give_back(r)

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
    r = m.routine("bind_args")
    r.label("start")
    r.label("loop")  # val = params left, ex = args left, nns = callee namespace
    r.step(cp("val", "mem"))
    r.step(act("mem_type"), bias("mctx", "car"))
    r.branch("type", {"nil": "run"}, "one")
    r.label("one")
    r.step(*DEREF)  # mem = parameter
    r.step(act("mem_lex"), cp("ex", "mem"))
    r.step(*DEREF, conv("lex_auto"))  # mem = argument expression
    k.call(r, "eval", ("val", "ex", "nns", "tmp", "lex"))
    k.define(r, "nns")
    r.step(cp("val", "mem"), bias("mctx", "cdr"))
    r.step(*DEREF)
    r.step(cp("mem", "val"), cp("ex", "mem"))
    r.step(*DEREF)
    r.jump("loop", cp("mem", "ex"))
    r.label("run")
    k.walk(r, "d", cp("tmp", "mem"), cp("nns", "env"))
    r.jump("body")


def _eval_args(k: Coder, r: Routine, n: int) -> None:
    """Evaluate the first n arguments of the form in ex: with n = 2 the first value ends
    in val and the second in mem; with n = 1 the value is in mem."""
    k.walk(r, "da", cp("ex", "mem"))
    if n == 1:
        k.call(r, "eval")
        return
    k.call(r, "eval", ("ex",))
    k.walk(r, "dda", cp("ex", "mem"), cp("mem", "val"))
    k.call(r, "eval", ("val", "ex"))


def _truth(k: Coder, r: Routine, true_label: str, false_label: str) -> None:
    r.label(true_label)
    k.constant(r, "true", last=(act("stk_ret"),))
    r.ret()
    r.label(false_label)
    k.constant(r, "false", last=(act("stk_ret"),))
    r.ret()


def _primitives(m: Microcode, k: Coder) -> None:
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

    r = m.routine("prim_print")
    r.label("start")
    _eval_args(k, r, 1)
    r.step(cp("mem", "tmp"))
    k.call(r, "print_value", ("tmp",))
    k.give_back(r, cp("tmp", "mem"), bias("lex", "<nl>"), prt("lex"))

    r = m.routine("prim_eval")
    r.label("start")
    _eval_args(k, r, 1)
    r.jump("eval")

    # (longer? a b): is list a longer than list b?
    r = m.routine("prim_longer?")
    r.label("start")
    _eval_args(k, r, 2)
    r.step(cp("mem", "tmp"))
    r.label("loop")
    r.step(cp("val", "mem"))
    r.step(act("mem_type"), cp("tmp", "mem"))
    r.branch("type", {"nil": "no"}, "a_left")
    r.label("a_left")
    r.step(act("mem_type"))
    r.branch("type", {"nil": "yes"}, "both")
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
    # print_value: mem = value; prints it as tokens on lex.
    r = m.routine("print_value")
    r.step(act("mem_type"))
    r.branch("type", {"cons": "list", "closure": "closure", "prim": "prim"}, "atom")
    r.label("atom")
    r.step(act("mem_lex"), conv("lex_auto"))
    k.give_back(r, prt("lex"))
    r.label("closure")
    k.give_back(r, bias("lex", "<closure>"), prt("lex"))
    r.label("prim")
    k.give_back(r, bias("lex", "<prim>"), prt("lex"))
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

    # (dolist (x list) body...): x bound to each element in turn in a new namespace.
    r = m.routine("form_dolist")
    r.label("start")
    k.call(r, "dolist_inner", ("env",))
    k.give_back(r)
    r = m.routine("dolist_inner")
    k.walk(r, "dada", cp("ex", "mem"))
    k.call(r, "eval", ("ex",))
    k.new_namespace(r, "env", cp("mem", "val"))
    r.step(cp("nns", "env"))
    r.label("loop")  # val = elements left
    r.step(cp("val", "mem"))
    r.step(act("mem_type"), bias("mctx", "car"))
    r.branch("type", {"nil": "done"}, "one")
    r.label("done")
    k.give_back(r)  # mem = NIL
    r.label("one")
    r.step(*DEREF)  # mem = element
    k.walk(r, "daa", cp("mem", "tmp"), cp("ex", "mem"))  # (dolist (x ...) ...) -> x
    r.step(act("mem_lex"), cp("tmp", "mem"))
    k.define(r, "env", conv("lex_auto"))
    k.walk(r, "dd", cp("ex", "mem"))
    k.call(r, "body", ("ex", "val"))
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


def _classes(m: Microcode, k: Coder) -> None:
    # (defclass Name Parent (method (params) body...) ...): a class is a cell whose
    # namespace holds its methods, ^self (the cell) and ^name, under its parent's.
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
    r.label("method")
    r.step(act("mem_type"), cp("mem", "val"), bias("mctx", "car"))
    r.branch("type", {"nil": "done"}, "one")
    r.label("done")
    k.give_back(r)  # mem = NIL
    r.label("one")
    r.step(*DEREF)  # mem = (name params . body)
    r.step(cp("mem", "tmp"), bias("mctx", "cdr"))
    r.step(*DEREF)  # mem = (params . body)
    k.call(r, "make_closure.start", ("val", "tmp", "nns"))
    k.walk(r, "a", cp("mem", "ex"), cp("tmp", "mem"))  # ex = closure; mem = method name
    r.step(act("mem_lex"), cp("ex", "mem"))
    k.define(r, "nns", conv("lex_auto"))
    k.walk(r, "d", cp("val", "mem"))
    r.jump("method")

    # (new Class args...): an object cell whose namespace (self, attributes) sits under
    # the class's; init, if the class chain has one, runs on it.
    r = m.routine("form_new")
    r.label("start")
    k.walk(r, "da", cp("ex", "mem"))
    k.call(r, "eval", ("ex",), act("mem_type"))
    r.branch("type", {"class": "ok"}, "bad")
    r.label("bad")
    k.error(r, "error:not-a-class")
    r.label("ok")
    _object_ns(r)
    k.new_namespace(r, "ns")
    r.step(noise("mem"), bias("type", "object"))
    r.step(
        learn("mem_auto"), learn("mem_type"), learn("mem_ns"), cp("mem", "val"), bias("lex", "self")
    )
    k.define(r, "nns", last=(bias("lex", "init"),))  # O.self = the object
    k.call(r, "find.start", ("val", "ex"))
    r.branch("cmp", {"true": "init"}, "built")
    r.label("built")
    k.give_back(r, cp("val", "mem"))
    r.label("init")
    k.walk(r, "dd", cp("mem", "tmp"), cp("ex", "mem"))
    r.step(cp("mem", "ex"), cp("tmp", "mem"))
    k.call(r, "invoke", ("val", "env"))
    r.step(cp("val", "mem"))
    k.give_back(r)

    # (send obj 'method args...)
    r = m.routine("form_send")
    r.label("start")
    k.walk(r, "da", cp("ex", "mem"))
    k.call(r, "eval", ("ex",))
    k.walk(r, "dda", cp("ex", "mem"), cp("mem", "val"))
    k.call(r, "eval", ("ex", "val"))
    r.step(act("mem_lex"), cp("val", "mem"))
    _object_ns(r, conv("lex_auto"))
    k.call(r, "find.start", ("val", "ex"))
    r.branch("cmp", {"true": "found"}, "missing")
    r.label("missing")
    k.error(r, "error:unknown-method")
    r.label("found")
    k.walk(r, "ddd", cp("mem", "tmp"), cp("ex", "mem"))
    r.step(cp("mem", "ex"), cp("tmp", "mem"))
    k.call(r, "invoke", ("env",))
    k.give_back(r)

    # (super 'method args...): the method as the parent of the current method's class
    # defines it, on the same self.
    r = m.routine("form_super")
    r.label("start")
    k.walk(r, "da", cp("ex", "mem"))
    k.call(r, "eval", ("ex",))  # mem = the method's name
    r.step(cp("mem", "tmp"), bias("lex", "self"), cp("env", "ns"))
    k.call(r, "find.start", ("ex", "tmp"))  # mem = self
    r.step(cp("mem", "val"), bias("lex", "^method"), cp("env", "ns"))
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
    r.step(act("ns_up", "bctx"), conv("ns_auto"), cp("tmp", "mem"))
    r.step(act("mem_lex"))
    k.call(r, "find.start", ("ex", "val"), conv("lex_auto"))
    r.branch("cmp", {"true": "call"}, "none")
    r.label("call")
    k.walk(r, "dd", cp("mem", "tmp"), cp("ex", "mem"))
    r.step(cp("mem", "ex"), cp("tmp", "mem"))
    k.call(r, "invoke", ("env",))
    k.give_back(r)


def _attributes(m: Microcode, k: Coder) -> None:
    # (get_attr obj 'name), (obj 'name): the attribute through the object's chain.
    r = m.routine("prim_get_attr")
    r.label("start")
    _eval_args(k, r, 2)
    r.label("have")  # val = object, mem = name
    r.step(act("mem_lex"), cp("val", "mem"))
    _object_ns(r, conv("lex_auto"))
    k.call(r, "find.start")
    r.branch("cmp", {"true": "found"}, "missing")
    r.label("found")
    k.give_back(r)
    r.label("missing")
    k.error(r, "error:unknown-attribute")

    r = m.routine("prim_has_attr")
    r.label("start")
    _eval_args(k, r, 2)
    r.step(act("mem_lex"), cp("val", "mem"))
    _object_ns(r, conv("lex_auto"))
    k.call(r, "find.start")
    r.branch("cmp", {"true": "yes"}, "no")
    _truth(k, r, "yes", "no")

    # (set_attr obj 'name value): binds the attribute in the object's own namespace.
    r = m.routine("prim_set_attr")
    r.label("start")
    _eval_args(k, r, 2)  # val = object, mem = name
    r.step(cp("mem", "tmp"))
    k.walk(r, "ddda", cp("ex", "mem"))
    k.call(r, "eval", ("val", "tmp"))
    r.step(cp("mem", "ex"), cp("tmp", "mem"))
    r.step(act("mem_lex"), cp("val", "mem"))
    _object_ns(r, conv("lex_auto"), cp("ex", "mem"))
    k.define(r, None)
    k.give_back(r)

    # (type x): an object's or class's class name, else the machine type as a symbol.
    r = m.routine("prim_type")
    r.label("start")
    _eval_args(k, r, 1)
    r.step(act("mem_type"))
    plain = [t for t in TYPES if t not in ("object", "class")]
    r.branch("type", {"object": "named", "class": "named", **{t: f"is_{t}" for t in plain}}, None)
    r.label("named")
    _object_ns(r, bias("lex", "^name"))
    k.call(r, "find.start")
    k.give_back(r)
    for t in plain:
        r.label(f"is_{t}")
        k.constant(r, t, last=(act("stk_ret"),))
        r.ret()

    # (instance_of obj Class): is Class on the object's class chain?
    r = m.routine("prim_instance_of")
    r.label("start")
    _eval_args(k, r, 2)  # val = object, mem = class
    r.step(cp("mem", "tmp"), cp("val", "mem"))
    _object_ns(r, cp("tmp", "val"))  # ns = the object's namespace, val = the class
    r.label("climb")
    r.step(bias("bctx", PARENT))
    r.step(act("ns_chk", "bctx"))
    r.step(act("ns_match", "bctx"))
    r.branch("cmp", {"true": "up"}, "no")
    r.label("up")
    r.step(act("ns_up", "bctx"), bias("lex", "^self"))
    r.step(conv("ns_auto"), act("lex_bctx"))
    r.step(act("ns_val", "bctx"), act("ns_chk", "bctx"), conv("mem_auto"))
    r.step(act("ns_match", "bctx"))
    r.branch("cmp", {"true": "compare"}, "no")
    r.label("compare")
    r.step(act("mem_match"))
    r.branch("cmp", {"true": "yes"}, "climb")
    _truth(k, r, "yes", "no")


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
