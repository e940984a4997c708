"""The language's rules that can be checked before a program runs, with file:line:col.

Takes the expressions of a program (from the reader, which records positions); returns
a list of :class:`SyntaxProblem` -- a special form or primitive with the wrong number of
arguments, a malformed defclass body, let binding, parameter list or dolist spec, a
reserved name defined, or an argument of the wrong kind written as a literal. The machine
would otherwise drop the extra argument or compute junk; the run refuses instead.

What the machine meets only at run time (a value of the wrong kind, a function called
with more arguments than parameters) it raises as a named error (error:...).

Quoted data is not code and is not checked. A primitive's name that the program binds
itself (a `defun list`, a parameter named `type`) is the program's, and its calls are not
checked either.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from ..formats.reader import Float, Int, Pos, String, Symbol, is_symbol, pos_of, to_source
from .language import ARITHMETIC, PRIMITIVES, SPECIAL_FORMS

__all__ = ["SyntaxProblem", "check_program", "ARITY"]


@dataclass(frozen=True)
class SyntaxProblem:
    """A rule broken at a place in the source; ``str`` is ``file:line:col: message``."""

    pos: Pos | None
    message: str

    def __str__(self) -> str:
        return f"{self.pos or '<unknown>'}: {self.message}"


# Arguments each form takes: (least, most); most None = any number. Forms checked in
# more detail below have their own rules on top.
ARITY: dict[str, tuple[int, int | None]] = {
    "quote": (1, 1),
    "if": (2, 3),
    "progn": (0, None),
    "lambda": (1, None),
    "defun": (2, None),
    "let": (1, None),
    "var": (1, None),
    "setq": (1, None),
    "and": (0, None),
    "or": (0, None),
    "cond": (0, None),
    "try": (1, 2),
    "raise": (0, 0),
    "loop": (0, None),
    "dolist": (1, None),
    "defclass": (2, None),
    "new": (1, None),
    "send": (2, None),
    "super": (1, None),
    "label": (2, 2),
    "repl": (0, 0),
    **{p: (1, 1) for p in ("car", "cdr", "caar", "cdar", "cadr", "cddr", "caddr", "cdddr")},
    "cadddr": (1, 1),
    "cons": (2, 2),
    "list": (0, None),
    "eq": (2, 2),
    "atom": (1, 1),
    "listp": (1, 1),
    "not": (1, 1),
    "print": (1, None),
    "eval": (1, 1),
    "longer?": (2, 2),
    "get_attr": (2, 2),
    "set_attr": (3, None),
    "has_attr": (2, 2),
    "type": (1, 1),
    "type-of": (1, 1),
    "instance_of": (2, 2),
    "read": (0, 0),
    "chain": (2, 2),
    "makehash": (0, 0),
    "sethash": (3, 3),
    "gethash": (2, 2),
    "checkhash": (2, 2),
    "remhash": (2, 2),
    "halt": (0, 0),
    **{p: (2, 2) for p in ARITHMETIC},
    "makeorderedhash": (0, 0),
    "hashkeys": (1, 1),
}
assert set(ARITY) == set(SPECIAL_FORMS) | set(PRIMITIVES), "every form has an arity"

_COND_HINT = (
    " (it is a further form of a cond clause: NeuroLISP evaluated only a clause's first"
    " form, NeuroCERIL and this machine evaluate them all; is a parenthesis misplaced?)"
)
_LISTS = {"car", "cdr", "caar", "cdar", "cadr", "cddr", "caddr", "cdddr", "cadddr"}
_OBJECTS = {"send": 0, "get_attr": 0, "set_attr": 0, "has_attr": 0, "chain": 0}
_HASHES = {"sethash": 2, "gethash": 1, "checkhash": 1, "remhash": 1, "hashkeys": 0}


def _name(x: Any) -> str | None:
    return x.name if isinstance(x, Symbol) else None


def _is_list(x: Any) -> bool:
    return isinstance(x, list)


def _literal_atom(x: Any) -> bool:
    """Is x an expression whose value is certainly an atom (a quoted atom, a number, a
    string, NIL/true/false)?"""
    if isinstance(x, Symbol):
        return x.name in ("NIL", "true", "false")
    if isinstance(x, list):
        return len(x) == 2 and is_symbol(x[0], "quote") and not isinstance(x[1], list)
    return True  # numbers and strings


def _no_integer(x: Any) -> bool:
    """Is x an expression whose value is certainly no integer (a literal or quoted
    value other than an integer)?"""
    if isinstance(x, list) and len(x) == 2 and is_symbol(x[0], "quote"):
        return not isinstance(x[1], Int)
    return _literal_atom(x) and not isinstance(x, Int)


def _kind(x: Any) -> str:
    """Why a literal is no integer, for a message: ' (a float)' or ''."""
    if isinstance(x, Float):
        return " (a float: the machine's integers are written without a point)"
    return " (a string)" if isinstance(x, String) else ""


def to_text(x: Any) -> str:
    """Take an expression; return it as source text for a message."""
    try:
        return to_source(x)
    except ValueError:
        return repr(x)


def _where(x: Any, fallback: Any) -> Pos | None:
    return pos_of(x) or pos_of(fallback)


def _bound_names(exprs: list[Any]) -> set[str]:
    """Every name the program binds somewhere (defun, var, setq, let, parameters,
    dolist, label, defclass and its methods): such a primitive name is the program's."""
    names: set[str] = set()
    stack = list(exprs)
    while stack:
        x = stack.pop()
        if not isinstance(x, list) or not x:
            continue
        head = _name(x[0])
        if head == "quote":
            continue
        if head in ("defun", "label", "defclass") and len(x) > 1 and _name(x[1]):
            names.add(_name(x[1]) or "")
        if head in ("var", "setq"):
            names.update(n for n in (_name(y) for y in x[1::2]) if n)
        if head in ("lambda", "defun") and len(x) > 2 - (head == "lambda"):
            params = x[1] if head == "lambda" else x[2]
            if isinstance(params, list):
                names.update(n for n in map(_name, params) if n)
        if head == "let" and len(x) > 1 and isinstance(x[1], list):
            for b in x[1]:
                n = _name(b[0]) if isinstance(b, list) and b else _name(b)
                if n:
                    names.add(n)
        if head == "dolist" and len(x) > 1 and isinstance(x[1], list) and x[1]:
            n = _name(x[1][0])
            if n:
                names.add(n)
        stack.extend(x)
    return names


