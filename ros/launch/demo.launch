<!-- End to end: roscore, the simulated Baxter, the bridge, and a demonstration streamed
     action by action; the plan is then executed on the simulator through the execute
     action, each command printed with its outcome; then everything shuts down.
     roslaunch neuroceril demo.launch demo:=replace_red_with_spare_1
     A demo:= that names no demonstration stops roslaunch at once (exit status 1), its
     first line saying why. -->
<launch>
  <arg name="demo" default="remove_red_drive_1"
       doc="the demonstration: a bundled name (ai, il, um, remove_red_drive_1, ...) or a .demo path"/>
  <arg name="backend" default="emulated" doc="inference machine: emulated, neural or check"/>
  <arg name="execute" default="true" doc="execute the plan on the simulator after streaming"/>
  <arg name="planner" default="machine"
       doc="machine: plan, watch and replan on the machine that explains; python: robot/plan.py"/>
  <arg name="ns" default="neuroceril" doc="namespace of the nodes"/>
  <arg name="journal" default="off"
       doc="the bridge's journal (off: every run starts afresh; auto, or a path)"/>

  <group ns="$(arg ns)">
    <!-- resolved while the launch file is read: a bad name fails here, before any node -->
    <param name="demo_file" command="rosrun neuroceril demo_file.py $(arg demo)"/>
  </group>
  <include file="$(find neuroceril)/launch/neuroceril.launch">
    <arg name="ns" value="$(arg ns)"/>
    <arg name="demo" value="$(arg demo)"/>
    <arg name="backend" value="$(arg backend)"/>
    <arg name="planner" value="$(arg planner)"/>
    <arg name="journal" value="$(arg journal)"/>
  </include>
  <group ns="$(arg ns)">
    <node pkg="neuroceril" type="stream_demo.py" name="stream_demo" output="screen">
      <param name="demo" type="str" value="$(arg demo)"/>
      <param name="execute" type="bool" value="$(arg execute)"/>
      <param name="end_launch" type="bool" value="true"/>
    </node>
  </group>
</launch>
