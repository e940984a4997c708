# One node of an explanation: an inferred intention or (a leaf) an observed action.
string type
string[] args
string label         # type(arg, ...)
int32 parent         # index of the parent node in Explanation.nodes; -1 for top-level
uint32 depth         # 0 for top-level
uint32 start         # index of the first action it covers
uint32 end           # one past the last action it covers
bool observed        # true for an observed action (a leaf)
