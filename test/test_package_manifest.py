"""package.xml against the code: each package that the code imports, runs or launches is
declared in the tag its use needs, each declared one is used, and tools/setup.sh installs
every one of them, on Debian and on /opt/ros/noetic.

Uses are read from the source, no import run: ``import`` statements (``ast``) and the ROS
commands run, of the package and scripts/, of setup.py and cfg/*.cfg for building, and of
test/, bench/ and tools/ for testing; ``pkg=`` and ``$(find X)`` of launch/*.launch and
test/*.test; and CMakeLists.txt. A third-party module or a command that none of the tables
below names fails the test: say there which rosdep key provides it, and declare that key in
package.xml.
"""
import ast
import functools
import glob
import os
import re
import sys
import xml.etree.ElementTree as ET
from collections import defaultdict

import pytest

from conftest import ROOT

#: Top-level module -> the rosdep key that provides it (a ROS package: its own name).
MODULE_KEYS = {
    "rospy": "rospy", "rosgraph": "rosgraph", "roslaunch": "roslaunch", "rosbag": "rosbag",
    "rosnode": "rosnode", "rostest": "rostest", "genpy": "genpy", "tf2_ros": "tf2_ros",
    "std_msgs": "std_msgs", "geometry_msgs": "geometry_msgs", "sensor_msgs": "sensor_msgs",
    "diagnostic_msgs": "diagnostic_msgs", "visualization_msgs": "visualization_msgs",
    "rosgraph_msgs": "rosgraph_msgs", "dynamic_reconfigure": "dynamic_reconfigure",
    "numpy": "python3-numpy", "scipy": "python3-scipy", "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib", "PIL": "python3-pil", "pytest": "python3-pytest",
    "hypothesis": "python3-hypothesis",
    "numba": "python3-numba", "setuptools": "python3-setuptools",
    "catkin_pkg": "python3-catkin-pkg", "rospkg": "python3-rospkg",
    # PyPI's OpenNI2 bindings have no rosdep key; the library they load has.
    "openni": "libopenni2-dev",
    "motmetrics": None,
}
#: Modules only PyPI has (no rosdep key) -> the PyPI name tools/setup.sh pip-installs.
PYPI = {"motmetrics": "motmetrics", "openni": "openni"}
#: ROS commands the code runs -> the rosdep key of the package that has them.
COMMAND_KEYS = {"roscore": "roslaunch", "roslaunch": "roslaunch", "rosrun": "rosbash",
                "rosparam": "rosparam", "rostopic": "rostopic", "rosnode": "rosnode",
                "rostest": "rostest", "rosbag": "rosbag"}
#: rosdep key -> its Debian 12 packages (ROS keys only: a python3-* or lib* key is its
#: package's name, on Debian and Ubuntu alike). On /opt/ros/noetic a ROS key is
#: ros-noetic-<key, - for _>.
DEBIAN = {
    "catkin": ("catkin",),
    "message_generation": ("ros-message-generation",),
    "message_runtime": ("ros-message-runtime",),
    "std_msgs": ("libstd-msgs-dev", "python3-std-msgs"),
    "geometry_msgs": ("libgeometry-msgs-dev", "python3-geometry-msgs"),
    "sensor_msgs": ("libsensor-msgs-dev", "python3-sensor-msgs"),
    "dynamic_reconfigure": ("libdynamic-reconfigure-config-init-mutex-dev",
                            "python3-dynamic-reconfigure"),
    "rospy": ("python3-rospy",),
    "rosgraph": ("python3-rosgraph",),
    # rosdep's roslaunch brings paramiko (ssh, for <machine>); Debian only recommends it.
    "roslaunch": ("python3-roslaunch", "python3-paramiko"),
    "rosbag": ("python3-rosbag",),
    "tf2_ros": ("python3-tf2-ros",),
    "diagnostic_msgs": ("python3-diagnostic-msgs",),
    "visualization_msgs": ("python3-visualization-msgs",),
    "rviz": ("rviz",),
    "rostest": ("librostest-dev", "python3-rostest"),
    "rosnode": ("python3-rosnode",),
    "rosparam": ("python3-rosparam",),
    "rostopic": ("python3-rostopic",),
    "rosbash": ("rosbash",),
    "rosgraph_msgs": ("python3-rosgraph-msgs",),
    "genpy": ("python3-genpy",),
}
#: package.xml tag -> the uses it declares. ``test`` is also met by ``exec``.
TAG_USES = {"buildtool_depend": {"build"}, "build_depend": {"build"},
            "build_export_depend": {"export"}, "buildtool_export_depend": {"export"},
            "exec_depend": {"exec"}, "depend": {"build", "export", "exec"},
            "test_depend": {"test"}}
