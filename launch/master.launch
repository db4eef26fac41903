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
       roslaunch's ros-args option lists the arguments, each with its doc (below).

       The calibration replaces whatever /psn held, and each node's private parameters are
       cleared before this file sets them: a second launch runs exactly its config.
       where_fusion is respawned respawn_delay seconds after it dies, so that the PSN
       outlives a crash; a configuration error (a bad config or method) then repeats its
       message every respawn_delay until it is fixed (psn.launch ends instead). The world,
       without which simulated units see nobody, ends the launch when it dies.           -->
  <arg name="config" default="$(find where_pkg)/config/paper.yaml"
       doc="the layout YAML (sensors and their calibration), loaded as /psn for every host"/>
  <arg name="method" default="where"
       doc="fusion rule of where_fusion: where, paper or distance"/>
  <arg name="fusion_params" default="none"
       doc="a YAML file of where_fusion's private parameters; none: its defaults"/>
  <arg name="respawn_delay" default="1.0"
       doc="seconds before where_fusion is started again after it died"/>
  <arg name="world" default="false"
       doc="true: the simulated world (/sim/people) runs here, for unit.launch source:=sim"/>
  <arg name="scenario" default="paper_walk.yaml"
       doc="world: the scenario (a name in config/scenarios/ or a path), /sim/scenario"/>
  <arg name="sim_mode" default="depth"
       doc="world: what the simulated units run, depth or detections (as their sim_mode)"/>
  <arg name="gestures" default="false"
       doc="true: start where_gestures (events on /where/gestures)"/>
  <arg name="gestures_config" default="$(find where_pkg)/config/gestures/default.yaml"
       doc="gestures: the where_gestures configuration file"/>
  <arg name="rviz" default="false" doc="true: start rviz with launch/psn.rviz"/>

  <!-- The calibration: unit hosts read their sensor's entry from here, not from a file.
       clear_params deletes the old /psn first: a load alone merges into it. -->
  <group ns="psn" clear_params="true">
    <rosparam command="load" file="$(arg config)"/>
  </group>
  <param name="/sim/scenario" value="$(arg scenario)" if="$(arg world)"/>
  <!-- The depth human detector reports body centres: the layouts' default measurement
       (docs/method.md). Light simulated units (sim_mode detections) report the near
       surface; where learns that bias from the stream. -->

  <node pkg="where_pkg" type="where_sim_world" name="world" ns="sim" output="screen"
        required="true" clear_params="true" if="$(arg world)"/>

  <node pkg="where_pkg" type="where_fusion" name="where_fusion" output="screen"
        respawn="true" respawn_delay="$(arg respawn_delay)" clear_params="true">
    <param name="method" value="$(arg method)"/>
    <param name="layout_ns" value="/psn"/>
    <rosparam command="load" file="$(arg fusion_params)"
              if="$(eval arg('fusion_params') != 'none')"/>
  </node>

  <node pkg="where_pkg" type="where_gestures" name="where_gestures" output="screen"
        clear_params="true" if="$(arg gestures)">
    <param name="config" value="$(arg gestures_config)"/>
    <param name="layout_ns" value="/psn"/>
  </node>

  <node pkg="rviz" type="rviz" name="rviz" args="-d $(find where_pkg)/launch/psn.rviz"
        if="$(arg rviz)"/>
</launch>
