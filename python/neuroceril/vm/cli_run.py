"""`neuroceril run FILE`: read a LISP file, run it on a backend, report the outcome.

Two ways to run a file, as the authors' harnesses do:

* as a program (the default): the file's expressions are evaluated in turn and the run
  prints only what they print; `(read)` takes the expressions of ``--input FILE2`` one
  by one, and NIL once they are used up;
* as a REPL session (``--repl``): the machine's own read-eval-print loop reads the file,
  evaluates each top-level form and prints its value after what the form printed; a
  `(read)` inside a form takes the next expression of the file. The session ends at the
  end of the file or at `(halt)`.

Takes the parsed command-line options; prints the program's output on stdout and
diagnostics on stderr, optionally writes a stats JSON file, and returns the exit status:

* 0 -- the program ran to its end with no uncaught error;
* 1 -- an uncaught machine error (``error:...``), a backend failure, or the step limit;
* 2 -- a file cannot be read, does not parse, or breaks a rule of the language
  (``file:line:col: message``); memories given (``--mem``/``--ns``) too small to build
  the machine for the program (the message names the least that builds); an output
  (``--stats-json``) that cannot be written;
* 3 -- the check backend found the network disagreeing with the emulator.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from ..formats.outputs import cannot_write, output_problem
from ..formats.reader import ReaderError, SList, Symbol, pos_of, read_all
from .build import Sizes
from .machine import (
    BACKENDS,
    Machine,
    MachineError,
    RunResult,
    _metrics,
    _offer,
    render,
    tokens_of,
)
from .profile import Profile, profile_run
from .syntax import check_program

__all__ = [
    "EXIT_OK",
    "EXIT_ERROR",
    "EXIT_USAGE",
    "EXIT_MISMATCH",
    "MODES",
    "MachineStop",
    "Outcome",
    "make_sizes",
    "run_exprs",
    "run_file",
    "split_error",
    "error_message",
    "stop_message",
    "stats",
    "build_minimum",
    "sizes_problem",
]

EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_MISMATCH = 0, 1, 2, 3
DEFAULT_MAX_STEPS = 50_000_000
MODES = ("prog", "repl")
NIL = Symbol("NIL")


@dataclass
class Outcome:
    """A whole run: what it printed (with the timestep of each token where the backend
    tells it), why it stopped, and the machine, for its metrics."""

    tokens: list[str]
    reason: str
    timesteps: int
    machine: Machine
    times: list[int | None] = field(default_factory=list)
    mismatch: Any = None
    sizes: Sizes | None = None

    @property
    def output(self) -> str:
        """Return the printed tokens as text (see machine.render)."""
        return render(self.tokens)

    @property
    def error(self) -> str | None:
        """Return the first uncaught error token printed, or None."""
        return next((t for t in self.tokens if t.startswith("error:")), None)

    @property
    def printed(self) -> list[str]:
        """Return the printed tokens without line breaks and markers, one per value
        token: what the authors' expected outputs list, one per line."""
        return [t for t in self.tokens if not t.startswith("<")]

    def metrics(self, since_token: str | None = None) -> dict[str, int]:
        """Return the run's memory metrics (attractors, transitions, bindings,
        namespaces, timesteps), counted from the first print of `since_token` on (from
        the start if None or never printed). Needs a backend that times its output."""
        since = 0
        if since_token is not None and since_token in self.tokens:
            at = self.times[self.tokens.index(since_token)]
            if at is None:
                raise ValueError("this backend does not time its output")
            since = at
        counts, _ = _metrics(self.machine.built, since)
        counts["timesteps"] = self.timesteps - since
        return counts

    def result(self) -> RunResult:
        """Return the outcome as a RunResult (tokens, reason, timesteps, metrics)."""
        return RunResult(
            self.output,
            self.tokens,
            self.reason,
            self.timesteps,
            self.metrics() if self.mismatch is None else {},
            self.error,
            self.mismatch,
        )


def make_sizes(mem: int | None, ns: int | None) -> Sizes | None:
    """Take the --mem/--ns options (None = default); return Sizes, or None for defaults."""
    if mem is None and ns is None:
        return None
    base = Sizes()
    return Sizes(mem=mem or base.mem, ns=ns or base.ns)


def build_minimum(exprs: list[Any] | None, mode: str = "prog", layout: str = "unified") -> Sizes:
    """Take a program's expressions (None: a REPL session's machine, which has none), its
    mode and layout; return the smallest orthogonal Sizes the machine can be built at,
    with no room for what a run learns (the lexicon's atoms counted as the builder adds
    them, from an emulated build)."""
    program = None if exprs is None else _program(exprs, mode)
    built = Machine(program, "emulated", layout=layout).built
    return Sizes.for_counts(built.image, 0, 0, headroom=1.0, input_names=0)


