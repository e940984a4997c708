"""The `neuroceril` command line.

Subcommands: `engine-demo` (a short demonstration of the attractor engine), `run` (run a
LISP file on the neural machine), `repl` (an interactive session on it), `explain` (infer
the explanation of a demonstration), `battery` (the paper's Table 1 and Figures 6-8),
`import` (a CERIL/SMILE transcript as a demo file) and `baseline` (the exhaustive,
non-neural CERIL covering of a demonstration).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .formats.demo import Demo
    from .formats.kb import KB

BACKENDS = ("neural", "emulated", "check")


def _machine_options(p: argparse.ArgumentParser) -> None:
    """Add the options shared by `run` and `repl` to parser p."""
    _backend_options(p)
    p.add_argument(
        "--mem",
        type=int,
        default=None,
        metavar="N",
        help="units in each memory (cell) region (default 4096)",
    )
    p.add_argument(
        "--ns",
        type=int,
        default=None,
        metavar="N",
        help="units in each namespace region (default 4096)",
    )
    p.add_argument(
        "--max-steps",
        type=int,
        default=50_000_000,
        metavar="N",
        help="stop after N timesteps (default 50000000)",
    )


def _parser() -> argparse.ArgumentParser:
    """Return the argument parser of all subcommands."""
    parser = argparse.ArgumentParser(prog="neuroceril", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("engine-demo", help="store and recall attractors, run a gated controller")
    demo.add_argument("--seed", type=int, default=0, help="random seed (default 0)")

    run = sub.add_parser(
        "run",
        help="run a LISP file on the machine",
        description="Run a LISP file; its output goes to stdout. Exit status: 0 ok, "
        "1 uncaught machine error or step limit, 2 unreadable file, syntax error or a "
        "form used against the language's rules (file:line:col), 3 check-backend mismatch.",
    )
    run.add_argument("file", help="LISP source file")
    _machine_options(run)
    _layout_option(run)
    run.add_argument(
        "--input",
        metavar="FILE2",
        default=None,
        help="serve FILE2's expressions to (read), one per call; NIL after the last",
    )
    run.add_argument(
        "--repl",
        action="store_true",
        help="run FILE as a REPL session: evaluate each top-level form and print its value "
        "after what it prints; (read) takes the next form of FILE",
    )
    run.add_argument(
        "--stats-json",
        metavar="PATH",
        default=None,
        help="write timesteps, metrics and wall time as JSON to PATH",
    )

    repl = sub.add_parser(
        "repl",
        help="interactive session with the machine's own read-eval-print loop",
        description="Read and evaluate expressions interactively: one machine reads each "
        "expression with its read microcode, evaluates it and prints its value; definitions "
        "persist and an uncaught error is reported without ending the session. Ctrl-D exits.",
    )
    _machine_options(repl)

    exp = sub.add_parser(
        "explain",
        help="infer the most parsimonious explanation of a demonstration",
        description="Explain a demonstration with a knowledge base on the machine and print "
        "the explanation. Exit status: 0 ok, 1 the run failed (machine error, step limit), "
        "2 unreadable or malformed demo/KB file (file:line:col: field: message), "
        "3 check-backend mismatch.",
    )
    exp.add_argument("demo", help="a demo name in demos/ (e.g. il) or a path to a .demo file")
    exp.add_argument(
        "--kb", default="il", help="a KB name in kb/ or a path to a .kb file (default il)"
    )
    _backend_options(exp)
    _layout_option(exp)
    exp.add_argument(
        "--format",
        choices=("text", "json"),
        default="text",
        help="indented explanation text, or JSON with top_level, tree and stats (default text)",
    )
    exp.add_argument(
        "--picture", metavar="PATH", default=None, help="also draw the explanation as a PNG"
    )
    _accounting_option(exp, ("paper", "lean"), "paper")
    _order_options(exp)

    bat = sub.add_parser(
        "battery",
        help="run the Table 1 battery and draw Figures 6-8",
        description="Explain the 11 Table 1 demonstrations; write table1.csv, table1.md, "
        "figure7.png, figure8_<demo>.png and figure6_<demo>.png into the output directory "
        "and print the markdown table. Exit status 1 if any run failed.",
    )
    _backend_options(bat)
    _layout_option(bat)
    bat.add_argument(
        "--out", default="out/battery", metavar="DIR", help="output directory (default out/battery)"
    )
    bat.add_argument(
        "--figure8-demo",
        default="replace_red_with_spare_1",
        metavar="NAME",
        help="demo for the lifespan/memory-load and explanation figures (default "
        "replace_red_with_spare_1)",
    )
    bat.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    _accounting_option(bat, ("paper", "lean", "both"), "both")
    _worker_options(bat)

    swp = sub.add_parser(
        "sweep",
        help="capacity and seed sweeps of the battery on the network",
        description="Run each demo on the network at sizes scaled from the sizing rule "
        "(infer.sizes_for) and over seeds, as tasks; write sweep.csv, sweep.md and "
        "sweep.png (demo x size -> clean, or where the run stopped) into the output "
        "directory and print the markdown table.",
    )
    swp.add_argument(
        "--demos", nargs="+", default=None, metavar="NAME", help="demos (default: all 11)"
    )
    swp.add_argument(
        "--factors",
        type=_float_list,
        default=None,
        metavar="F,F,...",
        help="size factors: multiples of the rule's estimate of what a run learns "
        "(default 0.25,0.5,0.75,1,1.5)",
    )
    swp.add_argument(
        "--seeds", type=_int_list, default=[0], metavar="S,S,...", help="seeds (default 0)"
    )
    swp.add_argument("--backend", choices=("neural", "check"), default="neural")
    swp.add_argument("--codes", choices=("orthogonal", "random"), default="orthogonal")
    _layout_option(swp)
    swp.add_argument(
        "--out", default="out/sweep", metavar="DIR", help="output directory (default out/sweep)"
    )
    swp.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    _worker_options(swp)
    _import_parser(sub)
    _baseline_parser(sub)
    return parser


def _order_options(p: argparse.ArgumentParser) -> None:
    """Add --order and --window to parser p (`explain`)."""
    p.add_argument(
        "--order",
        choices=("fixed", "interleaved"),
        default="fixed",
        help="fixed: an intention's effects one after another, as the paper (default); "
        "interleaved: other intentions' actions may come between them (README, "
        '"Interleaved and unordered"); its program has one accounting, --accounting is '
        "ignored",
    )
    p.add_argument(
        "--window",
        type=_positive_int,
        default=6,
        metavar="W",
        help="interleaved: an intention's next effect ends at most W actions after the one "
        "before it (default 6)",
    )


def _accounting_option(p: argparse.ArgumentParser, choices: tuple[str, ...], default: str) -> None:
    """Add --accounting to parser p (`explain`, `battery`)."""
    p.add_argument(
        "--accounting",
        choices=choices,
        default=default,
        help="paper: the timeline learned at run time and the explanation kept in memory "
        "and read back by the machine's TRACE (like for like with the paper); lean: the "
        "timeline a constant list of the program and each intention printed when inferred"
        f"{'; both: side by side' if 'both' in choices else ''} (default {default})",
    )


def _import_parser(sub: argparse._SubParsersAction) -> None:
    """Add the `import` subcommand."""
    imp = sub.add_parser(
        "import",
        help="convert a CERIL/SMILE transcript (JSON) into a demo file",
        description="Read a CERIL/SMILE demonstration transcript and write it as a .demo "
        "file (neuroceril.robot.importer). Exit status: 0 ok, 2 unreadable or malformed transcript "
        "(file:line:col: path: message) or an output that cannot be written.",
    )
    imp.add_argument("transcript", help="the transcript, e.g. demo_il.json")
    imp.add_argument("-o", "--output", required=True, metavar="DEMO", help="the .demo file")
    imp.add_argument("--name", default=None, help="the demo's name (default: the transcript's)")
    imp.add_argument(
        "--no-serialize",
        action="store_true",
        help="keep interleaved two-handed work in the transcript's order",
    )


def _baseline_parser(sub: argparse._SubParsersAction) -> None:
    """Add the `baseline` subcommand."""
    base = sub.add_parser(
        "baseline",
        help="explain a demonstration with the exhaustive CERIL covering (no machine)",
        description="Derive every intention that explains the demonstration (a "
        "contiguous span in the fixed order; with --order interleaved, actions that "
        "other intentions' actions may separate) and print its minimum covers "
        "(neuroceril.inference.baseline); with --all, every cover. Exit status: 0 ok, 1 the "
        "exhaustive search outgrew its caps, 2 unreadable or malformed demo/KB file "
        "(file:line:col: field: message) or a bad option.",
    )
    base.add_argument("demo", help="a demo name in demos/ (e.g. il) or a path to a .demo file")
    base.add_argument(
        "--kb", default="il", help="a KB name in kb/ or a path to a .kb file (default il)"
    )
    base.add_argument("--all", action="store_true", help="print every cover, not only the minimum")
    base.add_argument(
        "--max-covers",
        type=_positive_int,
        default=10_000,
        metavar="N",
        help="print at most N covers (default 10000); the counts are always exact",
    )
    base.add_argument(
        "--order",
        choices=("fixed", "interleaved"),
        default="fixed",
        help="fixed: an intention's children tile a contiguous span (the paper's); "
        "interleaved: they may be separated by other intentions' actions (default fixed)",
    )
    base.add_argument(
        "--window",
        type=_positive_int,
        default=None,
        metavar="W",
        help="interleaved order only: each child of an intention ends at most W actions "
        "after the previous one (default 6, the machine's)",
    )


def _float_list(text: str) -> list[float]:
    try:
        values = [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        msg = f"expected numbers separated by commas: {text!r}"
        raise argparse.ArgumentTypeError(msg) from None
    if not values or any(v <= 0 for v in values):
        raise argparse.ArgumentTypeError(f"expected positive numbers: {text!r}")
    return values


def _int_list(text: str) -> list[int]:
    try:
        return [int(t) for t in text.split(",") if t.strip()]
    except ValueError:
        msg = f"expected whole numbers separated by commas: {text!r}"
        raise argparse.ArgumentTypeError(msg) from None


def _worker_options(p: argparse.ArgumentParser) -> None:
    """Add --workers and --cluster to parser p (runs as Dask tasks:
    neuroceril.experiments.runner)."""
    p.add_argument(
        "--workers",
        type=_positive_int,
        default=1,
        metavar="N",
        help="run the demos as tasks on a local Dask cluster of N worker processes "
        "(default 1: one after another in this process)",
    )
    p.add_argument(
        "--cluster",
        default=None,
        metavar="ADDRESS",
        help="run the tasks on the Dask scheduler at ADDRESS (e.g. tcp://host:8786) "
        "instead of a local cluster",
    )


def _positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, not {n}")
    return n


def _backend_options(p: argparse.ArgumentParser) -> None:
    """Add --backend and --seed to parser p (the options of `explain` and `battery`)."""
    p.add_argument(
        "--backend",
        choices=BACKENDS,
        default="emulated",
        help="neural network, its symbolic emulator, or both compared step by "
        "step (default emulated)",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")


def _layout_option(p: argparse.ArgumentParser) -> None:
    """Add --layout to parser p (`run`, `explain` and `battery`)."""
    p.add_argument(
        "--layout",
        choices=("unified", "separated"),
        default="unified",
        help="memory layout: one memory (the paper's), or long-term memory (the program, "
        "flashed) separated from short-term memory (what the run learns); default unified",
    )


def _data_file(arg: str, kind: str, suffix: str) -> Path:
    """Take a command-line name or path, its data kind (demos/kb) and file suffix; return
    the file: an existing path or one ending in suffix as given, else the bundled one."""
    p = Path(arg)
    if p.suffix == suffix or p.exists() or "/" in arg:
        return p
    from .formats.data import data_dir

    return data_dir(kind) / f"{arg}{suffix}"


def _explain(args: argparse.Namespace) -> int:
    """Run `neuroceril explain` with parsed args; return the exit status."""
    import json

    from .formats.errors import FormatError

    loaded = _load_demo_and_kb(args, "explain")
    if isinstance(loaded, int):
        return loaded
    demo, kb = loaded

    from .inference.explainer import explanation_json, explanation_picture, explanation_text
    from .inference.infer import explain
    from .vm.machine import MachineError

    try:
        inf = explain(
            demo,
            kb,
            backend=args.backend,
            seed=args.seed,
            accounting=args.accounting,
            layout=args.layout,
            order=args.order,
            window=args.window,
        )
    except FormatError as exc:  # an action the KB cannot take
        print(exc, file=sys.stderr)
        return 2
    except MachineError as exc:
        print(f"neuroceril explain: {exc}", file=sys.stderr)
        return 1
    run = inf.run
    if args.format == "json":
        sys.stdout.write(json.dumps(explanation_json(inf), indent=2) + "\n")
    else:
        sys.stdout.write(explanation_text(inf))
    if args.picture:
        explanation_picture(inf, args.picture, title=demo.title)
    if run.mismatch is not None:
        print(f"neuroceril explain: check backend mismatch at {run.mismatch}", file=sys.stderr)
        return 3
    if not inf.ok:
        print(f"neuroceril explain: run stopped: {inf.error or run.reason}", file=sys.stderr)
        return 1
    return 0


def _load_demo_and_kb(args: argparse.Namespace, command: str) -> tuple[Demo, KB] | int:
    """Load args.demo and args.kb; return (demo, kb), or the exit status 2 after
    printing why (file:line:col: field: message, or a missing or unreadable file)."""
    from .formats.demo import load_demo
    from .formats.errors import FormatError
    from .formats.kb import load_kb

    loaded = []
    for arg, kind, suffix, loader in (
        (args.demo, "demos", ".demo", load_demo),
        (args.kb, "kb", ".kb", load_kb),
    ):
        path = _data_file(arg, kind, suffix)
        try:
            loaded.append(loader(path))
        except FormatError as exc:
            print(exc, file=sys.stderr)  # already "file:line:col: field: message"
            return 2
        except FileNotFoundError:
            hint = ""
            if path.parent.is_dir() and str(path) != arg:  # a name, not a path: list names
                names = sorted(f.stem for f in path.parent.glob(f"*{suffix}"))
                hint = f" (bundled: {', '.join(names)})"
            print(f"neuroceril {command}: {path}: no such file{hint}", file=sys.stderr)
            return 2
        except (OSError, UnicodeDecodeError) as exc:
            print(f"neuroceril {command}: cannot read {path}: {exc}", file=sys.stderr)
            return 2
    return loaded[0], loaded[1]


def _import(args: argparse.Namespace) -> int:
    """Run `neuroceril import` with parsed args; return the exit status."""
    from .formats.demo import format_demo
    from .robot.importer import TranscriptError, load_transcript

    try:
        demo = load_transcript(args.transcript, serialize=not args.no_serialize, name=args.name)
    except TranscriptError as exc:
        print(exc, file=sys.stderr)  # already "file:line:col: path: message"
        return 2
    except FileNotFoundError:
        print(f"neuroceril import: {args.transcript}: no such file", file=sys.stderr)
        return 2
    except (OSError, UnicodeDecodeError) as exc:
        print(f"neuroceril import: cannot read {args.transcript}: {exc}", file=sys.stderr)
        return 2
    header = [demo.title, f"Imported from {Path(args.transcript).name} by neuroceril import."]
    try:
        Path(args.output).write_text(format_demo(demo, header=header), encoding="utf-8")
    except OSError as exc:
        print(f"neuroceril import: cannot write {args.output}: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {args.output}: {len(demo.actions)} actions, {len(demo.objects)} objects")
    return 0


def _baseline(args: argparse.Namespace) -> int:
    """Run `neuroceril baseline` with parsed args; return the exit status."""
    loaded = _load_demo_and_kb(args, "baseline")
    if isinstance(loaded, int):
        return loaded
    demo, kb = loaded
    from .formats.errors import FormatError
    from .inference.baseline import DEFAULT_WINDOW, BaselineLimitError, baseline_text, explain
    from .inference.infer import check_demo

    if args.window is not None and args.order != "interleaved":
        print("neuroceril baseline: --window applies to --order interleaved only", file=sys.stderr)
        return 2
    try:  # the actions explain refuses (unknown objects, an arity the KB lacks)
        check_demo(demo, kb)
    except FormatError as exc:
        print(exc, file=sys.stderr)
        return 2
    window = DEFAULT_WINDOW if args.window is None else args.window
    try:
        result = explain(demo, kb, max_covers=args.max_covers, order=args.order, window=window)
    except BaselineLimitError as exc:
        print(f"neuroceril baseline: {exc}", file=sys.stderr)
        return 1
    sys.stdout.write(baseline_text(result, every=args.all, limit=args.max_covers))
    return 0


def _battery(args: argparse.Namespace) -> int:
    """Run `neuroceril battery` with parsed args; return the exit status."""
    from .experiments.battery import markdown_table, run_battery
    from .formats.paper import TABLE1

    if args.figure8_demo not in {r.demo for r in TABLE1}:
        names = ", ".join(r.demo for r in TABLE1)
        print(
            f"neuroceril battery: unknown demo {args.figure8_demo!r} (one of {names})",
            file=sys.stderr,
        )
        return 2
    rows = run_battery(
        backend=args.backend,
        out=Path(args.out),
        seed=args.seed,
        progress=not args.no_progress,
        figure8_demo=args.figure8_demo,
        workers=args.workers,
        cluster=args.cluster,
        accountings=("paper", "lean") if args.accounting == "both" else (args.accounting,),
        layout=args.layout,
    )
    sys.stdout.write(
        markdown_table(rows, figure8_demo=args.figure8_demo, backend=args.backend, seed=args.seed)
    )
    print(
        f"\nwrote {args.out}/: table1.csv table1.md figure7.png "
        f"figure8_{args.figure8_demo}.png figure6_{args.figure8_demo}.png"
    )
    return 0 if all(r.ok for r in rows) else 1


def _sweep(args: argparse.Namespace) -> int:
    """Run `neuroceril sweep` with parsed args; return the exit status."""
    from .experiments.sweep import DEFAULT_FACTORS, run_sweep, sweep_markdown, write_sweep
    from .formats.data import list_demos

    known = list_demos()
    demos = args.demos or known
    for d in demos:
        if d not in known:
            names = ", ".join(known)
            print(f"neuroceril sweep: unknown demo {d!r} (one of {names})", file=sys.stderr)
            return 2
    runs = run_sweep(
        demos,
        args.factors or DEFAULT_FACTORS,
        args.seeds,
        backend=args.backend,
        codes=args.codes,
        workers=args.workers,
        cluster=args.cluster,
        progress=not args.no_progress,
        layout=args.layout,
    )
    write_sweep(runs, Path(args.out))
    sys.stdout.write(sweep_markdown(runs))
    print(f"\nwrote {args.out}/: sweep.csv sweep.md sweep.png")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Parse argv (sys.argv[1:] if None), run the subcommand, return an exit status."""
    args = _parser().parse_args(argv)
    if args.command == "engine-demo":
        from .experiments.engine_demo import main as engine_main

        engine_main(seed=args.seed)
        return 0
    if args.command == "explain":
        return _explain(args)
    if args.command == "battery":
        return _battery(args)
    if args.command == "sweep":
        return _sweep(args)
    if args.command == "import":
        return _import(args)
    if args.command == "baseline":
        return _baseline(args)
    # The machine modules import the C++ engine; load them only for these subcommands.
    from .vm.cli_run import make_sizes, run_file

    sizes = make_sizes(args.mem, args.ns)
    if args.command == "run":
        return run_file(
            args.file,
            backend=args.backend,
            seed=args.seed,
            sizes=sizes,
            max_steps=args.max_steps,
            stats_json=args.stats_json,
            input_path=args.input,
            repl=args.repl,
            layout=args.layout,
        )
    from .vm.repl import interactive, repl

    opts = dict(backend=args.backend, seed=args.seed, sizes=sizes, max_steps=args.max_steps)
    if sys.stdin.isatty():
        return interactive(**opts)
    # Piped input: no prompts, like other interpreters reading a script from stdin.
    return repl(sys.stdin, sys.stdout, err=sys.stderr, **opts)


if __name__ == "__main__":
    sys.exit(main())
