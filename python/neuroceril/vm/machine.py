"""Running programs on the machine: the neural, emulated and check backends.

Takes LISP source (or expressions from the reader); returns a :class:`RunResult` with
the printed output, the stop reason, timesteps and the run's memory metrics. During a
run Python only steps the network (neural, emulated) or steps both in lockstep and
compares them (check); every decision is the network's.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..formats.reader import read_all
from .build import Built, Sizes, build
from .image import NIL, Image, load, symbol_text
from .interpreter import BEGIN

__all__ = [
    "RunResult",
    "Mismatch",
    "MachineError",
    "Machine",
    "Session",
    "Lockstep",
    "run_source",
    "run_program",
    "render",
    "tokens_of",
]

BACKENDS = ("neural", "emulated", "check")
PROGRESS_BATCH = 10_000  # timesteps between progress reports


class MachineError(RuntimeError):
    """The program stopped on an uncaught error, or a backend went wrong."""


@dataclass
class Mismatch:
    """Where the neural network first disagreed with the emulator (check backend)."""

    timestep: int
    region: str
    neural: str
    emulated: str
    similarity: float

    def __str__(self) -> str:
        return (
            f"timestep {self.timestep}: region '{self.region}' decodes to {self.neural!r} "
            f"(similarity {self.similarity:.2f}) where the emulator has {self.emulated!r}"
        )


@dataclass
class RunResult:
    """What a run on the machine gave: `output`, the printed text (`tokens` rendered);
    `tokens`, the printed lexicon tokens; `reason`, why it ended ("halted",
    "input_exhausted", "max_steps"; "mismatch" on check); `timesteps`, all of the run's;
    `metrics`, the memories learned (attractors, transitions, bindings, namespaces) and
    the timesteps, counted from the program's first `<begin>` print on if it has one
    (`setup_timesteps` before it); `error`, the first `error:...` token printed, if any;
    `mismatch`, the check backend's first difference; `lifespans`, each attractor's
    (first learned, last used) timesteps; `gates`, how often each gate opened; `sizes`,
    each region's units."""

    output: str
    tokens: list[str]
    reason: str
    timesteps: int
    metrics: dict[str, int] = field(default_factory=dict)
    error: str | None = None
    mismatch: Mismatch | None = None
    lifespans: list[tuple[int, int]] = field(default_factory=list)
    gates: dict[str, int] = field(default_factory=dict)
    sizes: dict[str, int] = field(default_factory=dict)


def render(tokens: list[str]) -> str:
    """Printed lexicon tokens as text: lists in parentheses, one line per print."""
    out: list[str] = []
    prev = ""
    for tok in tokens:
        if tok == BEGIN:
            continue
        if tok == "<nl>":
            out.append("\n")
        else:
            if out and prev not in ("(", "<nl>", "") and tok != ")":
                out.append(" ")
            out.append(tok)
        prev = tok
    return "".join(out)


def _metrics(built: Built, since: int = 0) -> tuple[dict[str, int], list[tuple[int, int]]]:
    """Memory metrics and attractor lifespans from the events at or after `since`:
    ({attractors, transitions, bindings, namespaces}, [(first learned, last used)] in
    ascending pattern id). The engine sums them in one pass over its events (the cost of
    a long run's millions of events stays linear and out of Python); an engine module
    without that falls back to `_metrics_from_events`, the reference."""
    net = built.net
    if not hasattr(net, "lifespans"):
        return _metrics_from_events(built, since)
    counts = net.event_counts(since)  # name -> (learnings, new patterns, retrievals)
    metrics = {
        "attractors": int(counts["mem_auto"][1]),
        "transitions": int(counts["mem_mem"][0]),
        "bindings": int(counts["ns_val"][0]),
        "namespaces": int(counts["ns_auto"][1]),
    }
    spans = net.lifespans("mem_auto", since)  # rows (pattern, born, last)
    return metrics, list(zip(spans[:, 1].tolist(), spans[:, 2].tolist()))


