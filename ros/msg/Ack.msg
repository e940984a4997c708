# The bridge's reply to each Environment, Action and DemoEnd message (on demo/ack).
std_msgs/Header header
string demo
string kind          # environment | action | end
int32 index          # the action's index; -1 for environment and end
bool ok
string field         # what was wrong, e.g. "args[1]"; empty when ok
string error         # the message; empty when ok
