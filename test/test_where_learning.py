"""What ``where`` learns of its units from the stream: bias, lag, noise, and the pairs it
refuses to learn from. Simulated units whose errors the layout does not state."""
from __future__ import annotations

import os

import numpy as np
import pytest

from where_pkg.fusion import Fuser
from where_pkg.fusion.where.calibration import VelocityMemory, consensus_pairs
from where_pkg.fusion.where.errors import ErrorModel, chosen_share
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


def test_noise_near_the_spacing_of_people_is_learnt_from_the_steps_of_tracks():
    # 0.3 m noise: the pairs it learns from lie within the calibration radius (0.6 m), so they
    # are the smaller errors, and from them alone it learnt 0.13-0.16 m. Its units' own tracks
    # step by the whole noise.
    layout, frames = simulated("ring6_crowd.yaml", lateral_noise=0.0, position_noise=0.3,
                               duration=6.0)
    fuser, _ = learnt(layout, frames)
    report = fuser.report().values()
    sigmas = [0.5 * (v["sigma_along_m"] + v["sigma_across_m"]) for v in report]
    assert 0.85 * 0.3 < np.median(sigmas) < 1.2 * 0.3, sigmas
    # The report says the steps widened it (where_fuse's summary, /diagnostics).
    assert np.median([max(v["widened_by_steps"]) for v in report]) > 1.3, list(report)


def _walked_steps(rng, sigma: float, every: int = 1, repeat: bool = False,
                  period: float | None = None, turn: float = 0.01):
    """The steps VelocityMemory finds over 200 frames of 20 walkers at 3 cm a frame, turning
    by ``turn`` a frame, reported with ``sigma`` noise every ``every`` frames (fused again
    unchanged in the frames between with ``repeat``); frames ``period`` seconds apart where
    given (None: no stamps)."""
    memory = VelocityMemory()
    heading = rng.uniform(0.0, 2.0 * np.pi, 20)
    truth = rng.uniform(0.0, 5.0, (20, 2))
    out, last = [], None
    for frame in range(200):
        heading += turn
        truth += 0.03 * np.column_stack([np.cos(heading), np.sin(heading)])
        keys = [("u", str(k)) for k in range(20)]
        stamp = None if period is None else frame * period
        if frame % every == 0:
            last = truth + rng.normal(0.0, sigma, truth.shape)
        elif not repeat:
            memory.update([], np.zeros((0, 2)), stamp)
            continue
        memory.update(keys, last, stamp)
        out.append(memory.steps[1])
    return np.concatenate(out)


@pytest.mark.parametrize("every, repeat, period", [(1, False, None), (2, False, None),
                                                   (2, True, None), (1, False, 1 / 30)])
def test_the_steps_of_a_track_scatter_as_one_report(every, repeat, period):
    steps = _walked_steps(np.random.default_rng(3), 0.1, every, repeat, period)
    assert len(steps) > 1000
    assert np.std(steps, axis=0) == pytest.approx([0.1, 0.1], rel=0.08)


def test_the_steps_of_a_steady_walker_are_nearly_nil():
    assert np.abs(_walked_steps(np.random.default_rng(4), 0.0)).max() < 0.002


def test_frames_far_apart_in_time_give_no_steps():
    # 1 Hz: walkers turn and change pace between its frames, and their steps would be
    # motion, not noise. The same frames unstamped are taken as a stream's, and 2 Hz
    # (Wildtrack's annotations) still gives steps.
    walk = dict(sigma=0.0, turn=0.3)
    assert len(_walked_steps(np.random.default_rng(4), period=1.0, **walk)) == 0
    assert len(_walked_steps(np.random.default_rng(4), period=None, **walk)) > 1000
    assert len(_walked_steps(np.random.default_rng(4), period=0.5, **walk)) > 1000


