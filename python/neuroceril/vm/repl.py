"""`neuroceril repl`: an interactive session on the machine, by replay.

The machine has no runtime reader yet: a program is laid out in memory before the
network is built, and a built network cannot take more source. So each input replays
the session on a fresh machine: the session keeps the list of accepted expressions and,
for every new input, builds and runs a fresh machine on all of them, then prints only
the output produced after the previous inputs' output. Each input therefore costs a
whole run of the session so far (quadratic in the session's length), and definitions
persist because they are re-evaluated, not because the machine remembers them.

An input that does not read (reported as ``<repl>:line:col: message``, lines counted
over the whole session), ends in an uncaught machine error, or hits the step limit is
reported and dropped from the session, so the next input runs as if it was never typed.
The prompt is ``> ``, and ``. `` while the input so far has an unclosed ``(`` or string.
Only printed output is shown: the machine does not echo the values of expressions.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator
from typing import Any, TextIO

from ..reader import ReaderError, read_all
from .build import Sizes
from .machine import BACKENDS, MachineError, render, run_program

__all__ = ["Session", "repl", "interactive", "PROMPT", "CONTINUE", "FILENAME"]

PROMPT, CONTINUE, FILENAME = "> ", ". ", "<repl>"
# Reader messages meaning "the input is not finished yet" rather than "it is wrong".
_INCOMPLETE = ("unclosed '('", "unterminated string")


class Session:
    """A REPL session: the accepted expressions and the output they have printed."""

    def __init__(
        self,
        backend: str = "emulated",
        *,
        seed: int = 0,
        sizes: Sizes | None = None,
        max_steps: int = 50_000_000,
    ) -> None:
        """Take the backend and run options used for every replay."""
        if backend not in BACKENDS:
            raise ValueError(f"unknown backend {backend!r}; expected one of {BACKENDS}")
        self.backend, self.seed, self.sizes, self.max_steps = backend, seed, sizes, max_steps
        self.exprs: list[Any] = []
        self.printed = ""  # rendered output of the accepted expressions
        self.pending: list[str] = []  # lines of an input still being typed
        self.first_line = 1  # session line number of the pending input's first line
        self.lines_read = 0

    @property
    def prompt(self) -> str:
        """Return the prompt to show before the next line."""
        return CONTINUE if self.pending else PROMPT

    def feed(self, line: str) -> tuple[str, str]:
        """Take one line of input; return (new output, error message), either may be ''.

        Lines are buffered until they read as complete expressions; then the session is
        replayed with them appended.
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
        return self._replay(exprs)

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

    def _replay(self, new: list[Any]) -> tuple[str, str]:
        exprs = self.exprs + new
        try:
            res = run_program(
                exprs, self.backend, seed=self.seed, sizes=self.sizes, max_steps=self.max_steps
            )
        except MachineError as exc:
            return "", f"error: {exc}"
        if res.mismatch is not None:
            return self._fresh(res.output), f"check backend mismatch at {res.mismatch}"
        if res.error is not None:
            cut = res.tokens.index(res.error)
            return self._fresh(render(res.tokens[:cut])), res.error
        if res.reason != "halted":
            stop = f"stopped after {res.timesteps} timesteps ({res.reason})"
            return self._fresh(res.output), stop
        fresh = self._fresh(res.output)
        self.exprs, self.printed = exprs, res.output
        return fresh, ""

    def _fresh(self, output: str) -> str:
        # Replays are deterministic, so the old output is a prefix of the new one; if a
        # backend ever breaks that, show everything rather than hide a divergence.
        if output.startswith(self.printed):
            return output[len(self.printed) :]
        return output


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
    Each input replays the session on a fresh machine.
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
    print("NeuroCERIL machine; each input replays the session on a fresh machine. Ctrl-D exits.")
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
