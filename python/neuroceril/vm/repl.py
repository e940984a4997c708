"""`neuroceril repl`: an interactive session with the machine's own read-eval-print loop.

One machine runs for the whole session (`neuroceril.vm.machine.Session`): it reads each
input expression from its input tokens with the `read` microcode, evaluates it, prints
its value, and waits for the next input -- so definitions persist because the machine
remembers them. An uncaught error is caught by the machine's REPL handler, reported, and
the loop goes on. Python buffers lines until they read as complete expressions (a
reader error is reported as ``<repl>:line:col: message``, lines counted over the whole
session) and serves the tokens. The prompt is ``> ``, and ``. `` while the input so far
has an unclosed ``(`` or string.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator
from typing import Any, TextIO

from ..formats.reader import ReaderError, read_all
from .build import Sizes
from .machine import MachineError, render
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
    ) -> None:
        """Take the backend and run options of the machine (which validates them)."""
        self.machine = MachineSession(backend, seed=seed, sizes=sizes, max_steps=max_steps)
        self.pending: list[str] = []  # lines of an input still being typed
        self.first_line = 1  # session line number of the pending input's first line
        self.lines_read = 0
        self.dead = ""  # why the machine stopped for good, if it did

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
            return self._where(exc)
        return ""

    def _where(self, exc: ReaderError) -> str:
        # The reader counts lines from the start of this input; report session lines.
        line = self.first_line + exc.line - 1
        return f"{FILENAME}:{line}:{exc.column}: {exc.message}"

    def _evaluate(self, new: list[Any]) -> tuple[str, str]:
        if self.dead:
            return "", self.dead
        try:
            res = self.machine.feed(new)
        except MachineError as exc:
            self.dead = f"error: {exc}"
            return "", self.dead
        shown = [t for t in res.tokens if not t.startswith("error:")]
        errors = [t for t in res.tokens if t.startswith("error:")]
        if res.mismatch is not None:
            self.dead = f"check backend mismatch at {res.mismatch}"
            return render(shown), self.dead
        if res.reason not in ("input_exhausted",):
            self.dead = f"the machine stopped ({res.reason}) after {res.timesteps} timesteps"
            return render(shown), self.dead
        return render(shown), "\n".join(errors)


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
    """Take input lines and an output stream; run the session, return 0 at end of input.

    Errors go to `err` (default `out`); prompts are written to `out` when `prompts`.
    One machine serves the whole session.
    """
    err = err or out
    session = Session(backend, seed=seed, sizes=sizes, max_steps=max_steps)
    source: Iterator[str] = iter(lines)
    while True:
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
    return 0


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
