"""Sweeps of the battery on the neural machine: how small can each demonstration's network
be, and does the answer depend on the seed?

:func:`run_sweep` runs every (demo, size factor, seed) as a task (neuroceril.experiments.runner). A
factor multiplies the sizing rule's estimate of what the run learns (infer.sizes_for with
``headroom=factor``): 1.5 is the rule's own headroom, below 1 the network is sized for
less than the run needs. Each run ends

* ``clean`` -- its explanation equals the emulator's and nothing fired;
* ``stopped`` -- the network's self-check or a full pattern space stopped it, at a
  timestep and region (neural backend);
* ``mismatch`` -- the check backend found a region decoding to another symbol;
* ``wrong`` -- it finished with another explanation (a failure nothing caught).

:func:`write_sweep` writes ``sweep.csv``, ``sweep.md`` and ``sweep.png`` (demo x factor,
each cell the share of clean seeds, a failed cell annotated with where it stopped).
"""

from __future__ import annotations

import csv
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

from ..formats.data import demo_path, kb_path
from ..formats.demo import load_demo
from ..formats.kb import load_kb
from ..formats.reader import read_all
from ..inference.infer import DEFAULT_ACCOUNTING, demo_facts, explain, program_source, sizes_for

__all__ = ["SweepRun", "run_sweep", "write_sweep", "DEFAULT_FACTORS"]

DEFAULT_FACTORS = (0.25, 0.5, 0.75, 1.0, 1.5)
OUTCOMES = ("clean", "stopped", "mismatch", "wrong")


@dataclass
class SweepRun:
    """One run of a sweep: what it was, how large its network was and how it ended."""

    demo: str
    factor: float
    seed: int
    backend: str
    codes: str
    mem: int
    ns: int
    outcome: str
    timestep: int = -1  # where it stopped or went wrong (-1: it did not)
    region: str = ""
    detail: str = ""
    timesteps: int = 0
    wall: float = 0.0
    layout: str = "unified"
    units: int = 0  # all the network's units (every region), 0 if it was never built


def _sweep_task(task: tuple[str, str, str, str, float, int, str]) -> SweepRun:
    """Take (demo, KB file, backend, codes, factor, seed, layout[, accounting]); run it;
    return its SweepRun."""
    from ..vm.build import total_units
    from ..vm.machine import MachineError

    name, kb_file, backend, codes, factor, seed, layout = task[:7]
    accounting = str(task[7]) if len(task) > 7 else DEFAULT_ACCOUNTING
    kb = load_kb(Path(kb_file))
    demo = load_demo(demo_path(name))
    program = read_all(program_source(kb, len(demo.actions), accounting))
    sizes = sizes_for(
        program,
        len(demo.actions),
        demo_facts(demo),
        headroom=factor,
        codes=codes,
        accounting=accounting,
    )
    run = SweepRun(name, factor, seed, backend, codes, sizes.mem, sizes.ns, "clean")
    run.layout = layout
    run.units = total_units(program, sizes)
    reference = explain(demo, kb, "emulated", accounting=accounting)
    start = time.perf_counter()
    try:
        inf = explain(
            demo, kb, backend, seed=seed, sizes=sizes, layout=layout, accounting=accounting
        )
    except MachineError as err:
        cause = err.__cause__
        run.outcome = "stopped"
        run.timestep = int(getattr(cause, "timestep", -1))
        run.region = str(getattr(cause, "region", ""))
        run.detail = str(err)
        run.wall = time.perf_counter() - start
        return run
    run.wall = time.perf_counter() - start
    run.timesteps = inf.run.timesteps
    if inf.run.mismatch is not None:
        mm = inf.run.mismatch
        run.outcome, run.timestep, run.region, run.detail = (
            "mismatch",
            mm.timestep,
            mm.region,
            str(mm),
        )
    elif not inf.ok or inf.trees != reference.trees:
        run.outcome = "wrong"
        run.detail = inf.run.error or inf.run.reason
    return run


def run_sweep(
    demos: Sequence[str],
    factors: Sequence[float] = DEFAULT_FACTORS,
    seeds: Sequence[int] = (0,),
    *,
    backend: str = "neural",
    codes: str = "orthogonal",
    kb: str | Path = "il",
    workers: int = 1,
    cluster: str | None = None,
    progress: bool = True,
    layout: str = "unified",
    accounting: str = DEFAULT_ACCOUNTING,
) -> list[SweepRun]:
    """Run every (demo, factor, seed) on `backend` in memory `layout` with the inference
    program of `accounting`; return the runs in that order."""
    from .runner import run_tasks

    if backend not in ("neural", "check"):
        raise ValueError(f"a sweep runs the network: backend neural or check, not {backend!r}")
    kb_file = Path(kb) if Path(kb).suffix == ".kb" else kb_path(str(kb))
    load_kb(kb_file)
    tasks = [
        (d, str(kb_file), backend, codes, float(f), int(s), layout, accounting)
        for d in demos
        for f in factors
        for s in seeds
    ]
    return run_tasks(
        _sweep_task, tasks, workers=workers, cluster=cluster, desc="sweep", progress=progress
    )