#: Where code is read, and the use its imports and commands are.
RUN_DIRS, TEST_DIRS = ("where_pkg", "scripts"), ("test", "bench", "tools")
SELF = "where_pkg"


def python_files(folder):
    """The Python files under ``folder``: *.py, and scripts without a suffix."""
    for base, dirs, files in os.walk(os.path.join(ROOT, folder)):
        dirs[:] = [d for d in dirs if d != "__pycache__"]
        for name in files:
            path = os.path.join(base, name)
            if name.endswith(".py"):
                yield path
            elif "." not in name:
                with open(path, "rb") as handle:
                    if b"python" in handle.readline():
                        yield path


def local_modules():
    """Modules of this repository, imported from beside the importer (conftest, bench)."""
    names = {SELF}
    for folder in TEST_DIRS:
        names |= {os.path.basename(p)[:-3] for p in python_files(folder) if p.endswith(".py")}
    return names


def code_uses(path):
    """(top-level modules not in the standard library, ROS commands) of a Python file."""
    with open(path, encoding="utf-8") as handle:
        tree = ast.parse(handle.read(), path)
    modules, commands = set(), set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            modules |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            modules.add(node.module.split(".")[0])
        elif isinstance(node, ast.Constant) and node.value in COMMAND_KEYS:
            commands.add(node.value)
    return modules - set(sys.stdlib_module_names), commands


def launch_keys(path):
    """The packages a launch or test file runs or finds (not this one)."""
    root = ET.parse(path).getroot()
    keys = {e.get("pkg") for e in root.iter() if e.get("pkg")}
    for element in root.iter():
        for text in [*element.attrib.values(), element.text or ""]:
            keys |= set(re.findall(r"\$\(find (\w+)\)", text))
    return keys - {SELF}


def cmake_uses():
    """{use: {key}} of CMakeLists.txt: find_package (build; test inside the testing block),
    generate_messages DEPENDENCIES and generate_dynamic_reconfigure_options (build, export),
    catkin_package CATKIN_DEPENDS (exec)."""
    with open(os.path.join(ROOT, "CMakeLists.txt"), encoding="utf-8") as handle:
        text = re.sub(r"#.*", "", handle.read())
    block = re.search(r"\bif\s*\(\s*CATKIN_ENABLE_TESTING\s*\)(.*?)\bendif\s*\(", text, re.S)
    testing = block.group(1) if block else ""
    main = text.replace(block.group(0), "") if block else text

    def names(args):   # CMake keywords are upper case, package names not
        return {word for word in args.split() if not word.isupper()}

    def calls(command, body):
        return [names(m) for m in re.findall(rf"\b{command}\s*\(([^)]*)\)", body)]

    uses = defaultdict(set)
    for use, body in (("build", main), ("test", testing)):
        for found in calls("find_package", body):
            uses[use] |= found
    # Generated messages and reconfigure headers: their users build against these too.
    for found in calls("generate_messages", main):
        uses["build"] |= found
        uses["export"] |= found
    if calls("generate_dynamic_reconfigure_options", main):
        uses["build"].add("dynamic_reconfigure")
        uses["export"].add("dynamic_reconfigure")
    for args in re.findall(r"\bcatkin_package\s*\(([^)]*)\)", main):
        depends = re.search(r"CATKIN_DEPENDS((?:\s+[a-z]\w*)+)", args)
        uses["exec"] |= names(depends.group(1)) if depends else set()
    return uses


@functools.lru_cache(maxsize=None)
def uses():
    """{key: {use: [where]}} of everything read, and the modules no table names."""
    found = defaultdict(lambda: defaultdict(list))
    unknown = defaultdict(list)
    local = local_modules()

    def add(key, use, where):
        found[key][use].append(os.path.relpath(where, ROOT))

    sources = (("exec", [p for f in RUN_DIRS for p in python_files(f)]),
               ("test", [p for f in TEST_DIRS for p in python_files(f)]),
               ("build", [os.path.join(ROOT, "setup.py"),
                          *glob.glob(os.path.join(ROOT, "cfg", "*.cfg"))]))
    for use, paths in sources:
        for path in paths:
            if os.path.samefile(path, __file__):
                continue     # its tables name every command, and use none
            modules, commands = code_uses(path)
            for module in modules - local:
                if module not in MODULE_KEYS:
                    unknown[module].append(os.path.relpath(path, ROOT))
                elif MODULE_KEYS[module] is not None:
                    add(MODULE_KEYS[module], use, path)
            for command in commands:
                add(COMMAND_KEYS[command], use, path)
    for folder, suffix, use, runner in (("launch", ".launch", "exec", "roslaunch"),
                                        ("test", ".test", "test", "rostest")):
        for name in sorted(os.listdir(os.path.join(ROOT, folder))):
            if name.endswith(suffix):
                path = os.path.join(ROOT, folder, name)
                for key in launch_keys(path) | {runner}:
                    add(key, use, path)
    for use, keys in cmake_uses().items():
        for key in keys - {SELF}:
            add(key, use, os.path.join(ROOT, "CMakeLists.txt"))
    return found, unknown


