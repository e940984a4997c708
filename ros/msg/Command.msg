# A high-level Baxter-style command. The robot executes a given id at most once: a retry
# after a lost acknowledgement repeats the id, and the robot answers with the first outcome.
string id
string primitive     # move_arm_and_grasp | move_grasped_object | release | press_dock_toggle
string arm           # left | right
string[] args        # after the gripper: [object] | [place, offset] | [] | [switch, value]
