<!-- The bridge and (unless sim:=false) the simulated Baxter, in one namespace (ns:=,
     default neuroceril: /neuroceril/demo/action, /neuroceril/execute, ...); roslaunch
     starts a roscore when none is running. A real robot: sim:=false command_service:=...
     state_service:=... (see ros/README.md). The ros-args option of roslaunch lists the
     arguments with their docs. -->
<launch>
  <arg name="ns" default="neuroceril" doc="namespace of the bridge and the simulator"/>
  <arg name="kb" default="il" doc="knowledge base: a bundled name or a .kb path"/>
  <arg name="backend" default="emulated" doc="inference machine: emulated, neural or check"/>
  <arg name="sizes" default="auto"
       doc="neural memory sizes, e.g. mem=40000,ns=40000; auto: sized for the demonstration"/>
  <arg name="seed" default="0" doc="the inference machine's seed"/>
  <arg name="sim" default="true" doc="start the simulated Baxter (false: a real robot)"/>
  <arg name="demo" default="remove_red_drive_1"
       doc="the simulator's world is deduced from this demonstration (name or .demo path)"/>
  <arg name="world" default="auto"
       doc="the simulator's world file; auto: worlds/DEMO.world when it exists"/>
  <arg name="command_service" default="baxter/command"
       doc="the robot's command service (neuroceril/BaxterCommand), relative to ns"/>
  <arg name="state_service" default="baxter/get_state"
       doc="the robot's world service (neuroceril/GetWorld), relative to ns"/>
  <arg name="state_topic" default="baxter/state"
       doc="the robot's world topic (neuroceril/WorldState), used when the service fails"/>
  <arg name="command_timeout" default="5.0" doc="seconds to wait for each acknowledgement"/>
  <arg name="command_retries" default="4" doc="retries of an unacknowledged command"/>
  <arg name="retry_backoff" default="0.5"
       doc="seconds before the first retry, doubled for each next one"/>
  <arg name="retry_backoff_max" default="4.0" doc="the longest wait between retries"/>
  <arg name="journal" default="auto"
       doc="the bridge's journal: auto (ROS_HOME/neuroceril/NODE.journal), off, or a path"/>
  <arg name="planner" default="machine"
       doc="machine: the machine that explains plans, watches and replans; python: robot/plan.py"/>
  <arg name="max_replans" default="8" doc="replans of one execution on the machine planner"/>
  <arg name="max_objects" default="500" doc="most objects in a demonstration's environment"/>
  <arg name="max_string" default="128" doc="most characters in any one text field"/>

  <group ns="$(arg ns)">
    <node if="$(arg sim)" pkg="neuroceril" type="baxter_sim.py" name="baxter_sim"
          output="screen">
      <param name="demo" type="str" value="$(arg demo)"/>
      <param name="world" type="str" value="$(arg world)"/>
    </node>

    <node pkg="neuroceril" type="bridge.py" name="bridge" output="screen">
      <param name="kb" type="str" value="$(arg kb)"/>
      <param name="backend" type="str" value="$(arg backend)"/>
      <param name="sizes" type="str" value="$(arg sizes)"/>
      <param name="seed" type="int" value="$(arg seed)"/>
      <param name="command_service" type="str" value="$(arg command_service)"/>
      <param name="state_service" type="str" value="$(arg state_service)"/>
      <param name="state_topic" type="str" value="$(arg state_topic)"/>
      <param name="command_timeout" type="double" value="$(arg command_timeout)"/>
      <param name="command_retries" type="int" value="$(arg command_retries)"/>
      <param name="retry_backoff" type="double" value="$(arg retry_backoff)"/>
      <param name="retry_backoff_max" type="double" value="$(arg retry_backoff_max)"/>
      <param name="journal" type="str" value="$(arg journal)"/>
      <param name="planner" type="str" value="$(arg planner)"/>
      <param name="max_replans" type="int" value="$(arg max_replans)"/>
      <param name="max_objects" type="int" value="$(arg max_objects)"/>
      <param name="max_string" type="int" value="$(arg max_string)"/>
    </node>
  </group>
</launch>
