"""Routines main, eval, lookup, body, apply and the calls of functions.

`main` evaluates the program's top-level expressions in turn; `eval` takes an expression
in mem and gives back its value there: a symbol's through `lookup`, a special form's
through its routine (`form_<name>`), an application's through `apply`, which evaluates
the head and calls a closure (`apply_closure`) or a primitive (`prim_<name>`), or applies
an object ((obj 'name) reads an attribute, (obj expr) evaluates expr in the object).
`invoke` (a method) and `invoke_ctor` (an init written the authors' way) are the calls
that send, new and super make; `bind_args` binds a call's arguments.
"""

from __future__ import annotations

from ..coder import DEREF, Coder, cp
from ..language import PARENT, PRIMITIVES, SPECIAL_FORMS
from ..micro import Microcode, Routine, act, bias, conv, learn, noise, stash


def main(m: Microcode, k: Coder) -> None:
    """Routine main: evaluate the program's top-level expressions in turn, then halt."""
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


def evaluate(m: Microcode, k: Coder) -> None:
    """Routines eval (an expression in mem -> its value in mem) and lookup."""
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


def body(m: Microcode, k: Coder) -> None:
    """Routine body: evaluate a list of expressions, giving back the last value."""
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


def apply(m: Microcode, k: Coder) -> None:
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
