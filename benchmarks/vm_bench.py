#!/usr/bin/env python3
"""Benchmark of the neural LISP machine: timesteps per second of each backend.

What it measures (one run, one machine):

* ``programs``: every program of tests/test_vm.py on the emulated, neural and check
  backends at mem = ns = 1024 (the tests' sizes); build time and run time separately,
  and whether the output is the expected one;
* ``long``: a long program on every backend (reversing a 10-element list 4 times, about
  12,800 timesteps: a reversal program long enough to time, yet whose fresh cells still
  fit the neural machine's memories at mem = ns = 1024 -- 20 elements twice did not on
  every version), and a much longer one (a 60-element list reversed 20
  times, about 340,000 timesteps) on the emulated backend only, since it overflows the
  memories of the neural machine at these sizes;
* ``sizes``: the neural backend's cost per timestep on the long program as mem = ns grows
  (1024 ... 16384), against the network's total units (sum of its region sizes).

Run time alone is ``built.net.run(max_steps)`` on a network from ``build()``; the build is
timed apart. The check backend steps both networks from Python and has no separate run
call, so its run time is its whole run minus the two builds, timed once more apart.

Anchors (measured by others on this kind of machine): the authors' Python emulator
about 21,000 timesteps/s; their numpy neural backend about 330 timesteps/s at 15,000
units in all. Targets: emulated >= 1,000,000 timesteps/s; neural >= 20x the numpy figure
at the same size (interpolated log-log to 15,000 units).

The verdicts are counts: every backend prints the expected output in the same
timesteps. Timesteps per second are the median of --repeat runs, each with the CPU (in
cores) other processes used while it ran beside, and are set against the anchors as
context, not as a pass or a fail: the machine is shared.

    python3 benchmarks/vm_bench.py [--quick] [--repeat 3] [--sizes 1024 ...] [--out DIR]

Writes OUT/vm_bench.md and OUT/vm_bench.png.
"""

from __future__ import annotations

import os
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
# By default benchmark the repository's sources (as the tests do); --installed benchmarks
# the installed package instead (useful when the sources are ahead of the built engine).
if "--installed" not in sys.argv:
    sys.path.insert(0, str(ROOT / "python"))
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "benchmarks"))

import common  # noqa: E402
import neuroceril  # noqa: E402
import neuroceril_cpp  # noqa: E402
from neuroceril.formats.reader import read_all  # noqa: E402
from neuroceril.vm.build import Sizes, build  # noqa: E402
from neuroceril.vm.machine import load, render, run_program  # noqa: E402
from test_vm import INPUTS, PROGRAMS  # noqa: E402

NAME = "vm_bench"
EMULATOR_ANCHOR = 21_000.0  # authors' Python emulator, timesteps/s
NUMPY_ANCHOR = 330.0  # authors' numpy neural backend, timesteps/s ...
NUMPY_ANCHOR_UNITS = 15_000  # ... at this many units in all
EMULATED_TARGET = 1_000_000.0
NEURAL_FACTOR = 20.0
# Random codes: the anchors are the authors' numpy backend on random patterns, at a
# number of units; orthogonal codes are measured by benchmarks/neural_battery.py.
SMALL = Sizes(mem=1024, ns=1024, codes="random")
MAX_STEPS = 50_000_000


def reversal(n: int, times: int) -> str:
    """Take a list length and a repeat count; return a program that reverses an n-element
    list `times` times and prints it."""
    items = " ".join(f"a{i}" for i in range(n))
    counter = " ".join(["x"] * times)
    return (
        "(defun rev (l acc) (if l (rev (cdr l) (cons (car l) acc)) acc))\n"
        "(defun again (n l) (if n (again (cdr n) (rev l NIL)) l))\n"
        f"(print (again '({counter}) '({items})))\n"
    )


# --------------------------------------------------------------------------- helpers


