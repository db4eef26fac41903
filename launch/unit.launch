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
       machine          a roslaunch machine to run on (psn_machines.launch); empty: here.
       The unit is respawned respawn_delay seconds after it dies, also when its sensor is
       missing (it exits 2 and says why): plug the sensor in and it starts.                -->
  <arg name="sensor"/>
  <arg name="source" default="openni2"/>
  <arg name="device" default=""/>
  <arg name="oni" default=""/>
  <arg name="oni_dir" default=""/>
  <arg name="loop" default="false"/>
  <arg name="rate" default=""/>
  <arg name="sim_mode" default="depth"/>
  <arg name="depth_size" default="[320, 240]"/>
  <arg name="scenario" default=""/>
  <arg name="publish_depth" default="false"/>
  <arg name="layout_ns" default="/psn"/>
  <arg name="respawn_delay" default="1.0"/>
  <arg name="machine" default=""/>

  <group ns="$(arg sensor)">
    <node pkg="where_pkg" type="where_unit" name="where_unit" output="screen"
          machine="$(arg machine)" respawn="true" respawn_delay="$(arg respawn_delay)">
      <param name="sensor" type="str" value="$(arg sensor)"/>
      <param name="source" value="$(arg source)"/>
      <param name="layout_ns" value="$(arg layout_ns)"/>
      <param name="publish_depth" value="$(arg publish_depth)"/>
      <param name="rate" value="$(arg rate)" if="$(eval arg('rate') != '')"/>
      <param name="device" type="str" value="$(arg device)"
             if="$(eval arg('source') == 'openni2' and arg('device') != '')"/>
      <param name="oni" type="str" value="$(arg oni)"
             if="$(eval arg('source') == 'openni2' and arg('oni') != '')"/>
      <param name="oni_dir" value="$(arg oni_dir)" if="$(eval arg('source') == 'openni2')"/>
      <param name="loop" value="$(arg loop)" if="$(eval arg('source') == 'openni2')"/>
      <param name="sim_mode" value="$(arg sim_mode)" if="$(eval arg('source') == 'sim')"/>
      <param name="scenario" type="str" value="$(arg scenario)"
             if="$(eval arg('source') == 'sim' and arg('scenario') != '')"/>
      <rosparam param="depth_size" subst_value="true"
                if="$(eval arg('source') == 'sim')">$(arg depth_size)</rosparam>
    </node>
  </group>
</launch>
