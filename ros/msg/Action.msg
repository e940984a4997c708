# One observed primitive action of a demonstration, with the change records it caused.
std_msgs/Header header
string demo          # the demonstration it belongs to (see Environment)
uint32 index         # its position in the demonstration: 0, 1, 2, ... (checked: no gaps)
string type          # move_arm_and_grasp | move_grasped_object | release | press_dock_toggle
string[] args        # as in a .demo file: gripper first, e.g. [right_gripper, c4]
Change[] changes
