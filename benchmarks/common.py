"""What every benchmark shares: its arguments, its machine and load line, its tables, its
progress bar, its wall-time context and how it writes its one result.

A benchmark answers one question and writes one current result, ``benchmarks/results/
NAME.md`` and its picture ``NAME.png`` (the documentation includes them): a title, the
command that made it, the date, the machine and its load, the tables, the picture, and a
paragraph of what it shows and what is weak. Verdicts come from counts (timesteps,
attractors, bytes, instructions); a wall time is the median of repeated runs with the
load average beside it, context for a reader, never a verdict.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import shlex
import statistics
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"
# The bound on flatness: a per-action count within 10% from 10 to 1,000 actions.
FLAT = 0.10


# ------------------------------------------------------------------------ arguments
def parser(doc: str | None, name: str, quick: str | None = None) -> argparse.ArgumentParser:
    """A benchmark's argument parser: its description (the docstring's first line), --out
    (where NAME.md and NAME.png go, default benchmarks/results) and, if `quick` says what
    it does, --quick."""
    first = (doc or name).strip().splitlines()[0]
    p = argparse.ArgumentParser(
        prog=f"benchmarks/{name}.py",
        description=first,
        epilog=f"Writes OUT/{name}.md and OUT/{name}.png.",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=RESULTS,
        help="directory of the result (default benchmarks/results, the current result)",
    )
    if quick is not None:
        p.add_argument("--quick", action="store_true", help=quick)
    return p


def add_backends(
    p: argparse.ArgumentParser, default: Sequence[str], choices: Sequence[str]
) -> None:
    """--backends A,B: a comma-separated subset of `choices` (checked by `listed`)."""
    p.add_argument(
        "--backends",
        default=",".join(default),
        help=f"comma-separated, of {','.join(choices)} (default {','.join(default)})",
    )


def listed(
    p: argparse.ArgumentParser,
    flag: str,
    text: str,
    choices: Sequence[str] | None = None,
    kind: Callable[[str], Any] = str,
) -> list[Any]:
    """A comma-separated argument's values, each converted by `kind` and (if given) one of
    `choices`; a bad one stops the program with an error naming the flag (p.error)."""
    out = []
    for raw in (x.strip() for x in text.split(",")):
        if not raw:
            continue
        try:
            value = kind(raw)
        except ValueError:
            p.error(f"{flag}: {raw!r} is not a valid {getattr(kind, '__name__', 'value')}")
        if choices is not None and value not in choices:
            p.error(f"{flag}: unknown {raw!r}; expected some of {', '.join(map(str, choices))}")
        out.append(value)
    if not out:
        p.error(f"{flag}: empty")
    return out


# ------------------------------------------------------------------- machine, load
def machine() -> str:
    """The machine in a line: host, cores, Python, the engine's thread setting."""
    return (
        f"{platform.node()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}"
    )


def load_average() -> float:
    """The 1-minute load average (runnable processes, 2 cores here)."""
    return os.getloadavg()[0]


