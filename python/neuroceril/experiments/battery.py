"""The Table 1 battery: run every demonstration, compare with the paper, draw Figures 6-8.

:func:`run_battery` explains the 11 Table 1 demonstrations on one backend, in each
accounting asked for (``infer.ACCOUNTINGS``: ``paper``, like for like with the paper,
and ``lean``), and returns one :class:`Row` per demonstration and accounting (our counts
next to the paper's). Timesteps count the same window as the memories: from the
inference's start (``begin``) to the end of its TRACE; the program's setup before it is
reported apart (``setup_timesteps``). Given an output directory it also writes

* ``table1.csv`` -- per demo: act, then per accounting interp, timesteps, attr, transit,
  bindings and setup_timesteps (``paper_timesteps``, ``lean_attr`` ...), then the
  published row (``published_*``);
* ``table1.md`` -- both accountings side by side with the published counts, ours/paper
  ratios, the R² of the linear fits and the memory-load maxima;
* ``figure7.png`` -- memory usage and runtime against demonstration length, with fits,
  one row per accounting;
* ``figure8_<demo>.png`` -- attractor lifespans and memory load for one demonstration,
  one column per accounting;
* ``figure6_<demo>.png`` -- that demonstration's explanation (see neuroceril.inference.explainer).
"""

from __future__ import annotations

import csv
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..formats.data import demo_path, kb_path
from ..formats.demo import load_demo
from ..formats.kb import load_kb
from ..formats.paper import TABLE1, Table1Row
from ..inference.explainer import explanation_picture
from ..inference.infer import ACCOUNTINGS, Inference, explain

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "ACCOUNTING_ORDER",
    "ACCOUNTING_TITLES",
    "COUNTS",
    "CSV_COLUMNS",
    "csv_columns",
    "by_accounting",
    "DEFAULT_FIGURE8_DEMO",
    "Row",
    "Fit",
    "LoadPeak",
    "run_battery",
    "linear_fit",
    "fits",
    "memory_load",
    "peak_living_ratio",
    "peak_working_set",
    "write_csv",
    "markdown_table",
    "figure7",
    "figure8",
]

OURS = ("demo", "act", "interp", "timesteps", "attr", "transit", "bindings")
COUNTS = ("timesteps", "attr", "transit", "bindings")  # the counts compared by ratio
PER_ACCOUNTING = ("interp", *COUNTS, "setup_timesteps")
# The paper accounting first: it is the one like for like with the paper.
ACCOUNTING_ORDER = ("paper", "lean")
ACCOUNTING_TITLES = {
    "paper": "paper accounting (like for like: timeline learned, explanation kept and traced)",
    "lean": "lean accounting (timeline a constant list, explanation printed as inferred)",
}


def csv_columns(accountings: Sequence[str] = ACCOUNTING_ORDER) -> tuple[str, ...]:
    """Take the accountings run; return table1.csv's columns: demo, act, each
    accounting's counts, then the published row's."""
    ours = tuple(f"{a}_{c}" for a in accountings for c in PER_ACCOUNTING)
    return ("demo", "act", *ours, *(f"published_{c}" for c in OURS[1:]))


CSV_COLUMNS = csv_columns()
DEFAULT_FIGURE8_DEMO = "replace_red_with_spare_1"
# The memory-load maximum is also reported after this fraction of the run, because in
# the first few hundred timesteps nearly every memory is still alive (1 of 1, 3 of 4...).
WARMUP = 0.05


@dataclass
class Planned:
    """The machine's plan of a battery demo for its own world: its commands, whether the
    simulator finds the goal reached, the named error if there is no plan, and the
    counts of the planning phase (the world read in, goals, search) beside the
    inference's on the same machine."""

    commands: int
    goal_reached: bool
    error: str | None
    timesteps: int
    attractors: int
    inference_timesteps: int


