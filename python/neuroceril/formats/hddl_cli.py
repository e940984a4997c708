"""``neuroceril import-hddl DOMAIN PROBLEM PLAN --out DIR``: an HDDL domain, problem and
plan (IPC 2020) as ``DIR/domain.kb``, ``DIR/plan.demo`` and ``DIR/truth.json``
(:mod:`neuroceril.formats.hddl_import` says the mapping).  Exit status 0, or 2 with
``file:line:col: field: message`` for a file that is malformed or uses what the formats
cannot express, a missing or unreadable file, or an output folder that cannot be written.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from .demo import format_demo
from .errors import FormatError
from .hddl import load_domain, load_plan, load_problem
from .hddl_import import import_hddl
from .kb import format_kb
from .outputs import cannot_write, output_problem

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> None:
    """Add the `import-hddl` subcommand to the subparsers `sub`."""
    p = sub.add_parser(
        "import-hddl",
        help="convert an HDDL domain, problem and plan into a KB, a demo and the truth",
        description="Read an HDDL domain and problem and a plan in the IPC 2020 format and "
        "write DIR/domain.kb (methods as schemas), DIR/plan.demo (the plan's actions in the "
        "problem's world) and DIR/truth.json (root tasks, and the decomposition where the "
        "plan gives it). Exit status: 0 ok, 2 a malformed file or an HDDL feature the "
        "formats cannot express (file:line:col: field: message), or an output that cannot "
        "be written.",
    )
    p.add_argument("domain", help="the HDDL domain file")
    p.add_argument("problem", help="the HDDL problem file")
    p.add_argument("plan", help="the plan (IPC 2020 format: ==> ... <==)")
    p.add_argument("--out", required=True, metavar="DIR", help="the folder to write into")


def run(args: argparse.Namespace) -> int:
    """Run `neuroceril import-hddl` with parsed args; return the exit status."""
    try:
        domain = load_domain(args.domain)
        problem = load_problem(args.problem, domain)
        plan = load_plan(args.plan)
        out = import_hddl(domain, problem, plan)
    except FormatError as exc:
        print(exc, file=sys.stderr)  # already "file:line:col: field: message"
        return 2
    except FileNotFoundError as exc:
        print(f"neuroceril import-hddl: {exc.filename}: no such file", file=sys.stderr)
        return 2
    except (OSError, UnicodeDecodeError) as exc:
        print(f"neuroceril import-hddl: cannot read: {exc}", file=sys.stderr)
        return 2
    problem_ = output_problem(args.out, directory=True)
    if problem_ is not None:
        return cannot_write("import-hddl", "--out", args.out, problem_)
    folder = Path(args.out)
    names = f"{Path(args.domain).name}, {Path(args.problem).name}, {Path(args.plan).name}"
    source = f"Imported from {names} by neuroceril import-hddl."
    files: dict[str, str] = {
        "domain.kb": format_kb(
            out.kb,
            header=[f"HDDL domain {domain.name}", " ".join(source.splitlines())],
            comments=out.kb_comments,
        ),
        "plan.demo": format_demo(out.demo, header=[out.demo.title, " ".join(source.splitlines())]),
        "truth.json": json.dumps(out.truth, indent=2) + "\n",
    }
    for name, text in files.items():
        try:
            (folder / name).write_text(text, encoding="utf-8")
        except OSError as exc:
            return cannot_write("import-hddl", "--out", args.out, f"{name}: {exc.strerror or exc}")
    tree = "with" if out.truth["tree"] is not None else "without"
    print(
        f"wrote {folder}: domain.kb ({len(out.kb.schemas)} schemas from "
        f"{len(domain.methods)} methods), plan.demo ({len(out.demo.actions)} actions, "
        f"{len(out.demo.objects)} objects), truth.json ({len(out.truth['root_tasks'])} root "
        f"tasks, {tree} the decomposition)"
    )
    return 0
