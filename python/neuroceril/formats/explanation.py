"""Explanation trees in the indented text format used by the reference explanations.

One node per line, ``type(arg1, arg2, ...)``, children indented two spaces deeper than
their parent; top-level intentions have no indentation.  Arguments are kept as text
(``2.0`` stays ``"2.0"``), so trees compare exactly as printed.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

__all__ = ["Tree", "ExplanationSyntaxError", "parse_explanation", "format_explanation"]

_LINE = re.compile(r"([^\s(),]+)\((.*)\)\Z")


@dataclass(frozen=True)
class Tree:
    """An explanation node: type, argument texts and child trees."""

    type: str
    args: tuple[str, ...]
    children: tuple[Tree, ...] = field(default=())

    def label(self) -> str:
        """Return ``type(arg, ...)``."""
        return f"{self.type}({', '.join(self.args)})"

    def leaves(self) -> list[Tree]:
        """Return the leaf nodes (observed actions) left to right."""
        if not self.children:
            return [self]
        return [leaf for c in self.children for leaf in c.leaves()]


class ExplanationSyntaxError(ValueError):
    """A malformed explanation file; str is ``file:line: message``."""

    def __init__(self, message: str, filename: str, line: int) -> None:
        super().__init__(f"{filename}:{line}: {message}")
        self.filename = filename
        self.line = line


def parse_explanation(text: str, filename: str = "<string>") -> list[Tree]:
    """Take indented explanation text; return the top-level Trees in order."""
    # stack of (depth, type, args, children list) for the open path
    roots: list[Tree] = []
    stack: list[tuple[int, str, tuple[str, ...], list[Tree]]] = []

    def close_to(depth: int) -> None:
        while stack and stack[-1][0] >= depth:
            d, t, a, ch = stack.pop()
            node = Tree(t, a, tuple(ch))
            (stack[-1][3] if stack else roots).append(node)

    for lineno, raw in enumerate(text.splitlines(), 1):
        if not raw.strip():
            continue
        indent = len(raw) - len(raw.lstrip(" "))
        if indent % 2 or raw[indent] == "\t":
            raise ExplanationSyntaxError(
                "indentation must be a multiple of two spaces", filename, lineno
            )
        depth = indent // 2
        m = _LINE.match(raw.strip())
        if not m:
            raise ExplanationSyntaxError(
                f"expected type(args), found {raw.strip()!r}", filename, lineno
            )
        if depth > (stack[-1][0] + 1 if stack else 0):
            raise ExplanationSyntaxError(
                "indented more than one level below its parent", filename, lineno
            )
        close_to(depth)
        args = tuple(a.strip() for a in m.group(2).split(",")) if m.group(2).strip() else ()
        stack.append((depth, m.group(1), args, []))
    close_to(0)
    return roots


def format_explanation(trees: list[Tree]) -> str:
    """Take top-level Trees; return the indented text (parse_explanation's inverse)."""
    lines: list[str] = []

    def walk(t: Tree, depth: int) -> None:
        lines.append("  " * depth + t.label())
        for c in t.children:
            walk(c, depth + 1)

    for t in trees:
        walk(t, 0)
    return "\n".join(lines) + ("\n" if lines else "")
