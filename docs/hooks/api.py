"""An MkDocs hook: the API reference lists a stage package's modules as they are.

A line ``<!-- api: neuroceril.vm -->`` in a page becomes ``::: neuroceril.vm`` (the
package's docstring) followed by ``::: neuroceril.vm.MODULE`` for every public module of
the package, sub-packages included, in file order, for mkdocstrings to render from the
docstrings. So a module added to or split out of a stage appears in the reference
without an edit here. Loaded by ``mkdocs.yml`` (``hooks:``).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

SOURCE = Path(__file__).resolve().parents[2] / "python"
_API = re.compile(r"^<!-- api: (?P<package>[\w.]+) -->[ \t]*$", re.M)


def modules(package: str) -> list[str]:
    """Take a dotted package name (under python/); return its public modules' dotted
    names, the package first, then its modules and sub-packages (depth first, by name).
    Raises ValueError when there is no such package, so a typo fails the build."""
    folder = SOURCE.joinpath(*package.split("."))
    if not (folder / "__init__.py").is_file():
        if folder.with_suffix(".py").is_file():
            return [package]
        raise ValueError(f"<!-- api: {package} -->: no package {folder}")
    names = [package]
    for path in sorted(folder.iterdir()):
        if path.name.startswith("_"):
            continue
        if path.suffix == ".py":
            names.append(f"{package}.{path.stem}")
        elif (path / "__init__.py").is_file():
            names.extend(modules(f"{package}.{path.name}"))
    return names


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    """Expand each ``<!-- api: PACKAGE -->`` line of a page into mkdocstrings blocks."""

    def expand(m: re.Match[str]) -> str:
        blocks = []
        for i, name in enumerate(modules(m["package"])):
            options = "" if i else "\n    options:\n      show_root_heading: false"
            blocks.append(f"::: {name}{options}")
        return "\n\n".join(blocks)

    return _API.sub(expand, markdown)
