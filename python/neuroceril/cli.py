"""The `neuroceril` command line.

Subcommands: `engine-demo` (a short demonstration of the attractor engine), `run` (run a
LISP file on the neural machine), `repl` (an interactive session on it), `explain` (infer
the explanation of a demonstration), `battery` (the paper's Table 1 and Figures 6-8),
`import` (a CERIL/SMILE transcript as a demo file) and `baseline` (the exhaustive,
non-neural CERIL covering of a demonstration).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Callable, TypeVar

from .formats.outputs import cannot_write, output_problem

T = TypeVar("T")

if TYPE_CHECKING:
    from .formats.demo import Demo
    from .formats.kb import KB

BACKENDS = ("neural", "emulated", "check")
MAX_SEED = 2**64 - 1  # the engine's seed type: uint64
MAX_UNITS = 2**24  # --mem/--ns; see _units
MAX_STEPS = 2**63 - 1  # the engine's timestep counter: int64
MAX_WORKERS = 256  # local Dask worker processes; more is a typo, not a cluster
DEFAULT_CLUSTER_TIMEOUT = 5.0  # seconds to reach a --cluster scheduler (Dask's own is 30)
DEFAULT_MAX_COVERS = 10  # baseline: covers printed unless --max-covers says otherwise


def _machine_options(p: argparse.ArgumentParser) -> None:
    """Add the options shared by `run` and `repl` to parser p."""
    _backend_options(p)
    p.add_argument(
        "--mem",
        type=_units,
        default=None,
        metavar="N",
        help=f"units in each memory (cell) region, 1 to {MAX_UNITS} (default: sized for the "
        "run); below what the program needs to be built it is refused, naming that minimum",
    )
    p.add_argument(
        "--ns",
        type=_units,
        default=None,
        metavar="N",
        help=f"units in each namespace region, 1 to {MAX_UNITS} (default: sized for the run; "
        "4096 when only --mem is given, and --mem is 4096 when only --ns is)",
    )
    p.add_argument(
        "--max-steps",
        type=_max_steps,
        default=50_000_000,
        metavar="N",
        help=f"stop after N timesteps, 0 to {MAX_STEPS} (default 50000000)",
    )


def _parser() -> argparse.ArgumentParser:
    """Return the argument parser of all subcommands."""
    parser = argparse.ArgumentParser(prog="neuroceril", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("engine-demo", help="store and recall attractors, run a gated controller")
    _seed_option(demo)

    run = sub.add_parser(
        "run",
        help="run a LISP file on the machine",
        description="Run a LISP file; its output goes to stdout. Exit status: 0 ok, "
        "1 uncaught machine error or step limit, 2 unreadable file, syntax error, nesting "
        "deeper than the reader's limit (256) or a form used against the language's rules "
        "(file:line:col), an option out of its range, --mem/--ns too small to build the "
        "machine, or a --stats-json that cannot be written; 3 check-backend mismatch.",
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
    run.add_argument(
        "--profile",
        type=_positive_int,
        nargs="?",
        const=25,
        default=None,
        metavar="N",
        help="after the run, print to stderr where its timesteps went: the N LISP functions "
        "(default 25) of most timesteps of their own, and the interpreter's routines "
        "(emulated backend only)",
    )

    repl = sub.add_parser(
        "repl",
        help="interactive session with the machine's own read-eval-print loop",
        description="Read and evaluate expressions interactively: one machine reads each "
        "expression with its read microcode, evaluates it and prints its value; definitions "
        "persist. An uncaught error, or a stop of the machine (stack overflow, step limit, "
        "which counts per form), is reported at its form (<repl>:line:col) and the session "
        "goes on with the next form. Ctrl-D exits. Exit status with piped input: 0 every "
        "form read and evaluated cleanly, 1 some form raised an uncaught error or stopped "
        "the machine, 2 some input could not be read (or --mem/--ns too small to build the "
        "machine), 3 check-backend mismatch; an interactive session exits 0.",
    )
    _machine_options(repl)

    exp = sub.add_parser(
        "explain",
        help="infer the most parsimonious explanation of a demonstration",
        description="Explain a demonstration with a knowledge base on the machine and print "
        "the explanation. Exit status: 0 ok, 1 the run failed (machine error, step limit), "
        "2 unreadable or malformed demo/KB file (file:line:col: field: message), an option "
        "out of its range or a --picture that cannot be written, 3 check-backend mismatch.",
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
    exp.add_argument(
        "--max-steps",
        type=_max_steps,
        default=None,
        metavar="N",
        help="stop the run after N timesteps (default: what the demonstration's actions and "
        "facts and the program spend, with a margin; at least 50000000)",
    )

    from .robot.cli_imitate import add_parser as add_imitate

    add_imitate(sub, _imitate_options)

    from .formats.hddl_cli import add_parser as add_import_hddl

    add_import_hddl(sub)

    bat = sub.add_parser(
        "battery",
        help="run the Table 1 battery and draw Figures 6-8",
        description="Explain the 11 Table 1 demonstrations; write table1.csv, table1.md, "
        "figure7.png, figure8_<demo>.png and figure6_<demo>.png into the output directory "
        "and print the markdown table. Exit status 1 if any run failed, 2 for an option "
        "out of its range, an --out that cannot be made or written, or no scheduler at "
        "--cluster.",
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
    bat.add_argument(
        "--no-plan",
        action="store_true",
        help="do not also plan each demo for its own world on the machine (the table's "
        "'Planning on the machine' section; paper accounting)",
    )
    _accounting_option(bat, ("paper", "lean", "both"), "both")
    _worker_options(bat)

    swp = sub.add_parser(
        "sweep",
        help="capacity and seed sweeps of the battery on the network",
        description="Run each demo on the network at sizes scaled from the sizing rule "
        "(infer.sizes_for) and over seeds, as tasks; write sweep.csv, sweep.md and "
        "sweep.png (demo x size -> clean, or where the run stopped) into the output "
        "directory and print the markdown table. Exit status 2 for an option out of its "
        "range, an --out that cannot be made or written, or no scheduler at --cluster.",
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
        "--seeds",
        type=_seed_list,
        default=[0],
        metavar="S,S,...",
        help=f"seeds, each 0 to {MAX_SEED} (default 0)",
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
        "before it (default 6; a W beyond the demonstration's length is that length)",
    )


def _imitate_options(p: argparse.ArgumentParser) -> None:
    """The options `imitate` shares with `explain`."""
    _backend_options(p)
    _layout_option(p)
    _accounting_option(p, ("paper", "lean"), "paper")
    _order_options(p)


def _imitate(args: argparse.Namespace) -> int:
    """Run `neuroceril imitate` with parsed args; return the exit status."""
    loaded = _load_demo_and_kb(args, "imitate")
    if isinstance(loaded, int):
        return loaded
    from .robot.cli_imitate import run

    return run(args, *loaded)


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
    imp.add_argument(
        "--name",
        type=_demo_name,
        default=None,
        help="the demo's name, a symbol (default: the transcript's)",
    )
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
    base.add_argument(
        "--all",
        action="store_true",
        help="print covers of every cardinality, not only the minimum ones (still at most "
        "--max-covers of them)",
    )
    base.add_argument(
        "--max-covers",
        type=_positive_int,
        default=DEFAULT_MAX_COVERS,
        metavar="N",
        help=f"print at most N covers (default {DEFAULT_MAX_COVERS}: a cover of a long "
        "demonstration is a tree over all its actions); the counts are always exact, and "
        "a last line says how many more there are",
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
    if not values or not all(math.isfinite(v) and v > 0 for v in values):
        raise argparse.ArgumentTypeError(f"expected positive finite numbers: {text!r}")
    return values


def _whole(text: str, low: int, high: int, what: str = "") -> int:
    """Take an option's text and its range; return the whole number, or raise the
    argparse error naming the range (argparse adds the option's name)."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if not low <= n <= high:
        raise argparse.ArgumentTypeError(f"{what}must be {low} to {high}, not {n}")
    return n


def _seed(text: str) -> int:
    # The engine's seed is a 64-bit unsigned integer (neuroceril_cpp.Network(seed)).
    return _whole(text, 0, MAX_SEED, "a seed ")


def _seed_list(text: str) -> list[int]:
    parts = [t for t in text.split(",") if t.strip()]
    if not parts:
        raise argparse.ArgumentTypeError(f"expected seeds separated by commas: {text!r}")
    return [_seed(t) for t in parts]


def _units(text: str) -> int:
    # The builder rounds a memory up to a power of two per block, so above 2**30 units
    # the engine's region size (a 32-bit signed integer) overflows; well before that the
    # emulator's state outgrows the machine (--mem and --ns of 4,194,304 units: 0.6 GB),
    # so the limit is 2**24.
    return _whole(text, 1, MAX_UNITS)


def _max_steps(text: str) -> int:
    return _whole(text, 0, MAX_STEPS)  # the engine counts timesteps in a signed 64-bit int


def _workers(text: str) -> int:
    return _whole(text, 1, MAX_WORKERS)


def _seconds(text: str) -> float:
    try:
        t = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of seconds: {text!r}") from None
    if not (math.isfinite(t) and 0 < t <= 3600):
        raise argparse.ArgumentTypeError(f"must be more than 0 and at most 3600 s, not {text}")
    return t


def _demo_name(text: str) -> str:
    from .robot.importer import name_problem

    problem = name_problem(text, "demo name")
    if problem:
        raise argparse.ArgumentTypeError(problem)
    return text


def _worker_options(p: argparse.ArgumentParser) -> None:
    """Add --workers and --cluster to parser p (runs as Dask tasks:
    neuroceril.experiments.runner)."""
    p.add_argument(
        "--workers",
        type=_workers,
        default=1,
        metavar="N",
        help=f"run the demos as tasks on a local Dask cluster of N worker processes, 1 to "
        f"{MAX_WORKERS} (default 1: one after another in this process)",
    )
    p.add_argument(
        "--cluster",
        default=None,
        metavar="ADDRESS",
        help="run the tasks on the Dask scheduler at ADDRESS (e.g. tcp://host:8786) "
        "instead of a local cluster",
    )
    p.add_argument(
        "--cluster-timeout",
        type=_seconds,
        default=DEFAULT_CLUSTER_TIMEOUT,
        metavar="SECONDS",
        help="give up connecting to --cluster after SECONDS, exit status 2 (default "
        f"{DEFAULT_CLUSTER_TIMEOUT:g})",
    )


def _positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, not {n}")
    return n


def _seed_option(p: argparse.ArgumentParser) -> None:
    """Add --seed to parser p."""
    p.add_argument(
        "--seed", type=_seed, default=0, help=f"random seed, 0 to {MAX_SEED} (default 0)"
    )


def _backend_options(p: argparse.ArgumentParser) -> None:
    """Add --backend and --seed to parser p (the options of `explain` and `battery`)."""
    p.add_argument(
        "--backend",
        choices=BACKENDS,
        default="emulated",
        help="neural network, its symbolic emulator, or both compared step by "
        "step (default emulated)",
    )
    _seed_option(p)


def _layout_option(p: argparse.ArgumentParser) -> None:
    """Add --layout to parser p (`run`, `explain` and `battery`)."""
    p.add_argument(
        "--layout",
        choices=("unified", "separated"),
        default="unified",
        help="memory layout: one memory (the paper's), or long-term memory (the program, "
        "flashed) separated from short-term memory (what the run learns); default unified",
    )


def _check_output(command: str, option: str, path: str | None, directory: bool = False) -> int:
    """0 if `path` (None: the option not given) can be written, else 2 after saying why."""
    problem = None if path is None else output_problem(path, directory=directory)
    return 0 if problem is None else cannot_write(command, option, str(path), problem)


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
    if _check_output("explain", "--picture", args.picture):
        return 2

    from .inference.explainer import explanation_json, explanation_picture, explanation_text
    from .inference.infer import explain
    from .vm.machine import MachineError

    # A window wider than the demonstration allows nothing more (an effect ends at most
    # len - 1 actions after another), but the program lists 1 .. window: clamp it (never
    # below the default, so that a short demo runs as it always has).
    window = min(args.window, max(6, len(demo.actions)))
    try:
        inf = explain(
            demo,
            kb,
            backend=args.backend,
            seed=args.seed,
            accounting=args.accounting,
            layout=args.layout,
            order=args.order,
            window=window,
            max_steps=args.max_steps,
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
        try:
            explanation_picture(inf, args.picture, title=demo.title)
        except OSError as exc:
            return cannot_write("explain", "--picture", args.picture, exc.strerror or str(exc))
    if run.mismatch is not None:
        print(f"neuroceril explain: check backend mismatch at {run.mismatch}", file=sys.stderr)
        return 3
    if not inf.ok:  # where it stopped (file:line:col of the action) and why
        print(f"neuroceril explain: run stopped: {inf.stop_message}", file=sys.stderr)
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
    # Header lines are comments: a line break in a file name would end one early.
    source = " ".join(Path(args.transcript).name.splitlines())
    header = [" ".join(demo.title.splitlines()), f"Imported from {source} by neuroceril import."]
    problem = output_problem(args.output)
    if problem is None:
        try:
            Path(args.output).write_text(format_demo(demo, header=header), encoding="utf-8")
        except OSError as exc:
            problem = exc.strerror or str(exc)
    if problem is not None:
        return cannot_write("import", "-o", args.output, problem)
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
            f"neuroceril battery: --figure8-demo: unknown demo {args.figure8_demo!r} "
            f"(one of {names})",
            file=sys.stderr,
        )
        return 2
    if _check_output("battery", "--out", args.out, directory=True):
        return 2
    rows = _as_tasks(
        "battery",
        args,
        lambda: run_battery(
            backend=args.backend,
            out=Path(args.out),
            seed=args.seed,
            progress=not args.no_progress,
            figure8_demo=args.figure8_demo,
            workers=args.workers,
            cluster=args.cluster,
            accountings=("paper", "lean") if args.accounting == "both" else (args.accounting,),
            layout=args.layout,
            plan=not args.no_plan,
        ),
    )
    if isinstance(rows, int):
        return rows
    sys.stdout.write(
        markdown_table(rows, figure8_demo=args.figure8_demo, backend=args.backend, seed=args.seed)
    )
    print(
        f"\nwrote {args.out}/: table1.csv table1.md figure7.png "
        f"figure8_{args.figure8_demo}.png figure6_{args.figure8_demo}.png"
    )
    planned = all(r.planning is None or r.planning.goal_reached for r in rows)
    return 0 if planned and all(r.ok for r in rows) else 1


def _sweep(args: argparse.Namespace) -> int:
    """Run `neuroceril sweep` with parsed args; return the exit status."""
    from .experiments.sweep import DEFAULT_FACTORS, run_sweep, sweep_markdown, write_sweep
    from .formats.data import list_demos

    known = list_demos()
    demos = args.demos or known
    for d in demos:
        if d not in known:
            names = ", ".join(known)
            print(
                f"neuroceril sweep: --demos: unknown demo {d!r} (one of {names})", file=sys.stderr
            )
            return 2
    if _check_output("sweep", "--out", args.out, directory=True):
        return 2
    runs = _as_tasks(
        "sweep",
        args,
        lambda: run_sweep(
            demos,
            args.factors or DEFAULT_FACTORS,
            args.seeds,
            backend=args.backend,
            codes=args.codes,
            workers=args.workers,
            cluster=args.cluster,
            progress=not args.no_progress,
            layout=args.layout,
        ),
    )
    if isinstance(runs, int):
        return runs
    try:
        write_sweep(runs, Path(args.out))
    except OSError as exc:
        return cannot_write("sweep", "--out", args.out, exc.strerror or str(exc))
    sys.stdout.write(sweep_markdown(runs))
    print(f"\nwrote {args.out}/: sweep.csv sweep.md sweep.png")
    return 0


def _as_tasks(command: str, args: argparse.Namespace, work: Callable[[], T]) -> T | int:
    """Run `work` (a battery or sweep, as tasks on --workers or --cluster); return what
    it returns, or exit status 2 after saying why when no scheduler answers at --cluster
    within --cluster-timeout, or when an output under --out cannot be written."""
    import dask

    from .experiments.runner import CONFIG_KEY, ClusterError

    try:
        with dask.config.set({CONFIG_KEY: args.cluster_timeout}):
            return work()
    except ClusterError as exc:
        print(f"neuroceril {command}: --cluster {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        out = Path(args.out).resolve()
        name = Path(exc.filename).resolve() if isinstance(exc.filename, str) else None
        if name is None or (name != out and out not in name.parents):
            raise
        return cannot_write(command, "--out", args.out, f"{exc.filename}: {exc.strerror}")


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
    if args.command == "imitate":
        return _imitate(args)
    if args.command == "sweep":
        return _sweep(args)
    if args.command == "import-hddl":
        from .formats.hddl_cli import run as import_hddl

        return import_hddl(args)
    if args.command == "import":
        return _import(args)
    if args.command == "baseline":
        return _baseline(args)
    # The machine modules import the C++ engine; load them only for these subcommands.
    from .vm.cli_run import make_sizes, run_file

    sizes = make_sizes(args.mem, args.ns)
    if args.command == "run":
        if _check_output("run", "--stats-json", args.stats_json):
            return 2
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
            profile=args.profile,
        )
    import neuroceril_cpp as nc

    from .vm.cli_run import sizes_problem
    from .vm.repl import interactive, repl

    opts = dict(backend=args.backend, seed=args.seed, sizes=sizes, max_steps=args.max_steps)
    try:
        if sys.stdin.isatty():
            return interactive(**opts)
        # Piped input: no prompts, like other interpreters reading a script from stdin.
        return repl(sys.stdin, sys.stdout, err=sys.stderr, **opts)
    except (nc.CapacityError, MemoryError) as exc:  # building the machine at sizes given
        print(f"neuroceril repl: {sizes_problem(exc, sizes, None)}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
