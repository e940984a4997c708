"""`neuroceril repl`: an interactive session with the machine's own read-eval-print loop.

One machine runs for the whole session (`neuroceril.vm.machine.Session`): it reads each
input expression from its input tokens with the `read` microcode, evaluates it, prints
its value, and waits for the next input -- so definitions persist because the machine
remembers them. Python buffers lines until they read as complete expressions (a
reader error is reported as ``<repl>:line:col: message``, lines counted over the whole
session) and gives the machine one expression (form) at a time. The prompt is ``> ``,
and ``. `` while the input so far has an unclosed ``(`` or string.

What goes wrong in a form is reported at the form, ``<repl>:line:col: ...``, and the
session goes on with the next form:

* an uncaught error (``error:unbound-variable`` ...) is caught by the machine's own REPL
  handler; the machine goes on;
* a stop of the machine itself (a stack overflow, a full memory, the step limit
  ``--max-steps``, which counts per form) leaves it mid-evaluation. A fresh machine
  then replays the forms before this one with their output discarded (the machine is
  deterministic, so it holds the same definitions) and the session goes on from there;
* a check-backend mismatch ends the session: the networks disagree, so nothing after
  it could be trusted; each form after it is reported as not evaluated.

``(halt)`` ends the session as the end of the input does: what follows is not read.

The machine's reader makes every symbol it has not seen a symbol atom (the authors'
machines read numbers as symbols), so a number, a string or an extension's name (``+``)
means what it says only if the machine was built knowing it, as ``neuroceril run
--repl`` builds it for the file's atoms. A form that brings such an atom the machine
does not know therefore builds a fresh machine for the session's atoms so far and
replays the forms before it (their output discarded), as after a stop. Input read from
a pipe or file is read to its end first, so that one machine, built for all its atoms,
serves the whole session.

Exit status of a session read from a pipe or file (:func:`repl`): 0 if every form was
read and evaluated without an uncaught error, 1 if some form raised an uncaught error
or stopped the machine, 2 if some input could not be read (a syntax error, nesting too
deep; this takes precedence over 1), 3 on a check-backend mismatch. An interactive
session (:func:`interactive`) exits 0.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator
from typing import Any, TextIO

from ..formats.reader import ReaderError, SList, Symbol, pos_of, read_all
from .build import Sizes
from .image import atom_type, load, symbol_text
from .language import EXTENSION_PRIMITIVES
from .machine import Machine, MachineError, render
from .machine import Session as MachineSession

__all__ = ["Session", "repl", "interactive", "PROMPT", "CONTINUE", "FILENAME"]

PROMPT, CONTINUE, FILENAME = "> ", ". ", "<repl>"
# Reader messages meaning "the input is not finished yet" rather than "it is wrong".
_INCOMPLETE = ("unclosed '('", "unterminated string")


class Session:
    """A REPL session: line buffering around one running machine."""

    def __init__(
        self,
        backend: str = "emulated",
        *,
        seed: int = 0,
        sizes: Sizes | None = None,
        max_steps: int = 50_000_000,
        expected: Iterable[Any] = (),
    ) -> None:
        """Take the backend and run options of the machine (which validates them), and
        forms the session is `expected` to read, whose atoms the machine is built to
        know (see the module docstring)."""
        self.options: dict[str, Any] = dict(seed=seed, sizes=sizes, max_steps=max_steps)
        self.backend = backend
        # The atoms that mean what they say only on a machine built knowing them, by
        # (type, text): the machine is built for these (none: the bare session machine).
        self.known: dict[tuple[type, str], Any] = {}
        for form in expected:
            self.known.update(_literals(form))
        self.machine = self._build()
        self.pending: list[str] = []  # lines of an input still being typed
        self.first_line = 1  # session line number of the pending input's first line
        self.lines_read = 0
        self.dead = ""  # why the machine stopped for good, if it did
        # Forms the machine evaluated to the end of their evaluation, in order: what a
        # fresh machine replays after a stop.
        self.history: list[Any] = []
        self.failed = 0  # forms that raised an uncaught error or stopped the machine
        self.unreadable = 0  # inputs the reader refused
        self.mismatch = False  # the check backend found the networks disagreeing
        self.halted = False  # a form evaluated (halt): the session is over

    @property
    def prompt(self) -> str:
        """Return the prompt to show before the next line."""
        return CONTINUE if self.pending else PROMPT

    def feed(self, line: str) -> tuple[str, str]:
        """Take one line of input; return (new output, error message), either may be ''.

        Lines are buffered until they read as complete expressions; then the machine
        evaluates them.
        """
        if not self.pending:
            self.first_line = self.lines_read + 1
        self.lines_read += 1
        self.pending.append(line.rstrip("\n"))
        text = "\n".join(self.pending)
        try:
            exprs = read_all(text, FILENAME)
        except ReaderError as exc:
            if exc.message in _INCOMPLETE:
                return "", ""  # wait for more lines
            self.pending = []
            self.unreadable += 1
            return "", self._where(exc)
        self.pending = []
        if not exprs:
            return "", ""  # blank line or comment
        return self._evaluate(exprs)

    def finish(self) -> str:
        """At end of input, return the error for an unfinished pending input (or '')."""
        if not self.pending:
            return ""
        text = "\n".join(self.pending)
        self.pending = []
        try:
            read_all(text, FILENAME)
        except ReaderError as exc:
            self.unreadable += 1
            return self._where(exc)
        return ""

    @property
    def status(self) -> int:
        """The session's exit status so far (see the module docstring)."""
        if self.mismatch:
            return 3
        if self.unreadable:
            return 2
        return 1 if self.failed else 0

    def _where(self, exc: ReaderError) -> str:
        # The reader counts lines from the start of this input; report session lines.
        line = self.first_line + exc.line - 1
        return f"{FILENAME}:{line}:{exc.column}: {exc.message}"

    def _at(self, form: Any) -> str:
        """``<repl>:line:col`` of a form read from the pending input (session lines)."""
        pos = pos_of(form)
        if pos is None:
            return FILENAME
        return f"{FILENAME}:{self.first_line + pos.line - 1}:{pos.column}"

    def _evaluate(self, new: list[Any]) -> tuple[str, str]:
        """Evaluate the forms one at a time; return (their output, the errors, each at
        its form), either may be ''."""
        shown: list[str] = []
        errors: list[str] = []
        for form in new:
            if self.halted:
                break  # the rest of the input is not read
            if self.dead:
                errors.append(f"{self._at(form)}: not evaluated: {self.dead}")
                continue
            output, error = self._form(form)
            shown.append(output)
            if error:
                errors.append(error)
        return "".join(shown), "\n".join(errors)

    def _form(self, form: Any) -> tuple[str, str]:
        """Evaluate one form; return (its output, what went wrong at it or '')."""
        at = self._at(form)
        new = {k: v for k, v in _literals(form).items() if k not in self.known}
        if new:
            self.known.update(new)
            restored = self._restore()
            if restored:
                self.failed += 1
                return "", f"{at}: not evaluated: {restored}"
        try:
            res = self.machine.feed([form])
        except MachineError as exc:
            return "", self._stopped(at, str(exc))
        shown = [t for t in res.tokens if not t.startswith("error:")]
        errors = [t for t in res.tokens if t.startswith("error:")]
        if res.mismatch is not None:
            self.mismatch = True
            self.dead = f"check backend mismatch at {res.mismatch}"
            return render(shown), f"{at}: {self.dead}"
        if res.reason not in ("input_exhausted", "halted"):
            why = f"the machine stopped ({res.reason}) after {res.timesteps} timesteps"
            return render(shown), self._stopped(at, why)
        self.halted = res.reason == "halted"
        self.history.append(form)
        if errors:
            self.failed += 1
        return render(shown), "\n".join(f"{at}: uncaught {e}" for e in errors)

    def _stopped(self, at: str, why: str) -> str:
        """The machine stopped in the form at `at`: count it, put a fresh machine where
        the session was (replaying the forms before it), and return the message."""
        self.failed += 1
        restored = self._restore()
        if restored:
            return f"{at}: {why}; {restored}"
        return f"{at}: {why}; the session goes on without this form"

    def _build(self) -> Machine:
        """A fresh machine for the session: the bare session machine, or one built for
        the known atoms as `neuroceril run --repl` builds it (the REPL after a quoted
        list of them)."""
        if not self.known:
            return MachineSession(self.backend, **self.options)
        program = [
            SList([Symbol("quote"), SList(list(self.known.values()))]),
            SList([Symbol("repl")]),
        ]
        sizes = self.options["sizes"] or Sizes.for_program(load(program)[0], capacity=4.0)
        return Machine(program, self.backend, **{**self.options, "sizes": sizes})

    def _restore(self) -> str:
        """Put a fresh machine where the session was, replaying the forms evaluated so
        far; return '' or, when that fails, why the session cannot go on (also kept in
        `dead`)."""
        try:
            self.machine = self._build()
            for form in self.history:
                res = self.machine.feed([form])
                if res.reason not in ("input_exhausted", "halted") or res.mismatch is not None:
                    raise MachineError(f"replaying the session stopped: {res.reason}")
        except MachineError as exc:
            self.dead = f"the session could not be restored ({exc})"
            return self.dead
        return ""


