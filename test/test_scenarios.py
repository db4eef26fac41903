"""The paper's figures, rebuilt as scene files: the count each method keeps, as the paper says."""
import os

import pytest

from conftest import FIGURE_SCENES, METHODS
from where_pkg.fusion import Fuser
from where_pkg.sim.scenes import load_scene

CASES = [(path, method) for path in FIGURE_SCENES for method in METHODS]


@pytest.mark.parametrize("path, method", CASES,
                         ids=[f"{os.path.basename(p)[:-5]}-{m}" for p, m in CASES])
def test_figure_counts(path, method):
    scene = load_scene(path)
    assert method in scene.expected_count, f"{path} states no count for {method}"
    humans = Fuser(scene.layout.with_fusion(method)).fuse(scene.detections)
    assert len(humans) == scene.expected_count[method]
    assert sum(1 + len(h.merged) for h in humans) == len(scene.detections)


@pytest.mark.parametrize("path", FIGURE_SCENES, ids=lambda p: os.path.basename(p)[:-5])
def test_figure_groups_are_one_person_each_with_where(path):
    scene = load_scene(path)
    for human in Fuser(scene.layout.with_fusion("where")).fuse(scene.detections):
        people = {scene.source_of[(d.sensor, d.name)] for d in (human.kept, *human.merged)}
        assert len(people) == 1


def test_fig5_keeps_p09_from_id1():
    scene = load_scene(FIGURE_SCENES[0])
    assert os.path.basename(FIGURE_SCENES[0]) == "fig5_parallel.yaml"
    for method in METHODS:
        kept = {scene.source_of[(h.kept.sensor, h.kept.name)]: h.kept
                for h in Fuser(scene.layout.with_fusion(method)).fuse(scene.detections)}
        for person, sensor in scene.expected_kept.items():
            assert kept[person].sensor == sensor
        assert kept["P9"].name == "p09"


def test_every_figure_is_tested():
    names = {os.path.basename(p) for p in FIGURE_SCENES}
    assert {"fig5_parallel.yaml", "fig6_facing.yaml", "fig7_border.yaml", "fig8_four.yaml",
            "fig9_crowd.yaml"} <= names
