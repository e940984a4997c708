"""Running programs on the machine: the neural, emulated and check backends.

Takes LISP source (or expressions from the reader); returns a :class:`RunResult` with
the printed output, the stop reason, timesteps and the run's memory metrics. During a
run Python only steps the network (neural, emulated) or steps both in lockstep and
compares them (check); every decision is the network's.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..reader import read_all
from .build import Built, Sizes, build
from .image import Image

__all__ = ["RunResult", "Mismatch", "MachineError", "run_source", "run_program", "render"]

BACKENDS = ("neural", "emulated", "check")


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
        if tok == "<nl>":
            out.append("\n")
        else:
            if out and prev not in ("(", "<nl>", "") and tok != ")":
                out.append(" ")
            out.append(tok)
        prev = tok
    return "".join(out)


def load(exprs: list[Any]) -> tuple[Image, str]:
    """Lay a program (its top-level expressions) out in memory; returns the image and
    the cell of the list of expressions."""
    image = Image()
    return image, image.add_list([image.add(e) for e in exprs])


def _metrics(built: Built) -> tuple[dict[str, int], list[tuple[int, int]]]:
    net = built.net
    ev = net.events()
    names = net.connections
    conn = np.asarray(ev["connection"])
    kind = np.asarray(ev["kind"])
    detail = np.asarray(ev["detail"])

    def count(name: str, new_only: bool) -> int:
        sel = (kind == 0) & (conn == names.index(name))
        if new_only:
            sel &= detail == 1
        return int(sel.sum())

    metrics = {
        "attractors": count("mem_auto", True),
        "transitions": count("mem_mem", False),
        "bindings": count("ns_val", False),
        "namespaces": count("ns_auto", True),
    }
    # Lifespans of the attractors learned during the run: first learned -> last retrieved.
    mem_auto = names.index("mem_auto")
    t = np.asarray(ev["t"])
    pattern = np.asarray(ev["pattern"])
    born: dict[int, int] = {}
    last: dict[int, int] = {}
    for ti, ki, ci, pi, di in zip(t, kind, conn, pattern, detail):
        if ci != mem_auto or pi < 0:
            continue
        if ki == 0 and di == 1:
            born[int(pi)] = int(ti)
            last[int(pi)] = int(ti)
        elif ki == 1 and int(pi) in born:
            last[int(pi)] = int(ti)
    lifespans = [(born[p], last[p]) for p in sorted(born)]
    return metrics, lifespans


def _finish(
    built: Built, tokens: list[str], reason: str, steps: int, mismatch: Mismatch | None = None
) -> RunResult:
    error = next((t for t in tokens if t.startswith("error:")), None)
    metrics, lifespans = _metrics(built)
    metrics["timesteps"] = steps
    net = built.net
    gates = {g: n for g, n in net.stats()["gates"].items() if n}
    sizes = {r: net.region(r).size for r in net.regions}
    return RunResult(
        render(tokens), tokens, reason, steps, metrics, error, mismatch, lifespans, gates, sizes
    )


def run_program(
    exprs: list[Any],
    backend: str = "emulated",
    *,
    seed: int = 0,
    sizes: Sizes | None = None,
    max_steps: int = 50_000_000,
) -> RunResult:
    """Run expressions on a backend (neural, emulated or check)."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; expected one of {', '.join(BACKENDS)}")
    image, program = load(exprs)
    if backend == "check":
        return _run_check(image, program, seed, sizes, max_steps)
    built = build(image, program, symbolic=backend == "emulated", seed=seed, sizes=sizes)
    try:
        res = built.net.run(max_steps)
    except RuntimeError as err:
        raise MachineError(
            f"{backend} backend stopped at timestep {built.net.time}: {err}"
        ) from err
    tokens = [sym for _, sym, _ in res["outputs"]]
    return _finish(built, tokens, res["reason"], res["steps"])


def run_source(text: str, filename: str = "<string>", **kw: Any) -> RunResult:
    """Read LISP source and run it (see run_program)."""
    return run_program(read_all(text, filename), **kw)


# -- check: both backends in lockstep --------------------------------------------------
_SKIP = {"gates", "nschk"}  # nschk is verified through the match it feeds (cmp)


def _run_check(
    image: Image, program: str, seed: int, sizes: Sizes | None, max_steps: int
) -> RunResult:
    neural = build(image, program, symbolic=False, seed=seed, sizes=sizes)
    emul = build(image, program, symbolic=True, seed=seed, sizes=sizes)
    nn, en = neural.net, emul.net
    space_of = {r: sp for sp, regs in neural.spaces.items() for r in regs}
    regions = [r for r in nn.regions if r not in _SKIP]
    tokens: list[str] = []
    steps = 0
    reason = "max_steps"
    threshold = 0.5
    while steps < max_steps:
        gates_e = en.controller_gates()
        gates_n = nn.controller_gates()
        if gates_e != gates_n:
            mm = Mismatch(steps, "gates", ",".join(gates_n), ",".join(gates_e), 0.0)
            return _finish(emul, tokens, "mismatch", steps, mm)
        halted_e = en.step(gates_e)
        halted_n = nn.step(gates_n)
        steps += 1
        # Fresh memories: name the neural pattern after the emulator's id, in every
        # register of its pattern space, so later states decode to the same name.
        for g in gates_e:
            if g.startswith("noise:"):
                region = g.split(":", 1)[1]
                name = en.region(region).symbol
                pattern = np.array(nn.region(region).output)
                for r in neural.spaces[space_of[region]]:
                    nn.add_symbol(r, name, pattern)
        for r in regions:
            want = en.region(r).symbol
            if want == "?":
                # Junk is "don't care": the emulator holds no meaningful pattern here,
                # and a decision taken on it would show up as a control mismatch.
                continue
            got, sim = nn.region(r).decode_output()
            got = got if (got is not None and sim >= threshold) else "?"
            if got != want:
                return _finish(emul, tokens, "mismatch", steps, Mismatch(steps, r, got, want, sim))
        out_e = [s for _, s, _ in en.take_printed()]
        out_n = [s for _, s, _ in nn.take_printed()]
        if out_e != out_n:
            mm = Mismatch(steps, "output", " ".join(out_n), " ".join(out_e), 0.0)
            return _finish(emul, tokens, "mismatch", steps, mm)
        tokens.extend(out_e)
        if halted_e or halted_n:
            reason = "halted"
            break
    return _finish(emul, tokens, reason, steps)
