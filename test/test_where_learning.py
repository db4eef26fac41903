"""What ``where`` learns of its units from the stream: bias, lag, noise, and the pairs it
refuses to learn from. Simulated units whose errors the layout does not state."""
from __future__ import annotations

import os

import numpy as np
import pytest

from where_pkg.fusion import Fuser
from where_pkg.fusion.where.calibration import consensus_pairs
from where_pkg.fusion.where.errors import ErrorModel
from where_pkg.layout import layout_from_dict
from where_pkg.sim import Simulation, load_scenario, scenario_from_dict

from conftest import ROOT

SCENARIOS = os.path.join(ROOT, "config", "scenarios")


def simulated(name: str, seed: int = 1, **overrides):
    """(layout as written, frames) of a scenario whose units declare nothing."""
    base = load_scenario(os.path.join(SCENARIOS, name))
    data = {**base.data, "declare": False, "seed": seed, **overrides}
    scenario = scenario_from_dict(data, source=f"{name} {overrides}", base_dir=SCENARIOS)
    return scenario.layout, Simulation(scenario).run()


def learnt(layout, frames, **options):
    """The fuser after the frames, and the count errors of each frame."""
    data = layout.with_fusion("where").to_dict()
    data["fusion"]["where"] = options
    fuser = Fuser(layout_from_dict(data))
    errors = []
    for frame in frames:
        humans = fuser.fuse(frame.detections)
        errors.append(len(humans) - sum(1 for p in frame.people if p.seen_by))
    return fuser, np.array(errors)


def test_undeclared_near_surface_reports_are_learnt_as_a_bias():
    # Every report 0.2 m towards its sensor; the layout says nothing. Facing units put each
    # person 0.4 m apart along the line between them until the bias is learnt.
    layout, frames = simulated("ring6_crowd.yaml", surface_bias=0.0, surface_offset=0.2,
                               duration=10.0)
    fuser, errors = learnt(layout, frames)
    bias = [v["bias_m"] for v in fuser.report().values()]
    assert min(bias) > 0.1 and max(bias) < 0.3, bias
    assert np.mean(errors[-150:] == 0) >= 0.98


def test_an_undeclared_bias_is_learnt_in_the_first_frames():
    # The same reports, the first second of six seeds: before the offsets are first solved
    # each person is two (14 wrong frames of 180 when first solved after 5 frames).
    wrong = 0
    for seed in range(1, 7):
        layout, frames = simulated("ring6_crowd.yaml", seed=seed, surface_bias=0.0,
                                   surface_offset=0.2, duration=1.0)
        wrong += int(np.sum(learnt(layout, frames)[1] != 0))
    assert wrong <= 8


def test_a_unit_whose_frames_lag_is_learnt_as_a_lag():
    # Every second unit reports what it saw 6 frames ago (200 ms at 30 Hz).
    layout, frames = simulated("ring6_crowd.yaml", clock_skew=0.2, duration=12.0)
    fuser, _ = learnt(layout, frames)
    lag = {sid: v["lag_frames"] for sid, v in fuser.report().items()}
    ids = sorted(lag)
    behind = np.mean([lag[s] for s in ids[1::2]]) - np.mean([lag[s] for s in ids[0::2]])
    assert behind == pytest.approx(6.0, abs=1.5), lag


@pytest.mark.parametrize("sigma", [0.1, 0.2])
def test_report_noise_is_learnt(sigma):
    # Isotropic floor-plane noise of a known sigma, far above the 0.05 m prior.
    layout, frames = simulated("ring6_crowd.yaml", lateral_noise=0.0, position_noise=sigma,
                               duration=8.0)
    fuser, _ = learnt(layout, frames)
    learnt_sigma = np.median([0.5 * (v["sigma_along_m"] + v["sigma_across_m"])
                              for v in fuser.report().values()])
    assert 0.6 * sigma < learnt_sigma < 1.3 * sigma


@pytest.mark.parametrize("scatter, tight", [(0.02, False), (0.2, True)])
def test_a_far_report_teaches_noise_only_where_the_consensus_scatters_as_far(scatter, tight):
    # Units 0-2 agree on one person; unit 3's only report lies 0.45 m off. Where the three
    # agree within 2 cm it is a unit off (the offsets learn it) or a hidden neighbour (two
    # people side by side, each hidden from the other's units): no lesson for the noise.
    # Where they scatter by 0.2 m, it is that person's report like theirs.
    angles = np.radians([0.0, 120.0, 240.0])
    members = np.array([2.0, 2.0]) + scatter * np.stack([np.cos(angles), np.sin(angles)], 1)
    xy = np.vstack([members, [[2.45, 2.0]]])
    labels, sensor = np.array([0, 0, 0, 1]), np.array([0, 1, 2, 3])
    i, j, is_tight = consensus_pairs(labels, sensor, xy, radius=0.6)
    assert sorted(j.tolist()) == [0, 1, 2] and set(i.tolist()) == {3}
    assert is_tight.tolist() == [tight] * 3


def test_pairs_outside_the_core_teach_the_tail_not_the_noise():
    # Three units' pairs 2 cm apart, and in every frame one pair of units 0 and 2 0.5 m
    # apart that is only for the tail (a far report next to a tight consensus): the
    # Gaussian part learns the same as without them, those two units' tail share grows.
    def model_after(far_pairs: bool):
        s = 3
        model = ErrorModel(np.tile([0.05 ** 2, 0.0, 0.0], (s, 1)),
                           np.tile([0.05 ** 2, 0.0], (s, 1)), np.full(s, 0.5), np.full(s, 5.0),
                           window=300, min_pairs=5)
        rng = np.random.default_rng(1)
        for _ in range(60):
            a, b = np.array([0, 1, 2, 0]), np.array([1, 2, 0, 2])
            residual = rng.normal(0.0, 0.02, (4, 2))
            core = np.ones(4, dtype=bool)
            if far_pairs:
                residual[3] = [0.5, 0.0]
                core[3] = False
            else:
                a, b, residual, core = a[:3], b[:3], residual[:3], core[:3]
            rays = np.tile([[2.0, 0.0]], (len(a), 1))
            model.add(a, b, residual, rays, rays, np.zeros((3, len(a))), core)
            model.settle()
        return model
    plain, with_far = model_after(False), model_after(True)
    for k in range(3):
        assert with_far.sigma(k, 2.0) == pytest.approx(plain.sigma(k, 2.0))
    assert (with_far.tail_share > plain.tail_share).tolist() == [True, False, True]
