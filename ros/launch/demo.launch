<!-- End to end: roscore, the simulated Baxter, the bridge, and a demonstration streamed
     action by action; the plan is then executed on the simulator.
     roslaunch neuroceril demo.launch demo:=replace_red_with_spare_1 -->
<launch>
  <arg name="demo" default="remove_red_drive_1"/>
  <arg name="backend" default="emulated"/>
  <arg name="execute" default="true"/>
  <include file="$(find neuroceril)/launch/neuroceril.launch">
    <arg name="demo" value="$(arg demo)"/>
    <arg name="backend" value="$(arg backend)"/>
  </include>
  <node pkg="neuroceril" type="stream_demo.py" name="stream_demo" output="screen"
        required="true">
    <param name="demo" type="str" value="$(arg demo)"/>
    <param name="execute" type="bool" value="$(arg execute)"/>
  </node>
</launch>
