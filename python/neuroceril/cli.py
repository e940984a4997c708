"""The `neuroceril` command line.

Subcommands: `engine-demo` (a short demonstration of the attractor engine), `run` (run a
LISP file on the neural machine) and `repl` (an interactive session on it). Later stages
add `explain` and `battery`.
"""

from __future__ import annotations

import argparse
import sys

BACKENDS = ("neural", "emulated", "check")


def _machine_options(p: argparse.ArgumentParser) -> None:
    """Add the options shared by `run` and `repl` to parser p."""
    p.add_argument(
        "--backend",
        choices=BACKENDS,
        default="emulated",
        help="neural network, its symbolic emulator, or both compared step by "
        "step (default emulated)",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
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
        "1 uncaught machine error or step limit, 2 unreadable file or syntax error, "
        "3 check-backend mismatch.",
    )
    run.add_argument("file", help="LISP source file")
    _machine_options(run)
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
    return parser


def main(argv: list[str] | None = None) -> int:
    """Parse argv (sys.argv[1:] if None), run the subcommand, return an exit status."""
    args = _parser().parse_args(argv)
    if args.command == "engine-demo":
        from .engine_demo import main as engine_main

        engine_main(seed=args.seed)
        return 0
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
        )
    from .vm.repl import interactive, repl

    opts = dict(backend=args.backend, seed=args.seed, sizes=sizes, max_steps=args.max_steps)
    if sys.stdin.isatty():
        return interactive(**opts)
    # Piped input: no prompts, like other interpreters reading a script from stdin.
    return repl(sys.stdin, sys.stdout, err=sys.stderr, **opts)


if __name__ == "__main__":
    sys.exit(main())