def plan_on_machine(name: str, kb_file: str, backend: str, seed: int, layout: str) -> Planned:
    """Explain battery demo `name` and plan it on one machine for its world (the
    checkout's ros/worlds/NAME.world over the world the demo implies; the demo's own
    when there is none); return the Planned."""
    from ..formats.data import data_root
    from ..robot.machine_plan import Imitation
    from ..robot.world import goal_of, load_world, simulate, unmet_goals, world_for_demo

    demo = load_demo(demo_path(name))
    try:
        wf = data_root("demos") / "ros" / "worlds" / f"{name}.world"
        world = world_for_demo(demo, load_world(wf)[1] if wf.is_file() else None)
    except FileNotFoundError:
        world = world_for_demo(demo)
    imi = Imitation(demo, load_kb(Path(kb_file)), backend, seed=seed, world=world, layout=layout)
    got = imi.plan(world)
    end = simulate(world, [(s.primitive, s.args) for s in got.steps])
    c = imi.counts
    return Planned(
        len(got.steps),
        got.error is None and not unmet_goals(end, goal_of(demo, world)),
        got.error,
        c["planning"]["timesteps"],
        c["planning"]["attractors"],
        c["inference"]["timesteps"],
    )


@dataclass
class Row:
    """One demonstration's result: our Table 1 numbers, the paper's row and run details."""

    demo: str
    title: str
    act: int
    interp: int
    timesteps: int  # from the inference's start (`begin`), as the memory counts
    attr: int
    transit: int
    bindings: int
    paper: Table1Row
    accounting: str = "paper"
    setup_timesteps: int = 0  # the program's own, before `begin`
    reason: str = "done"
    error: str | None = None
    covers: bool = True  # the explanation's leaves are the demo's actions, in order
    wall: float = 0.0
    lifespans: list[tuple[int, int]] = field(default_factory=list, repr=False)
    inference: Inference | None = field(default=None, repr=False, compare=False)
    # Imitation on the machine (paper accounting only): the demonstration planned for its
    # own world by lisp/plan.lisp on a machine that has just explained it (None: not run)
    planning: Planned | None = field(default=None, repr=False, compare=False)

    @property
    def ok(self) -> bool:
        """True iff the run explained the whole demo without error and the explanation
        covers it."""
        return self.reason == "done" and self.error is None and self.covers

    def csv_record(self) -> dict[str, object]:
        """Return this accounting's columns of table1.csv (``<accounting>_<count>``)."""
        return {f"{self.accounting}_{c}": getattr(self, c) for c in PER_ACCOUNTING}


def by_accounting(rows: Sequence[Row]) -> dict[str, list[Row]]:
    """Take battery Rows; return accounting -> its Rows (in ACCOUNTING_ORDER, then any
    other), each list in the order given."""
    out: dict[str, list[Row]] = {}
    for a in (*ACCOUNTING_ORDER, *sorted({r.accounting for r in rows})):
        mine = [r for r in rows if r.accounting == a]
        if mine and a not in out:
            out[a] = mine
    return out


def _row(
    paper: Table1Row, inf: Inference, act_labels: list[str], wall: float, accounting: str
) -> Row:
    """Take the paper's row, our Inference, the demo's action labels, the wall time and
    the accounting; return the Row."""
    run = inf.run
    leaves = [leaf.label() for t in inf.trees for leaf in t.leaves()]
    reason = "done" if inf.ok else run.reason
    if run.mismatch is not None:
        reason = f"mismatch: {run.mismatch}"
    return Row(
        demo=paper.demo,
        title=paper.task,
        act=len(act_labels),
        interp=len(inf.trees),
        timesteps=int(run.metrics.get("timesteps", run.timesteps)),
        attr=int(run.metrics.get("attractors", 0)),
        transit=int(run.metrics.get("transitions", 0)),
        bindings=int(run.metrics.get("bindings", 0)),
        paper=paper,
        accounting=accounting,
        setup_timesteps=int(run.metrics.get("setup_timesteps", 0)),
        reason=reason,
        error=run.error,
        covers=leaves == act_labels,
        wall=wall,
        lifespans=list(run.lifespans),
        inference=inf,
    )


