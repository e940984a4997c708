# The robot's world (see python/neuroceril/world.py): grippers (arm, gripping, available),
# object locations (at, offset), drawers (housing, open), slots and switches (state).
std_msgs/Header header
uint32 executed      # commands executed since the last reset
Object[] objects
