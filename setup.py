"""Installs the ROS-free where_pkg library for catkin (see catkin_python_setup in CMakeLists)."""
from setuptools import setup
from catkin_pkg.python_setup import generate_distutils_setup

setup(**generate_distutils_setup(
    packages=["where_pkg", "where_pkg.cli", "where_pkg.datasets", "where_pkg.depth",
              "where_pkg.evaluation", "where_pkg.fusion", "where_pkg.gestures", "where_pkg.ros",
              "where_pkg.sim"],
    package_dir={"": "."},
))
