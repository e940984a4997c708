"""The authors' 81 programs, unmodified, on our machine; and their inference program's
Table 1 counts on our machine beside the paper's (the same program on two machines).

    python3 benchmarks/authors_programs.py [--network [--small]]
        [--check-demo remove_red_drive_1] [--only NAME ...] [--capacity 1.0]
        [--programs DIR] [--out DIR]

Reads the programs where they are (default ../shared/reference/authors-programs). For
each it reports pass/fail against what the authors' interpreter printed: on the
emulated backend always, and with --network on the neural and check backends too (with
--small only the small programs there: all but imitA_*, imitB_* and nc_imitate). Then
Table 1: the authors' program (imitA_demo_*) on each battery demo, emulated, counted
from its BEGIN_DEMO on
(the paper counts inference only, not the program or the knowledge base), beside the
paper's counts and beside our own inference program's (lisp/ceril.lisp). --check-demo
runs one demo of the authors' program on the check backend. Every verdict is an
output or a count; wall seconds per program are one run's, context. Writes
OUT/authors_programs.md and OUT/authors_programs.png.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import common  # noqa: E402
from neuroceril.formats.data import demo_path, kb_path  # noqa: E402
from neuroceril.formats.demo import load_demo  # noqa: E402
from neuroceril.formats.kb import load_kb  # noqa: E402
from neuroceril.formats.paper import TABLE1  # noqa: E402
from neuroceril.formats.reader import Symbol  # noqa: E402
from neuroceril.inference.infer import explain  # noqa: E402
from neuroceril.vm import authors  # noqa: E402
from neuroceril.vm.build import assembly  # noqa: E402
from neuroceril.vm.cli_run import _feed, _machine  # noqa: E402

NAME = "authors_programs"
REPO = Path(__file__).resolve().parents[1]
DEFAULT_PROGRAMS = REPO.parent / "shared" / "reference" / "authors-programs"
COUNTS = ("timesteps", "attractors", "transitions", "bindings")


def run_one(program: authors.Program, backend: str, capacity: float) -> dict[str, Any]:
    """Take a program and a backend; run it and return its row (verdict, timesteps,
    wall time, sizes)."""
    t0 = time.perf_counter()
    outcome = authors.run(program, backend, capacity=capacity)
    wall = time.perf_counter() - t0
    return {
        "program": program.name,
        "backend": backend,
        "verdict": authors.verdict(program, outcome),
        "reason": outcome.reason,
        "timesteps": outcome.timesteps,
        "mem": outcome.sizes.mem if outcome.sizes else None,
        "ns": outcome.sizes.ns if outcome.sizes else None,
        "wall_s": round(wall, 2),
    }


def explanation(tokens: list[str]) -> list[str]:
    """The top-level intentions the authors' program printed after EXPLANATION."""
    body = tokens[tokens.index("EXPLANATION") + 2 : tokens.index("done")]
    depth, names = 0, []
    for t in body:
        if t == "(":
            depth += 1
        elif t == ")":
            depth -= 1
        elif depth == 0 and not t.startswith("+--"):
            names.append(t)
    return names


def _first_branch(routine: str) -> str:
    """The connection of a routine's first branching state: it fires once per call."""
    asm = assembly()
    states = [s for s in asm.states if s.startswith(routine + "/")]
    branching = {s for table in asm.branches.values() for s in table}
    return "br:" + next(s for s in states if s in branching)


def calls(program: authors.Program, begin: int, routines: tuple[str, ...]) -> int:
    """How many times the run entered these routines from timestep `begin` on. Reruns
    the program on the emulator, counting the routines' first branches."""
    branches = [_first_branch(r) for r in routines]
    machine = _machine(program.exprs, program.mode, "emulated", 0, None, begin)
    counts = []
    feed = list(program.inputs or [])
    for budget in (begin, 10**9):
        machine.max_steps = budget - machine.timesteps
        while machine.max_steps > 0:
            reason, _, _ = _feed(machine, feed)
            feed = [Symbol("NIL")]
            machine.max_steps = budget - machine.timesteps
            if reason != "input_exhausted":
                break
        stats = machine.built.net.stats()["connections"]
        counts.append(sum(stats[c]["activations"] for c in branches))
    return counts[1] - counts[0]


