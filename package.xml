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

  <!-- Every key is checked against what the code imports, runs and launches, and against
       what tools/setup.sh installs, by test/test_package_manifest.py. Two Python modules
       have no rosdep key, being on PyPI only, and tools/setup.sh installs them with pip:
       motmetrics (where_eval's CLEAR-MOT and IDF1) and openni (the OpenNI2 bindings, over
       the libOpenNI2 declared below). -->

  <!-- Building: catkin, setup.py, the messages. -->
  <buildtool_depend>catkin</buildtool_depend>
  <buildtool_depend condition="$ROS_PYTHON_VERSION == 3">python3-setuptools</buildtool_depend>
  <buildtool_depend condition="$ROS_PYTHON_VERSION == 3">python3-catkin-pkg</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <!-- where_fusion's live settings: cfg/Fusion.cfg generated at build time, served. -->
  <depend>dynamic_reconfigure</depend>

  <!-- Running: the nodes, the launch files, where_eval, where_record_oni. -->
  <exec_depend>message_runtime</exec_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>genpy</exec_depend>
  <exec_depend>rosgraph</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-rospkg</exec_depend>
  <exec_depend>roslaunch</exec_depend>
  <exec_depend>rosbag</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rviz</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-numpy</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-scipy</exec_depend>
  <!-- where's compiled kernels; without it where runs its numpy reference, slower. -->
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-numba</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-yaml</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-matplotlib</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-pil</exec_depend>
  <!-- -dev: the unversioned libOpenNI2.so that the openni bindings load. -->
  <exec_depend>libopenni2-dev</exec_depend>

  <!-- Testing: rostest files, their check nodes, the pytest suite, bench/. -->
  <test_depend>rostest</test_depend>
  <test_depend>rosnode</test_depend>
  <test_depend>rosparam</test_depend>
  <test_depend>rostopic</test_depend>
  <test_depend>rosbash</test_depend>
  <test_depend>rosgraph_msgs</test_depend>
  <test_depend condition="$ROS_PYTHON_VERSION == 3">python3-pytest</test_depend>
  <test_depend condition="$ROS_PYTHON_VERSION == 3">python3-hypothesis</test_depend>
</package>
