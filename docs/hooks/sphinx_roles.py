"""A griffe extension for the API reference: Sphinx roles in docstrings become links.

Some module docstrings cross-reference with Sphinx roles (``:class:`~neuroceril.formats.
demo.Demo```, ``:mod:`.battery```, ``:meth:`World.copy <neuroceril.robot.state.World.
copy>```). Markdown has no roles, so mkdocstrings would print them as they are. This
rewrites each into an *optional* mkdocs-autorefs cross-reference: a link where the
target is documented, plain code where it is not (a private name, another package), so
a role never fails ``mkdocs build --strict``. Loaded by mkdocs.yml's mkdocstrings
options (``extensions``).
"""

from __future__ import annotations

import re
from typing import Any

import griffe

# :role:`target`, :role:`~target`, :role:`title <target>`
_ROLE = re.compile(r":(?:py:)?(?:class|func|mod|meth|data|attr|exc|obj):`(?P<body>[^`]+)`")
_TITLED = re.compile(r"(?P<title>.+?)\s*<(?P<target>[^>]+)>\Z")


def _absolute(target: str, obj: griffe.Object) -> str:
    """Take a role's target and the object whose docstring holds it; return the target as
    a full dotted path (``.battery`` in ``neuroceril.experiments`` is
    ``neuroceril.experiments.battery``; a bare name is looked up from the object's
    module)."""
    if target.startswith("."):
        module = obj if obj.is_module else obj.module
        base = module.path if module.is_package else module.path.rpartition(".")[0]
        dots = len(target) - len(target.lstrip("."))
        for _ in range(dots - 1):
            base = base.rpartition(".")[0]
        return f"{base}.{target.lstrip('.')}"
    if "." not in target or not target.startswith("neuroceril"):
        module = obj if obj.is_module else obj.module
        head = target.split(".")[0]
        if head in module.members:
            member = module.members[head]
            path = member.target_path if member.is_alias else member.path
            return ".".join([path, *target.split(".")[1:]])
    return target


def rewrite(text: str, obj: griffe.Object) -> str:
    """Take docstring text and its object; return the text with every Sphinx role
    replaced by an optional cross-reference (`<autoref optional ...>`)."""

    def one(m: re.Match[str]) -> str:
        body = m["body"].strip()
        titled = _TITLED.match(body)
        if titled:
            title, target = titled["title"], titled["target"].strip()
        else:
            target = body.lstrip("~")
            title = target.rsplit(".", 1)[-1] if body.startswith("~") else target.lstrip(".")
        path = _absolute(target, obj)
        return f'<autoref identifier="{path}" optional><code>{title}</code></autoref>'

    return _ROLE.sub(one, text)


class SphinxRoles(griffe.Extension):
    """Rewrite the Sphinx roles of every docstring of a package once it is loaded (then
    the names a bare target may mean are all known)."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        """Take a loaded package; rewrite the roles of its docstrings and its members'."""
        stack: list[griffe.Object] = [pkg]
        while stack:
            obj = stack.pop()
            if obj.docstring is not None and ":" in obj.docstring.value:
                obj.docstring.value = rewrite(obj.docstring.value, obj)
            stack.extend(m for m in obj.members.values() if not m.is_alias)