def new_bindings(outcome: Any, begin: int) -> int:
    """Bindings to names not bound before, from timestep `begin` on (the count without
    rebindings: setq, or set_attr of an attribute that exists)."""
    import numpy as np

    net = outcome.machine.built.net
    ev = {k: np.asarray(v) for k, v in net.events().items()}
    sel = (ev["t"] >= begin) & (ev["kind"] == 0) & (ev["detail"] == 1)
    return int((sel & (ev["connection"] == net.connections.index("ns_val"))).sum())


def table1(directory: Path) -> list[dict[str, Any]]:
    """Return Table 1 of the authors' program on our machine (emulated), with the paper's
    counts and our inference program's beside it."""
    kb = load_kb(kb_path("il"))
    rows = []
    for paper in TABLE1:
        program = authors.load(directory, f"imitA_demo_{paper.demo}")
        outcome = authors.run(program)
        counts = outcome.metrics("BEGIN_DEMO")
        begin = outcome.times[outcome.tokens.index("BEGIN_DEMO")]
        ours = explain(load_demo(demo_path(paper.demo)), kb, "emulated").run.metrics
        rows.append(
            {
                "demo": paper.demo,
                "task": paper.task,
                "verdict": authors.verdict(program, outcome),
                "act": outcome.tokens.count("~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~"),
                "interp": len(explanation(outcome.printed)),
                **{k: counts[k] for k in COUNTS},
                "setup_timesteps": outcome.timesteps - counts["timesteps"],
                "new_bindings": new_bindings(outcome, begin),
                # Each method call and init binds ^method (for super); each object is
                # a cons of its class on the authors' machine (two transitions).
                "method_bindings": calls(program, begin, ("form_send", "ctor_bind", "form_super")),
                "objects": calls(program, begin, ("form_new",)),
                "paper": {
                    "act": paper.act,
                    "interp": paper.interp,
                    "timesteps": paper.timesteps,
                    "attractors": paper.attr,
                    "transitions": paper.transit,
                    "bindings": paper.bindings,
                },
                "ceril_lisp": {k: ours[k] for k in COUNTS},
            }
        )
    return rows


def check_demo(directory: Path, demo: str, capacity: float) -> dict[str, Any]:
    """Run the authors' program on one demo on the check backend; return its row."""
    program = authors.load(directory, f"imitA_demo_{demo}")
    row = run_one(program, "check", capacity)
    print(json.dumps(row), flush=True)
    return row


