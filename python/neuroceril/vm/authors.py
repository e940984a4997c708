"""The authors' programs as reference data: NeuroLISP's and NeuroCERIL's LISP programs
with what their interpreters print, read from a directory laid out as
``../shared/reference/authors-programs`` (README there): ``NAME.lisp``, optional
``NAME.input``, ``NAME.expected`` (one printed token per line) and ``manifest.json``
(each program's mode, repl or prog).

Takes the directory and a program's name; returns a :class:`Program` that
:func:`run` runs on our machine as the authors' harness ran it, and :func:`verdict`
compares with what the authors' interpreter printed. Nothing here is the authors'
code; their files are read where they are, never copied.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..formats.reader import read_all
from .cli_run import Outcome, run_exprs

__all__ = [
    "Program",
    "HARNESS_INPUTS",
    "NEUROLISP_COND",
    "LARGE",
    "names",
    "load",
    "run",
    "verdict",
]

# Three NeuroLISP programs read input that the reference set does not hold: their
# harness (test_neurolisp.py) passed it inline. These are those inputs, one token each.
HARNESS_INPUTS = {
    "nl_cfg": "append echo copy reverse repeat swap f g h , repeat i j $",
    "nl_cfg_mini": "remove-first copy f g h , copy i j $",
    "nl_stack": "0 1 2 3 $",
}
# Programs whose expected output (NeuroLISP's) relies on NeuroLISP's cond, which took
# only a clause's first form: a misplaced parenthesis puts (true x) inside a clause.
# NeuroCERIL's cond, and ours, evaluate every form, so (true x) is a call of true: an
# error, as it is on NeuroCERIL's interpreter. Where the dialects disagree NeuroCERIL's
# meaning is followed; these runs print the expected tokens up to that call.
NEUROLISP_COND = {"nl_y", "suite_36"}
# The authors' whole inference program: not among the small programs.
LARGE = ("imitA_", "imitB_", "nc_imitate")


@dataclass
class Program:
    """One of the authors' programs: its expressions, how it runs, what it prints."""

    name: str
    mode: str  # "prog" or "repl"
    exprs: list[Any]
    inputs: list[Any] | None
    expected: list[str]
    kb: str | None = None
    demo: str | None = None

    @property
    def large(self) -> bool:
        """Return True for the authors' inference program (hundreds of thousands of
        timesteps), False for the small test programs."""
        return self.name.startswith(LARGE)


def names(directory: Path) -> list[str]:
    """Take the directory; return the programs' names (from manifest.json), sorted."""
    return sorted(json.loads((directory / "manifest.json").read_text()))


def load(directory: Path, name: str) -> Program:
    """Take the directory and a name; return the Program (ReaderError if a file does not
    read, with its file:line:col)."""
    info = json.loads((directory / "manifest.json").read_text())[name]
    path = directory / f"{name}.lisp"
    exprs = read_all(path.read_text(encoding="utf-8"), str(path))
    inp = directory / f"{name}.input"
    inputs = None
    if inp.exists():
        inputs = read_all(inp.read_text(encoding="utf-8"), str(inp))
    elif name in HARNESS_INPUTS:
        inputs = read_all(HARNESS_INPUTS[name], f"<{name} harness input>")
    expected = (directory / f"{name}.expected").read_text(encoding="utf-8").split()
    return Program(name, info["mode"], exprs, inputs, expected, info.get("kb"), info.get("demo"))


def run(program: Program, backend: str = "emulated", **kw: Any) -> Outcome:
    """Run a program on our machine as the authors' harness did (see cli_run.run_exprs
    for the keywords); returns the Outcome."""
    return run_exprs(program.exprs, mode=program.mode, inputs=program.inputs, backend=backend, **kw)


def verdict(program: Program, outcome: Outcome) -> str:
    """Compare a run with what the authors' interpreter printed. Returns "pass" (the
    same tokens), "neuroceril-cond" (one of NEUROLISP_COND, printing the expected tokens
    up to the call of true and then error:not-a-function, as NeuroCERIL's cond means) or
    "FAIL: ..." with the first difference."""
    got, want = outcome.printed, program.expected
    if outcome.mismatch is not None:
        return f"FAIL: check mismatch at {outcome.mismatch}"
    if program.name in NEUROLISP_COND:
        ok = got[-1:] == ["error:not-a-function"] and got[:-1] == want[: len(got) - 1]
        if ok and len(got) > 1:
            return "neuroceril-cond"
    if got == want:
        return "pass"
    i = next((i for i, (a, b) in enumerate(zip(got, want)) if a != b), min(len(got), len(want)))
    return (
        f"FAIL: token {i}: got {' '.join(got[i : i + 5])!r}, "
        f"expected {' '.join(want[i : i + 5])!r} ({outcome.reason})"
    )
