#!/usr/bin/env python3
"""Instructions and cache misses per action, from 10 to 1,000 actions: a measure of cost
against length that the host cannot move.

    python3 benchmarks/instructions.py [--lengths 10,100,1000] [--shapes discards,towers,drawers]
        [--accountings paper,lean] [--backends emulated,neural] [--neural-max 300]
        [--jobs 1] [--window N] [--quick] [--out DIR]

Wall and CPU time on this shared machine swing by up to 2x for seconds to minutes.
valgrind's callgrind counts the instructions a run executes and, with its cache simulator, the
reads and writes that miss the first-level and the last-level cache: the same counts
for the same program and input, whatever else the machine is doing. Each run is one
batch `infer.explain` of a synthetic demonstration (scaling.make: the same shapes as
scaling.py) in a fresh Python under callgrind, with PYTHONHASHSEED fixed; every count is
the whole process's, so a length's cost per action is taken net of the same world with
no action (length 0: the interpreter's start, the build, the setup, reading the world),
as scaling.py does for timesteps and time. The verdict is the spread of each
per-action count over the lengths against the 10% bound.

Counted work, not time: a last-level miss costs some hundred cycles, an instruction
a fraction of one, so a flat count of both is flat cost up to what the simulator
leaves out (the TLB, prefetching, the real cache's policy). Under callgrind a run is
about 30-50 times slower: 1,000 actions on the network take an hour, hence
--neural-max.

With --window N the network's long runs come within reach: each run counts only N
timesteps starting at WINDOW_AT of its timesteps, or as late as a short run allows (the
program well into the demonstration; the emulator, run first outside valgrind, says
where that is, since both backends take the same timesteps), instrumentation switched
on and off by callgrind_control from the progress callback and the process ended at
the window's end.
Counts are then per timestep, not net per action: timesteps per action are flat
(scaling.py, tests/test_infer.py), so a flat count per timestep is a flat count per
action. Valgrind runs the rest uninstrumented, about 10 times slower than natively
(a 1,000-action run on the network: about 10 minutes).

Writes OUT/instructions.md and OUT/instructions.png.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "python"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import common  # noqa: E402
import scaling  # noqa: E402

NAME = "instructions"

# callgrind's events with --cache-sim=yes: instruction fetches, data reads and writes,
# and their first-level (I1, D1) and last-level (IL, DL) misses.
EVENTS = ("Ir", "Dr", "Dw", "I1mr", "D1mr", "D1mw", "ILmr", "DLmr", "DLmw")
# What the report judges, per action: instructions, and data misses at each level.
MEASURES = {
    "instructions": ("Ir",),
    "D1 misses": ("D1mr", "D1mw"),
    "LL misses": ("DLmr", "DLmw"),
}


def parse_callgrind(text: str) -> dict[str, int]:
    """A callgrind output file's text -> its event totals by name (the `totals:` line,
    the sum of the file's costs, else the `summary:` line, in the order of its `events:`
    line). ValueError if both are missing, or `events:`, or they differ in length. (With
    instrumentation switched off before the end, callgrind writes `summary: 0` and the
    window's counts in `totals:`.)"""
    events = totals = summary = None
    for line in text.splitlines():
        if line.startswith("events:"):
            events = line.split()[1:]
        elif line.startswith("totals:") and totals is None:
            totals = [int(v) for v in line.split()[1:]]
        elif line.startswith("summary:") and summary is None:
            summary = [int(v) for v in line.split()[1:]]
    totals = totals if totals is not None else summary
    if events is None or totals is None:
        raise ValueError("not a callgrind output: no events: or summary: line")
    if len(totals) > len(events):
        raise ValueError(f"callgrind summary has {len(totals)} values for {len(events)} events")
    # callgrind leaves out trailing zero counts.
    return {e: (totals[i] if i < len(totals) else 0) for i, e in enumerate(events)}


# Where a window starts, as a fraction of the run's timesteps.
WINDOW_AT = 0.7


def child(
    shape: str, length: int, accounting: str, backend: str, window: tuple[int, int] | None = None
) -> None:
    """The measured process: one batch explanation, its counts printed as JSON. With a
    window (start, stop) in timesteps, instrumentation is on only from the first progress
    report at or past start to the first at or past stop; then the process ends."""
    from neuroceril.inference.infer import explain

    demo = scaling.make(shape, length)
    progress = None
    if window is not None:
        start, stop = window
        state = {"steps": 0, "on": -1}

        def progress(steps: int) -> None:
            state["steps"] += steps
            now = state["steps"]
            if state["on"] < 0 and now >= start:
                subprocess.run(
                    ["callgrind_control", "-i", "on", str(os.getpid())],
                    check=True,
                    capture_output=True,
                )
                state["on"] = now
            elif state["on"] >= 0 and now >= stop:
                subprocess.run(
                    ["callgrind_control", "-i", "off", str(os.getpid())],
                    check=True,
                    capture_output=True,
                )
                print(
                    json.dumps({"act": len(demo.actions), "ok": True, "window": now - state["on"]})
                )
                sys.stdout.flush()
                os._exit(0)  # callgrind writes its counts at exit; the rest is not measured

    inf = explain(demo, scaling._kb(), backend, accounting=accounting, progress=progress)
    if window is not None:
        raise RuntimeError(f"the run ended at timestep {state['steps']}, before its window")
    m = inf.run.metrics
    print(
        json.dumps(
            {
                "act": len(demo.actions),
                "ok": bool(inf.ok),
                "timesteps": int(m.get("timesteps", 0)),
                "setup_timesteps": int(m.get("setup_timesteps", 0)),
                "attractors": int(m.get("attractors", 0)),
            }
        )
    )


def l2_cache(root: Path = Path("/sys/devices/system/cpu/cpu0/cache")) -> str | None:
    """The host's second-level cache as callgrind's --LL wants it, "size,assoc,line" in
    bytes, read from sysfs; None if it does not say."""
    for d in sorted(root.glob("index*")):
        try:
            if (d / "level").read_text().strip() != "2":
                continue
            size = (d / "size").read_text().strip()
            kib = int(size[:-1]) * (1024 if size.endswith("M") else 1) if size[-1] in "KM" else 0
            ways = int((d / "ways_of_associativity").read_text())
            line = int((d / "coherency_line_size").read_text())
        except (OSError, ValueError):
            return None
        return f"{kib * 1024},{ways},{line}" if kib else None
    return None


def window_of(shape: str, length: int, accounting: str, steps: int) -> tuple[int, int]:
    """The window (start, stop) of `steps` timesteps at WINDOW_AT of a run, or as late as
    the run allows, from the emulator's run of the same demonstration (the same
    timesteps as the network's). ValueError if the inference (after the setup) is
    shorter than the window."""
    from neuroceril.inference.infer import explain
    from neuroceril.vm.machine import PROGRESS_BATCH

    inf = explain(scaling.make(shape, length), scaling._kb(), "emulated", accounting=accounting)
    m = inf.run.metrics
    setup = int(m["setup_timesteps"])
    total = int(m["timesteps"]) + setup
    # Instrumentation switches at progress reports, every PROGRESS_BATCH timesteps.
    start = max(setup, min(int(WINDOW_AT * total), total - steps - PROGRESS_BATCH))
    if start + steps > total:
        raise ValueError(
            f"{shape} {length} {accounting}: {total:,} timesteps hold no window of "
            f"{steps:,} at {WINDOW_AT:.0%}"
        )
    return start, start + steps


class ValgrindCannotRun(RuntimeError):
    """valgrind met an instruction it cannot decode (SIGILL) in the engine."""


def measure(task: tuple[str, int, str, str, str | None, tuple[int, int] | None]) -> dict[str, Any]:
    """Run one (shape, length, accounting, backend, LL cache or None for valgrind's
    choice, window or None for the whole run) under callgrind -> its counts. Raises
    ValgrindCannotRun if valgrind stops on an instruction it cannot decode."""
    shape, length, accounting, backend, ll, window = task
    env = {**os.environ, "PYTHONHASHSEED": "0", "OMP_NUM_THREADS": "1"}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        cmd = [
            "valgrind",
            "--tool=callgrind",
            "--cache-sim=yes",
            *(["--instr-atstart=no"] if window else []),
            *([f"--LL={ll}"] if ll else []),
            f"--callgrind-out-file={out}",
            sys.executable,
            str(Path(__file__).resolve()),
            "--child",
            shape,
            str(length),
            accounting,
            backend,
            *(map(str, window) if window else []),
        ]
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
        if proc.returncode == -signal.SIGILL:
            # valgrind (3.19 and later alike) decodes no AVX-512, which -march=native
            # emits on a CPU that has it.
            raise ValgrindCannotRun(
                f"{' '.join(map(str, task[:4]))}: valgrind stopped on an instruction it "
                "cannot decode (SIGILL): the engine is built for this CPU "
                "(NEUROCERIL_NATIVE=ON, -march=native) and uses AVX-512, which valgrind "
                "does not support; build it with -DNEUROCERIL_NATIVE=OFF to count "
                "instructions"
            )
        if proc.returncode != 0 or not out.exists():
            tail = proc.stderr.strip().splitlines()[-5:]
            raise RuntimeError(
                f"{' '.join(map(str, task[:4]))}: exit {proc.returncode}: " + " | ".join(tail)
            )
        counts = parse_callgrind(out.read_text())
    run = json.loads(proc.stdout.strip().splitlines()[-1])
    return {"shape": shape, "accounting": accounting, "backend": backend, **run, **counts}


def per_timestep(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Windowed rows -> one entry per series (shape, accounting, backend): for each
    measure, the count per timestep of the window at each length, and its spread."""
    out = []
    for key in sorted({(r["shape"], r["accounting"], r["backend"]) for r in rows}):
        mine = sorted(
            (r for r in rows if (r["shape"], r["accounting"], r["backend"]) == key),
            key=lambda r: r["act"],
        )
        entry: dict[str, Any] = dict(zip(("shape", "accounting", "backend"), key))
        entry["lengths"] = [r["act"] for r in mine]
        entry["ok"] = all(r["ok"] for r in mine)
        entry["window"] = [r["window"] for r in mine]
        for name, events in MEASURES.items():
            vals = [sum(r[e] for e in events) / r["window"] for r in mine]
            entry[name] = vals
            entry[f"{name} spread"] = common.spread(vals)
        out.append(entry)
    return out


def per_action(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows of one series (shape, accounting, backend), length 0 among them -> one entry
    per series: for each measure (and timesteps), the per-action count at each length
    net of length 0, and its spread. Series without a length-0 row are skipped."""
    out = []
    keys = sorted({(r["shape"], r["accounting"], r["backend"]) for r in rows})
    for key in keys:
        mine = sorted(
            (r for r in rows if (r["shape"], r["accounting"], r["backend"]) == key),
            key=lambda r: r["act"],
        )
        zero = next((r for r in mine if r["act"] == 0), None)
        longer = [r for r in mine if r["act"] > 0]
        if zero is None or not longer:
            continue
        entry: dict[str, Any] = dict(zip(("shape", "accounting", "backend"), key))
        entry["lengths"] = [r["act"] for r in longer]
        entry["ok"] = all(r["ok"] for r in mine)
        for name, events in {"timesteps": ("timesteps",), **MEASURES}.items():

            def total(r: dict[str, Any], events: tuple[str, ...] = events) -> int:
                return sum(r[e] for e in events)

            vals = [(total(r) - total(zero)) / r["act"] for r in longer]
            entry[name] = vals
            entry[f"{name} spread"] = common.spread(vals)
        out.append(entry)
    return out


def markdown(entries: list[dict[str, Any]], settings: dict[str, Any]) -> str:
    """The result's body: per series, each count per action (or per timestep of the
    window) over the lengths, and whether every one is within common.FLAT."""
    window = settings.get("window")
    judged = (*MEASURES,) if window else ("timesteps", *MEASURES)
    what = (
        f"per timestep of a window of {window:,} timesteps at {WINDOW_AT:.0%} of each run"
        if window
        else "each count is a whole process's, per action net of the same world with no action"
    )
    lines = [
        f"callgrind (--cache-sim=yes, LL cache {settings.get('ll', '?')}); {what}. Lengths: "
        + ", ".join(map(str, settings["lengths"]))
        + (
            f" (the network to {settings['neural_max']})"
            if settings["neural_max"]
            else " (the emulator only)"
        )
        + ". Each cell: least-most over the "
        f"lengths (spread); flat: every count within {common.FLAT:.0%}.",
        "",
        *common.table(
            ["shape", "accounting", "backend", "lengths", *judged, "flat"],
            (
                [
                    e["shape"],
                    e["accounting"],
                    e["backend"],
                    ", ".join(map(str, e["lengths"])),
                    *(common.value_range(e[name]) for name in judged),
                    all(e[f"{name} spread"] <= common.FLAT for name in judged),
                ]
                for e in entries
            ),
            "llll" + "r" * len(judged) + "l",
        ),
    ]
    flat = sum(all(e[f"{n} spread"] <= common.FLAT for n in judged) for e in entries)
    lines += ["", f"{flat} of {len(entries)} series within {common.FLAT:.0%} on every count."]
    return "\n".join(lines) + "\n"


def summary(entries: list[dict[str, Any]], settings: dict[str, Any]) -> str:
    """The paragraph under the picture: what the counts show, and what is weak."""
    judged = (*MEASURES,) if settings.get("window") else ("timesteps", *MEASURES)
    flat = [e for e in entries if all(e[f"{n} spread"] <= common.FLAT for n in judged)]
    worst = max(
        ((e, n) for e in entries for n in judged),
        key=lambda en: en[0][f"{en[1]} spread"],
        default=None,
    )
    said = (
        f" The widest spread: {worst[1]} of {worst[0]['shape']} {worst[0]['accounting']} "
        f"{worst[0]['backend']}, {worst[0][f'{worst[1]} spread']:.1%}."
        if worst
        else ""
    )
    return (
        f"{len(flat)} of {len(entries)} series are flat on every count from "
        f"{min(settings['lengths']):,} to {max(settings['lengths']):,} actions.{said} These "
        "counts are the same on any machine and at any load, so they are the measure of "
        "time per action that a verdict can rest on; a miss count that grows where "
        "instructions do not says the working set outgrew the simulated cache. Weak: "
        "callgrind simulates the cache (no TLB, no prefetcher, not the real replacement "
        "policy), so a flat miss count is flat cost only up to what it leaves out; "
        + (
            f"the network's runs stop at {settings['neural_max']:,} actions"
            if settings["neural_max"]
            else "the network was not run"
        )
        + " (an hour a run at 1,000 actions under callgrind) unless --window counts a "
        "slice of each run."
    )


def plot(entries: list[dict[str, Any]]) -> Any:
    """Per-action instructions and LL misses against length, one line per series, each
    over its value at the shortest length (the band: within common.FLAT)."""
    fig, axes = common.figure(11, 4.2, 1, 2)
    unit = "timestep" if entries and "window" in entries[0] else "action"
    for ax, name in zip(axes, ("instructions", "LL misses")):
        for e in entries:
            base = e[name][0] or 1.0
            ax.plot(
                e["lengths"],
                [v / base for v in e[name]],
                marker="o",
                label=f"{e['shape']} {e['accounting']} {e['backend']}",
            )
        ax.axhspan(1 - common.FLAT, 1 + common.FLAT, color="0.9", zorder=0)
        ax.set_xscale("log")
        ax.set_xlabel("actions")
        ax.set_ylabel(f"{name} per {unit} / at the shortest")
        ax.set_title(f"{name} per {unit}" + ("" if unit == "timestep" else " (net of no action)"))
    axes[1].legend(fontsize=7)
    return fig


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--child"]:
        shape, length, accounting, backend = argv[1:5]
        window = (int(argv[5]), int(argv[6])) if len(argv) >= 7 else None
        child(shape, int(length), accounting, backend, window)
        return 0
    p = common.parser(
        __doc__,
        NAME,
        quick="the emulator alone, the paper accounting, lengths 10,100,1000 (a shape's "
        "runs take some minutes on one job, 1,000 actions most of them)",
    )
    p.add_argument("--lengths", default="10,100,1000")
    p.add_argument("--shapes", default=",".join(scaling.SHAPES))
    p.add_argument("--accountings", default="paper,lean")
    common.add_backends(p, scaling.BACKENDS, scaling.BACKENDS)
    p.add_argument(
        "--neural-max",
        type=int,
        default=300,
        help="the longest length run on the network (default 300: 1,000 take an hour each)",
    )
    p.add_argument(
        "--jobs",
        type=int,
        default=1,
        help="runs at once (default 1; the counts do not depend on the load)",
    )
    p.add_argument(
        "--ll",
        default="l2",
        help="the simulated last-level cache: 'l2' (default: the host's second level, where "
        "a growing working set first misses), 'host' (valgrind's choice: the host's last "
        "level) or size,assoc,line in bytes",
    )
    p.add_argument(
        "--window",
        type=int,
        default=0,
        help="count only this many timesteps of each run, at 70%% of it, per timestep "
        "(0: whole runs, per action net of length 0)",
    )
    args = p.parse_args(argv)
    if args.quick:
        args.backends, args.accountings, args.lengths = "emulated", "paper", "10,100,1000"
    if shutil.which("valgrind") is None:
        p.error("valgrind is not installed (apt-get install valgrind)")
    if args.window and shutil.which("callgrind_control") is None:
        p.error("--window needs callgrind_control (valgrind)")
    from neuroceril.inference.infer import ACCOUNTINGS

    lengths = common.listed(p, "--lengths", args.lengths, kind=int)
    shapes = common.listed(p, "--shapes", args.shapes, scaling.SHAPES)
    accountings = common.listed(p, "--accountings", args.accountings, tuple(ACCOUNTINGS))
    backends = common.listed(p, "--backends", args.backends, scaling.BACKENDS)
    ll = {"l2": l2_cache(), "host": None}.get(args.ll, args.ll)
    report = common.Report(
        NAME,
        "Instructions and cache misses per " + ("timestep" if args.window else "action"),
        argv,
        settings=f"shapes {', '.join(shapes)}; accountings {', '.join(accountings)}; "
        f"backends {', '.join(backends)}; lengths {', '.join(map(str, lengths))}"
        + (f"; a window of {args.window:,} timesteps" if args.window else "")
        + (" (--quick)" if args.quick else "")
        + ".",
    )
    series = [
        (s, n, a, b)
        for b in backends
        for s in shapes
        for a in accountings
        for n in (lengths if args.window else [0, *lengths])
        if b != "neural" or n <= args.neural_max
    ]
    windows = {(s, n, a): window_of(s, n, a, args.window) for s, n, a, _ in series if args.window}
    tasks = [(s, n, a, b, ll, windows.get((s, n, a))) for s, n, a, b in series]
    # Longest first, so that the pool ends on short runs rather than waiting on one.
    tasks.sort(key=lambda t: -t[1] * (20 if t[3] == "neural" else 1))
    print(
        f"{len(tasks)} runs under callgrind, LL cache {ll or 'valgrind default'}", file=sys.stderr
    )
    rows: list[dict[str, Any]] = []
    bar = common.progress(total=len(tasks), desc="callgrind")
    with ThreadPoolExecutor(args.jobs) as pool, bar:
        for done in as_completed([pool.submit(measure, t) for t in tasks]):
            rows.append(done.result())
            bar.update()
    entries = per_timestep(rows) if args.window else per_action(rows)
    settings = {
        "lengths": lengths,
        "neural_max": args.neural_max if "neural" in backends else 0,
        "ll": ll or "valgrind's (the host's last level)",
        "window": args.window,
    }
    path = report.write(
        args.out, [markdown(entries, settings)], summary(entries, settings), plot(entries)
    )
    print(path.read_text())
    return 0 if all(e["ok"] for e in entries) else 1


if __name__ == "__main__":
    sys.exit(main())