def markdown(results: list[dict], rows: list[dict], checked: dict | None) -> list[str]:
    """The result's body: pass/fail per backend, failures, Table 1 and the check run."""
    out = []
    by_backend: dict[str, list[dict]] = {}
    for r in results:
        by_backend.setdefault(r["backend"], []).append(r)
    out += ["| backend | programs | pass | NeuroCERIL's cond | fail |", "|---|---:|---:|---:|---:|"]
    for backend, rs in by_backend.items():
        n_pass = sum(r["verdict"] == "pass" for r in rs)
        n_cond = sum(r["verdict"] == "neuroceril-cond" for r in rs)
        out.append(f"| {backend} | {len(rs)} | {n_pass} | {n_cond} | {len(rs) - n_pass - n_cond} |")
    out += [""]
    failed = [r for r in results if r["verdict"] not in ("pass", "neuroceril-cond")]
    for r in failed:
        out.append(f"- {r['program']} on {r['backend']}: {r['verdict']}")
    if failed:
        out.append("")
    cond = sorted({r["program"] for r in results if r["verdict"] == "neuroceril-cond"})
    if cond:
        out += [
            f"{', '.join(cond)}: NeuroLISP's expected output; a misplaced parenthesis puts "
            "(true x) inside a cond clause, which NeuroLISP ignored (it took one form per "
            "clause) and NeuroCERIL, whose meaning we follow, evaluates: the run prints the "
            "expected tokens up to there, then error:not-a-function.",
            "",
        ]
    if rows:
        out += [
            "## Table 1: the authors' inference program, ours / the paper's",
            "",
            "Emulated backend, counted from the program's BEGIN_DEMO on (the paper counts "
            "inference, not the program or the knowledge base). Last column: our own "
            "inference program (lisp/ceril.lisp) on the same demo.",
            "",
            "| demo | act | interp | timesteps | attractors | transitions | bindings "
            "| ceril.lisp timesteps |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for r in rows:
            p = r["paper"]
            cells = [f"{r['act']} / {p['act']}", f"{r['interp']} / {p['interp']}"]
            cells += [f"{r[k]:,} / {p[k]:,}" for k in COUNTS]
            out.append(
                f"| {r['task']} | " + " | ".join(cells) + f" | {r['ceril_lisp']['timesteps']:,} |"
            )
        ratios = {k: [r[k] / r["paper"][k] for r in rows] for k in COUNTS}
        out += [""]
        for k, v in ratios.items():
            out.append(f"- {k}: ours / the paper's {min(v):.2f}-{max(v):.2f}")
        first = rows[0]
        plain = [(r["new_bindings"] - r["method_bindings"]) / r["paper"]["bindings"] for r in rows]
        out += [
            f"- bindings, counting only names not bound before and leaving out the ^method "
            f"binding each method call and init makes for super (which the authors' machine "
            f"does not make): ours / the paper's {min(plain):.2f}-{max(plain):.2f} "
            f"({first['task']}: {first['new_bindings']:,} new, of which "
            f"{first['method_bindings']} ^method; the paper's {first['paper']['bindings']:,})",
        ]
        plain = [(r["transitions"] + 2 * r["objects"]) / r["paper"]["transitions"] for r in rows]
        out += [
            f"- transitions, adding the two the authors' machine learns per object (an "
            f"object is a cons of its class there; ours links it to its namespace): "
            f"ours / the paper's {min(plain):.2f}-{max(plain):.2f} ({first['task']}: "
            f"{first['transitions']} + 2 x {first['objects']} objects; the paper's "
            f"{first['paper']['transitions']})",
            "",
        ]
    if checked is not None:
        out += [
            "## One demo on the check backend",
            "",
            f"{checked['program']}: {checked['verdict']}, {checked['timesteps']:,} timesteps, "
            f"mem = {checked['mem']:,}, ns = {checked['ns']:,} units, {checked['wall_s']:,} s.",
            "",
        ]
    return out


def summary(results: list[dict], rows: list[dict]) -> str:
    """The paragraph under the picture: what the run shows, and what is weak."""
    passed = sum(r["verdict"] == "pass" for r in results)
    cond = sum(r["verdict"] == "neuroceril-cond" for r in results)
    backends = ", ".join(dict.fromkeys(r["backend"] for r in results))
    ratios = (
        "; on Table 1 ours / the paper's: "
        + ", ".join(
            f"{k} {min(r[k] / r['paper'][k] for r in rows):.2f}-"
            f"{max(r[k] / r['paper'][k] for r in rows):.2f}"
            for k in COUNTS
        )
        if rows
        else ""
    )
    return (
        f"{passed} of {len(results)} program runs ({backends}) print what the authors' "
        f"interpreter printed, {cond} NeuroLISP's expected output up to the cond clause "
        f"NeuroCERIL evaluates (above), {len(results) - passed - cond} fail{ratios}. The "
        "counts differ where the two machines differ "
        "(bindings for super, objects as conses), as the notes under the table say. Weak: "
        "the verdict compares printed tokens, not the machines' internal states; the "
        "network runs only with --network (the large programs take long), and the wall "
        "seconds are one run each on a shared machine."
    )


def plot(results: list[dict], rows: list[dict]) -> Any:
    """Pass / NeuroCERIL's cond / fail per backend, and Table 1's counts, ours over the
    paper's, per demo."""
    fig, axes = common.figure(13, 4.5, 1, 2)
    ax = axes[0]
    backends = list(dict.fromkeys(r["backend"] for r in results))
    bottom = [0] * len(backends)
    for verdict, colour in (("pass", "C2"), ("neuroceril-cond", "C1"), (None, "C3")):
        counts = [
            sum(
                1
                for r in results
                if r["backend"] == b
                and (
                    r["verdict"] == verdict
                    if verdict
                    else r["verdict"] not in ("pass", "neuroceril-cond")
                )
            )
            for b in backends
        ]
        ax.bar(backends, counts, bottom=bottom, color=colour, label=verdict or "fail")
        bottom = [x + c for x, c in zip(bottom, counts)]
    ax.set(title="the authors' programs: verdict per backend", ylabel="programs")
    ax.legend(fontsize=8)
    ax = axes[1]
    for k in COUNTS:
        ax.plot(
            [r["task"] for r in rows],
            [r[k] / r["paper"][k] for r in rows],
            marker="o",
            label=k,
        )
    ax.axhline(1.0, color="0.5", lw=0.8)
    ax.set(title="Table 1: ours / the paper's", ylabel="ratio")
    ax.tick_params(axis="x", rotation=60, labelsize=6)
    ax.legend(fontsize=8)
    return fig


def main(argv: list[str] | None = None) -> int:
    """Run the report; return 0 if every program printed what it should, else 1."""
    argv = sys.argv[1:] if argv is None else argv
    ap = common.parser(__doc__, NAME)
    ap.add_argument("--programs", type=Path, default=DEFAULT_PROGRAMS)
    ap.add_argument("--only", nargs="*", default=None, help="these programs only")
    ap.add_argument("--network", action="store_true", help="also on the neural and check backends")
    ap.add_argument(
        "--small", action="store_true", help="with --network: only the small programs there"
    )
    ap.add_argument("--no-table", action="store_true", help="skip Table 1")
    ap.add_argument("--check-demo", default=None, metavar="DEMO")
    ap.add_argument("--capacity", type=float, default=1.0, help="Sizes.for_run capacity")
    args = ap.parse_args(argv)
    if not (args.programs / "manifest.json").exists():
        ap.error(f"--programs: no authors' programs at {args.programs} (no manifest.json)")
    report = common.Report(
        NAME,
        "The authors' programs on our machine",
        argv,
        settings=("every backend" if args.network else "the emulated backend")
        + (" (the small programs on the network)" if args.small else "")
        + ("; Table 1 left out" if args.no_table or args.only else "; Table 1")
        + ".",
    )
    names = args.only or authors.names(args.programs)
    plan = [
        (backend, name)
        for backend in ("emulated", "neural", "check")
        for name in names
        if backend == "emulated" or args.network
    ]
    results = []
    for backend, name in common.progress(plan, desc="authors' programs", unit="program"):
        program = authors.load(args.programs, name)
        if backend != "emulated" and args.small and program.large:
            continue
        results.append(run_one(program, backend, args.capacity))
    rows = [] if args.no_table or args.only else table1(args.programs)
    checked = check_demo(args.programs, args.check_demo, args.capacity) if args.check_demo else None
    path = report.write(
        args.out, markdown(results, rows, checked), summary(results, rows), plot(results, rows)
    )
    print(path.read_text())
    ok = all(r["verdict"] in ("pass", "neuroceril-cond") for r in results)
    return 0 if ok and (checked is None or checked["verdict"] == "pass") else 1


if __name__ == "__main__":
    sys.exit(main())