def _model_taught(pair_sigma: float, step_sigma: float | None) -> ErrorModel:
    """A model of three units taught pairs with ``pair_sigma`` noise and steps along
    tracks with ``step_sigma`` (None: no steps), both along x at 2 m."""
    model = ErrorModel(np.tile([0.05 ** 2, 0.0, 0.0], (3, 1)), np.tile([0.05 ** 2, 0.0], (3, 1)),
                       np.full(3, 0.5), np.full(3, 5.0), window=300, min_pairs=5)
    rng, step_rng = np.random.default_rng(2), np.random.default_rng(5)
    for _ in range(60):
        a, b = np.array([0, 1, 2]), np.array([1, 2, 0])
        rays = np.tile([[2.0, 0.0]], (3, 1))
        model.add(a, b, rng.normal(0.0, pair_sigma * np.sqrt(2.0), (3, 2)), rays, rays,
                  np.zeros((3, 3)), np.ones(3, dtype=bool))
        if step_sigma is not None:
            model.add_steps(np.repeat(np.arange(3), 4), step_rng.normal(0.0, step_sigma, (12, 2)),
                            np.tile([[2.0, 0.0]], (12, 1)))
        model.settle()
    return model


def test_steps_wider_than_the_pairs_widen_the_model_and_narrower_do_not_narrow_it():
    assert _model_taught(0.1, 0.3).sigma(0, 2.0) == pytest.approx((0.3, 0.3), rel=0.15)
    # A unit's error that holds from frame to frame does not show in its steps.
    assert _model_taught(0.1, 0.01).sigma(0, 2.0) == pytest.approx(
        _model_taught(0.1, None).sigma(0, 2.0))


def test_the_share_of_a_gaussian_within_a_reach_is_its_truncated_second_moment():
    e = np.random.default_rng(1).normal(0.0, 0.2, (200000, 2))
    r2 = np.sum(e ** 2, axis=1)
    for reach in (0.1, 0.3, 0.6):
        kept = r2[r2 < reach ** 2]
        assert chosen_share(np.array([reach]), np.array([0.04]))[0] == pytest.approx(
            kept.mean() / r2.mean(), rel=0.02)
    assert chosen_share(np.array([np.inf, 0.0]), np.array([0.04, 0.04])).tolist() == [1.0, 0.0]


def _model_taught_near(sigma: float, told: bool, frames: int = 60) -> ErrorModel:
    """A model of three units (prior 0.05 m) taught only the pairs of one person's reports,
    ``sigma`` noise each, that a neighbour 0.25-0.9 m away let be chosen (within 0.6 m and
    0.3 m nearer than the neighbour), their reach told or not."""
    model = ErrorModel(np.tile([0.05 ** 2, 0.0, 0.0], (3, 1)), np.tile([0.05 ** 2, 0.0], (3, 1)),
                       np.full(3, 0.5), np.full(3, 5.0), window=300, min_pairs=5)
    rng = np.random.default_rng(7)
    a, b = np.array([0, 1, 2] * 4), np.array([1, 2, 0] * 4)
    rays = np.tile([[2.0, 0.0]], (12, 1))
    for _ in range(frames):
        e = rng.normal(0.0, sigma * np.sqrt(2.0), (12, 2))
        reach = np.minimum(0.6, rng.uniform(0.25, 0.9, 12) - 0.3)
        near = np.hypot(e[:, 0], e[:, 1]) < reach
        model.add(a[near], b[near], e[near], rays[near], rays[near], np.zeros((3, near.sum())),
                  np.ones(near.sum(), dtype=bool), reach[near] if told else None)
        model.settle()
    return model


def test_pairs_chosen_by_being_near_teach_the_whole_noise_when_their_reach_is_known():
    # Snapshots: 60 frames, no tracks. Alone, the pairs chosen near show two thirds of the
    # 0.2 m noise; told how near each had to be, the model learns it.
    assert max(_model_taught_near(0.2, told=False).sigma(0, 2.0)) < 0.14
    assert _model_taught_near(0.2, told=True).sigma(0, 2.0) == pytest.approx((0.2, 0.2),
                                                                             rel=0.2)
    # Where the model is already as wide, it stays.
    assert _model_taught_near(0.03, told=True).sigma(0, 2.0) == pytest.approx(
        _model_taught_near(0.03, told=False).sigma(0, 2.0))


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
