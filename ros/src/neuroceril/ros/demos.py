"""Finding a demonstration by name: a bundled name (``remove_red_drive_1``) or a path to a
``.demo`` file.  Imports no ROS module (``scripts/demo_file.py`` runs it while roslaunch
reads demo.launch)."""

from __future__ import annotations

import sys
from pathlib import Path

from neuroceril.formats.data import demo_path, list_demos
from neuroceril.formats.demo import Demo, load_demo
from neuroceril.formats.errors import FormatError

__all__ = ["find_demo", "load_named_demo", "main"]


def find_demo(name: str) -> Path:
    """Take a demo name or a path; return the .demo file (ValueError with a one-line
    message naming the bundled demos when there is none)."""
    if not name.strip():
        raise ValueError("no demonstration given (demo:=NAME or a path to a .demo file)")
    as_path = Path(name)
    if name.endswith(".demo") or "/" in name:
        if not as_path.is_file():
            raise ValueError(f"no such demonstration file: {name}")
        return as_path
    path = demo_path(name)
    if not path.is_file():
        raise ValueError(
            f"unknown demonstration {name!r} (bundled: {', '.join(list_demos())}; "
            "or a path to a .demo file)"
        )
    return path


def load_named_demo(name: str) -> Demo:
    """Take a demo name or a path; return the loaded Demo (ValueError, one line)."""
    path = find_demo(name)
    try:
        return load_demo(path)
    except (OSError, FormatError) as err:
        raise ValueError(f"cannot read demonstration {name!r}: {err}") from None


def main(argv: list[str]) -> int:
    """demo_file.py NAME: print the .demo path (exit 0), or one line on stderr (exit 2)."""
    if len(argv) != 1:
        print("usage: demo_file.py NAME_OR_PATH", file=sys.stderr)
        return 2
    try:
        path = find_demo(argv[0])
        load_named_demo(str(path))
    except ValueError as err:
        print(f"neuroceril: {err}", file=sys.stderr)
        return 2
    print(path.resolve())
    return 0
