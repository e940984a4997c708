<!-- The bridge and (unless sim:=false) the simulated Baxter; roslaunch starts a roscore
     when none is running. A real robot: sim:=false command_service:=... state_service:=...
     (see ros/README.md). -->
<launch>
  <arg name="kb" default="il"/>
  <arg name="backend" default="emulated"/>
  <arg name="sizes" default=""/>
  <arg name="seed" default="0"/>
  <arg name="sim" default="true"/>
  <!-- the simulator's world: deduced from this demonstration, with worlds/DEMO.world -->
  <arg name="demo" default="remove_red_drive_1"/>
  <arg name="world" default=""/>
  <arg name="command_service" default="baxter/command"/>
  <arg name="state_service" default="baxter/get_state"/>
  <arg name="state_topic" default="baxter/state"/>
  <arg name="command_timeout" default="5.0"/>
  <arg name="command_retries" default="2"/>

  <node if="$(arg sim)" pkg="neuroceril" type="baxter_sim.py" name="baxter_sim"
        output="screen">
    <param name="demo" type="str" value="$(arg demo)"/>
    <param name="world" type="str" value="$(arg world)"/>
  </node>

  <node pkg="neuroceril" type="bridge.py" name="neuroceril_bridge" output="screen">
    <param name="kb" type="str" value="$(arg kb)"/>
    <param name="backend" type="str" value="$(arg backend)"/>
    <param name="sizes" type="str" value="$(arg sizes)"/>
    <param name="seed" type="int" value="$(arg seed)"/>
    <param name="command_service" type="str" value="$(arg command_service)"/>
    <param name="state_service" type="str" value="$(arg state_service)"/>
    <param name="state_topic" type="str" value="$(arg state_topic)"/>
    <param name="command_timeout" type="double" value="$(arg command_timeout)"/>
    <param name="command_retries" type="int" value="$(arg command_retries)"/>
  </node>
</launch>
