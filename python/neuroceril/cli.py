"""The `neuroceril` command line.

Subcommands: `engine-demo` (a short demonstration of the attractor engine). Later stages
add `run`, `repl`, `explain` and `battery`.
"""

from __future__ import annotations

import argparse
import sys


def main(argv: list[str] | None = None) -> int:
    """Parse argv (sys.argv[1:] if None), run the subcommand, return an exit status."""
    parser = argparse.ArgumentParser(prog="neuroceril", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("engine-demo", help="store and recall attractors, run a gated controller")
    demo.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    args = parser.parse_args(argv)
    if args.command == "engine-demo":
        from .engine_demo import main as engine_main

        engine_main(seed=args.seed)
    return 0


if __name__ == "__main__":
    sys.exit(main())
