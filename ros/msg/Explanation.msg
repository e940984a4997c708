# The current best explanation of a demonstration (published after every action).
std_msgs/Header header   # stamp: when the bridge received the action that led to it
string demo
uint32 actions           # actions explained so far
string[] top_level       # labels of the top-level intentions, e.g. discard_object(c4)
Intention[] nodes        # the full hierarchy, depth first, parents before children
string text              # the same in the indented text format (neuroceril.formats.explanation)
float64 inference_time   # seconds the inference machine took for the last action
