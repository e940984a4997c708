"""`neuroceril run FILE`: read a LISP file, run it on a backend, report the outcome.

Takes the parsed command-line options; prints the program's output on stdout and
diagnostics on stderr, optionally writes a stats JSON file, and returns the exit status:

* 0 -- the program ran to its end (halted) with no uncaught error;
* 1 -- an uncaught machine error (``error:...``), a backend failure, or the step limit;
* 2 -- the file cannot be read or does not parse (``file:line:col: message``);
* 3 -- the check backend found the network disagreeing with the emulator.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any, TextIO

from ..reader import ReaderError, read_all
from .build import Sizes
from .machine import BACKENDS, MachineError, RunResult, render, run_program

__all__ = [
    "EXIT_OK",
    "EXIT_ERROR",
    "EXIT_USAGE",
    "EXIT_MISMATCH",
    "make_sizes",
    "run_file",
    "split_error",
    "stats",
]

EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_MISMATCH = 0, 1, 2, 3
DEFAULT_MAX_STEPS = 50_000_000


def make_sizes(mem: int | None, ns: int | None) -> Sizes | None:
    """Take the --mem/--ns options (None = default); return Sizes, or None for defaults."""
    if mem is None and ns is None:
        return None
    base = Sizes()
    return Sizes(mem=mem or base.mem, ns=ns or base.ns)


def split_error(result: RunResult) -> tuple[str, str | None]:
    """Take a RunResult; return (text printed before any uncaught error, the error token).

    The machine prints an uncaught error as an ordinary output token and halts, so the
    token is cut off here to send it to stderr rather than mix it into stdout.
    """
    if result.error is None:
        return result.output, None
    cut = result.tokens.index(result.error)
    return render(result.tokens[:cut]), result.error


def stats(
    result: RunResult, backend: str, seed: int, wall: float, sizes: Sizes | None
) -> dict[str, Any]:
    """Take a run's result, its settings and wall time in seconds; return the stats dict."""
    sizes = sizes or Sizes()
    return {
        "backend": backend,
        "seed": seed,
        "timesteps": result.timesteps,
        "reason": result.reason,
        "metrics": dict(result.metrics),
        "wall_seconds": wall,
        "timesteps_per_second": result.timesteps / wall if wall > 0 else None,
        "sizes": {"mem": sizes.mem, "ns": sizes.ns},
    }


def run_file(
    path: str,
    *,
    backend: str = "emulated",
    seed: int = 0,
    sizes: Sizes | None = None,
    max_steps: int = DEFAULT_MAX_STEPS,
    stats_json: str | None = None,
    stdout: TextIO | None = None,
    stderr: TextIO | None = None,
) -> int:
    """Take a LISP file path and run options; print the output, return the exit status."""
    out = stdout or sys.stdout
    err = stderr or sys.stderr
    if backend not in BACKENDS:
        print(f"neuroceril run: unknown backend {backend!r}", file=err)
        return EXIT_USAGE
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        print(f"neuroceril run: {path}: no such file", file=err)
        return EXIT_USAGE
    except (OSError, UnicodeDecodeError) as exc:
        print(f"neuroceril run: cannot read {path}: {exc}", file=err)
        return EXIT_USAGE
    try:
        exprs = read_all(text, path)
    except ReaderError as exc:
        print(exc, file=err)  # str(exc) is already "file:line:col: message"
        return EXIT_USAGE

    start = time.perf_counter()
    try:
        result = run_program(exprs, backend, seed=seed, sizes=sizes, max_steps=max_steps)
    except MachineError as exc:
        print(f"neuroceril run: {exc}", file=err)
        return EXIT_ERROR
    wall = time.perf_counter() - start

    printed, error = split_error(result)
    out.write(printed)
    out.flush()
    if stats_json is not None:
        Path(stats_json).write_text(
            json.dumps(stats(result, backend, seed, wall, sizes), indent=2) + "\n",
            encoding="utf-8",
        )
    if result.mismatch is not None:
        print(f"{path}: check backend mismatch at {result.mismatch}", file=err)
        return EXIT_MISMATCH
    if error is not None:
        print(f"{path}: uncaught {error}", file=err)
        return EXIT_ERROR
    if result.reason != "halted":
        print(f"{path}: stopped after {result.timesteps} timesteps ({result.reason})", file=err)
        return EXIT_ERROR
    return EXIT_OK
