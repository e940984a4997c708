"""What the planning tests share: the dock worlds, the battery, and each demo's trees from
the symbolic baseline (which gives the machine's trees), computed once per session."""

from __future__ import annotations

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
