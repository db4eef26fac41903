"""Tests of the simulator's evaluation knobs: the fixed-size calibration error, clock skew and
seeded random layouts."""
import math

import numpy as np
import pytest

from where_pkg.config import ConfigError, read_yaml
from where_pkg.sim import Simulation, scenario_from_dict
from where_pkg.sim.random_layout import random_layout

BASE = read_yaml("config/scenarios/paper_crowd.yaml", "scenario")


def scenario(**changes):
    return scenario_from_dict({**BASE, "duration": 2.0, **changes}, base_dir="config/scenarios")


def test_fixed_calibration_error_has_the_stated_size():
    sc = scenario(calibration_error={"translation": 0.1, "rotation": 2.0, "model": "fixed"})
    sim = Simulation(sc)
    for sid in sc.layout.sensor_ids:
        true, cal = sim.true_geometries[sid], sc.layout.sensors[sid]
        shift = np.subtract(true.position, cal.position)
        assert math.hypot(*shift[:2]) == pytest.approx(0.1) and shift[2] == 0.0
        assert abs(true.orientation[2] - cal.orientation[2]) == pytest.approx(2.0)
        assert true.orientation[:2] == pytest.approx(cal.orientation[:2])


def test_gaussian_calibration_error_is_unchanged_by_default():
    """Existing scenarios draw the very same sensor poses as before the model key existed."""
    a = Simulation(scenario()).true_geometries
    b = Simulation(scenario(calibration_error={**BASE["calibration_error"],
                                               "model": "gaussian"})).true_geometries
    assert all(np.array_equal(a[s].position, b[s].position) for s in a)


def test_bad_calibration_model_is_named():
    with pytest.raises(ConfigError, match="calibration_error.model"):
        scenario(calibration_error={"translation": 0.1, "model": "uniform"})


def test_clock_skew_delays_every_second_unit():
    """Lagging units report in frame k what they saw in frame k - lag; the others now."""
    plain = Simulation(scenario()).run()
    skewed = Simulation(scenario(clock_skew=0.1)).run()     # 3 frames at 30 Hz
    ids = scenario().layout.sensor_ids
    lagging = set(ids[1::2])

    def of(frame, sensors):
        return sorted((d.sensor, d.name, d.position) for d in frame.detections
                      if d.sensor in sensors)

    for k in (10, 30, 50):
        assert of(skewed[k], set(ids) - lagging) == of(plain[k], set(ids) - lagging)
        assert of(skewed[k], lagging) == of(plain[k - 3], lagging)
        assert skewed[k].people == tuple(
            p.__class__(p.id, p.floor, p.torso,
                        tuple(s for s in p.seen_by if s not in lagging)
                        + tuple(s for s in plain[k - 3].people[i].seen_by if s in lagging))
            for i, p in enumerate(plain[k].people))
    assert not of(skewed[1], lagging)


def test_random_layouts_are_seeded_and_overlap():
    a, b = random_layout({"sensors": 5}, 7), random_layout({"sensors": 5}, 7)
    assert a.to_dict() == b.to_dict()
    assert a.to_dict() != random_layout({"sensors": 5}, 8).to_dict()
    for sid in a.sensor_ids:
        x, y, z = a.sensors[sid].position
        assert (x in (0.0, 6.0) or y in (0.0, 5.0)) and 2.0 <= z <= 2.8


def test_random_layout_scenario_redraws_with_the_seed():
    data = {k: v for k, v in BASE.items() if k != "room"}
    sc = scenario_from_dict({**data, "layout": {"random": {"sensors": 3}}, "seed": 4})
    again = sc.with_overrides(seed=5)
    assert len(sc.layout.sensor_ids) == 3
    assert sc.layout.to_dict() != again.layout.to_dict()
    assert sc.room.x[0] >= 0.0 and sc.room.x[1] <= 6.0 and sc.room.y[1] <= 5.0
    assert len(Simulation(sc.with_overrides(duration=0.5)).run()) == 15


@pytest.mark.parametrize("spec, named", [
    ({"sensors": 1}, "sensors"), ({"room": [6]}, "room"), ({"pitch": [10, 95]}, "pitch"),
    ({"colour": 1}, "colour"),
    ({"sensors": 12, "room": [1.0, 1.0], "min_overlap": 5.0}, "no layout"),
])
def test_bad_random_layouts_are_named(spec, named):
    with pytest.raises(ConfigError, match=named):
        random_layout(spec, 0)
