"""Locate the bundled data directories (demos/, kb/, lisp/).

Installed package: ``neuroceril/data/{demos,kb,lisp}`` (the build copies them there).
Source checkout: the repository root, i.e. ``python/neuroceril/../..``.
``NEUROCERIL_DATA`` (a directory holding the three folders) overrides both.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["KINDS", "data_root", "data_dir", "all_data_dirs", "demo_path", "kb_path", "list_demos"]

KINDS = ("demos", "kb", "lisp")
_PACKAGE = Path(__file__).resolve().parents[1]  # the neuroceril package


def _candidates() -> list[Path]:
    out = []
    env = os.environ.get("NEUROCERIL_DATA")
    if env:
        out.append(Path(env))
    out.append(_PACKAGE / "data")
    out.append(_PACKAGE.parents[1])  # repo root in a source checkout
    return out


def data_root(kind: str = "demos") -> Path:
    """Take a kind (demos/kb/lisp); return the first root that has that folder.

    Raises FileNotFoundError listing the places searched.
    """
    if kind not in KINDS:
        raise ValueError(f"unknown data kind {kind!r} (expected one of {', '.join(KINDS)})")
    tried = _candidates()
    for root in tried:
        if (root / kind).is_dir():
            return root
    raise FileNotFoundError(
        f"no {kind}/ directory found; looked in: {', '.join(str(t) for t in tried)}"
    )


def data_dir(kind: str) -> Path:
    """Take a kind (demos/kb/lisp); return the path of that data directory."""
    return data_root(kind) / kind


def all_data_dirs() -> dict[str, Path | None]:
    """Return kind -> directory (None where not found)."""
    out: dict[str, Path | None] = {}
    for kind in KINDS:
        try:
            out[kind] = data_dir(kind)
        except FileNotFoundError:
            out[kind] = None
    return out


def demo_path(name: str) -> Path:
    """Take a demo name (e.g. ``il``); return the path of its ``.demo`` file."""
    return data_dir("demos") / f"{name}.demo"


def kb_path(name: str = "il") -> Path:
    """Take a KB name (default ``il``); return the path of its ``.kb`` file."""
    return data_dir("kb") / f"{name}.kb"


def list_demos() -> list[str]:
    """Return the names of the bundled demos, sorted."""
    return sorted(p.stem for p in data_dir("demos").glob("*.demo"))
