"""Output paths: whether a command can write where it was asked to, said before it runs.

`output_problem` takes a path and returns why it cannot be written (or None);
`cannot_write` prints that as ``neuroceril COMMAND: OPTION PATH: cannot write: REASON`` and
returns exit status 2. Every command that writes a file checks its outputs with these
before a run of minutes, so that the run never ends in a traceback.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path
from typing import TextIO

__all__ = ["output_problem", "cannot_write"]


def output_problem(path: str, *, directory: bool = False) -> str | None:
    """Take an output path (a file, or with `directory` a folder the command creates if
    need be and writes into); return why it cannot be written, or None if it can.

    Commands check their outputs before they run, so that a run of minutes does not end
    in a traceback; a file that did not exist before is left absent."""
    p = Path(path)
    folder = p if directory else p.parent
    for up in [folder, *folder.parents]:
        if up.exists():
            if not up.is_dir():
                return f"{up} is a file, not a folder"
            break
    try:
        if directory:
            p.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryFile(dir=p):
                pass
            return None
        if not folder.is_dir():
            return f"its folder {folder} does not exist"
        if p.is_dir():
            return "it is a folder"
        existed = p.exists()
        with open(p, "ab"):
            pass
        if not existed:
            p.unlink()
    except OSError as exc:
        return exc.strerror or str(exc)
    return None


def cannot_write(
    command: str, option: str, path: str, reason: str, err: TextIO | None = None
) -> int:
    """Print to `err` (default stderr) that `option`'s output `path` cannot be written,
    and why; return exit status 2."""
    print(f"neuroceril {command}: {option} {path}: cannot write: {reason}", file=err or sys.stderr)
    return 2