def _literals(form: Any) -> dict[tuple[type, str], Any]:
    """The atoms of a form that a machine must be built knowing (numbers, strings, the
    extensions' names), by (type, lexicon symbol)."""
    out: dict[tuple[type, str], Any] = {}
    stack = [form]
    while stack:  # no recursion: a form may nest deeper than Python's stack
        x = stack.pop()
        if isinstance(x, list):
            stack.extend(reversed(x))
        elif atom_type(x) in ("number", "string") or (
            isinstance(x, Symbol) and x.name in EXTENSION_PRIMITIVES
        ):
            # by the lexicon's name: 2.0 and 2.00 are one value, but two names
            out.setdefault((type(x), symbol_text(x)), x)
    return out


def repl(
    lines: Iterable[str],
    out: TextIO,
    backend: str = "emulated",
    *,
    err: TextIO | None = None,
    prompts: bool = False,
    seed: int = 0,
    sizes: Sizes | None = None,
    max_steps: int = 50_000_000,
) -> int:
    """Take input lines and an output stream; run the session, return its exit status
    at end of input (0 if every form was read and evaluated cleanly; see the module
    docstring).

    Errors go to `err` (default `out`); prompts are written to `out` when `prompts`.
    One machine serves the whole session (a fresh one after a stop of the machine).
    """
    err = err or out
    expected: list[Any] = []
    if not prompts:
        # A script: read it to its end, so one machine built for its atoms serves it all
        # (input that does not read is left to the session to report, form by form).
        lines = list(lines)
        try:
            expected = read_all("\n".join(x.rstrip("\n") for x in lines), FILENAME)
        except ReaderError:
            pass
    session = Session(backend, seed=seed, sizes=sizes, max_steps=max_steps, expected=expected)
    source: Iterator[str] = iter(lines)
    while not session.halted:  # (halt) ends the session as the end of input does
        if prompts:
            out.write(session.prompt)
            out.flush()
        line = next(source, None)
        if line is None:
            break
        _show(session.feed(line), out, err)
    if prompts:
        out.write("\n")
    _show(("", session.finish()), out, err)
    return session.status


def interactive(
    backend: str = "emulated",
    *,
    seed: int = 0,
    sizes: Sizes | None = None,
    max_steps: int = 50_000_000,
) -> int:
    """Run the session on the terminal (line editing if available); return 0 on EOF.

    Ctrl-C drops the input being typed; Ctrl-D ends the session.
    """
    try:
        import readline  # noqa: F401  (importing it gives input() line editing)
    except ImportError:
        pass
    session = Session(backend, seed=seed, sizes=sizes, max_steps=max_steps)
    print("NeuroCERIL machine REPL (one machine for the session). Ctrl-D exits.")
    while True:
        try:
            line = input(session.prompt)
        except EOFError:
            print()
            break
        except KeyboardInterrupt:
            session.pending = []
            print()
            continue
        _show(session.feed(line), sys.stdout, sys.stderr)
        if session.halted:
            break
    _show(("", session.finish()), sys.stdout, sys.stderr)
    return 0


def _show(result: tuple[str, str], out: TextIO, err: TextIO) -> None:
    output, error = result
    if output:
        out.write(output)
        if not output.endswith("\n"):
            out.write("\n")
        out.flush()
    if error:
        err.write(error + "\n")
        err.flush()
