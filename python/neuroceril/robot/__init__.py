"""Robot: from the explanation's intentions to what a Baxter-style robot does.

:mod:`.world` is the robot's world (objects with properties, world files, the world a
demonstration implies, its goal); :mod:`.primitives` the four primitives' preconditions
and effects; :mod:`.plan` refines top-level intentions into primitive commands for the
current world; :mod:`.kinds` checks that an action's arguments are the kinds of thing its
primitive takes; :mod:`.importer` turns CERIL/SMILE transcripts recorded on the robot
into demos. Uses :mod:`neuroceril.formats` and :mod:`neuroceril.inference`.
"""
