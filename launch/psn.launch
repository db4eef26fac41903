<launch>
  <!-- The whole PSN: calibration on the parameter server, the units (one per sensor of the
       layout, started by where_units), the WHERE fusion node, and optionally rviz.

       source:=sim      the simulated world (where_sim_world) walks the scenario's people; it
                        loops the scenario when its duration ends. sim_mode:=depth (default):
                        each unit renders its simulated Kinect depth image and runs the depth
                        human detector; sim_mode:=detections: the light detection-level model.
       source:=openni2  each unit opens its sensor's `device` (URI) or `oni` (recording) entry
                        of the config; relative .oni names are looked up in oni_dir first.

       roslaunch where_pkg psn.launch [config:=FILE] [scenario:=FILE] [source:=sim|openni2]
                 [sim_mode:=depth|detections] [oni_dir:=DIR] [loop:=true]
                 [publish_depth:=true] [method:=where|paper|distance] [rviz:=true]
                 [gestures:=true] [gestures_config:=FILE]
       gestures:=true   where_gestures evaluates /where and publishes /where/gestures.      -->
  <arg name="config" default="$(find where_pkg)/config/paper.yaml"/>
  <arg name="scenario" default="$(find where_pkg)/config/scenarios/paper_walk.yaml"/>
  <arg name="source" default="sim"/>
  <arg name="sim_mode" default="depth"/>
  <arg name="depth_size" default="[320, 240]"/>
  <arg name="oni_dir" default=""/>
  <arg name="loop" default="false"/>
  <arg name="publish_depth" default="false"/>
  <arg name="method" default="where"/>
  <arg name="rviz" default="false"/>
  <arg name="gestures" default="false"/>
  <arg name="gestures_config" default="$(find where_pkg)/config/gestures/default.yaml"/>

  <!-- The calibration (layout YAML), read by the units and the fusion node. -->
  <rosparam command="load" file="$(arg config)" ns="psn"/>
  <param name="/sim/scenario" value="$(arg scenario)" if="$(eval arg('source') == 'sim')"/>
  <!-- The depth human detector reports body centres: the layouts' default measurement
       (docs/method.md). Light simulated units (sim_mode detections) report the near
       surface; where learns that bias from the stream. -->

  <!-- Ground truth on /sim/people. -->
  <node pkg="where_pkg" type="where_sim_world" name="world" ns="sim" output="screen"
        if="$(eval arg('source') == 'sim')"/>

  <!-- /<id>/where_unit for every sensor id in /psn/sensors, publishing /<id>/detector. -->
  <node pkg="where_pkg" type="where_units" name="where_units" output="screen">
    <param name="source" value="$(arg source)"/>
    <param name="layout_ns" value="/psn"/>
    <param name="publish_depth" value="$(arg publish_depth)"/>
    <param name="sim_mode" value="$(arg sim_mode)" if="$(eval arg('source') == 'sim')"/>
    <rosparam param="depth_size" subst_value="true"
              if="$(eval arg('source') == 'sim')">$(arg depth_size)</rosparam>
    <param name="oni_dir" value="$(arg oni_dir)" if="$(eval arg('source') == 'openni2')"/>
    <param name="loop" value="$(arg loop)" if="$(eval arg('source') == 'openni2')"/>
  </node>

  <node pkg="where_pkg" type="where_fusion" name="where_fusion" output="screen">
    <param name="method" value="$(arg method)"/>
    <param name="layout_ns" value="/psn"/>
  </node>

  <node pkg="where_pkg" type="where_gestures" name="where_gestures" output="screen"
        if="$(arg gestures)">
    <param name="config" value="$(arg gestures_config)"/>
    <param name="layout_ns" value="/psn"/>
  </node>

  <node pkg="rviz" type="rviz" name="rviz" args="-d $(find where_pkg)/launch/psn.rviz"
        if="$(arg rviz)"/>
</launch>
