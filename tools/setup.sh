#!/usr/bin/env bash
# Installs what where_pkg needs and builds its catkin workspace in .ws/. Safe to run again.
#
# Debian 12: ROS 1 from Debian's own packages (run as root, or with sudo).
# Ubuntu 20.04 + ROS Noetic: with /opt/ros/noetic present, the ROS packages come from there
# (ros-noetic-*), the rest from Ubuntu; see README.md.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"

# Every dependency in package.xml, by its Debian (or ros-noetic-*) name; the rosdep key of
# each name is in test/test_package_manifest.py, which checks these lists against it.
if [ -f /opt/ros/noetic/setup.bash ]; then
  ros_packages="ros-noetic-ros-base ros-noetic-catkin ros-noetic-message-generation
    ros-noetic-message-runtime ros-noetic-std-msgs ros-noetic-geometry-msgs
    ros-noetic-sensor-msgs ros-noetic-dynamic-reconfigure ros-noetic-rospy ros-noetic-rosgraph
    ros-noetic-roslaunch ros-noetic-rosbag ros-noetic-tf2-ros ros-noetic-diagnostic-msgs
    ros-noetic-visualization-msgs ros-noetic-rviz ros-noetic-rostest ros-noetic-rosnode
    ros-noetic-rosparam ros-noetic-rostopic ros-noetic-rosbash ros-noetic-rosgraph-msgs
    ros-noetic-genpy python3-catkin-pkg"
else
  # python3-paramiko: roslaunch's <machine> launches (psn_machines.launch) need it, and
  # Debian has it only as a recommendation of python3-roslaunch.
  ros_packages="ros-core-dev catkin python3-catkin-pkg python3-rospy python3-rosgraph
    python3-rostest librostest-dev python3-rosbag python3-roslaunch python3-paramiko
    python3-rosnode python3-rosparam python3-rostopic rosbash python3-genpy
    python3-rosgraph-msgs ros-message-generation ros-message-runtime
    libstd-msgs-dev libgeometry-msgs-dev libsensor-msgs-dev libvisualization-msgs-dev
    libdiagnostic-msgs-dev python3-std-msgs python3-geometry-msgs python3-sensor-msgs
    python3-visualization-msgs python3-diagnostic-msgs python3-tf2-ros
    python3-dynamic-reconfigure libdynamic-reconfigure-config-init-mutex-dev rviz"
fi
packages="$ros_packages python3-setuptools python3-rospkg python3-numpy python3-scipy python3-numba
  python3-yaml python3-pytest python3-hypothesis python3-matplotlib python3-pil python3-pandas
  python3-xmltodict flake8 python3-pip libopenni2-0 libopenni2-dev cmake g++ make
  xvfb x11-apps imagemagick"

missing=""
for p in $packages; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" \
    || missing="$missing $p"
done
if [ -n "$missing" ]; then
  echo "setup: installing Debian packages:$missing"
  sudo=""
  if [ "$(id -u)" != 0 ]; then
    command -v sudo >/dev/null || { echo "setup: need root (or sudo) to install:$missing" >&2; exit 1; }
    sudo=sudo
  fi
  $sudo apt-get update -q
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q --no-install-recommends $missing
fi

# OpenNI2's Python bindings (ctypes over Debian's libOpenNI2) are only on PyPI. Debian's pip
# refuses system installs without --break-system-packages; older pips do not know the flag.
if ! /usr/bin/python3 -c "import openni" 2>/dev/null; then
  echo "setup: installing PyPI's openni (OpenNI2 bindings) for /usr/bin/python3"
  /usr/bin/python3 -m pip install -q --break-system-packages "openni==2.3.0" 2>/dev/null \
    || /usr/bin/python3 -m pip install -q "openni==2.3.0"
fi

# motmetrics (CLEAR-MOT and IDF1 for where_eval) is only on PyPI; its dependencies (numpy,
# scipy, pandas, xmltodict) come from Debian above, so pip adds nothing else.
if ! /usr/bin/python3 -c "import motmetrics" 2>/dev/null; then
  echo "setup: installing PyPI's motmetrics for /usr/bin/python3"
  /usr/bin/python3 -m pip install -q --break-system-packages "motmetrics==1.4.0" 2>/dev/null \
    || /usr/bin/python3 -m pip install -q "motmetrics==1.4.0"
fi

# The catkin workspace. .ws/src/where_pkg mirrors this checkout entry by entry (links), all
# but .ws itself: a link to the whole checkout would put the workspace inside its own
# package, and rosrun would find every script several times over.
mkdir -p .ws/src
[ -L .ws/src/where_pkg ] && rm .ws/src/where_pkg
mkdir -p .ws/src/where_pkg
find .ws/src/where_pkg -maxdepth 1 -type l -delete
for entry in * .ci; do
  [ -e "$entry" ] && ln -s "../../../$entry" ".ws/src/where_pkg/$entry"
done
if [ -f /opt/ros/noetic/setup.bash ]; then
  set +u; source /opt/ros/noetic/setup.bash; set -u
fi
export PATH="/usr/bin:$PATH"   # Debian's ROS 1 is built for /usr/bin/python3
echo "setup: building the catkin workspace in .ws/"
catkin_make -C .ws -DPYTHON_EXECUTABLE=/usr/bin/python3 -DCMAKE_BUILD_TYPE=Release \
  > .ws/build.log 2>&1 || { tail -40 .ws/build.log >&2; echo "setup: catkin_make failed (full log: .ws/build.log)" >&2; exit 1; }
# where's compiled kernels (numba): compiled once into their cache now, not by the first
# node or test that fuses (about 10 s).
/usr/bin/python3 -c "from where_pkg.fusion.where import kernels; print(kernels.describe())" \
  || echo "setup: where's compiled kernels did not load; where runs its numpy reference" >&2
echo "setup: ready. Use it with:  source tools/env.sh"
