<launch>
  <!-- The whole PSN: calibration on the parameter server, the units (one per sensor of the
       layout, started by where_units), the WHERE fusion node, and optionally rviz.

       source:=sim      the simulated world (where_sim_world) walks the scenario's people; it
                        loops the scenario when its duration ends. sim_mode:=depth (default):
                        each unit renders its simulated Kinect depth image and runs the depth
                        human detector; sim_mode:=detections: the light detection-level model.
       source:=openni2  each unit opens its sensor's `device` (URI) or `oni` (recording) entry
                        of the config; relative .oni names are looked up in oni_dir first
                        (default: the config file's folder). Recordings play on one clock:
                        every unit shows the frame recorded at the same instant (stamped
                        with the time it plays at), skipping frames it is late for;
                        playback_speed:=0.5 or 2 plays slower or faster, start_offset:=S
                        starts S seconds into the recordings. truth:=DIR/truth.jsonl (the
                        truth where_record_oni wrote with them) plays that on /sim/people,
                        on the same clock: where_eval live scores the played recording.
       Relative paths (oni_dir, truth, a scenario path) are relative to the folder roslaunch
       runs in.

       roslaunch where_pkg psn.launch [config:=FILE] [scenario:=FILE] [source:=sim|openni2]
                 [sim_mode:=depth|detections] [depth_size:="[W, H]"] [oni_dir:=DIR]
                 [loop:=true] [playback_speed:=X] [start_offset:=S] [truth:=FILE]
                 [publish_depth:=true] [method:=where|paper|distance]
                 [rviz:=true] [gestures:=true] [gestures_config:=FILE]
       gestures:=true   where_gestures evaluates /where and publishes /where/gestures.
       roslaunch's ros-args option lists the arguments, each with its doc (below).

       The calibration replaces whatever /psn held (a previous launch on the same master),
       and each node's private parameters are cleared before this file sets them: a second
       launch with another config runs exactly that config. where_fusion, where_units, the
       world and where_gestures are required: one that dies (a bad config, scenario or
       method stops it at start) ends the launch, its message in the output. A unit that
       dies is restarted by where_units; rviz may be closed.                              -->
  <arg name="config" default="$(find where_pkg)/config/paper.yaml"
       doc="the layout YAML (sensors and their calibration), loaded as /psn"/>
  <arg name="scenario" default="$(find where_pkg)/config/scenarios/paper_walk.yaml"
       doc="source sim: the scenario file the simulated world walks (/sim/scenario)"/>
  <arg name="source" default="sim"
       doc="what the units observe: sim (the simulated world) or openni2 (devices or .oni)"/>
  <arg name="sim_mode" default="depth"
       doc="source sim: depth (render depth images, run the detector) or detections (light)"/>
  <arg name="depth_size" default="[320, 240]"
       doc="source sim: [width, height] in pixels of the simulated depth images"/>
  <arg name="oni_dir" default="$(eval arg('config').rpartition('/')[0])"
       doc="source openni2: folder searched first for relative .oni names of the config"/>
  <arg name="loop" default="false"
       doc="source openni2: true plays each .oni recording again when it ends"/>
  <arg name="playback_speed" default="1.0"
       doc="source openni2, .oni: times the recorded pace (0.5 half speed, 2 double)"/>
  <arg name="start_offset" default="0.0"
       doc="source openni2, .oni: seconds into the recordings to start at"/>
  <arg name="truth" default="none"
       doc="source openni2, .oni: a truth.jsonl of the recordings to play on /sim/people"/>
  <arg name="publish_depth" default="false"
       doc="true: each unit also publishes its depth image and camera info"/>
  <arg name="method" default="where"
       doc="fusion rule of where_fusion: where, paper or distance"/>
  <arg name="rviz" default="false" doc="true: start rviz with launch/psn.rviz"/>
  <arg name="gestures" default="false"
       doc="true: start where_gestures (events on /where/gestures)"/>
  <arg name="gestures_config" default="$(find where_pkg)/config/gestures/default.yaml"
       doc="gestures: the where_gestures configuration file"/>

  <!-- The calibration (layout YAML), read by the units and the fusion node. clear_params
       deletes the old /psn first: a load alone merges into it. -->
  <group ns="psn" clear_params="true">
    <rosparam command="load" file="$(arg config)"/>
  </group>
  <!-- Relative paths given here are relative to the folder roslaunch runs in ($PWD): the
       nodes run in ROS_HOME. A scenario given by name alone (paper_crowd) is looked up in
       the package's config/scenarios. -->
  <param name="/sim/scenario" if="$(eval arg('source') == 'sim')"
         value="$(eval arg('scenario') if arg('scenario').startswith('/') or '/' not in arg('scenario') else optenv('PWD', '.') + '/' + arg('scenario'))"/>
  <!-- The depth human detector reports body centres: the layouts' default measurement
       (docs/method.md). Light simulated units (sim_mode detections) report the near
       surface; where learns that bias from the stream. -->

  <!-- Ground truth on /sim/people: without it the simulated units see nobody. -->
  <node pkg="where_pkg" type="where_sim_world" name="world" ns="sim" output="screen"
        required="true" clear_params="true" if="$(eval arg('source') == 'sim')"/>

  <!-- A played recording's truth on /sim/people, on the recordings' clock. -->
  <node pkg="where_pkg" type="where_sim_world" name="world" ns="sim" output="screen"
        required="true" clear_params="true"
        if="$(eval arg('source') == 'openni2' and arg('truth') != 'none')">
    <param name="truth" value="$(eval arg('truth') if arg('truth').startswith('/') else optenv('PWD', '.') + '/' + arg('truth'))"/>
    <param name="layout_ns" value="/psn"/>
  </node>

  <!-- /<id>/where_unit for every sensor id in /psn/sensors, publishing /<id>/detector.
       Required: it stops the units when it ends. It restarts a unit that dies itself. -->
  <node pkg="where_pkg" type="where_units" name="where_units" output="screen"
        required="true" clear_params="true">
    <param name="source" value="$(arg source)"/>
    <param name="layout_ns" value="/psn"/>
    <param name="publish_depth" value="$(arg publish_depth)"/>
    <param name="sim_mode" value="$(arg sim_mode)" if="$(eval arg('source') == 'sim')"/>
    <rosparam param="depth_size" subst_value="true"
              if="$(eval arg('source') == 'sim')">$(arg depth_size)</rosparam>
    <param name="oni_dir" if="$(eval arg('source') == 'openni2')"
           value="$(eval arg('oni_dir') if arg('oni_dir').startswith('/') else optenv('PWD', '.') + '/' + arg('oni_dir'))"/>
    <param name="loop" value="$(arg loop)" if="$(eval arg('source') == 'openni2')"/>
    <param name="playback_speed" value="$(arg playback_speed)"
           if="$(eval arg('source') == 'openni2')"/>
    <param name="start_offset" value="$(arg start_offset)"
           if="$(eval arg('source') == 'openni2')"/>
  </node>

  <node pkg="where_pkg" type="where_fusion" name="where_fusion" output="screen"
        required="true" clear_params="true">
    <param name="method" value="$(arg method)"/>
    <param name="layout_ns" value="/psn"/>
  </node>

  <node pkg="where_pkg" type="where_gestures" name="where_gestures" output="screen"
        required="true" clear_params="true" if="$(arg gestures)">
    <param name="config" value="$(arg gestures_config)"/>
    <param name="layout_ns" value="/psn"/>
  </node>

  <node pkg="rviz" type="rviz" name="rviz" args="-d $(find where_pkg)/launch/psn.rviz"
        if="$(arg rviz)"/>
</launch>
