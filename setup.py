"""Installs the ROS-free where_pkg library for catkin (see catkin_python_setup in CMakeLists)."""
import os

from setuptools import find_packages, setup
from catkin_pkg.python_setup import generate_distutils_setup

# Every subpackage, found rather than listed: a listed one is forgotten when a package is
# added, and the install space then fails at import (the where rule's package was).
setup(**generate_distutils_setup(
    packages=find_packages(os.path.dirname(os.path.abspath(__file__)),
                           include=["where_pkg", "where_pkg.*"]),
    package_dir={"": "."},
))