def sizes_problem(
    exc: BaseException,
    sizes: Sizes | None,
    exprs: list[Any] | None,
    mode: str = "prog",
    layout: str = "unified",
) -> str:
    """Take the error that stopped the machine's build (a CapacityError, a MemoryError),
    the Sizes given and the program; return what to tell the user: which of --mem/--ns is
    below the least that builds (the builder rounds a size up, so that least is half the
    rounded minimum plus one), or why else it could not be built."""
    if isinstance(exc, MemoryError):
        return f"not enough memory to build the machine at these sizes ({exc})"
    least = build_minimum(exprs, mode, layout)
    what = "a REPL session" if exprs is None else "this program"
    given = sizes or Sizes()
    short = [
        f"--{name} {value} is too small for {what}: the machine needs --{name} "
        f"{need // 2 + 1} or more to be built (rounded up to {need} units)"
        for name, value, need in (("mem", given.mem, least.mem), ("ns", given.ns, least.ns))
        if value < need // 2 + 1
    ]
    if not short:
        return f"the machine cannot be built at these sizes: {exc}"
    return (
        "; ".join(short) + ", and more for what a run learns (leave the option out to size "
        "the memories for the run)"
    )


def _atoms(exprs: list[Any]) -> list[Any]:
    """The distinct atoms of some expressions, in order of appearance."""
    seen: dict[tuple[type, str], Any] = {}
    stack = list(reversed(exprs))
    while stack:
        x = stack.pop()
        if isinstance(x, list):
            stack.extend(reversed(x))
        else:
            seen.setdefault((type(x), str(x)), x)
    return list(seen.values())


def _program(exprs: list[Any], mode: str) -> list[Any]:
    """The program the machine is built with. A REPL session is the program (repl),
    preceded by a quoted list of the session's atoms, so that the lexicon and the
    memories are sized for what the session reads."""
    if mode == "prog":
        return exprs
    return [SList([Symbol("quote"), SList(_atoms(exprs))]), SList([Symbol("repl")])]


def _machine(
    exprs: list[Any],
    mode: str,
    backend: str,
    seed: int,
    sizes: Sizes | None,
    max_steps: int,
    layout: str = "unified",
) -> Machine:
    program = _program(exprs, mode)
    # The log of events: Outcome.metrics counts from any token's print.
    return Machine(
        program,
        backend,
        seed=seed,
        sizes=sizes,
        max_steps=max_steps,
        layout=layout,
        record_events=True,
    )


def run_exprs(
    exprs: list[Any],
    *,
    mode: str = "prog",
    inputs: list[Any] | None = None,
    backend: str = "emulated",
    seed: int = 0,
    sizes: Sizes | None = None,
    max_steps: int = DEFAULT_MAX_STEPS,
    capacity: float = 1.0,
    layout: str = "unified",
    profile: Profile | None = None,
) -> Outcome:
    """Run expressions as a program (`inputs` served to (read), then NIL) or as a REPL
    session (the expressions are its input); returns the Outcome.

    On the neural and check backends without `sizes`, the memories are sized from an
    emulated rehearsal of the same run (Sizes.for_run with `capacity`), since a REPL
    session learns every expression it reads. `layout` is the machine's memory layout
    (unified or separated). With a `profile` (emulated only) the run's timesteps are
    added to it by LISP function (:mod:`neuroceril.vm.profile`)."""
    if mode not in MODES:
        raise ValueError(f"unknown mode {mode!r}; expected one of {', '.join(MODES)}")
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; expected one of {', '.join(BACKENDS)}")
    if backend != "emulated" and sizes is None:
        rehearsal = run_exprs(exprs, mode=mode, inputs=inputs, max_steps=max_steps, seed=seed)
        sizes = Sizes.for_run(rehearsal.machine.built.image, rehearsal.metrics(), capacity)
    machine = _machine(exprs, mode, backend, seed, sizes, max_steps, layout)
    feed = list(inputs or []) if mode == "prog" else [*exprs, *(inputs or [])]
    tokens: list[str] = []
    times: list[int | None] = []
    while True:
        machine.max_steps = max_steps - machine.timesteps
        try:
            reason, printed, mismatch = _feed(machine, feed, profile)
        except MachineError as exc:
            raise MachineStop(str(exc), machine, feed) from exc
        tokens += [s for _, s in printed]
        times += [t for t, _ in printed]
        # A program that reads past its input gets NIL, like an end-of-file value; a
        # REPL session ends when its input does.
        if reason != "input_exhausted" or mode == "repl" or machine.max_steps <= 0:
            break
        feed = [NIL]
    return Outcome(tokens, reason, machine.timesteps, machine, times, mismatch, sizes)