def write_sweep(runs: Sequence[SweepRun], out: Path) -> dict[str, Path]:
    """Write the runs as sweep.csv, sweep.md and sweep.png into `out`; return the paths."""
    out.mkdir(parents=True, exist_ok=True)
    paths = {"csv": out / "sweep.csv", "md": out / "sweep.md", "png": out / "sweep.png"}
    with paths["csv"].open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(asdict(runs[0]).keys()) if runs else ["demo"])
        w.writeheader()
        for r in runs:
            w.writerow(asdict(r))
    paths["md"].write_text(sweep_markdown(runs))
    _sweep_figure(runs, paths["png"])
    return paths


def _grid(
    runs: Sequence[SweepRun],
) -> tuple[list[str], list[float], dict[tuple[str, float], list[SweepRun]]]:
    demos = list(dict.fromkeys(r.demo for r in runs))
    factors = sorted({r.factor for r in runs})
    cells: dict[tuple[str, float], list[SweepRun]] = {}
    for r in runs:
        cells.setdefault((r.demo, r.factor), []).append(r)
    return demos, factors, cells


def _cell_text(rs: list[SweepRun]) -> str:
    clean = sum(r.outcome == "clean" for r in rs)
    first_bad = next((r for r in rs if r.outcome != "clean"), None)
    text = f"{clean}/{len(rs)} clean"
    if first_bad is not None:
        where = (
            f" at t={first_bad.timestep} ({first_bad.region})" if first_bad.timestep >= 0 else ""
        )
        text += f"; {first_bad.outcome}{where}"
    return text


def sweep_markdown(runs: Sequence[SweepRun]) -> str:
    """The sweep as a markdown table: a row per demo, a column per size factor, each
    cell the clean seeds and where the first failing one stopped; then the sizes."""
    if not runs:
        return "No runs.\n"
    demos, factors, cells = _grid(runs)
    head = (
        f"# Sweep ({runs[0].backend} backend, {runs[0].codes} codes, {runs[0].layout} layout)\n\n"
    )
    lines = [
        "| demo | " + " | ".join(f"x{f:g}" for f in factors) + " |",
        "|---|" + "---|" * len(factors),
    ]
    for d in demos:
        lines.append(f"| {d} | " + " | ".join(_cell_text(cells[(d, f)]) for f in factors) + " |")
    lines += ["", "Network sizes (mem / ns units) per cell:", ""]
    lines.append("| demo | " + " | ".join(f"x{f:g}" for f in factors) + " |")
    lines.append("|---|" + "---|" * len(factors))
    for d in demos:
        lines.append(
            f"| {d} | "
            + " | ".join(f"{cells[(d, f)][0].mem:,} / {cells[(d, f)][0].ns:,}" for f in factors)
            + " |"
        )
    smallest = []
    for d in demos:
        ok = [f for f in factors if all(r.outcome == "clean" for r in cells[(d, f)])]
        smallest.append(f"{d}: x{min(ok):g}" if ok else f"{d}: none clean")
    return head + "\n".join(lines) + "\n\nSmallest clean factor: " + ", ".join(smallest) + ".\n"


def _sweep_figure(runs: Sequence[SweepRun], path: Path) -> Path:
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import LinearSegmentedColormap
    from matplotlib.figure import Figure

    demos, factors, cells = _grid(runs)
    share = np.array(
        [[np.mean([r.outcome == "clean" for r in cells[(d, f)]]) for f in factors] for d in demos]
    )
    fig = Figure(figsize=(1.6 + 1.5 * len(factors), 0.9 + 0.45 * len(demos)))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    cmap = LinearSegmentedColormap.from_list("clean", ["#d62728", "#ffbf00", "#2ca02c"])
    ax.imshow(share, cmap=cmap, vmin=0, vmax=1, aspect="auto")
    for i, d in enumerate(demos):
        for j, f in enumerate(factors):
            rs = cells[(d, f)]
            bad = next((r for r in rs if r.outcome != "clean"), None)
            label = (
                "clean"
                if bad is None
                else (f"t={bad.timestep}" if bad.timestep >= 0 else bad.outcome)
            )
            ax.text(j, i, label, ha="center", va="center", fontsize=7)
    ax.set_xticks(range(len(factors)), [f"x{f:g}" for f in factors])
    ax.set_yticks(range(len(demos)), demos, fontsize=8)
    ax.set_xlabel("size factor (x the sizing rule's estimate of what the run learns)")
    ax.set_title(
        f"{runs[0].backend} backend, {runs[0].codes} codes: "
        "clean seeds (green) or where a run stopped",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    return path
