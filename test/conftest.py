"""Shared fixtures: the repository's layouts and the paper-figure scenes."""
import glob
import os

import pytest

from where_pkg.layout import load_layout

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONFIG = os.path.join(ROOT, "config")
SCENARIOS = os.path.join(ROOT, "test", "scenarios")
FIGURE_SCENES = sorted(glob.glob(os.path.join(SCENARIOS, "fig*.yaml")))
METHODS = ("paper", "where", "distance")


@pytest.fixture
def paper_layout():
    return load_layout(os.path.join(CONFIG, "paper.yaml"))
