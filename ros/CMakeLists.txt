cmake_minimum_required(VERSION 3.0.2)
project(neuroceril)

# Configure with the interpreter that also has the neuroceril library and its C++ module
# (scripts/install.sh: -DPYTHON_EXECUTABLE=build/ros/venv/bin/python), so that rosrun
# starts the nodes with it.
find_package(catkin REQUIRED COMPONENTS message_generation std_msgs actionlib_msgs)

# The Python package `neuroceril` here (src/neuroceril: the ROS nodes, neuroceril.ros) is
# one namespace with the library `neuroceril` and the generated neuroceril.msg/.srv.
catkin_python_setup()

add_message_files(FILES
  Property.msg Object.msg Change.msg Environment.msg Action.msg DemoEnd.msg Ack.msg
  Intention.msg Explanation.msg Command.msg Execution.msg WorldState.msg)
add_service_files(FILES
  BaxterCommand.srv GetWorld.srv ResetWorld.srv ExplainDemo.srv)
# the execute action (actionlib): goal, result and feedback messages are generated too
add_action_files(FILES ExecutePlan.action)
generate_messages(DEPENDENCIES std_msgs actionlib_msgs)

catkin_package(CATKIN_DEPENDS message_runtime std_msgs actionlib_msgs)

catkin_install_python(
  PROGRAMS scripts/bridge.py scripts/baxter_sim.py scripts/stream_demo.py
    scripts/demo_file.py
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY launch worlds DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
