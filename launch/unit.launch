<launch>
  <!-- One PSN unit on its own host (docs/deploy.md): /<sensor>/where_unit, publishing
       /<sensor>/detector to the fusion node on the master host. The unit reads its
       calibration (its sensor's entry, and its device or oni) from the master's parameter
       server at layout_ns, loaded there by master.launch: nothing to copy to this host but
       the package. ROS_MASTER_URI must name the master, ROS_IP (or ROS_HOSTNAME) this host.

       roslaunch where_pkg unit.launch sensor:=ID [source:=openni2|sim]
                 [device:=URI] [oni:=FILE] [oni_dir:=DIR] [loop:=true] [rate:=HZ]
                 [sim_mode:=depth|detections] [depth_size:="[320, 240]"] [scenario:=NAME]
                 [publish_depth:=true] [layout_ns:=/psn] [respawn_delay:=S] [machine:=NAME]

       source:=openni2  (default) the sensor plugged into this host: device (an OpenNI2
                        URI) or oni (a recording) if given, else the sensor's device / oni
                        entry of the calibration, else the first device found.
       source:=sim      a simulated unit observing /sim/people of master.launch world:=true;
                        scenario defaults to the master's /sim/scenario.
       rate             frames per second (sim, oni); a device sets its own.
       machine          a roslaunch machine to run on (psn_machines.launch); none: here.
       device, oni, oni_dir, rate, scenario and machine default to none: not set.
       roslaunch's ros-args option lists the arguments, each with its doc (below).
       The unit's private parameters are cleared before this file sets them. It is
       respawned respawn_delay seconds after it dies, also when its sensor is missing (it
       exits 2 and says why): plug the sensor in and it starts.                            -->
  <arg name="sensor" doc="the sensor id in the calibration (e.g. id1): the unit's namespace"/>
  <arg name="source" default="openni2"
       doc="openni2 (the sensor on this host, or a recording) or sim (simulated unit)"/>
  <arg name="device" default="none"
       doc="openni2: the device URI to open; none: the calibration's device or oni entry"/>
  <arg name="oni" default="none"
       doc="openni2: a .oni recording to play instead of a device; none: as for device"/>
  <arg name="oni_dir" default="none"
       doc="openni2: folder searched first for a relative oni name; none: no such folder"/>
  <arg name="loop" default="false"
       doc="openni2: true plays the recording again when it ends"/>
  <arg name="rate" default="none"
       doc="frames per second (sim, oni); none: the scenario's or the recording's own"/>
  <arg name="sim_mode" default="depth"
       doc="sim: depth (render depth images, run the detector) or detections (light)"/>
  <arg name="depth_size" default="[320, 240]"
       doc="sim: [width, height] in pixels of the simulated depth images"/>
  <arg name="scenario" default="none"
       doc="sim: the scenario file; none: the master's /sim/scenario"/>
  <arg name="publish_depth" default="false"
       doc="true: also publish the depth image and camera info"/>
  <arg name="layout_ns" default="/psn"
       doc="where the calibration is on the master's parameter server"/>
  <arg name="respawn_delay" default="1.0"
       doc="seconds before the unit is started again after it died"/>
  <arg name="machine" default="none"
       doc="the roslaunch machine to run on (psn_machines.launch); none: this host"/>

  <group ns="$(arg sensor)">
    <node pkg="where_pkg" type="where_unit" name="where_unit" output="screen"
          machine="$(eval '' if arg('machine') == 'none' else arg('machine'))"
          respawn="true" respawn_delay="$(arg respawn_delay)" clear_params="true">
      <param name="sensor" type="str" value="$(arg sensor)"/>
      <param name="source" value="$(arg source)"/>
      <param name="layout_ns" value="$(arg layout_ns)"/>
      <param name="publish_depth" value="$(arg publish_depth)"/>
      <param name="rate" value="$(arg rate)" if="$(eval arg('rate') != 'none')"/>
      <param name="device" type="str" value="$(arg device)"
             if="$(eval arg('source') == 'openni2' and arg('device') != 'none')"/>
      <param name="oni" type="str" value="$(arg oni)"
             if="$(eval arg('source') == 'openni2' and arg('oni') != 'none')"/>
      <param name="oni_dir" type="str" value="$(arg oni_dir)"
             if="$(eval arg('source') == 'openni2' and arg('oni_dir') != 'none')"/>
      <param name="loop" value="$(arg loop)" if="$(eval arg('source') == 'openni2')"/>
      <param name="sim_mode" value="$(arg sim_mode)" if="$(eval arg('source') == 'sim')"/>
      <param name="scenario" type="str" value="$(arg scenario)"
             if="$(eval arg('source') == 'sim' and arg('scenario') != 'none')"/>
      <rosparam param="depth_size" subst_value="true"
                if="$(eval arg('source') == 'sim')">$(arg depth_size)</rosparam>
    </node>
  </group>
</launch>