def _metrics_from_events(
    built: Built, since: int = 0
) -> tuple[dict[str, int], list[tuple[int, int]]]:
    """`_metrics` computed in numpy from the whole event arrays (the reference)."""
    net = built.net
    ev = net.events()
    names = net.connections
    # The network appends events in time order (its clock only goes back to 0 when the
    # events are cleared too), so the window is a slice: views, no copies of a long run's
    # millions of events.
    start = int(np.searchsorted(ev["t"], since))
    t, conn, kind, detail, pattern = (
        ev[k][start:] for k in ("t", "connection", "kind", "detail", "pattern")
    )
    learn = kind == 0

    def count(name: str, new_only: bool) -> int:
        sel = learn & (conn == names.index(name))
        if new_only:
            sel &= detail == 1
        return int(np.count_nonzero(sel))

    metrics = {
        "attractors": count("mem_auto", True),
        "transitions": count("mem_mem", False),
        "bindings": count("ns_val", False),
        "namespaces": count("ns_auto", True),
    }
    # Lifespans of the attractors learned during the run: first learned -> last retrieved.
    # Patterns are renumbered over the events at hand, so that the cost follows those
    # events, not the number of patterns the machine holds (a feed of an online run).
    mine = (conn == names.index("mem_auto")) & (pattern >= 0)
    t = t[mine].astype(np.int64)
    pattern, kind, detail = pattern[mine], kind[mine], detail[mine]
    _, pid = np.unique(pattern, return_inverse=True)  # ascending pattern ids
    fresh = (kind == 0) & (detail == 1)
    born_t = np.full(int(pid.max(initial=-1)) + 1, -1, dtype=np.int64)
    born_t[pid[fresh][::-1]] = t[fresh][::-1]  # the first learning wins
    seen = ((kind == 1) | fresh) & (born_t[pid] >= 0) & (t >= born_t[pid])
    last_t = born_t.copy()
    np.maximum.at(last_t, pid[seen], t[seen])
    ids = np.flatnonzero(born_t >= 0)
    lifespans = list(zip(born_t[ids].tolist(), last_t[ids].tolist()))
    return metrics, lifespans


def _finish(
    built: Built,
    timed: list[tuple[int, str]],
    reason: str,
    steps: int,
    mismatch: Mismatch | None = None,
) -> RunResult:
    """Collect a run's result from the printed (timestep, symbol) pairs. If the program
    printed <begin>, metrics count from that timestep on."""
    tokens = [s for _, s in timed]
    error = next((t for t in tokens if t.startswith("error:")), None)
    since = next((t for t, s in timed if s == BEGIN), 0)
    metrics, lifespans = _metrics(built, since)
    metrics["timesteps"] = steps - since
    metrics["setup_timesteps"] = since
    net = built.net
    # gate_counts/region_sizes: one call each, whose cost does not grow with the run
    # (stats() sums every connection's weights); older engine modules lack them.
    if hasattr(net, "gate_counts"):
        counted, sizes = net.gate_counts(), net.region_sizes()
    else:
        counted, sizes = net.stats()["gates"], {r: net.region(r).size for r in net.regions}
    gates = {g: n for g, n in counted.items() if n}
    return RunResult(
        render(tokens), tokens, reason, steps, metrics, error, mismatch, lifespans, gates, sizes
    )


def tokens_of(exprs: list[Any]) -> list[str]:
    """Expressions as the lexicon tokens the machine's reader consumes."""
    out: list[str] = []

    def walk(x: Any) -> None:
        if isinstance(x, list):
            out.append("(")
            for item in x:
                walk(item)
            out.append(")")
        else:
            out.append(symbol_text(x))

    for e in exprs:
        walk(e)
    return out


def _offer(built: Built, tokens: list[str]) -> None:
    """Symbol I/O service: put symbols first seen in the input into the lexicon."""
    lex = built.net.region("lex")
    for t in tokens:
        if not lex.has_symbol(t):
            built.net.add_symbol("lex", t)


def run_program(
    exprs: list[Any],
    backend: str = "emulated",
    *,
    seed: int = 0,
    sizes: Sizes | None = None,
    max_steps: int = 50_000_000,
    inputs: list[Any] | None = None,
    progress: Callable[[int], object] | None = None,
    layout: str = "unified",
) -> RunResult:
    """Run expressions on a backend (neural, emulated or check) in a machine `layout`
    (unified or separated); `inputs` are the expressions `(read)` returns, in order;
    `progress` is called with each batch of timesteps done (e.g. a progress bar's
    update)."""
    machine = Machine(exprs, backend, seed=seed, sizes=sizes, max_steps=max_steps, layout=layout)
    return machine.feed(inputs or [], progress=progress)


def run_source(text: str, filename: str = "<string>", **kw: Any) -> RunResult:
    """Read LISP source and run it (see run_program)."""
    return run_program(read_all(text, filename), **kw)