class _Checker:
    def __init__(self, shadowed: set[str]) -> None:
        self.shadowed = shadowed
        self.problems: list[SyntaxProblem] = []

    def problem(self, where: Any, form: Any, message: str) -> None:
        self.problems.append(SyntaxProblem(_where(where, form), message))

    def code(self, x: Any, hint: str = "") -> None:
        """Check an expression that is evaluated (`hint`: why it may have been written)."""
        if not isinstance(x, list) or not x:
            return
        head = _name(x[0])
        if _literal_atom(x[0]):
            self.problem(x[0], x, f"{to_text(x[0])} is not a function{hint}")
            self.generic(x[1:])
            return
        if head == "quote":
            self.arity(x, head)
            return
        if head in SPECIAL_FORMS:
            self.arity(x, head)
            getattr(self, "form_" + head, self.generic)(x)
            return
        if head in PRIMITIVES and head not in self.shadowed:
            self.arity(x, head)
            self.kinds(x, head)
        self.generic(x)

    def generic(self, x: list[Any]) -> None:
        for y in x:
            self.code(y)

    def body(self, xs: list[Any]) -> None:
        for y in xs:
            self.code(y)

    def arity(self, x: list[Any], head: str) -> None:
        least, most = ARITY[head]
        n = len(x) - 1
        if n < least or (most is not None and n > most):
            if most is None:
                want = f"at least {least}"
            elif least == most:
                want = str(least)
            else:
                want = f"{least} to {most}"
            s = "" if want in ("1", "at least 1") else "s"
            where = x[most + 1] if most is not None and n > most else x
            self.problem(where, x, f"{head} takes {want} argument{s}, given {n}")

    def kinds(self, x: list[Any], head: str) -> None:
        if head == "set_attr" and len(x) > 3 and len(x) % 2 == 1:
            self.problem(x[-1], x, "set_attr takes an object, then key value pairs: no value")
        if head in _LISTS and len(x) == 2 and _literal_atom(x[1]):
            self.problem(x[1], x, f"{head} of an atom: it needs a list")
        if head in _OBJECTS and len(x) > 1 and _literal_atom(x[1]):
            self.problem(x[1], x, f"{head} needs an object, not an atom")
        i = _HASHES.get(head)
        if i is not None and len(x) > i + 1 and _literal_atom(x[i + 1]):
            maker = "makeorderedhash" if head == "hashkeys" else "makehash"
            self.problem(x[i + 1], x, f"{head} needs a hash table ({maker}), not an atom")
        if head in ARITHMETIC:
            for a in x[1:3]:
                if _no_integer(a):
                    self.problem(a, x, f"{head} needs integers, not {to_text(a)}{_kind(a)}")

    def params(self, p: Any, form: list[Any], what: str) -> None:
        if _name(p) == "NIL":
            return
        if not isinstance(p, list):
            self.problem(p, form, f"{what}: the parameters must be a list of names")
            return
        for q in p:
            if not isinstance(q, Symbol):
                self.problem(q, form, f"{what}: a parameter must be a name")

    def reserved(self, name: Any, form: list[Any], what: str) -> bool:
        n = _name(name)
        if n is None:
            self.problem(name, form, f"{what} must be a name")
            return False
        if n in SPECIAL_FORMS:
            self.problem(name, form, f"{what} {n} is a special form's name and could not be called")
            return False
        return True

    # -- special forms ------------------------------------------------------------
    def form_lambda(self, x: list[Any]) -> None:
        if len(x) > 1:
            self.params(x[1], x, "lambda")
            self.body(x[2:])

    def form_defun(self, x: list[Any]) -> None:
        if len(x) > 2:
            self.reserved(x[1], x, "defun: the function's name")
            self.params(x[2], x, f"defun {_name(x[1]) or ''}".strip())
            self.body(x[3:])

    def form_label(self, x: list[Any]) -> None:
        if len(x) == 3:
            self.reserved(x[1], x, "label: the function's name")
            self.code(x[2])

    def form_let(self, x: list[Any]) -> None:
        if len(x) < 2:
            return
        bindings = x[1]
        if _name(bindings) != "NIL":
            if not isinstance(bindings, list):
                self.problem(bindings, x, "let: the bindings must be a list of (name value)")
                bindings = []
            for b in bindings:
                if not (isinstance(b, list) and 1 <= len(b) <= 2 and isinstance(b[0], Symbol)):
                    self.problem(b, x, "let: a binding must be (name value)")
                elif len(b) == 2:
                    self.code(b[1])
        self.body(x[2:])

    def _pairs(self, x: list[Any], head: str, start: int) -> None:
        for i in range(start, len(x), 2):
            if not isinstance(x[i], Symbol) and head != "set_attr":
                self.problem(x[i], x, f"{head}: {x[i]!r} is not a name")
            elif head == "set_attr":
                self.code(x[i])
            if i + 1 < len(x):
                self.code(x[i + 1])

    def form_var(self, x: list[Any]) -> None:
        self._pairs(x, "var", 1)

    def form_setq(self, x: list[Any]) -> None:
        self._pairs(x, "setq", 1)

    def form_cond(self, x: list[Any]) -> None:
        for clause in x[1:]:
            if not (isinstance(clause, list) and clause):
                self.problem(clause, x, "cond: a clause must be (test form...)")
                continue
            self.body(clause[:2])
            for form in clause[2:]:
                # NeuroLISP took the first form of a clause and ignored the rest; a
                # misplaced parenthesis there went unnoticed.
                self.code(form, _COND_HINT)

    def form_dolist(self, x: list[Any]) -> None:
        spec = x[1] if len(x) > 1 else None
        if not (isinstance(spec, list) and 2 <= len(spec) <= 3 and isinstance(spec[0], Symbol)):
            self.problem(spec, x, "dolist: the spec must be (name list [result])")
        else:
            self.body(spec[1:])
        self.body(x[2:])

    def form_defclass(self, x: list[Any]) -> None:
        if len(x) < 3:
            return
        if not isinstance(x[1], Symbol):
            self.problem(x[1], x, "defclass: the class's name must be a name")
        self.code(x[2])
        cls = _name(x[1]) or "?"
        for item in x[3:]:
            if not (isinstance(item, list) and item):
                self.problem(
                    item,
                    x,
                    f"defclass {cls}: an item must be (name (params) body...) or "
                    "(defun name (params) body...)",
                )
                continue
            method = item[1:] if is_symbol(item[0], "defun") else item
            what = f"defclass {cls}: the method's name"
            if len(method) < 2:
                self.problem(item, x, f"defclass {cls}: a method needs a name and parameters")
                continue
            if self.reserved(method[0], item, what):
                self.params(method[1], item, f"defclass {cls}: method {_name(method[0])}")
            self.body(method[2:])

    def form_send(self, x: list[Any]) -> None:
        if len(x) > 1 and _literal_atom(x[1]):
            self.problem(x[1], x, "send needs an object, not an atom")
        if len(x) > 2:
            self.code(x[1])
            if not isinstance(x[2], (Symbol, list)):
                self.problem(x[2], x, "send: the method must be a name or an expression")
            elif isinstance(x[2], list):
                self.code(x[2])
            self.body(x[3:])

    def form_new(self, x: list[Any]) -> None:
        if len(x) > 1 and _literal_atom(x[1]):
            self.problem(x[1], x, "new needs a class, not an atom")
        self.generic(x[1:])


def _forms(exprs: list[Any], session: bool, known: set[str]) -> Iterator[Any]:
    for e in exprs:
        # In a session, a top-level list that does not start with a form or a function
        # the session defines may be data for a (read), as in (let ((rule (read))) ...)
        # followed by the rule: it is not checked as code.
        if session and isinstance(e, list) and e and _name(e[0]) not in known:
            continue
        yield e


def check_program(exprs: list[Any], *, session: bool = False) -> list[SyntaxProblem]:
    """Take a program's expressions (`session`: a REPL session's input, where top-level
    data may follow a (read)); return the rules it breaks, in source order."""
    shadowed = _bound_names(exprs)
    checker = _Checker(shadowed & set(PRIMITIVES))
    known = set(SPECIAL_FORMS) | set(PRIMITIVES) | shadowed
    for e in _forms(exprs, session, known):
        checker.code(e)
    return sorted(
        checker.problems,
        key=lambda p: (p.pos.line, p.pos.column) if p.pos else (0, 0),
    )
