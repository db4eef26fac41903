<launch>
  <!-- The whole PSN: calibration on the parameter server, the units (one per sensor of the
       layout, started by where_units), the WHERE fusion node, and optionally rviz. With
       source:=sim the simulated world (where_sim_world) walks the scenario's people and
       the units observe them; the world loops the scenario when its duration ends.

       roslaunch where_pkg psn.launch [config:=FILE] [scenario:=FILE] [source:=sim]
                                      [method:=where|paper|distance] [rviz:=true]      -->
  <arg name="config" default="$(find where_pkg)/config/paper.yaml"/>
  <arg name="scenario" default="$(find where_pkg)/config/scenarios/paper_walk.yaml"/>
  <arg name="source" default="sim"/>
  <arg name="method" default="where"/>
  <arg name="rviz" default="false"/>

  <!-- The calibration (layout YAML), read by the units and the fusion node. -->
  <rosparam command="load" file="$(arg config)" ns="psn"/>
  <param name="/sim/scenario" value="$(arg scenario)"/>

  <!-- Ground truth on /sim/people. -->
  <node pkg="where_pkg" type="where_sim_world" name="world" ns="sim" output="screen"
        if="$(eval arg('source') == 'sim')"/>

  <!-- /<id>/where_unit for every sensor id in /psn/sensors, publishing /<id>/detector. -->
  <node pkg="where_pkg" type="where_units" name="where_units" output="screen">
    <param name="source" value="$(arg source)"/>
    <param name="layout_ns" value="/psn"/>
  </node>

  <node pkg="where_pkg" type="where_fusion" name="where_fusion" output="screen">
    <param name="method" value="$(arg method)"/>
    <param name="layout_ns" value="/psn"/>
  </node>

  <node pkg="rviz" type="rviz" name="rviz" args="-d $(find where_pkg)/launch/psn.rviz"
        if="$(arg rviz)"/>
</launch>
