<?xml version="1.0"?>
<package format="3">
  <name>where_pkg</name>
  <version>0.1.0</version>
  <description>
    WHERE: fuses the humans detected by the units of a Perception Sensor Network (several
    partly overlapping depth sensors) into one set of people, each once, on /where.
  </description>
  <maintainer email="where_pkg@example.org">where_pkg developers</maintainer>
  <license>MIT</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <exec_depend>message_runtime</exec_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-numpy</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-scipy</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-yaml</exec_depend>
  <test_depend>rostest</test_depend>
  <test_depend condition="$ROS_PYTHON_VERSION == 3">python3-pytest</test_depend>
  <test_depend condition="$ROS_PYTHON_VERSION == 3">python3-hypothesis</test_depend>
</package>