def _battery_task(task: tuple[str, ...]) -> Row:
    """One battery run, as a task for neuroceril.experiments.runner: take (demo, KB file,
    backend, seed[, accounting[, layout[, plan]]]); return its Row, with the machine's
    plan of the demo (`planning`) on the paper accounting unless `plan` is false. A
    machine that stops (a self-check, a capacity error) gives a Row whose error says
    where, not an exception."""
    from ..vm.machine import MachineError

    name, kb_file, backend, seed = task[:4]
    accounting = str(task[4]) if len(task) > 4 else "paper"
    layout = str(task[5]) if len(task) > 5 else "unified"
    plan = bool(task[6]) if len(task) > 6 else True
    paper = next(r for r in TABLE1 if r.demo == name)
    demo = load_demo(demo_path(name))
    labels = [str(a) for a in demo.actions]
    start = time.perf_counter()
    try:
        inf = explain(
            demo,
            load_kb(Path(kb_file)),
            backend=backend,
            seed=int(seed),
            accounting=accounting,
            layout=layout,
        )
    except MachineError as err:
        wall = time.perf_counter() - start
        row = Row(paper.demo, paper.task, len(labels), 0, 0, 0, 0, 0, paper, accounting)
        row.wall = wall
        row.reason, row.error, row.covers = "stopped", str(err), False
        return row
    row = _row(paper, inf, labels, time.perf_counter() - start, accounting)
    if plan and accounting == "paper":
        try:
            row.planning = plan_on_machine(name, str(kb_file), backend, int(seed), layout)
        except MachineError as err:
            row.planning = Planned(0, False, str(err), 0, 0, 0)
    return row


def run_battery(
    backend: str = "emulated",
    out: Path | str | None = None,
    seed: int = 0,
    progress: bool = True,
    figure8_demo: str = DEFAULT_FIGURE8_DEMO,
    kb: str | Path = "il",
    workers: int = 1,
    cluster: str | None = None,
    accountings: Sequence[str] = ACCOUNTING_ORDER,
    layout: str = "unified",
    plan: bool = True,
) -> list[Row]:
    """Take a backend, an optional output directory, a seed, whether to show a progress
    bar, the demo for Figures 6 and 8, the KB (name or path), the accountings and the
    memory layout (unified or separated) and whether to plan each demo on the machine
    too (`Row.planning`, paper accounting); run
    the Table 1 demos in each and return their Rows, accounting by accounting (as
    given), each in the paper's order, writing the tables and figures into out. With
    `workers` > 1 or a `cluster` address the demos run as tasks on Dask workers
    (neuroceril.experiments.runner); the Rows are the same."""
    from .runner import run_tasks

    if figure8_demo not in {r.demo for r in TABLE1}:
        raise ValueError(f"unknown Figure 8 demo {figure8_demo!r}")
    unknown = [a for a in accountings if a not in ACCOUNTINGS]
    if unknown or not accountings:
        raise ValueError(f"unknown accounting(s) {unknown}; expected some of {ACCOUNTINGS}")
    kb_file = Path(kb) if Path(kb).suffix == ".kb" else kb_path(str(kb))
    load_kb(kb_file)  # a broken KB fails here, with its file and line, not in a worker
    tasks = [
        (paper.demo, str(kb_file), backend, seed, accounting, layout, plan)
        for accounting in dict.fromkeys(accountings)
        for paper in TABLE1
    ]
    rows = run_tasks(
        _battery_task,
        tasks,
        workers=workers,
        cluster=cluster,
        desc=f"battery ({backend})",
        progress=progress,
    )
    if out is not None:
        write_outputs(rows, Path(out), figure8_demo=figure8_demo, backend=backend, seed=seed)
    return rows


def write_outputs(
    rows: list[Row], out: Path, *, figure8_demo: str, backend: str, seed: int
) -> dict[str, Path]:
    """Take battery Rows (any accountings), a directory, the Figure 6/8 demo and the run
    settings; write the CSV, markdown and figures; return name -> path of each file."""
    out.mkdir(parents=True, exist_ok=True)
    paths = {
        "csv": write_csv(rows, out / "table1.csv"),
        "figure7": figure7(rows, out / "figure7.png"),
    }
    chosen = [r for r in rows if r.demo == figure8_demo]
    paths["figure8"] = figure8(chosen, out / f"figure8_{figure8_demo}.png")
    shown = next((r for r in chosen if r.inference is not None and r.inference.trees), None)
    if shown is not None and shown.inference is not None:
        paths["figure6"] = explanation_picture(
            shown.inference, out / f"figure6_{figure8_demo}.png", title=shown.title
        )
    md = out / "table1.md"
    md.write_text(markdown_table(rows, figure8_demo=figure8_demo, backend=backend, seed=seed))
    paths["md"] = md
    return paths


