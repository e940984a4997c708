# An object of a demonstration's environment or of the robot's world, with its properties
# (demonstrations: identity, gripping, ...; worlds add arm, at, offset, open, state, ...,
# see python/neuroceril/world.py).
string id
Property[] properties