def _feed(
    machine: Machine, exprs: list[Any], profile: Profile | None = None
) -> tuple[str, list[tuple[int | None, str]], Any]:
    """Give the machine expressions to read and run it (one timestep at a time into
    `profile`, if given); returns (stop reason, printed (timestep, token) pairs,
    mismatch). The check backend does not time its output."""
    if machine.lock is not None:
        res = machine.feed(exprs)
        return res.reason, [(None, t) for t in res.tokens], res.mismatch
    tokens = tokens_of(exprs)
    _offer(machine.built, tokens)
    if profile is not None:
        return (*profile_run(machine, tokens, profile), None)
    reason, printed = machine._run(tokens, None)
    return reason, printed, None


class MachineStop(MachineError):
    """The machine stopped itself in a run of run_exprs (a stack overflow, a full
    memory, the self-check): the MachineError, with the stopped `machine`, whose
    registers tell where it was, and the expressions it was fed (`feed`), of which it
    had read some (:func:`stop_message`)."""

    def __init__(self, message: str, machine: Machine, feed: list[Any]) -> None:
        super().__init__(message)
        self.machine = machine
        self.feed = feed


def _read_last(stop: MachineStop) -> Any | None:
    """The expression of the feed whose tokens the machine read last (None: none)."""
    consumed = len(tokens_of(stop.feed)) - stop.machine.networks()[0].pending_inputs
    seen = 0
    for x in stop.feed if consumed > 0 else ():
        seen += len(tokens_of([x]))
        if seen >= consumed:
            return x
    return None


def _ex_place(machine: Machine, path: str) -> tuple[str, str]:
    """(where, more): the source place of the expression in the machine's ex register
    (the file when the machine cannot tell), and where else the same expression is."""
    built = machine.built
    region = built.net.region("ex")
    name = region.symbol if built.symbolic else region.decode_output()[0]
    places = built.image.where.get(name, []) if name in built.image.cells else []
    if not places:
        return path, ""
    also = ", ".join(f"{p.line}:{p.column}" for p in places[1:])
    return str(places[0]), f" (the same expression is also at {also})" if also else ""


def stop_message(
    stop: MachineStop, path: str, input_path: str | None = None, repl: bool = False
) -> str:
    """Take a stop of the machine in a run of the program at `path`; return
    ``file:line:col: the machine stopped[ reading PLACE]: <why>``. A program names the
    expression it was evaluating (the ex register holds it: the call whose evaluation
    overflowed the stack, or the (read) that was reading the input) and, when it
    stopped in the reader, the input expression it was reading; a REPL session (`repl`)
    names the form it read last."""
    last = _read_last(stop)
    if repl:
        pos = pos_of(last)
        return f"{pos if pos is not None else path}: the machine stopped: {stop}"
    where, more = _ex_place(stop.machine, path)
    built = stop.machine.built
    ctrl = built.net.region("ctrl")
    state = ctrl.symbol if built.symbolic else ctrl.decode_output()[0]
    reading = ""
    if input_path and str(state or "").split("/")[0] in _READ_ROUTINES:
        pos = pos_of(last)
        reading = f" reading {pos if pos is not None else input_path}"
    return f"{where}: the machine stopped{reading}: {stop}{more}"


# The reader's routines (vm.routines.reader): a stop in them is a stop reading input.
_READ_ROUTINES = ("read_expr", "read_list", "intern", "prim_read")


def error_message(outcome: Outcome, path: str, error: str) -> str:
    """Take the outcome of a run that stopped on an uncaught error; return the message
    ``file:line:col: uncaught error:... <what>``, with the place in the source where it
    happened (just the file when the machine cannot tell).

    Every error leaves the expression it concerns in the ex register (the form, the
    arguments left over, or the unbound symbol); its cell's source positions are known
    from the program image (identical expressions share a cell, so there may be
    several)."""
    built = outcome.machine.built
    region = built.net.region("ex")
    name = region.symbol if built.symbolic else region.decode_output()[0]
    cell = built.image.cells.get(name) if name else None
    what = f" {cell.symbol}" if cell is not None and cell.symbol else ""
    where, more = _ex_place(outcome.machine, path)
    return f"{where}: uncaught {error}{what}{more}"


def split_error(result: RunResult | Outcome) -> tuple[str, str | None]:
    """Take a run's result; return (text printed before any uncaught error, the error).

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


def _read_file(path: str, err: TextIO, what: str = "") -> list[Any] | None:
    """Read and parse a LISP file; print why not and return None if it cannot be."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        print(f"neuroceril run: {what}{path}: no such file", file=err)
        return None
    except (OSError, UnicodeDecodeError) as exc:
        print(f"neuroceril run: cannot read {what}{path}: {exc}", file=err)
        return None
    try:
        return read_all(text, path)
    except ReaderError as exc:
        print(exc, file=err)  # str(exc) is already "file:line:col: message"
        return None


