"""Imitate a demonstration in changed worlds: explain it on the machine, then refine the
explanation's top-level intentions through the knowledge base for each world.

Run from the top of the repository: ``python3 docs/examples/imitate.py``.
"""

from pathlib import Path

from neuroceril.formats.data import demo_path, kb_path
from neuroceril.formats.demo import load_demo
from neuroceril.formats.kb import load_kb
from neuroceril.inference.infer import explain
from neuroceril.robot.plan import plan
from neuroceril.robot.world import World, load_world, world_for_demo

name = "remove_red_drive_1"
demo = load_demo(demo_path(name))
kb = load_kb(kb_path("il"))

# 1. The demonstrator's intentions, inferred on the machine (emulated backend).
intentions = explain(demo, kb, backend="emulated").trees
print("intentions:", ", ".join(t.label() for t in intentions))

# 2. The world the demonstration started in: what the demo implies, with the initial
#    state it does not record laid over it (the drawer closed, the drive's slot locked).
_, description = load_world(Path("ros/worlds") / f"{name}.world")
start = world_for_demo(demo, description)


def show(title: str, world: World) -> None:
    """Print the plan of the intentions for `world`, one robot command a line."""
    p = plan(intentions, kb, world)
    skipped = [intentions[i].label() for i in p.skipped]
    print(f"{title}: {len(p.steps)} commands" + (f", skipped {skipped}" if skipped else ""))
    for command in p.commands():
        print("  " + command.label())


# 3. The same intentions in three worlds.
show("as demonstrated", start)

busy = start.copy()
busy.objects["right_gripper"]["available"] = "false"  # the right arm is busy
show("right arm busy", busy)

half_done = start.copy()
half_done.objects["dock-body"]["open"] = "true"  # someone opened the drawer
half_done.objects["dock-body_8_2"]["state"] = 2.0  # and released the drive's slot
show("drawer open, slot released", half_done)
