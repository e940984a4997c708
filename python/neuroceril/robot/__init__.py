"""Robot: from the explanation's intentions to what a Baxter-style robot does.

Bottom up, each module importing only those before it: :mod:`.state` is the robot's
world as state (objects with properties, the questions asked of them, the value
helpers); :mod:`.primitives` the four primitives' preconditions and effects
(:func:`~.primitives.check`, :func:`~.primitives.apply`); :mod:`.world` world files, the
world a demonstration implies and its goal; :mod:`.plan` refines top-level intentions into
primitive commands for the current world; :mod:`.kinds` checks that an action's arguments
are the kinds of thing its primitive takes; :mod:`.importer` turns CERIL/SMILE transcripts
recorded on the robot into demos; :mod:`.htn` translates a KB into a GTPyhop domain, the
independent reference planner the tests hold :mod:`.plan` to, and :mod:`.variations`
makes seeded changed worlds of the demonstrations to judge planners on. Uses
:mod:`neuroceril.formats` and :mod:`neuroceril.inference`.
"""