# --------------------------------------------------------------------------- analysis


@dataclass(frozen=True)
class Fit:
    """A least-squares line y = slope * x + intercept and its coefficient of determination."""

    slope: float
    intercept: float
    r2: float


def linear_fit(x: Sequence[float], y: Sequence[float]) -> Fit:
    """Take paired samples; return the least-squares line and its R² (1.0 if y is constant
    and fitted exactly)."""
    xa, ya = np.asarray(x, float), np.asarray(y, float)
    slope, intercept = np.polyfit(xa, ya, 1)
    resid = ya - (slope * xa + intercept)
    ss_tot = float(((ya - ya.mean()) ** 2).sum())
    ss_res = float((resid**2).sum())
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else 1.0
    return Fit(float(slope), float(intercept), r2)


def fits(rows: Sequence[Row | Table1Row]) -> dict[str, Fit]:
    """Take rows (ours or the paper's); return count name -> linear fit against act."""
    x = [r.act for r in rows]
    return {c: linear_fit(x, [getattr(r, c) for r in rows]) for c in COUNTS}


def memory_load(
    lifespans: Sequence[tuple[int, int]], times: Sequence[int] | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Take (first_learned, last_retrieved) per memory and optional sample times; return
    (times, total, living) as arrays.

    total[k] counts memories learned at or before times[k]; living[k] counts those also
    retrieved after it (first <= t < last).  Without times, the sample times are every
    distinct first/last timestep, where the two step functions change value.
    """
    spans = np.asarray(lifespans, dtype=np.int64).reshape(-1, 2)
    first = np.sort(spans[:, 0])
    last = np.sort(spans[:, 1])
    if times is None:
        times = np.unique(np.concatenate([first, last]))
    t = np.asarray(times, dtype=np.int64)
    total = np.searchsorted(first, t, side="right")
    # living = learned by t minus those whose last retrieval is at or before t; a memory
    # whose last retrieval is at or before t has first <= last <= t, so it is in total.
    dead = np.searchsorted(last, t, side="right")
    return t, total, total - dead


@dataclass(frozen=True)
class LoadPeak:
    """The largest living/total ratio over a time window, where it occurs and the counts."""

    ratio: float
    t: int
    living: int
    total: int
    start: int  # the window is t >= start


def peak_living_ratio(lifespans: Sequence[tuple[int, int]], start: int = 0) -> LoadPeak:
    """Take lifespans and a start timestep; return the maximum of living/total over t >=
    start (ratio 0 at t=start when nothing has been learned)."""
    t, _, _ = memory_load(lifespans)
    # The step functions are right-continuous, so the window's start is a sample too.
    t = np.concatenate([[start], t[t >= start]])
    _, total, living = memory_load(lifespans, t)
    ratio = np.divide(living, total, out=np.zeros(len(t)), where=total > 0)
    k = int(np.argmax(ratio))
    return LoadPeak(float(ratio[k]), int(t[k]), int(living[k]), int(total[k]), start)


def peak_working_set(lifespans: Sequence[tuple[int, int]]) -> LoadPeak:
    """Take lifespans; return the most memories alive at once, when, and their share of
    all the memories the run learns (the paper's Figure 8b: "never exceeds 20% of the
    total"). `total` is the whole run's; `start` is the first learning."""
    n = len(lifespans)
    if n == 0:
        return LoadPeak(0.0, 0, 0, 0, 0)
    t, _, living = memory_load(lifespans)
    k = int(np.argmax(living))
    start = min(b for b, _ in lifespans)
    return LoadPeak(int(living[k]) / n, int(t[k]), int(living[k]), n, start)


def window_start(row: Row, frac: float) -> int:
    """The timestep `frac` of the way through the inference (from its first learning, so
    the program's setup does not count, to the end of the run)."""
    t0 = min((b for b, _ in row.lifespans), default=0)
    end = row.setup_timesteps + row.timesteps  # the run's last timestep
    return int(t0 + frac * (end - t0))


# ----------------------------------------------------------------------------- tables


def write_csv(rows: Sequence[Row], path: Path) -> Path:
    """Take Rows (any accountings) and a path; write table1.csv, one line per demo with
    each accounting's columns side by side (csv_columns); return the path."""
    groups = by_accounting(rows)
    demos = list(dict.fromkeys(r.demo for r in rows))
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(csv_columns(list(groups))))
        w.writeheader()
        for name in demos:
            mine = [r for r in rows if r.demo == name]
            rec: dict[str, object] = {"demo": name, "act": mine[0].act}
            for r in mine:
                rec.update(r.csv_record())
            rec.update({f"published_{c}": getattr(mine[0].paper, c) for c in OURS[1:]})
            w.writerow(rec)
    return path


_NAMES = {"timesteps": "Timesteps", "attr": "Attr", "transit": "Transit", "bindings": "Bindings"}


def _n(v: float) -> str:
    return f"{v:,}"


def markdown_table(
    rows: Sequence[Row],
    *,
    figure8_demo: str = DEFAULT_FIGURE8_DEMO,
    backend: str = "emulated",
    seed: int = 0,
) -> str:
    """Take Rows (any accountings) and the run settings; return the markdown report:
    Table 1 with each accounting beside the paper's counts, ours/paper ratios, the
    fits' R², the memory-load maxima and any failed runs."""
    groups = by_accounting(rows)
    names = list(groups)
    lines = [
        f"# Table 1 — NeuroCERIL on the battery ({backend} backend, seed {seed})",
        "",
        "Accountings:",
        "",
        *(f"- **{a}**: {ACCOUNTING_TITLES.get(a, a)}" for a in names),
        "",
        "Every count is taken over one window: from the start of the inference (`begin`, "
        "before the demonstration's world is read) to the end of its TRACE. The program's "
        "own setup before it (defining the program, compiling the knowledge base) is "
        "excluded, as in the paper, and given apart. Act and Interp are shown as ours / "
        "the paper's.",
        "",
        "## Side by side",
        "",
    ]
    head = ["Task", "Act", "Interp"]
    for c in COUNTS:
        head.append(f"{_NAMES[c]}: " + " / ".join([*names, "paper's"]))
    head.append("Setup: " + " / ".join(names))
    lines += [
        "| " + " | ".join(head) + " |",
        "|" + "|".join([":---"] + ["---:"] * (len(head) - 1)) + "|",
    ]
    demos = list(dict.fromkeys(r.demo for r in rows))
    for name in demos:
        mine = {r.accounting: r for r in rows if r.demo == name}
        first = next(iter(mine.values()))
        interp = " / ".join(str(mine[a].interp) for a in names if a in mine)
        cells = [
            first.title,
            f"{first.act} / {first.paper.act}",
            f"{interp} / {first.paper.interp}",
        ]
        for c in COUNTS:
            vals = [_n(getattr(mine[a], c)) if a in mine else "—" for a in names]
            cells.append(" / ".join([*vals, _n(getattr(first.paper, c))]))
        cells.append(" / ".join(_n(mine[a].setup_timesteps) if a in mine else "—" for a in names))
        lines.append("| " + " | ".join(cells) + " |")
    lines += _planning_lines(rows)
    for a, mine in groups.items():
        lines += _accounting_section(a, mine, figure8_demo)
    bad = [r for r in rows if not r.ok]
    lines += ["", "## Runs", ""]
    if bad:
        for r in bad:
            why = r.error or (
                "explanation does not cover the demo" if r.reason == "done" else r.reason
            )
            lines.append(f"- {r.title} ({r.accounting}): FAILED ({why})")
    else:
        lines.append(
            f"All {len(rows)} runs finished without error and every explanation's leaves are "
            "the demonstration's actions in order."
        )
    lines.append(f"Wall time: {sum(r.wall for r in rows):.1f} s.")
    return "\n".join(lines) + "\n"


def _planning_lines(rows: Sequence[Row]) -> list[str]:
    """The section on imitation: each demo planned by the machine for its own world."""
    planned = [r for r in rows if r.planning is not None]
    if not planned:
        return []
    lines = [
        "",
        "## Planning on the machine",
        "",
        "Each demonstration planned for its own world by `lisp/plan.lisp`, on the machine "
        "that has just explained it (paper accounting): the commands, whether the World "
        "simulator finds the demonstration's goal reached, and the planning phase's counts "
        "(the world read in, the goals, the search) beside the inference's on that machine "
        "(beyond the paper, which does not plan).",
        "",
        "| Task | Commands | Goal reached | Planning timesteps | Planning attractors "
        "| Inference timesteps | Planning / inference |",
        "|:---|---:|:---:|---:|---:|---:|---:|",
    ]
    for r in planned:
        p = r.planning
        assert p is not None
        ratio = f"{p.timesteps / p.inference_timesteps:.2f}" if p.inference_timesteps else "—"
        reached = "yes" if p.goal_reached else f"no ({p.error})" if p.error else "no"
        lines.append(
            f"| {r.title} | {p.commands} | {reached} | {_n(p.timesteps)} | {_n(p.attractors)} "
            f"| {_n(p.inference_timesteps)} | {ratio} |"
        )
    return lines


def _accounting_section(accounting: str, rows: list[Row], figure8_demo: str) -> list[str]:
    """The markdown for one accounting: Table 1 with ratios, fits, memory load."""
    return [
        *_table1_lines(accounting, rows),
        *_fit_lines(accounting, rows),
        *_memory_lines(accounting, rows, figure8_demo),
    ]


def _table1_lines(accounting: str, rows: list[Row]) -> list[str]:
    """Table 1 of an accounting, ours beside the paper's, with their ratios."""
    head = ["Task", "Act", "Interp"]
    for c in COUNTS:
        head += [_NAMES[c], f"{_NAMES[c]} (paper)", "ratio"]
    head.append("Setup")
    lines = [
        "",
        f"## {accounting}: {ACCOUNTING_TITLES.get(accounting, accounting)}",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "|".join([":---"] + ["---:"] * (len(head) - 1)) + "|",
    ]
    for r in rows:
        cells = [r.title, f"{r.act} / {r.paper.act}", f"{r.interp} / {r.paper.interp}"]
        for c in COUNTS:
            ours, theirs = getattr(r, c), getattr(r.paper, c)
            cells += [str(ours), str(theirs), f"{ours / theirs:.2f}"]
        cells.append(str(r.setup_timesteps))
        lines.append("| " + " | ".join(cells) + " |")
    ratios = {c: [getattr(r, c) / getattr(r.paper, c) for r in rows] for c in COUNTS}
    lines += [
        "",
        "Ours / the paper's over the demos: "
        + ", ".join(f"{c} {min(v):.2f}-{max(v):.2f}" for c, v in ratios.items())
        + ".",
    ]
    return lines


def _fit_lines(accounting: str, rows: list[Row]) -> list[str]:
    """Figure 7's linear fits of each count against length, ours and the paper's."""
    ours_fit, paper_fit = fits(rows), fits([r.paper for r in rows])
    lines = [
        "",
        f"### {accounting}: linear fits against demonstration length (Figure 7)",
        "",
        "| Count | slope (ours) | intercept (ours) | R² (ours) | slope (paper) | R² (paper) |",
        "|:---|---:|---:|---:|---:|---:|",
    ]
    for c in COUNTS:
        o, p = ours_fit[c], paper_fit[c]
        lines.append(
            f"| {c} | {o.slope:.1f} | {o.intercept:.1f} | {o.r2:.4f} | {p.slope:.1f} | {p.r2:.4f} |"
        )
    return lines


def _memory_lines(accounting: str, rows: list[Row], figure8_demo: str) -> list[str]:
    """Figure 8's memory load: the peak of living attractors per demo, and for its demo
    the share of those learned so far, from several points of the run."""
    lines = [
        "",
        f"### {accounting}: memory load (Figure 8)",
        "",
        "Attractors learned during the run, and the most of them alive at once (learned, "
        "and to be retrieved later). The paper: the living memories never exceed 20% of "
        "the total learned.",
        "",
        "| Demo | learned | peak alive | share | at (of the inference) |",
        "|:---|---:|---:|---:|---:|",
    ]
    for r in rows:
        pk = peak_working_set(r.lifespans)
        end = max((d for _, d in r.lifespans), default=pk.start)
        where = (pk.t - pk.start) / max(end - pk.start, 1)
        lines.append(f"| {r.title} | {pk.total} | {pk.living} | {pk.ratio:.1%} | {where:.0%} |")
    chosen = next((r for r in rows if r.demo == figure8_demo), None)
    if chosen is not None and chosen.lifespans:
        paper = next(p for p in TABLE1 if p.demo == chosen.demo)
        pk = peak_working_set(chosen.lifespans)
        lines += [
            "",
            f"{chosen.title} (Figure 8's demo), {accounting}: at most {pk.living} alive, "
            f"against the paper's bound of 20% of its {paper.attr}, {0.2 * paper.attr:.0f}. "
            "Counted against the memories learned so far instead, the share is high at the "
            "start (the first memory is 1 of 1) and falls as the run goes on:",
            "",
            "| window | max living / learned so far | at timestep | living | learned |",
            "|:---|---:|---:|---:|---:|",
        ]
        for frac in (WARMUP, 0.25, 0.5):
            lp = peak_living_ratio(chosen.lifespans, window_start(chosen, frac))
            lines.append(
                f"| t ≥ {lp.start} ({frac:.0%} of the inference) | {lp.ratio:.1%} | {lp.t} | "
                f"{lp.living} | {lp.total} |"
            )
    return lines


# ---------------------------------------------------------------------------- figures


def _figure(width: float, height: float) -> Figure:
    """Return a matplotlib Figure of the given size (inches) drawing with Agg."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=120)
    FigureCanvasAgg(fig)  # Agg without pyplot: no global backend switch, no display
    return fig


def _short(v: float, _pos: int) -> str:
    """Take a tick value; return it as 0, 500k, 1.5m (the paper's runtime axis style)."""
    if abs(v) >= 1e6:
        return f"{v / 1e6:g}m"
    return f"{v / 1e3:g}k" if abs(v) >= 1e3 else f"{v:g}"


def figure7(rows: Sequence[Row], path: Path) -> Path:
    """Take Rows (any accountings) and a path; draw memory usage and runtime against
    demonstration length with dashed least-squares lines (R² in the legend), one row of
    panels per accounting, the paper's counts faint beside ours; save as PNG and return
    the path."""
    from matplotlib.ticker import FuncFormatter

    groups = by_accounting(rows)
    fig = _figure(11, 4.6 * len(groups))
    axes = np.asarray(fig.subplots(len(groups), 2)).reshape(len(groups), 2)
    for (accounting, mine), (ax_m, ax_t) in zip(groups.items(), axes):
        _figure7_row(mine, accounting, ax_m, ax_t, FuncFormatter(_short))
    fig.tight_layout()
    fig.savefig(path)
    return path


def _figure7_row(rows: list[Row], accounting: str, ax_m, ax_t, formatter) -> None:  # noqa: ANN001
    x = np.array([r.act for r in rows], float)
    # Like the paper, start the axis just left of the shortest demonstration.
    xs = np.linspace(max(0.0, x.min() - 2), x.max() + 3, 50)
    ours = fits(rows)
    series = (
        ("bindings", "Bindings", "^", "C2"),
        ("transit", "Transitions", "x", "C1"),
        ("attr", "Attractors", "o", "C0"),
    )
    for key, name, marker, color in series:
        y = [getattr(r, key) for r in rows]
        f = ours[key]
        ax_m.scatter(
            x,
            y,
            marker=marker,
            color=color,
            facecolors="none" if marker != "x" else color,
            label=f"{name} (R² = {f.r2:.3f})",
            zorder=3,
        )
        ax_m.plot(xs, f.slope * xs + f.intercept, "--", color=color, lw=1)
        # The paper's counts for the same demonstrations, faint, for comparison.
        ax_m.scatter(
            x,
            [getattr(r.paper, key) for r in rows],
            marker=marker,
            color=color,
            alpha=0.3,
            s=14,
            facecolors="none" if marker != "x" else color,
        )
    ax_m.scatter(
        [], [], marker="o", color="0.6", s=14, facecolors="none", label="faint: the paper's"
    )
    ax_m.set(
        title=f"(a) Memory usage — {accounting} accounting",
        xlabel="Demonstration length (actions)",
        ylabel="Count",
        xlim=(xs[0], xs[-1]),
        ylim=(0, None),
    )
    ax_m.legend(title="Memory type", loc="upper left", fontsize=8)
    y = [r.timesteps for r in rows]
    f = ours["timesteps"]
    ax_t.scatter(x, y, marker="*", color="k", s=60, label=f"Timesteps (R² = {f.r2:.3f})", zorder=3)
    ax_t.scatter(
        x,
        [r.paper.timesteps for r in rows],
        marker="*",
        color="k",
        s=30,
        alpha=0.3,
        label="the paper's",
    )
    ax_t.plot(xs, f.slope * xs + f.intercept, "--", color="C3", lw=1)
    ax_t.set(
        title=f"(b) Runtime — {accounting} accounting",
        xlabel="Demonstration length (actions)",
        ylabel="Timesteps (from the inference's start)",
        xlim=(xs[0], xs[-1]),
        ylim=(0, None),
    )
    ax_t.yaxis.set_major_formatter(formatter)
    ax_t.legend(loc="upper left", fontsize=8)
    for ax in (ax_m, ax_t):
        ax.grid(alpha=0.3)


def figure8(rows: Row | Sequence[Row], path: Path) -> Path:
    """Take one demo's Row, or its Rows in several accountings, and a path; draw, one
    column per accounting, (a) one line per attractor from first learned to last
    retrieved and (b) total vs living memories over time; save as PNG, return the path."""
    from matplotlib.collections import LineCollection

    rows = [rows] if isinstance(rows, Row) else list(rows)
    groups = by_accounting(rows)
    fig = _figure(7 * len(groups), 8.5)
    axes = np.asarray(fig.subplots(2, len(groups), sharex="col")).reshape(2, len(groups))
    top = max((len(r.lifespans) for r in rows), default=1)
    for k, (accounting, mine) in enumerate(groups.items()):
        row = mine[0]
        ax_a, ax_b = axes[0, k], axes[1, k]
        spans = sorted(row.lifespans)  # memory index = order of learning
        segs = [((a, i), (b, i)) for i, (a, b) in enumerate(spans)]
        ax_a.add_collection(LineCollection(segs, colors="C0", linewidths=0.35))
        # Memories never retrieved after learning would be invisible as zero-length lines.
        flat = [(a, i) for i, (a, b) in enumerate(spans) if a == b]
        if flat:
            ax_a.scatter(*zip(*flat), s=1.5, color="C0")
        ax_a.set(
            title=f"(a) Memory lifespans — {row.title}, {accounting} accounting",
            ylabel="Memory index",
            xlim=(min((a for a, _ in spans), default=0), max((b for _, b in spans), default=1)),
            ylim=(0, max(top, 1)),
        )
        t, total, living = memory_load(spans)
        ax_b.step(t, total, where="post", color="k", label="Total")
        ax_b.step(t, living, where="post", color="C1", label="“Alive”")
        pk = peak_working_set(spans)
        # The paper's claim, for reference: alive stays below 20% of the total learned.
        ax_b.axhline(0.2 * len(spans), color="0.5", ls=":", lw=1, label="20% of the total")
        ax_b.plot(
            [pk.t],
            [pk.living],
            "o",
            color="C3",
            ms=4,
            label=f"peak alive: {pk.living} ({pk.ratio:.1%} of {pk.total})",
        )
        ax_b.set(
            title=f"(b) Memory load — {accounting} accounting",
            xlabel="Time (timesteps)",
            ylabel="Count",
            ylim=(0, max(top, 1) * 1.05),
        )
        ax_b.legend(loc="upper left", fontsize=8)
        for ax in (ax_a, ax_b):
            ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    return path
