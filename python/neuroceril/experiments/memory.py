"""Short- and long-term memory on the network: the experiments of issue #15.

The paper's last limitation: in a unified memory, what a run learns shares every weight
with the program and its knowledge base, so run-time memories may degrade them. The
separated layout (neuroceril.vm.build, ``layout="separated"``) keeps what the builder
flashed as long-term memory and writes the run's learning to a short-term store that
``Machine.restart(clear=True)`` empties. Each function here runs one piece of the
comparison as tasks (neuroceril.experiments.runner) and returns plain records; benchmarks/memory.py
puts them together into tables and figures.

* :func:`run_layouts` -- every demo in both layouts on the check backend: the
  explanation against the emulator's, and the lockstep comparison (clean or where not).
* :func:`run_interference` -- a demo on a machine with random cell codes (``mixed``:
  orthogonal cells do not interfere until they are full), probing after every batch of
  timesteps the fraction of program cells that recall exactly from a cue with 10% of its
  units flipped (``Connection.recall_probe`` through ``mem_auto``, reading the weights
  as the interpreter does: both stores).
* :func:`run_lifetime` -- many demonstrations in a row on one machine, restarting it
  (and, separated, clearing its short-term memory) between them.
* :func:`run_degradation` -- explanations right vs unit noise during the run and vs
  synapses removed at random, per layout, over seeds.

Every random choice takes a seed; every run is a task, so ``workers``/``cluster`` spread
them over processes or machines.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..formats.data import demo_path, kb_path
from ..formats.demo import Demo, load_demo
from ..formats.kb import load_kb
from ..formats.reader import read_all
from ..inference.infer import (
    EXPLAIN,
    Inference,
    demo_facts,
    explain,
    parse_explanation,
    program_source,
    sizes_for,
    step_exprs,
    world_exprs,
)
from ..vm.build import LAYOUTS, Sizes, program_cells
from .runner import run_tasks

__all__ = [
    "MEMORY_CONNECTIONS",
    "NOISE_REGIONS",
    "Outcome",
    "LayoutRun",
    "Sample",
    "InterferenceRun",
    "LifetimeStep",
    "DegradationRun",
    "demo_inputs",
    "observe",
    "run_layouts",
    "run_interference",
    "run_lifetime",
    "run_degradation",
]

# The machine's memories: the connections that hold the program, the KB and what the run
# learns (cells, bindings, the lexicon's meanings). Lesions remove synapses from these.
MEMORY_CONNECTIONS = ("mem_auto", "mem_mem", "ns_val", "ns_chk", "ns_auto", "lex_mem")
# Unit noise flips units of mem, the register through which every cell of the program is
# read: a flip on an orthogonal-code region costs a coefficient update (about 1 ms), so
# the namespace registers (up to a million units each) or all four cell registers would
# cost more time than the 2 shared cores this was measured on have.
NOISE_REGIONS = ("mem",)
# The accounting the experiments run (infer.ACCOUNTINGS): the lean program, which prints
# the explanation as it goes, so that one feed of a demonstration is one whole run (and
# the numbers in the README, measured before the paper accounting became the default,
# reproduce).
ACCOUNTING = "lean"
OUTCOMES = ("right", "wrong", "stopped", "mismatch", "runaway")


# observe's wall budget: checked after a first batch of FIRST_BATCH timesteps, then
# BUDGET_CHECKS times a budget at the run's pace (batches of MIN_BATCH timesteps at
# least, Machine's PROGRESS_BATCH at most).
BUDGET_CHECKS = 20
FIRST_BATCH = 1_000
MIN_BATCH = 100


class _OverBudget(Exception):
    """Raised from a progress callback: a damaged run took longer than its wall budget."""


def _kb_file(kb: str | Path) -> Path:
    return Path(kb) if Path(kb).suffix == ".kb" else kb_path(str(kb))


def demo_inputs(demo: Demo) -> list[Any]:
    """The expressions the inference program reads for a demonstration: its world, its
    steps and the request to explain."""
    return [*world_exprs(demo.objects), *(x for a in demo.actions for x in step_exprs(a)), EXPLAIN]


@dataclass
class Outcome:
    """How one demonstration ended on a machine: ``right`` (the emulator's explanation),
    ``wrong`` (another one, or none), ``stopped`` (the self-check or a full pattern space
    stopped it, at `timestep` in `region`), ``mismatch`` (check backend) or ``runaway``
    (a damaged machine still running when its budget of time or timesteps ran out)."""

    outcome: str
    timestep: int = -1
    region: str = ""
    detail: str = ""
    timesteps: int = 0
    wall: float = 0.0


def observe(
    machine: Any,
    demo: Demo,
    reference: list[Any],
    progress: Any = None,
    budget_s: float | None = None,
) -> Outcome:
    """Feed a demonstration to a built inference machine (neuroceril.vm.machine.Machine,
    at the start of its program); return its Outcome against the `reference` trees.
    `progress` is passed to Machine.feed (called with each batch of timesteps); with
    `budget_s` a run still going after that many seconds ends as ``runaway``, checked
    BUDGET_CHECKS times a budget at the run's pace so far (a lesioned network may take
    milliseconds a timestep), so that a run ends within a tenth past its budget.
    Machine.max_steps bounds its timesteps."""
    from ..vm.machine import PROGRESS_BATCH, MachineError

    start = time.perf_counter()
    before = machine.timesteps
    done = 0
    if budget_s is not None:
        machine.progress_batch = FIRST_BATCH

    def watch(steps: int) -> None:
        nonlocal done
        if progress is not None:
            progress(steps)
        asked, done = machine.progress_batch, done + steps
        if budget_s is None:
            return
        spent = time.perf_counter() - start
        # A batch shorter than asked is the run's last (it ended for another reason):
        # only a run still going is cut.
        if spent > budget_s and steps >= asked:
            raise _OverBudget
        # The next batch: the timesteps that take a BUDGET_CHECKS-th of the budget at
        # the pace so far.
        pace = spent / max(done, 1)
        fit = int(budget_s / BUDGET_CHECKS / pace) if pace > 0 else PROGRESS_BATCH
        machine.progress_batch = max(MIN_BATCH, min(PROGRESS_BATCH, fit))

    try:
        res = machine.feed(demo_inputs(demo), progress=watch)
    except _OverBudget:
        t = machine.built.net.time
        wall = time.perf_counter() - start
        return Outcome("runaway", t, "", f"still running after {wall:.0f} s", t, wall)
    except MachineError as err:
        cause = err.__cause__
        # A self-check names its timestep; an engine refusal (EngineValueError) does not,
        # but the network's clock stopped where it happened.
        when = getattr(cause, "timestep", None)
        return Outcome(
            "stopped",
            int(when if when is not None else machine.built.net.time),
            str(getattr(cause, "region", "")),
            str(err),
            machine.timesteps - before,
            time.perf_counter() - start,
        )
    finally:
        machine.progress_batch = PROGRESS_BATCH
    wall = time.perf_counter() - start
    steps = res.timesteps - before
    if res.mismatch is not None:
        mm = res.mismatch
        return Outcome("mismatch", mm.timestep, mm.region, str(mm), steps, wall)
    inf = Inference([], res, ACCOUNTING)
    if res.reason == "max_steps":
        return Outcome("runaway", res.timesteps, "", "ran out of timesteps", steps, wall)
    if not inf.ok:
        return Outcome("wrong", detail=inf.error or res.reason, timesteps=steps, wall=wall)
    trees = parse_explanation(read_all(res.output), demo.actions, ACCOUNTING)
    if trees != reference:
        return Outcome("wrong", detail="another explanation", timesteps=steps, wall=wall)
    return Outcome("right", timesteps=steps, wall=wall)


def _setup(name: str, kb_file: str, max_actions: int | None = None) -> tuple[Demo, Any, list]:
    """(demo, KB, inference program for max_actions or the demo's own count)."""
    kb = load_kb(Path(kb_file))
    demo = load_demo(demo_path(name))
    program = read_all(program_source(kb, max_actions or len(demo.actions), ACCOUNTING))
    return demo, kb, program


# -- Layouts -------------------------------------------------------------------------


@dataclass
class LayoutRun:
    """One demo in one layout on one backend."""

    demo: str
    layout: str
    backend: str
    outcome: str
    same_as_emulator: bool
    timesteps: int
    attractors: int
    units: int
    wall: float
    detail: str = ""


def _layout_task(task: tuple[str, str, str, str, int]) -> LayoutRun:
    """Take (demo, KB file, layout, backend, seed); run the demo; return its LayoutRun."""
    from ..vm.machine import MachineError

    name, kb_file, layout, backend, seed = task
    kb = load_kb(Path(kb_file))
    demo = load_demo(demo_path(name))
    reference = explain(demo, kb, "emulated", accounting=ACCOUNTING)
    start = time.perf_counter()
    try:
        inf = explain(demo, kb, backend, seed=seed, layout=layout, accounting=ACCOUNTING)
    except MachineError as err:
        return LayoutRun(name, layout, backend, "stopped", False, 0, 0, 0, 0.0, str(err))
    wall = time.perf_counter() - start
    r = inf.run
    if r.mismatch is not None:
        outcome, detail = "mismatch", str(r.mismatch)
    elif not inf.ok:
        outcome, detail = "wrong", inf.error or r.reason
    else:
        outcome = "right" if inf.trees == reference.trees else "wrong"
        detail = ""
    return LayoutRun(
        name,
        layout,
        backend,
        outcome,
        inf.ok and inf.trees == reference.trees,
        r.timesteps,
        int(r.metrics.get("attractors", 0)),
        sum(r.sizes.values()),
        wall,
        detail,
    )


def run_layouts(
    demos: Sequence[str],
    *,
    backend: str = "check",
    kb: str | Path = "il",
    seed: int = 0,
    workers: int = 1,
    cluster: str | None = None,
    progress: bool = True,
) -> list[LayoutRun]:
    """Run each demo in each layout on `backend` (check: the network compared with the
    emulator at every timestep); return the runs, demo-major."""
    tasks = [(d, str(_kb_file(kb)), lay, backend, seed) for d in demos for lay in LAYOUTS]
    return run_tasks(
        _layout_task, tasks, workers=workers, cluster=cluster, desc="layouts", progress=progress
    )


# -- Interference --------------------------------------------------------------------


@dataclass
class Sample:
    """One probe during a run: at `timestep`, with `stored` patterns in mem_auto (its rank:
    the program's cells plus what the run learned), the fraction of the probed program
    cells that recalled exactly from a flipped cue through the weights the interpreter
    reads (`recall`: both stores) and through long-term memory alone (`long_term`: the
    same as `recall` in the unified layout, which has nothing else)."""

    timestep: int
    stored: int
    recall: float
    long_term: float


@dataclass
class InterferenceRun:
    """A demo on a machine of `mem` units per cell register (mixed codes unless said
    otherwise), probed as it ran."""

    demo: str
    layout: str
    mem: int
    flip: float
    seed: int
    cells: int
    outcome: Outcome
    samples: list[Sample] = field(default_factory=list)
    units: int = 0
    codes: str = "mixed"


def sample_cells(cells: list[Any], n: int, seed: int) -> list[Any]:
    """`n` of the cells (all if n is 0 or at least their number), chosen by `seed`, in
    their order."""
    if not n or n >= len(cells):
        return cells
    import numpy as np

    pick = np.random.default_rng(seed).choice(len(cells), n, replace=False)
    return [cells[i] for i in sorted(pick)]


def _interference_task(
    task: tuple[str, str, str, int, float, int, int, int, str],
) -> InterferenceRun:
    """Take (demo, KB file, layout, mem, flip, seed, probe every n timesteps, cells to
    probe (0: all), codes); run the demo, probing; return its InterferenceRun."""

    from ..vm.machine import PROGRESS_BATCH, Machine

    name, kb_file, layout, mem, flip, seed, every, n_cells, codes = task
    demo, kb, program = _setup(name, kb_file)
    rule = sizes_for(program, len(demo.actions), demo_facts(demo), accounting=ACCOUNTING)
    sizes = Sizes(mem=mem, ns=rule.ns, codes=codes)
    reference = explain(demo, kb, "emulated", accounting=ACCOUNTING).trees
    machine = Machine(program, "neural", seed=seed, sizes=sizes, layout=layout)
    net = machine.built.net
    conn = net.connection("mem_auto")
    cells = sample_cells(program_cells(machine.built.image), n_cells, seed)
    run = InterferenceRun(name, layout, mem, flip, seed, len(cells), Outcome("right"), codes=codes)
    run.units = sum(net.region(r).size for r in net.regions)

    def probe() -> None:
        # The same cue seed at every probe: changes in recall are the weights', not the cue's.
        both = float(conn.recall_probe(cells, flip, seed).mean())
        alone = float(conn.recall_probe(cells, flip, seed, long_term_only=True).mean())
        run.samples.append(Sample(machine.timesteps, conn.rank, both, alone))

    probe()
    pending = [0]

    def progress(steps: int) -> None:
        # Machine.feed reports after every PROGRESS_BATCH timesteps; probe every `every`.
        pending[0] += steps
        if pending[0] >= every:
            pending[0] = 0
            probe()

    if every < PROGRESS_BATCH:
        raise ValueError(f"probe interval {every} is below the run's batch {PROGRESS_BATCH}")
    run.outcome = observe(machine, demo, reference, progress)
    if pending[0]:
        probe()
    return run


def run_interference(
    demo: str,
    mems: Sequence[int],
    *,
    kb: str | Path = "il",
    flip: float = 0.1,
    seed: int = 0,
    every: int = 10_000,
    cells: int = 0,
    codes: str = "mixed",
    workers: int = 1,
    cluster: str | None = None,
    progress: bool = True,
) -> list[InterferenceRun]:
    """Run `demo` on machines (`codes`, mixed by default) with each cell-register size in
    `mems`, in both layouts, probing recall of program cells (all, or `cells` of them
    chosen with `seed`) from a `flip`-flipped cue every `every` timesteps; return the
    runs."""
    if not 0.0 <= flip <= 1.0:
        raise ValueError(f"flip must be in [0, 1], not {flip}")
    tasks = [
        (demo, str(_kb_file(kb)), lay, int(m), float(flip), seed, every, cells, codes)
        for m in mems
        for lay in LAYOUTS
    ]
    return run_tasks(
        _interference_task,
        tasks,
        workers=workers,
        cluster=cluster,
        desc="interference",
        progress=progress,
    )


# -- Lifetime ------------------------------------------------------------------------


@dataclass
class LifetimeStep:
    """Demonstration number `index` (from 1) of a lifetime on one machine: how it ended,
    and then the fraction of program (and KB) cells that recall exactly from a
    `flip`-flipped cue through both stores (`recall`) and through long-term memory alone
    (`long_term`; unified: the same weights), and that are still fixed points (`fixed`:
    recall from their own pattern)."""

    layout: str
    index: int
    demo: str
    outcome: Outcome
    recall: float
    long_term: float
    fixed: float
    stored: int


def _lifetime_task(
    task: tuple[str, tuple[str, ...], str, str, int, float, int],
) -> list[LifetimeStep]:
    """Take (layout, demos in order, KB file, codes, seed, flip, cells to probe (0: all));
    run them one after another on one machine, restarting it between them (clearing
    short-term memory when separated); return a LifetimeStep for the machine as built
    (index 0, outcome ``built``) and one per demo."""

    from ..vm.machine import Machine

    layout, names, kb_file, codes, seed, flip, n_cells = task
    kb = load_kb(Path(kb_file))
    demos = {n: load_demo(demo_path(n)) for n in dict.fromkeys(names)}
    most = max(len(d.actions) for d in demos.values())
    program = read_all(program_source(kb, most, ACCOUNTING))
    # Sized by the rule for the largest single demonstration, not for the lifetime: a
    # separated machine forgets each run; a unified one has to hold all of them.
    facts = max(demo_facts(d) for d in demos.values())
    sizes = sizes_for(program, most, facts, codes=codes, accounting=ACCOUNTING)
    references = {}
    for n, d in demos.items():
        # The reference machine takes the same program (sized for the most actions).
        ref = Machine(program, "emulated", seed=seed)
        res = ref.feed(demo_inputs(d))
        references[n] = parse_explanation(read_all(res.output), d.actions, ACCOUNTING)
    machine = Machine(program, "neural", seed=seed, sizes=sizes, layout=layout)
    net = machine.built.net
    conn = net.connection("mem_auto")
    cells = sample_cells(program_cells(machine.built.image), n_cells, seed)
    steps = []
    for i, n in enumerate(["", *names]):
        if i > 1:
            machine.restart(clear=True)
        # Index 0: the machine as built, before any demonstration.
        out = observe(machine, demos[n], references[n]) if i else Outcome("built")
        # The same cues after every demonstration: what changes is the weights.
        recall = float(conn.recall_probe(cells, flip, seed).mean())
        alone = float(conn.recall_probe(cells, flip, seed, long_term_only=True).mean())
        fixed = float(conn.recall_probe(cells, 0.0, seed).mean())
        steps.append(LifetimeStep(layout, i, n, out, recall, alone, fixed, conn.rank))
    return steps


def run_lifetime(
    demos: Sequence[str],
    *,
    kb: str | Path = "il",
    codes: str = "orthogonal",
    seed: int = 0,
    flip: float = 0.1,
    cells: int = 0,
    workers: int = 1,
    cluster: str | None = None,
    progress: bool = True,
) -> list[LifetimeStep]:
    """Run the demonstrations `demos` in order on one machine per layout, probing the
    program cells (all, or `cells` of them chosen with `seed`) after each; return every
    LifetimeStep, unified first."""
    kb_file = str(_kb_file(kb))
    tasks = [(lay, tuple(demos), kb_file, codes, seed, flip, cells) for lay in LAYOUTS]
    runs = run_tasks(
        _lifetime_task, tasks, workers=workers, cluster=cluster, desc="lifetime", progress=progress
    )
    return [s for r in runs for s in r]


# -- Graceful degradation ------------------------------------------------------------


@dataclass
class DegradationRun:
    """One run under damage: `kind` noise (each unit of NOISE_REGIONS flips with
    probability `level` after every timestep) or lesion (a `level` fraction of the
    synapses of MEMORY_CONNECTIONS removed at random: see lesion_memory). `removed` is
    the fraction of each lesioned connection's synapses actually removed."""

    demo: str
    layout: str
    kind: str
    level: float
    seed: int
    outcome: Outcome
    flips: int = 0
    removed: dict[str, float] = field(default_factory=dict)


def lesion_memory(net: Any, level: float, seed: int) -> dict[str, float]:
    """Remove the fraction `level` of the synapses of every MEMORY_CONNECTIONS connection
    of the engine network `net` (seeded by `seed` and the connection's place): each
    target unit loses round(level x source units) synapses, the same ones within each of
    16 classes of target units (neuroceril_cpp Connection.set_lesion). Return each
    connection's fraction of synapses removed, which is `level` to within one synapse
    per target unit. A level that rounds to no synapse of some connection raises
    ValueError (the engine refuses it rather than remove nothing)."""
    removed = {}
    for i, c in enumerate(MEMORY_CONNECTIONS):
        conn = net.connection(c)
        conn.set_lesion(level, seed * 101 + i)
        removed[c] = float(conn.lesioned)
    return removed


def _degradation_task(
    task: tuple[str, str, str, str, float, int, float],
) -> DegradationRun:
    """Take (demo, KB file, layout, kind, level, seed, wall budget in s); damage a machine
    sized by the rule that way, run the demo (at most 3x the undamaged run's timesteps);
    return its DegradationRun."""
    from ..vm.machine import Machine

    name, kb_file, layout, kind, level, seed, budget_s = task
    demo, kb, program = _setup(name, kb_file)
    ref = explain(demo, kb, "emulated", accounting=ACCOUNTING)
    sizes = sizes_for(program, len(demo.actions), demo_facts(demo), accounting=ACCOUNTING)
    machine = Machine(
        program, "neural", seed=seed, sizes=sizes, layout=layout, max_steps=3 * ref.run.timesteps
    )
    net = machine.built.net
    removed: dict[str, float] = {}
    if kind == "noise":
        net.set_unit_noise(list(NOISE_REGIONS), level, seed)
    elif kind == "lesion":
        removed = lesion_memory(net, level, seed)
    else:
        raise ValueError(f"unknown damage {kind!r}; expected noise or lesion")
    out = observe(machine, demo, ref.trees, budget_s=budget_s)
    return DegradationRun(name, layout, kind, level, seed, out, int(net.unit_flips), removed)


def run_degradation(
    demo: str,
    noise: Sequence[float],
    lesion: Sequence[float],
    seeds: Sequence[int],
    *,
    kb: str | Path = "il",
    budget_s: float = 60.0,
    workers: int = 1,
    cluster: str | None = None,
    progress: bool = True,
) -> list[DegradationRun]:
    """Run `demo` in both layouts at every noise rate and lesion fraction, once per seed,
    each run for at most `budget_s` seconds (then it counts as a runaway); return the
    runs."""
    for level in (*noise, *lesion):
        if not 0.0 <= level <= 1.0:
            raise ValueError(f"a noise rate or lesion fraction must be in [0, 1], not {level}")
    kb_file = str(_kb_file(kb))
    tasks = [
        (demo, kb_file, lay, kind, float(level), int(s), float(budget_s))
        for kind, levels in (("noise", noise), ("lesion", lesion))
        for level in levels
        for lay in LAYOUTS
        for s in seeds
    ]
    return run_tasks(
        _degradation_task,
        tasks,
        workers=workers,
        cluster=cluster,
        desc="degradation",
        progress=progress,
    )
