<launch>
  <!-- The master host of a PSN spread over several machines (docs/deploy.md): the
       calibration on the parameter server at /psn (read by every unit host), the WHERE
       fusion node, and optionally the simulated world, where_gestures and rviz. Run it where
       roscore runs (roslaunch starts one when ROS_MASTER_URI names this host and none is up);
       each unit host runs unit.launch. psn.launch is the same PSN on one machine.

       roslaunch where_pkg master.launch [config:=FILE] [method:=where|paper|distance]
                 [fusion_params:=FILE] [respawn_delay:=S]
                 [world:=true] [scenario:=NAME] [sim_mode:=depth|detections]
                 [gestures:=true] [gestures_config:=FILE] [rviz:=true]

       fusion_params:=FILE  a YAML file of where_fusion's private parameters (max_age,
                            max_future, tracking, and the admission settings
                            allowed_publishers, max_rate, max_skew; docs/deploy.md).
       world:=true          the simulated world (where_sim_world, /sim/people) runs here;
                            unit hosts then run unit.launch source:=sim. scenario is a file
                            name looked up in each host's config/scenarios/ (or a path that
                            exists on every host), set as /sim/scenario for all of them.
       sim_mode             with world:=true, what the simulated units run (the same value
                            as their unit.launch sim_mode): depth renders and detects depth
                            images, detections is the light detection-level model.
       where_fusion is respawned respawn_delay seconds after it dies.                       -->
  <arg name="config" default="$(find where_pkg)/config/paper.yaml"/>
  <arg name="method" default="where"/>
  <arg name="fusion_params" default=""/>
  <arg name="respawn_delay" default="1.0"/>
  <arg name="world" default="false"/>
  <arg name="scenario" default="paper_walk.yaml"/>
  <arg name="sim_mode" default="depth"/>
  <arg name="gestures" default="false"/>
  <arg name="gestures_config" default="$(find where_pkg)/config/gestures/default.yaml"/>
  <arg name="rviz" default="false"/>

  <!-- The calibration: unit hosts read their sensor's entry from here, not from a file. -->
  <rosparam command="load" file="$(arg config)" ns="psn"/>
  <param name="/sim/scenario" value="$(arg scenario)" if="$(arg world)"/>
  <!-- The depth human detector reports body centres: the layouts' default measurement
       (docs/method.md). Light simulated units (sim_mode detections) report the near
       surface; where learns that bias from the stream. -->

  <node pkg="where_pkg" type="where_sim_world" name="world" ns="sim" output="screen"
        if="$(arg world)"/>

  <node pkg="where_pkg" type="where_fusion" name="where_fusion" output="screen"
        respawn="true" respawn_delay="$(arg respawn_delay)">
    <param name="method" value="$(arg method)"/>
    <param name="layout_ns" value="/psn"/>
    <rosparam command="load" file="$(arg fusion_params)"
              if="$(eval arg('fusion_params') != '')"/>
  </node>

  <node pkg="where_pkg" type="where_gestures" name="where_gestures" output="screen"
        if="$(arg gestures)">
    <param name="config" value="$(arg gestures_config)"/>
    <param name="layout_ns" value="/psn"/>
  </node>

  <node pkg="rviz" type="rviz" name="rviz" args="-d $(find where_pkg)/launch/psn.rviz"
        if="$(arg rviz)"/>
</launch>
