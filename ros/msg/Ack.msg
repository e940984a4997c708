# The bridge's reply to each Environment, Action and DemoEnd message (on demo/ack).
std_msgs/Header header
string demo          # the message's demo (shortened when longer than ~max_string)
string kind          # environment | action | end
int32 index          # the action's index; -1 for environment and end
bool ok
bool duplicate       # ok, and this message had already been acknowledged: nothing changed
uint32 next_index    # the index of the action the bridge expects next for its demonstration
string field         # what was wrong, e.g. "args[1]"; empty when ok
string error         # the message; empty when ok
