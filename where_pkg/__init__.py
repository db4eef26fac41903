"""where_pkg: fusing the humans detected by a Perception Sensor Network (ROS-free core)."""

# The generated messages (where_pkg.msg) live in the catkin devel space; extending the
# package path finds them even when this source folder is first on sys.path.
__path__ = __import__("pkgutil").extend_path(__path__, __name__)

__version__ = "0.1.0"
