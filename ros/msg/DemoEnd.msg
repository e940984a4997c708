# The demonstration is over. With execute true the bridge refines the explanation into a
# plan for the robot's current world and sends it (progress on the execution topic).
std_msgs/Header header
string demo
bool execute
