<?xml version="1.0"?>
<package format="2">
  <name>neuroceril</name>
  <version>0.1.0</version>
  <description>
    ROS 1 bridge for NeuroCERIL: demonstrations streamed in, explanations (inferred on the
    neural LISP machine) out, and the inferred intentions refined into a plan of
    Baxter-style commands for the robot's current world; with a simulated Baxter.
  </description>
  <maintainer email="neuroceril@example.org">NeuroCERIL developers</maintainer>
  <license>MIT</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <build_depend>std_msgs</build_depend>
  <build_depend>actionlib_msgs</build_depend>
  <exec_depend>message_runtime</exec_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>actionlib</exec_depend>
  <exec_depend>actionlib_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>roslaunch</exec_depend>
</package>