def rss_mb() -> float:
    """This process's peak resident set size, MB."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def busy() -> tuple[float, float]:
    """(CPU seconds the whole machine has been busy, this process's CPU seconds) so far:
    two readings give the cores other processes used in between (`others`)."""
    try:
        with open("/proc/stat") as f:
            fields = [float(v) for v in f.readline().split()[1:]]
        machine_s = (sum(fields[:8]) - fields[3] - fields[4]) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        machine_s = 0.0
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return machine_s, me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def others(before: tuple[float, float], after: tuple[float, float], wall_s: float) -> float:
    """Cores other processes kept busy between two `busy()` readings `wall_s` apart."""
    return max(0.0, ((after[0] - before[0]) - (after[1] - before[1])) / max(wall_s, 1e-9))


@dataclass
class Timing:
    """Wall time of repeated runs: the median (what a reader sees), every run's, and the
    1-minute load average before and after them (context: the machine is shared)."""

    median_s: float
    runs_s: list[float]
    load: tuple[float, float]

    def cell(self, scale: float = 1e3, digits: int = 2) -> str:
        """'12.34 (n=3, load 1.2)': the median scaled (default ms), runs and load."""
        return (
            f"{scale * self.median_s:.{digits}f} (n={len(self.runs_s)}, load {max(self.load):.1f})"
        )


def median_wall(fn: Callable[[], Any], repeats: int) -> tuple[Any, Timing]:
    """Call fn `repeats` times (at least once); return its last result and the Timing."""
    load0 = load_average()
    runs, result = [], None
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        result = fn()
        runs.append(time.perf_counter() - t0)
    return result, Timing(statistics.median(runs), runs, (load0, load_average()))


# ----------------------------------------------------------------------- progress
def progress(
    items: Iterable[Any] | None = None,
    desc: str = "",
    unit: str = "run",
    total: float | None = None,
    disable: bool = False,
) -> Any:
    """A progress bar on stderr with its rate and its ETA (tqdm), for runs of minutes."""
    from tqdm import tqdm

    return tqdm(
        items,
        desc=desc,
        unit=unit,
        total=total,
        file=sys.stderr,
        dynamic_ncols=True,
        mininterval=1.0,
        disable=disable,
    )


# ------------------------------------------------------------------------- tables
def table(header: Sequence[str], rows: Iterable[Sequence[Any]], align: str = "") -> list[str]:
    """A markdown table's lines. `align` has one letter a column, l or r (default: the
    first column left, the others right); ints get thousands separators, floats are
    given as the caller formatted them or with 2 decimals, None is '-'."""
    header = list(header)
    align = (align or "l" + "r" * (len(header) - 1)).ljust(len(header), "r")
    if len(align) != len(header):
        raise ValueError(f"table: {len(align)} alignments for {len(header)} columns")

    def cell(v: Any) -> str:
        if v is None:
            return "-"
        if isinstance(v, bool):
            return "yes" if v else "no"
        if isinstance(v, int):
            return f"{v:,}"
        if isinstance(v, float):
            return f"{v:,.2f}"
        return str(v).replace("|", "\\|")

    lines = [
        "| " + " | ".join(header) + " |",
        "|" + "|".join(":---" if a == "l" else "---:" for a in align) + "|",
    ]
    for row in rows:
        row = list(row)
        if len(row) != len(header):
            raise ValueError(f"table: a row of {len(row)} cells under {len(header)} columns")
        lines.append("| " + " | ".join(cell(v) for v in row) + " |")
    return lines


def spread(values: Sequence[float]) -> float:
    """max / min - 1 of the positive values (0 for fewer than two)."""
    vals = [v for v in values if v > 0]
    return max(vals) / min(vals) - 1 if len(vals) > 1 else 0.0


def value_range(values: Sequence[float], scale: float = 1.0, fmt: str = "{:,.0f}") -> str:
    """'lo-hi (spread%)' of values times `scale` ('-' if there are none)."""
    if not values:
        return "-"
    lo, hi = min(values) * scale, max(values) * scale
    return f"{fmt.format(lo)}-{fmt.format(hi)} ({spread(values):.1%})"


# ------------------------------------------------------------------------- result
def figure(width: float, height: float, rows: int = 1, cols: int = 1) -> tuple[Any, list[Any]]:
    """A matplotlib figure (Agg, no display) and its rows x cols axes, flat."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=110)
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False)
    return fig, [a for row in axes for a in row]


@dataclass
class Report:
    """One benchmark's result in the making: started when made (date, load), written by
    `write` as OUT/NAME.md and OUT/NAME.png."""

    name: str
    title: str
    argv: Sequence[str]
    started: float = field(default_factory=time.time)
    load_start: float = field(default_factory=load_average)
    settings: str = ""
    python: str = "python3"  # the interpreter the command is run with

    def command(self) -> str:
        """The command that made the result, as typed from the repository (--out left out
        where it was the default)."""
        args = list(self.argv)
        if "--out" in args:
            i = args.index("--out")
            if i + 1 < len(args) and Path(args[i + 1]).resolve() == RESULTS.resolve():
                del args[i : i + 2]
        return shlex.join([self.python, f"benchmarks/{self.name}.py", *args])

    def header(self) -> list[str]:
        """The result's first lines: title, command, date and time taken, machine, load."""
        took = time.time() - self.started
        when = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime(self.started))
        lines = [
            f"# {self.title}",
            "",
            f"`{self.command()}` — {when}, {took:,.0f} s.",
            "",
            f"Machine: {machine()}; load average {self.load_start:.2f} at the start, "
            f"{load_average():.2f} at the end (1 minute, {os.cpu_count()} cores shared with "
            "other work: wall times are context, not verdicts).",
        ]
        if self.settings:
            lines += ["", f"Settings: {self.settings}"]
        return [*lines, ""]

    def write(self, out: Path, body: Sequence[str], summary: str, fig: Any = None) -> Path:
        """Write OUT/NAME.md (header, body, the picture, the summary paragraph) and, if
        `fig` is a figure, OUT/NAME.png; return the markdown's path."""
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        lines = [*self.header(), *body, ""]
        if fig is not None:
            fig.tight_layout()
            fig.savefig(out / f"{self.name}.png")
            lines += [f"![{self.title}]({self.name}.png)", ""]
        lines += [summary.strip(), ""]
        path = out / f"{self.name}.md"
        path.write_text("\n".join(lines))
        return path