def measured(fn: Callable[[], Any]) -> tuple[Any, float, float]:
    """Take a function; run it, return (its value, wall seconds, cores used by others)."""
    before, t0 = common.busy(), time.perf_counter()
    value = fn()
    wall = time.perf_counter() - t0
    others = common.others(before, common.busy(), wall)
    # /proc/stat ticks are 10 ms: on very short runs the estimate is meaningless.
    return value, wall, (others if wall >= 0.2 else float("nan"))


def total_units(net: Any) -> int:
    """Take an engine network; return the sum of its region sizes."""
    return int(sum(net.region(name).size for name in net.regions))


def run_once(source: str, backend: str, sizes: Sizes, seed: int = 0) -> dict[str, Any]:
    """Take a program, a backend and sizes; build and run it once, return the timings.

    Returns a dict with steps, reason, output, build_s, run_s, units and other_load.
    """
    exprs = read_all(source, "<bench>")
    if backend == "check":
        # No separate run call: time the builds apart, then the whole check run.
        def builds() -> Any:
            for symbolic in (False, True):
                image, cell = load(exprs)
                net = build(image, cell, symbolic=symbolic, seed=seed, sizes=sizes).net
            return net

        net, build_s, _ = measured(builds)
        res, wall, others = measured(
            lambda: run_program(exprs, "check", seed=seed, sizes=sizes, max_steps=MAX_STEPS)
        )
        ok = res.mismatch is None
        return {
            "steps": res.timesteps,
            "reason": res.reason,
            "output": res.output,
            "build_s": build_s,
            "run_s": max(wall - build_s, 1e-9),
            "wall_s": wall,
            "units": total_units(net),
            "other_load": others,
            "consistent": ok,
            "mismatch": None if ok else str(res.mismatch),
        }
    image, cell = load(exprs)
    built, build_s, _ = measured(
        lambda: build(image, cell, symbolic=backend == "emulated", seed=seed, sizes=sizes)
    )
    res, run_s, others = measured(lambda: built.net.run(MAX_STEPS))
    output = render([sym for _, sym, _ in res["outputs"]])
    return {
        "steps": int(res["steps"]),
        "reason": res["reason"],
        "output": output,
        "build_s": build_s,
        "run_s": run_s,
        "wall_s": build_s + run_s,
        "units": total_units(built.net),
        "other_load": others,
    }


def median_of(source: str, backend: str, sizes: Sizes, repeat: int) -> dict[str, Any]:
    """Take run_once's arguments and a repeat count; return the last run with the median
    build, run and wall times of all, and the most cores others used in any. RuntimeError
    if the runs differ in timesteps or output (the machine is deterministic)."""
    runs = [run_once(source, backend, sizes) for _ in range(max(1, repeat))]
    if any((r["steps"], r["output"]) != (runs[0]["steps"], runs[0]["output"]) for r in runs):
        raise RuntimeError(f"{backend}: repeated runs differ in timesteps or output")
    row = dict(runs[-1])
    for k in ("build_s", "run_s", "wall_s"):
        row[k] = statistics.median(r[k] for r in runs)
    loads = [r["other_load"] for r in runs if r["other_load"] == r["other_load"]]
    row["other_load"] = max(loads) if loads else float("nan")
    row["repeats"] = len(runs)
    return row


def rate(steps: float, seconds: float) -> float:
    """Take timesteps and seconds; return timesteps per second (0 if no time)."""
    return steps / seconds if seconds > 0 else 0.0


def interpolate_loglog(xs: list[float], ys: list[float], x: float) -> float | None:
    """Take points (xs increasing) and an x; return y interpolated on a log-log line
    through the two neighbouring points (extrapolated from the end segments), or None
    with fewer than two points."""
    import math

    if len(xs) < 2:
        return None
    i = 0
    while i < len(xs) - 2 and x > xs[i + 1]:
        i += 1
    lx0, lx1 = math.log(xs[i]), math.log(xs[i + 1])
    ly0, ly1 = math.log(ys[i]), math.log(ys[i + 1])
    return math.exp(ly0 + (ly1 - ly0) * (math.log(x) - lx0) / (lx1 - lx0))