def run_file(
    path: str,
    *,
    backend: str = "emulated",
    seed: int = 0,
    sizes: Sizes | None = None,
    max_steps: int = DEFAULT_MAX_STEPS,
    stats_json: str | None = None,
    input_path: str | None = None,
    repl: bool = False,
    stdout: TextIO | None = None,
    stderr: TextIO | None = None,
    layout: str = "unified",
    profile: int | None = None,
) -> int:
    """Take a LISP file path and run options; print the output, return the exit status.

    `input_path` names a file whose expressions (read) returns; `repl` runs the file as
    a REPL session (see the module docstring); `profile` N prints to stderr, after the
    run, the N LISP functions of most timesteps (:mod:`neuroceril.vm.profile`)."""
    out = stdout or sys.stdout
    err = stderr or sys.stderr
    if backend not in BACKENDS:
        print(f"neuroceril run: unknown backend {backend!r}", file=err)
        return EXIT_USAGE
    if profile is not None and backend != "emulated":
        print(
            "neuroceril run: --profile reads the machine's registers as symbols: it needs "
            "--backend emulated",
            file=err,
        )
        return EXIT_USAGE
    timed = Profile() if profile is not None else None
    loaded = _load(path, input_path, repl, err)
    if loaded is None:
        return EXIT_USAGE
    exprs, inputs = loaded
    mode = "repl" if repl else "prog"
    start = time.perf_counter()
    import neuroceril_cpp as nc

    try:
        outcome = run_exprs(
            exprs,
            mode=mode,
            inputs=inputs,
            backend=backend,
            seed=seed,
            sizes=sizes,
            max_steps=max_steps,
            layout=layout,
            profile=timed,
        )
    except MachineStop as stop:
        print(stop_message(stop, path, input_path, repl), file=err)
        return EXIT_ERROR
    except MachineError as exc:
        print(f"neuroceril run: {exc}", file=err)
        return EXIT_ERROR
    except (nc.CapacityError, MemoryError) as exc:
        # A run's own overflow is a MachineError; this is the build, at sizes given.
        print(f"neuroceril run: {sizes_problem(exc, sizes, exprs, mode, layout)}", file=err)
        return EXIT_USAGE
    wall = time.perf_counter() - start
    result = outcome.result()

    if repl:
        # The session reports an uncaught error and goes on, as the REPL does.
        printed = render([t for t in outcome.tokens if not t.startswith("error:")])
        errors = [t for t in outcome.tokens if t.startswith("error:")]
    else:
        printed, error = split_error(outcome)
        errors = [error] if error else []
    out.write(printed)
    out.flush()
    if timed is not None and profile is not None:
        print(timed.table(profile), file=err)
    if stats_json is not None:
        text = json.dumps(stats(result, backend, seed, wall, outcome.sizes or sizes), indent=2)
        problem = output_problem(stats_json)
        if problem is None:
            try:
                Path(stats_json).write_text(text + "\n", encoding="utf-8")
            except OSError as exc:
                problem = exc.strerror or str(exc)
        if problem is not None:
            return cannot_write("run", "--stats-json", stats_json, problem, err)
    return _status(outcome, path, repl, errors, err)


def _load(
    path: str, input_path: str | None, repl: bool, err: TextIO
) -> tuple[list[Any], list[Any]] | None:
    """The program's expressions and its input's, checked; None (the problems printed
    to `err`) if a file cannot be read or the program is not well formed."""
    exprs = _read_file(path, err)
    if exprs is None:
        return None
    inputs: list[Any] = []
    if input_path is not None:
        read = _read_file(input_path, err, "input ")
        if read is None:
            return None
        inputs = read
    problems = check_program(exprs, session=repl)
    for p in problems:
        print(p, file=err)
    return None if problems else (exprs, inputs)


def _status(outcome: Outcome, path: str, repl: bool, errors: list[str], err: TextIO) -> int:
    """How a run ended, as the exit status, with what went wrong printed to `err`."""
    if outcome.mismatch is not None:
        print(f"{path}: check backend mismatch at {outcome.mismatch}", file=err)
        return EXIT_MISMATCH
    if errors and not repl:
        print(error_message(outcome, path, errors[0]), file=err)
    for e in errors if repl else []:
        print(f"{path}: uncaught {e}", file=err)
    if errors:
        return EXIT_ERROR
    finished = ("halted", "input_exhausted") if repl else ("halted",)
    if outcome.reason not in finished:
        print(f"{path}: stopped after {outcome.timesteps} timesteps ({outcome.reason})", file=err)
        return EXIT_ERROR
    return EXIT_OK
