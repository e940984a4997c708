# Progress of a plan's execution (on the execution topic, latched); the execute action
# gives the same per goal.
std_msgs/Header header
string demo
string state         # running | succeeded | aborted (robot rejected a command) | failed
                     # | preempted (cancelled)
Command[] commands   # the whole plan
uint32 done          # commands acknowledged so far
int32 failed         # index of the command that was rejected or unacknowledged; -1 if none
string message