# --------------------------------------------------------------------------- sections


def bench_programs(
    backends: list[str], programs: list[tuple[str, str, str]], repeat: int, bar: Any
) -> list[dict[str, Any]]:
    """Take backends, (name, source, expected) programs, repeats and a progress bar; return
    one row per (backend, program)."""
    rows = []
    for backend in backends:
        for name, source, expected in programs:
            bar.set_postfix_str(f"{backend} {name}")
            r = median_of(source, backend, SMALL, repeat)
            r.update(backend=backend, program=name, correct=r["output"] == expected)
            rows.append(r)
            bar.update(1)
    return rows


def summarize_programs(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Take the per-program rows; return one total per backend."""
    out = []
    for backend in dict.fromkeys(r["backend"] for r in rows):
        sel = [r for r in rows if r["backend"] == backend]
        steps = sum(r["steps"] for r in sel)
        run_s = sum(r["run_s"] for r in sel)
        wall_s = sum(r["wall_s"] for r in sel)
        out.append(
            {
                "backend": backend,
                "programs": len(sel),
                "correct": sum(r["correct"] for r in sel),
                "steps": steps,
                "build_s": sum(r["build_s"] for r in sel),
                "run_s": run_s,
                "wall_s": wall_s,
                "steps_per_s_run": rate(steps, run_s),
                "steps_per_s_wall": rate(steps, wall_s),
            }
        )
    return out


# --------------------------------------------------------------------------- report


def fmt(x: float, digits: int = 0) -> str:
    """Take a number; return it with thousands separators (or '-' for None/NaN)."""
    if x is None or x != x:
        return "-"
    return f"{x:,.{digits}f}"


def report(R: dict[str, Any]) -> list[str]:
    """Take the results dict; return the result's body (markdown lines)."""
    m = R["machine"]
    L = [f"neuroceril from `{m['neuroceril']}`, engine built {m['engine_built']}.", ""]
    loads = [
        r["other_load"]
        for sec in ("programs", "long", "sizes")
        for r in R[sec]
        if r.get("other_load") == r.get("other_load") and r.get("other_load") is not None
    ]
    if loads:
        L += [
            f"CPU used by other processes during the timed runs: max {max(loads):.2f} "
            f"cores, mean {sum(loads) / len(loads):.2f} (runs of 0.2 s or more). Times: "
            f"the median of {R['repeat']} run(s).",
            "",
        ]
    if R["programs_summary"]:
        L += [
            f"## Test programs (mem = ns = 1024): {R['programs_summary'][0]['programs']} of "
            "tests/test_vm.py's (those that read no input)",
            "",
            *common.table(
                [
                    "backend",
                    "correct",
                    "timesteps",
                    "build s",
                    "run s",
                    "timesteps/s (run)",
                    "timesteps/s (incl. build)",
                ],
                (
                    [
                        s["backend"],
                        f"{s['correct']}/{s['programs']}",
                        s["steps"],
                        f"{s['build_s']:.3f}",
                        f"{s['run_s']:.3f}",
                        fmt(s["steps_per_s_run"]),
                        fmt(s["steps_per_s_wall"]),
                    ]
                    for s in R["programs_summary"]
                ),
            ),
            "",
        ]
    wrong = [r for r in R["programs"] if not r["correct"] or r.get("mismatch")]
    steps: dict[str, dict[str, int]] = {}
    for r in R["programs"]:
        steps.setdefault(r["program"], {})[r["backend"]] = r["steps"]
    apart = {p: by for p, by in steps.items() if len(set(by.values())) > 1}
    if wrong or apart:
        L += [
            "Test programs whose output is wrong, or whose timesteps differ between "
            "backends (the same program: the same timesteps, unless the network "
            "diverged from the emulator):",
            "",
            *(
                f"- {r['program']} on {r['backend']}: {r['reason']}"
                + (f"; {r['mismatch']}" if r.get("mismatch") else "")
                for r in wrong
            ),
            *(
                f"- {p}: timesteps " + ", ".join(f"{b} {n:,}" for b, n in by.items())
                for p, by in apart.items()
            ),
            "",
        ]
    if R["long"]:
        L += [
            "## Long programs",
            "",
            *common.table(
                [
                    "program",
                    "backend",
                    "mem=ns",
                    "units",
                    "correct",
                    "timesteps",
                    "build s",
                    "run s",
                    "timesteps/s (run)",
                    "timesteps/s (incl. build)",
                    "others' cores",
                ],
                (
                    [
                        r["program"],
                        r["backend"],
                        r["mem"],
                        r["units"],
                        "yes" if r["correct"] else "NO",
                        r["steps"],
                        f"{r['build_s']:.3f}",
                        f"{r['run_s']:.3f}",
                        fmt(rate(r["steps"], r["run_s"])),
                        fmt(rate(r["steps"], r["wall_s"])),
                        fmt(r["other_load"], 2),
                    ]
                    for r in R["long"]
                ),
                "llrrlrrrrrr",
            ),
            "",
        ]
    if R["sizes"]:
        L += [
            f"## Neural backend against size ({R['sizes_program']})",
            "",
            *common.table(
                [
                    "mem=ns",
                    "total units",
                    "correct",
                    "timesteps",
                    "build s",
                    "run s",
                    "ms/timestep",
                    "timesteps/s (run)",
                    "timesteps/s (incl. build)",
                    "others' cores",
                ],
                (
                    [
                        r["mem"],
                        r["units"],
                        "yes" if r["correct"] else "NO",
                        r["steps"],
                        f"{r['build_s']:.3f}",
                        f"{r['run_s']:.3f}",
                        f"{1e3 * r['run_s'] / max(r['steps'], 1):.4f}",
                        fmt(rate(r["steps"], r["run_s"])),
                        fmt(rate(r["steps"], r["wall_s"])),
                        fmt(r["other_load"], 2),
                    ]
                    for r in R["sizes"]
                ),
                "rrlrrrrrrr",
            ),
            "",
        ]
    if R["targets"]:
        L += [
            "## Against the anchors (timed: context, not a verdict)",
            "",
            *common.table(
                ["what", "anchor", "target", "measured", "reached here"],
                (
                    [t["what"], t["anchor"], t["target"], t["measured"], t["met"]]
                    for t in R["targets"]
                ),
                "lrrrl",
            ),
            "",
        ]
    return L


def summary(R: dict[str, Any]) -> str:
    """The paragraph under the picture: the counted verdict, the timed context, and what
    is weak."""
    wrong = [
        f"{r['backend']} {r['program']}" for r in R["programs"] + R["long"] if not r["correct"]
    ]
    wrong += [f"neural at mem={r['mem']}" for r in R["sizes"] if not r["correct"]]
    steps: dict[str, set[int]] = {}
    for r in R["long"]:
        steps.setdefault(r["program"], set()).add(r["steps"])
    same = all(len(v) == 1 for v in steps.values())
    tests: dict[str, set[int]] = {}
    for r in R["programs"]:
        tests.setdefault(r["program"], set()).add(r["steps"])
    apart = sorted(p for p, v in tests.items() if len(v) > 1)
    timed = "; ".join(f"{t['what']}: {t['measured']}" for t in R["targets"])
    return (
        (
            "Every backend printed the expected output"
            if not wrong
            else f"Wrong output: {', '.join(wrong)}"
        )
        + (
            ", each long program in the same timesteps on every backend"
            if same
            else "; the backends differ in timesteps on a long program"
        )
        + (
            f"; {len(apart)} test program(s) take other timesteps on the network than on "
            f"the emulator ({', '.join(apart)}): its run differed from the emulator's there. "
            if apart
            else ". "
        )
        + (f"Timed, as context: {timed}. " if timed else "")
        + "Weak: the anchors were measured by others on another day; the neural figure "
        "at 15,000 units is interpolated from the size sweep; the test programs are short, "
        "so their rates include per-run overheads; times are medians on a shared machine."
    )


def plot(R: dict[str, Any]) -> Any:
    """Take the results; return a figure of neural seconds per timestep against units
    (None without a size sweep)."""
    rows = [r for r in R["sizes"] if r["steps"] > 0]
    if not rows:
        return None
    units = [r["units"] for r in rows]
    spt = [r["run_s"] / r["steps"] for r in rows]
    fig, (ax,) = common.figure(6.4, 4.4)
    ax.loglog(units, spt, "o-", label="neuroceril_cpp neural backend (run only)")
    for r, u, s in zip(rows, units, spt):
        ax.annotate(
            f"mem={r['mem']}", (u, s), textcoords="offset points", xytext=(4, -10), fontsize=7
        )
    ax.loglog(
        [NUMPY_ANCHOR_UNITS],
        [1 / NUMPY_ANCHOR],
        "s",
        color="tab:red",
        label=f"authors' numpy backend ({NUMPY_ANCHOR:.0f} timesteps/s)",
    )
    ax.loglog(
        [NUMPY_ANCHOR_UNITS],
        [1 / (NEURAL_FACTOR * NUMPY_ANCHOR)],
        "v",
        color="tab:green",
        label=f"target ({NEURAL_FACTOR:.0f}x numpy)",
    )
    ax.set_xlabel("total units (sum of region sizes)")
    ax.set_ylabel("seconds per timestep")
    ax.set_title(f"Neural backend cost per timestep ({R['sizes_program']})")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def targets(R: dict[str, Any]) -> list[dict[str, Any]]:
    """Take the results; return the comparisons against the anchors and targets."""
    out = []
    emu = [r for r in R["long"] if r["backend"] == "emulated"]
    if emu:
        best = max(emu, key=lambda r: r["steps"])
        v = rate(best["steps"], best["run_s"])
        out.append(
            {
                "what": f"emulated timesteps/s ({best['program']}, run only)",
                "anchor": f"{EMULATOR_ANCHOR:,.0f}",
                "target": f">= {EMULATED_TARGET:,.0f}",
                "measured": f"{v:,.0f} ({v / EMULATOR_ANCHOR:.0f}x anchor)",
                "met": v >= EMULATED_TARGET,
            }
        )
    # Only sizes at which the program printed the right output count as measurements.
    rows = [r for r in R["sizes"] if r["steps"] > 0 and r["correct"]]
    if rows:
        xs = [float(r["units"]) for r in rows]
        ys = [rate(r["steps"], r["run_s"]) for r in rows]
        at = interpolate_loglog(xs, ys, NUMPY_ANCHOR_UNITS)
        if at is not None:
            goal = NEURAL_FACTOR * NUMPY_ANCHOR
            out.append(
                {
                    "what": f"neural timesteps/s at {NUMPY_ANCHOR_UNITS:,} units "
                    "(log-log interpolation of the size sweep, run only)",
                    "anchor": f"{NUMPY_ANCHOR:,.0f}",
                    "target": f">= {goal:,.0f}",
                    "measured": f"{at:,.0f} ({at / NUMPY_ANCHOR:.0f}x numpy)",
                    "met": at >= goal,
                }
            )
    return out


# --------------------------------------------------------------------------- main


def main(argv: list[str] | None = None) -> int:
    """Parse argv, run the benchmark, write the result; return an exit status."""
    argv = sys.argv[1:] if argv is None else argv
    ap = common.parser(__doc__, NAME, quick="four test programs, short long programs, two sizes")
    ap.add_argument(
        "--sizes",
        type=int,
        nargs="*",
        default=None,
        help="mem = ns sizes of the neural sweep (default 1024 ... 16384)",
    )
    ap.add_argument(
        "--repeat",
        type=int,
        default=3,
        help="runs of each measurement, the median time kept (default 3)",
    )
    ap.add_argument(
        "--installed",
        action="store_true",
        help="benchmark the installed neuroceril package, not the sources",
    )
    ap.add_argument(
        "--skip",
        nargs="*",
        default=[],
        choices=["programs", "long", "sizes"],
        help="sections to leave out",
    )
    args = ap.parse_args(argv)
    report_ = common.Report(
        NAME,
        "Neural LISP machine: timesteps per second of each backend",
        argv,
        settings=f"{args.repeat} run(s) of each measurement"
        + (" (--quick: four test programs, short long programs, two sizes)" if args.quick else "")
        + ".",
    )

    if args.quick:
        programs = [p for p in PROGRAMS if p[0] not in INPUTS][:4]
        long_all, long_emu = reversal(10, 1), reversal(60, 2)
        long_names = ("rev10x1", "rev60x2")
        sizes = args.sizes or [1024, 2048]
    else:
        programs = [p for p in PROGRAMS if p[0] not in INPUTS]  # (read) programs need input
        long_all, long_emu = reversal(10, 4), reversal(60, 20)
        long_names = ("rev10x4", "rev60x20")
        sizes = args.sizes or [1024, 2048, 4096, 8192, 16384]
    backends = ["emulated", "neural", "check"]
    st = os.stat(neuroceril_cpp.__file__)
    R: dict[str, Any] = {
        "machine": {
            # Where the package came from says which sources were measured; the engine's
            # build time says whether it is as new as they are.
            "neuroceril": str(Path(neuroceril.__file__).parent.relative_to(ROOT))
            if Path(neuroceril.__file__).is_relative_to(ROOT)
            else "the installed package",
            "engine_built": time.strftime("%Y-%m-%d %H:%M", time.localtime(st.st_mtime)),
        },
        "repeat": args.repeat,
        "anchors": {
            "emulator_timesteps_per_s": EMULATOR_ANCHOR,
            "numpy_timesteps_per_s": NUMPY_ANCHOR,
            "numpy_units": NUMPY_ANCHOR_UNITS,
        },
        "programs": [],
        "programs_summary": [],
        "long": [],
        "sizes": [],
        "sizes_program": long_names[0],
    }
    emulated_expect: dict[str, str] = {}

    if "programs" not in args.skip:
        with common.progress(total=len(backends) * len(programs), desc="test programs") as bar:
            R["programs"] = bench_programs(backends, programs, args.repeat, bar)
        R["programs_summary"] = summarize_programs(R["programs"])

    if "long" not in args.skip:
        plan = [(long_names[0], long_all, b) for b in backends]
        plan.append((long_names[1], long_emu, "emulated"))
        for name, source, backend in common.progress(plan, desc="long programs"):
            r = median_of(source, backend, SMALL, args.repeat)
            # The emulator is the reference; the other backends must print what it prints.
            emulated_expect.setdefault(name, r["output"] if backend == "emulated" else "")
            r.update(
                program=name,
                backend=backend,
                mem=SMALL.mem,
                correct=r["output"] == emulated_expect[name] and r["reason"] == "halted",
            )
            R["long"].append(r)

    if "sizes" not in args.skip:
        expect = (
            emulated_expect.get(long_names[0]) or run_once(long_all, "emulated", SMALL)["output"]
        )
        for n in common.progress(sizes, desc="neural sizes"):
            r = median_of(long_all, "neural", Sizes(mem=n, ns=n, codes="random"), args.repeat)
            r.update(mem=n, correct=r["output"] == expect and r["reason"] == "halted")
            R["sizes"].append(r)

    R["targets"] = targets(R)
    path = report_.write(args.out, report(R), summary(R), plot(R))
    print(path.read_text())
    bad = [r for r in R["programs"] + R["long"] + R["sizes"] if not r["correct"]]
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