class Machine:
    """A machine that stays up between inputs: built once for a program, then fed
    expressions that its `(read)` calls consume. Each `feed` runs until the program
    halts or waits for input it does not have yet, and returns what it printed.

    With no program it starts in its own read-eval-print loop (a REPL session).

    On the neural backend the network checks itself as it runs (`self_check`, on by
    default): a controller state, printed symbol or branch input that decodes to no
    symbol, a converge with no fixed point, or a pattern space with no free pattern
    stops the run with MachineError naming the timestep and region (its __cause__ is
    neuroceril_cpp.SelfCheckError, with .timestep and .region).

    `layout` is the machine's memory layout (neuroceril.vm.build): unified, or separated
    into the long-term memory the builder flashed and a short-term one for the run,
    which `restart(clear=True)` empties between demonstrations. `representation` is the
    engine's weights on the same codes (spectral, lowrank or dense; see vm.build.build).

    A run's metrics count from the program's print of BEGIN (or the last clear of the
    events); `record_events` also keeps every learning and retrieval event (the
    network's `events()`, and metrics from any timestep), which costs memory that grows
    with the run."""

    def __init__(
        self,
        exprs: list[Any] | None = None,
        backend: str = "emulated",
        *,
        seed: int = 0,
        sizes: Sizes | None = None,
        max_steps: int = 50_000_000,
        self_check: bool = True,
        layout: str = "unified",
        record_events: bool = False,
        representation: str = "spectral",
    ) -> None:
        if backend not in BACKENDS:
            raise ValueError(f"unknown backend {backend!r}; expected one of {', '.join(BACKENDS)}")
        if exprs is None:
            image, program, start = Image(), NIL, "repl/0"
            sizes = sizes or Sizes.for_program(image, capacity=4.0)
        else:
            (image, program), start = load(exprs), "main/0"
        self.backend = backend
        self.layout = layout
        self.max_steps = max_steps
        if backend == "check":
            self.lock: Lockstep | None = Lockstep(
                image,
                program,
                seed,
                sizes,
                start=start,
                layout=layout,
                record_events=record_events,
                representation=representation,
            )
            self.built = self.lock.neural
        else:
            self.lock = None
            self.built = build(
                image,
                program,
                symbolic=backend == "emulated",
                seed=seed,
                sizes=sizes,
                start=start,
                layout=layout,
                record_events=record_events,
                representation=representation,
            )
            self.built.net.self_check = self_check and backend == "neural"
        self.timesteps = 0
        self.halted = False
        # Timesteps between progress reports; a progress callback may change it between
        # batches (a wall budget checked at the run's own pace).
        self.progress_batch = PROGRESS_BATCH

    def feed(self, exprs: list[Any], progress: Callable[[int], object] | None = None) -> RunResult:
        """Give the machine expressions to read and run it; returns what it printed.
        `progress`, if given, is called with each batch of timesteps done."""
        tokens = tokens_of(exprs)
        if self.lock is not None:
            self.lock.feed(tokens)
            res = self.lock.run(self.max_steps, progress)
            self.timesteps = res.timesteps
        else:
            _offer(self.built, tokens)
            reason, printed = self._run(tokens, progress)
            res = _finish(self.built, printed, reason, self.timesteps)
        self.halted = res.reason == "halted"
        return res

    def networks(self) -> list[Any]:
        """The engine networks this machine steps (two on the check backend)."""
        return [self.lock.neural.net, self.lock.emul.net] if self.lock else [self.built.net]

    def restart(self, clear: bool = True) -> None:
        """Start the program again from its first expression, with no input pending.
        With `clear` a separated machine first forgets its short-term memory (everything
        learned since it was built), so it starts as built; a unified machine keeps what
        it learned either way (it has no short-term memory to clear)."""
        for built in [self.lock.neural, self.lock.emul] if self.lock else [self.built]:
            if clear and built.layout == "separated":
                built.net.clear_short_term()
            built.restart()
        if self.lock is not None:
            # Check mode compares from here on; the lockstep holds no learned state.
            self.lock.restart()
        self.halted = False

    def _run(
        self, tokens: list[str], progress: Callable[[int], object] | None
    ) -> tuple[str, list[tuple[int, str]]]:
        # Without a progress callback the engine runs in one call; with one, in batches.
        net, budget, printed = self.built.net, self.max_steps, []
        while True:
            batch = budget if progress is None else min(budget, self.progress_batch)
            try:
                out = net.run(batch, tokens)
            except (RuntimeError, ValueError) as err:
                # ValueError: a damaged network (unit noise, lesions) can hand a learning
                # event an all-zero pattern, which the engine refuses (EngineValueError).
                raise MachineError(
                    f"{self.backend} backend stopped at timestep {net.time}: {err}"
                ) from err
            tokens = []
            self.timesteps += out["steps"]
            budget -= out["steps"]
            printed += [(t, sym) for t, sym, _ in out["outputs"]]
            if progress is not None:
                progress(out["steps"])
            if out["reason"] != "max_steps" or budget <= 0:
                return out["reason"], printed


