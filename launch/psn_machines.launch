<launch>
  <!-- The paper's four-unit PSN started from the master host alone: master.launch here,
       and one unit.launch on each unit host through roslaunch machine entries (ssh).
       An example to copy and edit: host names, user and env loader are this example's.
       docs/deploy.md says what each host needs (ssh key in known_hosts, python3-paramiko on
       the master, the env loader script exporting ROS_IP, the package installed).

       roslaunch where_pkg psn_machines.launch [config:=FILE] [fusion_params:=FILE]
                 [user:=NAME] [env_loader:=PATH] [unit1:=HOST] [unit2:=HOST] [unit3:=HOST]
                 [unit4:=HOST] [source:=openni2|sim] [respawn_delay:=S] [timeout:=S]

       Each unit takes its sensor's device or oni from the calibration (config) unless its
       include below sets device or oni. To start the units by hand instead, run
       unit.launch on each unit host and master.launch here. roslaunch's ros-args option
       lists the arguments, each with its doc (below).                                     -->
  <arg name="config" default="$(find where_pkg)/config/paper.yaml"
       doc="the layout YAML (sensors and their calibration), loaded as /psn"/>
  <arg name="fusion_params" default="none"
       doc="a YAML file of where_fusion's private parameters; none: its defaults"/>
  <arg name="user" default="psn" doc="the ssh user on every unit host"/>
  <arg name="env_loader" default="/opt/where_pkg/env_loader.sh"
       doc="on each unit host, the script that sets up ROS for the remote nodes"/>
  <arg name="timeout" default="20.0"
       doc="seconds to wait for a unit host's roslaunch to connect (machine timeout)"/>
  <arg name="unit1" default="psn-unit1" doc="host name or address of id1's unit host"/>
  <arg name="unit2" default="psn-unit2" doc="host name or address of id2's unit host"/>
  <arg name="unit3" default="psn-unit3" doc="host name or address of id3's unit host"/>
  <arg name="unit4" default="psn-unit4" doc="host name or address of id4's unit host"/>
  <arg name="source" default="openni2"
       doc="what the units observe: openni2 (their sensors) or sim (a world run here)"/>
  <arg name="respawn_delay" default="1.0"
       doc="seconds before a unit or where_fusion is started again after it died"/>

  <!-- The master host's own nodes (no machine: this host). -->
  <include file="$(find where_pkg)/launch/master.launch">
    <arg name="config" value="$(arg config)"/>
    <arg name="fusion_params" value="$(arg fusion_params)"/>
    <arg name="respawn_delay" value="$(arg respawn_delay)"/>
    <arg name="world" value="$(eval arg('source') == 'sim')"/>
    <arg name="sim_mode" value="detections"/>
  </include>

  <machine name="unit1" address="$(arg unit1)" user="$(arg user)"
           env-loader="$(arg env_loader)" timeout="$(arg timeout)"/>
  <machine name="unit2" address="$(arg unit2)" user="$(arg user)"
           env-loader="$(arg env_loader)" timeout="$(arg timeout)"/>
  <machine name="unit3" address="$(arg unit3)" user="$(arg user)"
           env-loader="$(arg env_loader)" timeout="$(arg timeout)"/>
  <machine name="unit4" address="$(arg unit4)" user="$(arg user)"
           env-loader="$(arg env_loader)" timeout="$(arg timeout)"/>

  <include file="$(find where_pkg)/launch/unit.launch">
    <arg name="sensor" value="id1"/>
    <arg name="machine" value="unit1"/>
    <arg name="source" value="$(arg source)"/>
    <arg name="sim_mode" value="detections"/>
    <arg name="respawn_delay" value="$(arg respawn_delay)"/>
  </include>
  <include file="$(find where_pkg)/launch/unit.launch">
    <arg name="sensor" value="id2"/>
    <arg name="machine" value="unit2"/>
    <arg name="source" value="$(arg source)"/>
    <arg name="sim_mode" value="detections"/>
    <arg name="respawn_delay" value="$(arg respawn_delay)"/>
  </include>
  <include file="$(find where_pkg)/launch/unit.launch">
    <arg name="sensor" value="id3"/>
    <arg name="machine" value="unit3"/>
    <arg name="source" value="$(arg source)"/>
    <arg name="sim_mode" value="detections"/>
    <arg name="respawn_delay" value="$(arg respawn_delay)"/>
  </include>
  <include file="$(find where_pkg)/launch/unit.launch">
    <arg name="sensor" value="id4"/>
    <arg name="machine" value="unit4"/>
    <arg name="source" value="$(arg source)"/>
    <arg name="sim_mode" value="detections"/>
    <arg name="respawn_delay" value="$(arg respawn_delay)"/>
  </include>
</launch>
