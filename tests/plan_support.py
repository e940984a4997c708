"""What the planning tests share: the dock worlds, the battery, and each demo's trees from
the symbolic baseline (which gives the machine's trees), computed once per session; and
:func:`import_cycle`, with which the robot's and the bridge's tests keep their modules'
imports one way."""

from __future__ import annotations

import ast
from pathlib import Path

from neuroceril.formats.data import demo_path, list_demos
from neuroceril.formats.demo import load_demo
from neuroceril.formats.explanation import Tree
from neuroceril.inference.baseline import explain as baseline_explain
from neuroceril.robot.world import World, load_world, world_for_demo

REPO = Path(__file__).resolve().parents[1]
WORLDS = REPO / "ros" / "worlds"
BATTERY = list_demos()
# the battery's dock demos (ros/worlds also holds the worlds of demos/beyond/)
DOCK = sorted(p.stem for p in WORLDS.glob("*.world") if p.stem in BATTERY)


def world_of(name: str) -> World:
    """The demo's world: its .world file under ros/worlds if there is one, else its own."""
    demo = load_demo(demo_path(name))
    wf = WORLDS / f"{name}.world"
    return world_for_demo(demo, load_world(wf)[1] if wf.is_file() else None)


_TREES: dict[str, list[Tree]] = {}


def trees_of(name: str, kb) -> list[Tree]:
    """The demo's explanation trees (the baseline's first minimum cover), cached."""
    if name not in _TREES:
        _TREES[name] = list(baseline_explain(load_demo(demo_path(name)), kb).trees(0))
    return _TREES[name]


def _imports(path: Path, package: str) -> set[str]:
    """The modules of ``package`` (its dotted name) that the file imports, anywhere in
    it: at the top, inside functions, under TYPE_CHECKING."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level == 1:  # from .x import y, or from . import x
                names = [base] if base else [a.name for a in node.names]
            elif base.startswith(package + "."):
                names = [base[len(package) + 1 :]]
            else:
                continue
            out.update(n.split(".")[0] for n in names)
        elif isinstance(node, ast.Import):
            out.update(
                a.name[len(package) + 1 :].split(".")[0]
                for a in node.names
                if a.name.startswith(package + ".")
            )
    return out


def import_cycle(directory: Path, package: str) -> list[str]:
    """Take a package's directory and dotted name; return a cycle of its modules that
    import each other (``[a, b, a]``), or [] when the imports all go one way."""
    mods = {p.stem for p in directory.glob("*.py") if p.stem != "__init__"}
    graph = {m: sorted(_imports(directory / f"{m}.py", package) & mods) for m in mods}
    state: dict[str, int] = {}  # 1: on the current path, 2: done

    def visit(m: str, path: list[str]) -> list[str]:
        state[m] = 1
        for n in graph[m]:
            if state.get(n) == 1:
                return [*path[path.index(n) :], m, n] if n in path else [m, n]
            if n not in state:
                found = visit(n, [*path, m])
                if found:
                    return found
        state[m] = 2
        return []

    for m in sorted(mods):
        if m not in state:
            found = visit(m, [])
            if found:
                return found
    return []
