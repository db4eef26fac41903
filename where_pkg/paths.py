"""Where the package's shipped files are (config/, launch/, the scenes): in a checkout or
devel space beside the Python package, in an install space under ``<prefix>/share``.

Found without ROS, since the core runs without it; rospkg, when present, is the last resort
(a package path set by hand).
"""
from __future__ import annotations

import os

PACKAGE = "where_pkg"


def _ships_files(folder: str) -> bool:
    return (os.path.isfile(os.path.join(folder, "package.xml"))
            and os.path.isdir(os.path.join(folder, "config")))


def package_candidates(module_file: str = __file__) -> list[str]:
    """Folders that may hold the shipped files, in the order they are tried: the checkout
    the module lies in (as linked, then as resolved), then ``<prefix>/share/where_pkg``
    for every prefix above it (an install space's lib/python3/dist-packages, or /usr)."""
    out = []
    for module in (os.path.abspath(module_file), os.path.realpath(module_file)):
        package = os.path.dirname(module)
        out.append(os.path.dirname(package))
        parent = os.path.dirname(package)
        while True:
            out.append(os.path.join(parent, "share", PACKAGE))
            if os.path.dirname(parent) == parent:
                break
            parent = os.path.dirname(parent)
    return list(dict.fromkeys(out))


def find_package_dir(module_file: str = __file__) -> str | None:
    """The first of :func:`package_candidates` that ships the files, else rospkg's path
    for the package; None if neither knows it."""
    for folder in package_candidates(module_file):
        if _ships_files(folder):
            return folder
    try:
        import rospkg
        folder = rospkg.RosPack().get_path(PACKAGE)
    except Exception:   # no rospkg, or the package is not on ROS_PACKAGE_PATH
        return None
    return folder if _ships_files(folder) else None


#: The folder of the shipped files. Where none is found it is the checkout's place, so
#: that a missing file is reported with the path it was looked for at.
PACKAGE_DIR = find_package_dir() or package_candidates()[0]
CONFIG_DIR = os.path.join(PACKAGE_DIR, "config")
#: The paper's figure scenes and the tests' scenarios (test/scenarios/, installed too).
SCENE_DIR = os.path.join(PACKAGE_DIR, "test", "scenarios")