def needed(use_map):
    """The uses a key must be declared for (a test use is met by an exec one)."""
    kinds = set(use_map)
    return kinds - {"test"} if "exec" in kinds else kinds


def declared():
    """{key: {use}} of package.xml, its conditions evaluated for ROS_PYTHON_VERSION 3."""
    out = defaultdict(set)
    for element in ET.parse(os.path.join(ROOT, "package.xml")).getroot():
        if element.tag not in TAG_USES:
            continue
        condition = element.get("condition")
        if condition is not None:
            match = re.fullmatch(r"\$ROS_PYTHON_VERSION\s*(==|!=)\s*(\d)", condition.strip())
            assert match, f"package.xml: condition {condition!r}: teach this test to read it"
            if (match.group(1) == "==") != (match.group(2) == "3"):
                continue
        out[element.text.strip()] |= TAG_USES[element.tag]
    return out


pytestmark = pytest.mark.skipif(not hasattr(sys, "stdlib_module_names"),
                                reason="sys.stdlib_module_names needs Python 3.10")


def test_every_import_has_a_key():
    _, unknown = uses()
    assert not unknown, ("modules of no known package (add each to MODULE_KEYS with its "
                         "rosdep key, and the key to package.xml): "
                         + "; ".join(f"{m} in {sorted(set(w))[:3]}" for m, w in unknown.items()))


def test_every_use_is_declared():
    found, _ = uses()
    have = declared()
    missing = {}
    for key, use_map in found.items():
        kinds = needed(use_map) - have.get(key, set())
        if kinds:
            missing[key] = (sorted(kinds), sorted({w for k in kinds for w in use_map[k]})[:3])
    assert not missing, "used but not declared (key: [uses], where): " + "; ".join(
        f"{key}: {kinds} in {where}" for key, (kinds, where) in sorted(missing.items()))


def test_every_declaration_is_used_as_declared():
    found, _ = uses()
    wrong = {}
    for key, kinds in declared().items():
        need = needed(found.get(key, {}))
        if kinds != need:
            wrong[key] = (sorted(kinds), sorted(need))
    assert not wrong, "declared for other uses than the code's (key: declared, used): " + \
        "; ".join(f"{key}: {d} vs {u}" for key, (d, u) in sorted(wrong.items()))


def setup_lists():
    """tools/setup.sh's packages: {branch: {name}} for noetic and debian, and pip's names."""
    with open(os.path.join(ROOT, "tools", "setup.sh"), encoding="utf-8") as handle:
        text = handle.read()
    ros = re.findall(r'^\s*ros_packages="([^"]*)"', text, re.M)
    common = re.findall(r'^\s*packages="\$ros_packages([^"]*)"', text, re.M)
    assert len(ros) == 2 and len(common) == 1, \
        "tools/setup.sh: expected ros_packages for noetic, then for Debian, and one packages"
    lists = {branch: set(names.split()) | set(common[0].split())
             for branch, names in zip(("noetic", "debian"), ros)}
    pip = set(re.findall(r'pip install [^\n]*?"([\w.-]+)==', text))
    return lists, pip


def packages_of(key, branch):
    """The Debian or Ubuntu packages of a rosdep key on a setup.sh branch."""
    if key.startswith(("python3-", "lib")):
        return (key,)
    if branch == "noetic":
        return ("ros-noetic-" + key.replace("_", "-"),)
    assert key in DEBIAN, f"{key}: add its Debian packages to DEBIAN"
    return DEBIAN[key]


@pytest.mark.parametrize("branch", ["debian", "noetic"])
def test_setup_installs_every_dependency(branch):
    lists, _ = setup_lists()
    absent = {key: [p for p in packages_of(key, branch) if p not in lists[branch]]
              for key in declared()}
    absent = {key: names for key, names in absent.items() if names}
    assert not absent, f"tools/setup.sh ({branch}) does not install: {absent}"


def test_setup_installs_the_pypi_only_modules():
    _, pip = setup_lists()
    assert set(PYPI.values()) <= pip, f"tools/setup.sh pip-installs {sorted(pip)}"
    assert {m for m, key in MODULE_KEYS.items() if key is None} <= set(PYPI), \
        "a module without a rosdep key must be in PYPI"
