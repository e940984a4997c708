"""The package's layout: one sub-package a stage of the data path, each importing only the
stages before it, and no import circle anywhere (function-level and TYPE_CHECKING imports
count: a circle dodged by a local import is still a circle)."""

from __future__ import annotations

import ast
from pathlib import Path

from conftest import REPO

PKG = REPO / "python" / "neuroceril"
#: the data path, bottom up; the top-level modules (cli, __main__) come last
STAGES = ("formats", "vm", "inference", "robot", "experiments")


def _module(path: Path) -> str:
    parts = list(path.relative_to(PKG.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path, me: str) -> set[str]:
    """The neuroceril modules a file (module `me`) imports, wherever in the file."""
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("neuroceril.")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                target = ".".join([*base, *([node.module] if node.module else [])])
            else:
                target = node.module or ""
            if target.split(".")[0] != "neuroceril":
                continue
            # `from .x import y` may name a module y of package x
            for a in node.names:
                out.add(f"{target}.{a.name}")
            out.add(target)
    return out


def _graph() -> dict[str, set[str]]:
    files = {_module(p): p for p in PKG.rglob("*.py")}
    return {m: {i for i in _imports(p, m) if i in files and i != m} for m, p in files.items()}


def _cycle(graph: dict[str, set[str]]) -> list[str]:
    state: dict[str, int] = {}

    def visit(m: str, path: list[str]) -> list[str]:
        state[m] = 1
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                return [*path[path.index(n) :], m, n] if n in path else [m, n]
            if n not in state and (found := visit(n, [*path, m])):
                return found
        state[m] = 2
        return []

    for m in sorted(graph):
        if m not in state and (found := visit(m, [])):
            return found
    return []


def _stage(module: str) -> int:
    parts = module.split(".")
    if len(parts) > 1 and parts[1] in STAGES:
        return STAGES.index(parts[1])
    return len(STAGES)  # neuroceril, neuroceril.cli, neuroceril.__main__


def test_the_package_has_no_import_circle():
    assert _cycle(_graph()) == []


def test_each_stage_imports_only_the_stages_before_it():
    upward = [
        f"{m} -> {n}"
        for m, targets in _graph().items()
        for n in targets
        if _stage(n) > _stage(m) and not n.endswith("__init__")
    ]
    assert upward == []


def test_the_checks_see_a_circle_and_an_upward_import(tmp_path):
    # the checker itself can fail: a circle through a function-level import, and a
    # formats module that imports the robot
    assert _cycle({"a": {"b"}, "b": {"a"}}) == ["a", "b", "a"]
    f = tmp_path / "demo.py"
    f.write_text("def f():\n    from ..robot.world import World\n")
    found = _imports(f, "neuroceril.formats.demo")
    assert "neuroceril.robot.world" in found
    assert _stage("neuroceril.robot.world") > _stage("neuroceril.formats.demo")


def test_every_stage_package_says_what_it_takes_and_returns():
    for stage in STAGES:
        doc = ast.get_docstring(ast.parse((PKG / stage / "__init__.py").read_text()))
        assert doc and len(doc.split()) >= 20, stage