class Session(Machine):
    """A REPL session: a machine with no program, in its read-eval-print loop, whose
    definitions persist from one feed to the next."""

    def __init__(self, backend: str = "emulated", **kw: Any) -> None:
        super().__init__(None, backend, **kw)


# -- check: both backends in lockstep --------------------------------------------------
_SKIP = ["gates", "nschk"]  # nschk is verified through the match it feeds (cmp)


class Lockstep:
    """The neural and the emulated machine stepped together (neuroceril_cpp.Lockstep);
    stops at the first timestep where a region of the neural one decodes to another
    symbol. Its result carries the neural network's own metrics and lifespans (from
    the network's events), so that they can be compared with the emulator's."""

    # A state this close to the expected pattern decodes to it: another pattern p with
    # cos(p, want) = rho is within SURE*rho + sqrt((1 - SURE^2)(1 - rho^2)) of it, below SURE for
    # any code book whose patterns overlap by rho < 0.25 (random, sparse and Hadamard
    # codes here stay far below). One dot product instead of a full decode.
    SURE = 0.8
    THRESHOLD = 0.5

    def __init__(
        self,
        image: Image,
        program: str,
        seed: int,
        sizes: Sizes | None,
        start: str = "main/0",
        layout: str = "unified",
        record_events: bool = False,
        representation: str = "spectral",
    ) -> None:
        kw: dict[str, Any] = {
            "seed": seed,
            "sizes": sizes,
            "start": start,
            "layout": layout,
            "record_events": record_events,
            "representation": representation,
        }
        self.neural = build(image, program, symbolic=False, **kw)
        self.emul = build(image, program, symbolic=True, **kw)
        self._steps_before = 0
        self.restart()

    def restart(self) -> None:
        """A fresh lockstep over the two networks as they are now (after a restart of the
        machine); steps keep counting from where they were."""
        import neuroceril_cpp as nc

        if hasattr(self, "lock"):
            self._steps_before += self.lock.steps
        self.lock = nc.Lockstep(
            self.neural.net, self.emul.net, _SKIP, sure=self.SURE, threshold=self.THRESHOLD
        )
        self.mismatch: Mismatch | None = None

    @property
    def steps(self) -> int:
        return self._steps_before + self.lock.steps

    def feed(self, tokens: list[str]) -> None:
        """Queue input tokens for `(read)` on both networks alike."""
        for built in (self.neural, self.emul):
            _offer(built, tokens)
        self.lock.feed(tokens)

    def run(self, max_steps: int, progress: Callable[[int], object] | None = None) -> RunResult:
        """Step both networks in lockstep for at most `max_steps` timesteps (calling
        `progress` with each batch done); return the neural network's RunResult, with
        the first mismatch if there was one. Raises MachineError if either network
        stopped itself (a full pattern space, a stack overflow, the self-check)."""
        budget, printed = max_steps, []
        while budget > 0:
            batch = budget if progress is None else min(budget, PROGRESS_BATCH)
            try:
                out = self.lock.run(batch)
            except (RuntimeError, ValueError) as err:
                # Either network stopped itself (a full pattern space, a stack overflow,
                # the neural self-check): the same error as the other backends give.
                raise MachineError(
                    f"check backend stopped at timestep {self.steps}: {err}"
                ) from err
            budget -= out["steps"]
            printed += [(t, sym) for t, sym, _ in out["outputs"]]
            if progress is not None:
                progress(out["steps"])
            if out["mismatch"] is not None or out["reason"] != "max_steps":
                break
        reason = out["reason"]
        mm = out["mismatch"]
        if mm is not None:
            self.mismatch = Mismatch(
                mm["timestep"] + self._steps_before,
                mm["region"],
                mm["neural"],
                mm["emulated"],
                mm["similarity"],
            )
            reason = "mismatch"
        return _finish(self.neural, printed, reason, self.steps, self.mismatch)
